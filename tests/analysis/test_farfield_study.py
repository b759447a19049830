"""The far-field radius study's meshes, its extrapolation and its refusals (the study itself runs
minutes on the paper mesh: python -m analysis.farfield_study, docs/euler_model.md)."""
import pytest

from analysis.farfield_study import main, mesh_label, richardson
from euler_flow.params import MeshParams


def test_meshes_hold_the_wall_spacing_and_add_four_rings_per_doubling():
    assert mesh_label(40.0) == "96x32:radius=40:first=0.0032"
    assert mesh_label(20.0) == "96x28:radius=20:first=0.0032" and mesh_label(320.0) == "96x44:radius=320:first=0.0032"
    far = MeshParams.from_label(mesh_label(320.0))
    assert far.first_height == 0.0032 and far.radius == 320.0 and far.nj == 44


def test_richardson_is_exact_for_an_error_linear_in_one_over_r():
    rows = [{"radius": r, "x": 6.25 + 1.5 / r} for r in (40.0, 80.0, 160.0)]
    assert richardson(rows, "x") == pytest.approx(6.25, rel=1e-14)


def test_a_radius_off_the_ladder_is_one_line_and_exit_code_2(capsys):
    assert main(["--radii", "40", "30"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "power of 2" in err[0]


def test_a_dissipation_coefficient_not_above_zero_is_one_line_and_exit_code_2(capsys):
    assert main(["--radii", "40", "--k4", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0] == "error: k4 must be > 0, got 0"
