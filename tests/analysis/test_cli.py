"""The aeroharvest command line: the contract of its options, JSON keys and bad-input handling."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from analysis.cli import main

EXE = str(Path(sys.executable).parent / "aeroharvest")


def run(*args, timeout=120):
    return subprocess.run([EXE, *args], capture_output=True, text=True, timeout=timeout)


def test_flutter_json_through_the_console_script():
    p = run("flutter", "--aero", "strip", "--mount", "none", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert round(out["ustar_f"], 4) == 6.3246 and round(out["omega_f"], 4) == 0.0846
    assert out["version"] and out["section"]["mu"] == 100.0 and out["mount"] == "none"


def test_lco_json_keys(capsys):
    code = main(["lco", "--aero", "strip", "--model", "fom", "--ustar", "7.0", "--mount", "plunge", "--chi", "0.2",
                 "--r", "1.0", "--t-end", "1500", "--window", "500", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("alpha", "xi", "delta", "v", "power", "power_common", "period", "ratio_xi_alpha",
                "phase_xi_alpha_deg", "status", "version", "section", "scheme", "dt"):
        assert key in out, key
    assert out["power_common"] == pytest.approx(out["power"] * 0.04)
    assert out["section"]["beta_alpha"] == 100.0 and out["dt"] == 0.2


def test_lco_history_holds_the_march_the_measure_came_from(capsys, tmp_path):
    import numpy as np

    from aero_struct.cycles import measure_cycle

    path = tmp_path / "h" / "run.npz"
    assert main(["lco", "--t-end", "1500", "--window", "500", "--history", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    h = np.load(path)
    assert len(h["t"]) == 1500 / 0.2 + 1 and h["t"][-1] == pytest.approx(1500.0)
    m = measure_cycle(h["t"], h["alpha"], h["xi"], h["delta"], h["v"], h["power"], 500.0, 0.04)
    for k in ("alpha", "xi", "delta", "v", "power", "period"):
        assert getattr(m, k) == out[k], k
    assert sorted(p.name for p in path.parent.iterdir()) == ["run.npz"]  # written whole, nothing left over


def test_rom_json_with_the_first_harmonic(capsys):
    """The paper basis at 7.0 (docs/rom_method.md, section 2) and the first-harmonic cycles: the full
    model's period within 1 % of its marched 74.32 (measured 73.98)."""
    assert main(["rom", "--mount", "plunge", "--basis", "paper", "--basis-at", "7.0", "--harmonic", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [m["role"] for m in out["modes"]] == ["flutter", "second"]
    assert out["modes"][1]["real"] == pytest.approx(-0.071964, abs=1e-6)
    assert out["biorthonormality_error"] < 1e-12
    h = out["first_harmonic"]
    assert h["fom"]["period"] == pytest.approx(74.32, rel=0.01)
    assert h["rom_error_percent"]["v"] == pytest.approx(100.0 * (h["rom"]["v"] / h["fom"]["v"] - 1.0))


def test_rom_json_of_the_forced_basis(capsys):
    """The forced basis (docs/rom_method.md, section 2): the flutter pair as its one mode, two more
    coordinates, its shift the flutter pair's frequency; the JSON names the basis used."""
    assert main(["rom", "--basis", "forced", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["basis"] == "forced" and out["m"] == 4 and [m["role"] for m in out["modes"]] == ["flutter"]
    assert out["forced_shift"] == out["modes"][0]["imag"]
    assert out["coordinates"][2:] == ["Re y[forced]", "Im y[forced]"]
    assert main(["rom", "--json"]) == 0  # the default on strip theory, auto, is the paper's
    assert json.loads(capsys.readouterr().out)["basis"] == "paper"


def test_set_changes_the_section(capsys):
    assert main(["flutter", "--set", "omega_delta=1000", "--json"]) == 0
    assert round(json.loads(capsys.readouterr().out)["ustar_f"], 4) == 6.2851  # the flap-locked 2-DOF section


def test_modes_json_lists_the_flutter_pair_and_the_pole(capsys):
    assert main(["modes", "--ustar", "7.0", "--mount", "plunge", "--chi", "0.2", "--r", "1.0", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    lead = out["modes"][0]
    assert lead["real"] == pytest.approx(0.020091, abs=1e-6) and lead["imag"] == pytest.approx(0.073765, abs=1e-6)
    assert out["transducer_decay"] == pytest.approx(-1 / 7.0)


BAD = [
    (["flutter", "--mount", "plunge", "--r", "-1"], "r must be > 0"),
    (["flutter", "--mount", "plunge", "--r", "0"], "r must be > 0"),
    (["flutter", "--mount", "plunge", "--chi", "nan"], "finite"),
    (["flutter", "--mount", "tail"], "invalid choice"),
    (["flutter", "--set", "nu=3"], "unknown parameter"),
    (["flutter", "--set", "mu"], "NAME=VALUE"),
    (["flutter", "--set", "mu=-1"], "mu must be > 0"),
    (["flutter", "--set", "mu=0"], "mu must be > 0"),
    (["flutter", "--set", "x_alpha=0.7"], "positive definite"),
    (["lco", "--ustar", "0"], "U* must be > 0"),
    (["lco", "--ustar", "-7"], "U* must be > 0"),
    (["modes", "--ustar", "inf"], "finite"),
    (["lco", "--window", "4000"], "window"),
    (["lco", "--dt", "0"], "dt must be > 0"),
    (["lco", "--t-end", "100.1"], "whole number of steps"),
    (["lco", "--beta", "50", "--set", "beta_alpha=60"], "disagree"),
    (["lco", "--scheme", "rk4"], "invalid choice"),
    (["lco", "--model", "hybrid"], "invalid choice"),
    (["lco", "--model", "rom", "--basis", "pairs:x"], "basis"),
    (["rom", "--mount", "plunge", "--basis", "pairs:3"], "needs 3 eligible pairs"),
    (["rom", "--mount", "plunge", "--ustar", "6.0", "--harmonic"], "no first-harmonic cycle"),
    (["rom", "--ustar", "10", "--basis", "forced"], "the forced pair has the growing pole"),
    (["lco", "--cubic", "spring"], "--model rom"),
    (["lco", "--history", "run.csv"], "--history must name a .npz file"),
    (["rom", "--cubic", "quadratic"], "invalid choice"),
    (["lco", "--mach", "0.2"], "takes no options"),
    (["flutter", "--aero", "euler", "--mesh", "96by32"], "NIxNJ"),
    (["flutter", "--aero", "euler", "--mesh", "96x32:far=deep"], "must be a number"),
    (["flutter", "--aero", "euler", "--mesh", "96x32:far=600"], "far_height"),
    (["flutter", "--aero", "euler", "--mesh", "96x32:radius=-5"], "radius"),
    (["lco", "--aero", "euler", "--mesh", "96x32:first=nan"], "first_height must be finite"),
    (["flutter", "--far-field", "wake"], "takes no options"),
    (["flutter", "--aero", "euler", "--far-field", "sponge"], "invalid choice"),
    (["flutter", "--aero", "euler", "--mach", "1.5"], "Mach number"),
    (["flutter", "--u-range", "5", "4"], "U* range"),
    (["cosim", "--bag", "/tmp/x", "--tol", "-1"], "tol must be > 0"),
    (["cosim", "--bag", "/tmp/x", "--max-iterations", "0"], "max_iterations"),
    (["cosim", "--bag", "/tmp/x", "--domain-id", "300"], "domain id"),
    (["cosim", "--bag", "/tmp/x", "--namespace", "/case_a"], "--namespace '/case_a': ROS names joined by /"),
    (["cosim", "--bag", "/tmp/x", "--namespace", "2nd"], "--namespace '2nd'"),
    (["cosim", "--bag", "/tmp/x", "--coupling", "loose"], "invalid choice"),
    (["cosim", "--bag", "/tmp/x", "--r", "0"], "r must be > 0"),
    (["cosim", "--bag", "/tmp/x", "--t-end", "2000", "--window", "2500"], "window"),
    (["cosim"], "--bag"),
    (["report", "/nonexistent/run"], "no recording"),
    (["replay", "/nonexistent/run"], "no recording"),
]


@pytest.mark.parametrize("argv, words", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input_exits_2_with_one_line(argv, words, capsys):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse-level errors
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert words in err


def test_cosim_refuses_a_used_run_folder(tmp_path, capsys):
    (tmp_path / "old.txt").write_text("x")
    assert main(["cosim", "--t-end", "10", "--window", "5", "--bag", str(tmp_path)]) == 2
    assert "exists and is not empty" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.txt"]  # nothing was started or written


def test_bad_input_through_the_console_script():
    p = run("lco", "--mount", "plunge", "--r", "-1")
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr.strip().splitlines() == ["aeroharvest: error: r must be > 0, got -1"]


@pytest.mark.parametrize("cls_path", ["euler_flow.nodes.flow_node:FlowConfig",
                                      "harvester_rom.nodes.rom_node:RomConfig"])
@pytest.mark.parametrize("kw, words", [({"aero": "panel"}, "unknown aerodynamic model 'panel'"),
                                       ({"aero": "strip", "mach": 0.2}, "strip theory takes no options, got mach")])
def test_a_node_refuses_a_model_it_cannot_build_before_it_starts(cls_path, kw, words):
    import importlib

    from aero_struct import InputError

    module, name = cls_path.split(":")
    with pytest.raises(InputError, match=words):
        getattr(importlib.import_module(module), name)(**kw)


def test_far_field_reaches_the_flow_model_and_its_record(capsys, tmp_path, monkeypatch):
    """--far-field picks the flow model's far field and the JSON names it; on 32x10 the point vortex
    moves the boundary (measured 6.766 free stream, 6.799 vortex: the 40 b radius' missing
    circulation) by far more than the search's tolerance 1e-6."""
    monkeypatch.setenv("AEROHARVEST_CACHE", str(tmp_path))
    out = {}
    for far_field in ("freestream", "vortex"):
        assert main(["flutter", "--aero", "euler", "--mesh", "32x10", "--far-field", far_field, "--json"]) == 0
        out[far_field] = json.loads(capsys.readouterr().out)
        assert out[far_field]["far_field"] == far_field and out[far_field]["mesh"] == "32x10"
    assert abs(out["vortex"]["ustar_f"] - out["freestream"]["ustar_f"]) > 1e-3
