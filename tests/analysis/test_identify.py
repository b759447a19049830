"""`aeroharvest identify` (analysis.identify): the modes of a recorded free response by ERA from
the motion and voltage alone, against the eigen-analysis at the run's parameters; on a march's
history here (the co-simulation's recording: tests/analysis/test_cosim.py)."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from analysis.identify import identify

BIN = Path(sys.executable).parent
GUST = "1-cos:amp=0.01,length=20,start=10"


def aeroharvest(*args, check=True):
    out = subprocess.run([str(BIN / "aeroharvest"), *args], capture_output=True, text=True, timeout=300)
    if check:
        assert out.returncode == 0, out.stderr
    return out


@pytest.fixture(scope="module")
def history(tmp_path_factory):
    """U* 6 (below the boundary 6.3246), plunge chi 0.2 r 1, the section at rest, a 1-cos gust; 1200 tau."""
    path = tmp_path_factory.mktemp("identify") / "h.npz"
    aeroharvest("lco", "--ustar", "6.0", "--gust", GUST, "--alpha0", "0", "--t-end", "1200", "--window", "200",
                "--history", str(path), "--json")
    return path


def flutter_mode(res: dict) -> dict:
    """The identified mode matched to the least damped pitch-plunge eigenvalue (the flap pair, 0.67i, is
    less damped at U* 6 but the plunge gust hardly excites it)."""
    eig = [complex(*e) for e in res["eigen"]]
    target = max((z for z in eig if z.imag < 0.3), key=lambda z: z.real)
    return next(m for m in res["modes"] if m["eigen_imag"] == target.imag)


@pytest.mark.parametrize("noise, omega_pct, zeta_pct", [(None, 0.5, 5.0), (40.0, 2.0, 15.0)])
def test_the_flutter_mode_from_the_free_response_after_a_gust(history, noise, omega_pct, zeta_pct):
    """The free response after the gust (from tau 29.8): omega within 0.5 % and zeta within 5 % of the
    eigenvalue (measured 0.007 % and 0.008 %: ERA on the BDF2 record is exact but for dt^2), and at
    40 dB of measurement noise within 2 % and 15 % (measured +1.47 % and -0.53 %)."""
    res = identify(history, noise_db=noise)
    assert res["from"] == pytest.approx(29.8) and res["order"] == 24
    m = flutter_mode(res)
    assert abs(m["omega_diff_pct"]) <= omega_pct and abs(m["zeta_diff_pct"]) <= zeta_pct, m
    assert complex(m["eigen_real"], m["eigen_imag"]) == pytest.approx(-0.0208172 + 0.1044689j, abs=1e-6)
    assert m["zeta"] == pytest.approx(-m["decay"] / abs(complex(m["decay"], m["omega"])))
    assert [x["omega"] for x in res["modes"]] == sorted(x["omega"] for x in res["modes"])


def test_both_coupled_pairs_and_the_stabilisation_diagram(history, tmp_path):
    """Both pitch-plunge pairs identified within 0.1 % (noise-free), each stable in the diagram at
    the chosen order; the JSON and the PNG from the command line."""
    png = tmp_path / "stab.png"
    res = json.loads(aeroharvest("identify", str(history), "--plot", str(png), "--json").stdout)
    matched = [m for m in res["modes"] if m["eigen_imag"] is not None and m["eigen_imag"] < 0.3]
    assert len(matched) == 2 and all(abs(m["omega_diff_pct"]) <= 0.1 for m in matched)
    for m in matched:
        assert any(p["stable"] and p["order"] == res["order"] and abs(p["omega"] - m["omega"]) < 1e-12
                   for p in res["stabilisation"])
    assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert set(res["modes"][0]) == {"omega", "zeta", "decay", "share", "eigen_real", "eigen_imag", "omega_diff_pct",
                                    "zeta_diff_pct"}


def test_a_shorter_window_and_a_lower_order_still_find_the_mode(history):
    """[100, 700] tau at order 16: the flutter mode within 1 % (the order's own error, 0.7 %)."""
    res = identify(history, 100.0, 700.0, order=16)
    assert res["from"] == 100.0 and res["to"] == 700.0 and res["order"] == 16
    assert abs(flutter_mode(res)["omega_diff_pct"]) <= 1.0


@pytest.mark.parametrize("args, words", [
    (["--from", "1300"], "must lie in the record's [0, 1200]"),
    (["--from", "900", "--to", "1100"], "the free response holds 201 samples"),
    (["--order", "0"], "--order must be from 1 to"),
])
def test_bad_input_is_one_line_and_exit_code_2(history, args, words):
    out = aeroharvest("identify", str(history), *args, check=False)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 1 and words in lines[0], out.stderr


def test_a_missing_record_or_one_without_its_case(tmp_path):
    out = aeroharvest("identify", str(tmp_path / "none.npz"), check=False)
    assert out.returncode == 2 and "no history file at" in out.stderr
    old = tmp_path / "old.npz"
    np.savez(old, t=np.arange(10.0), xi=np.zeros(10), alpha=np.zeros(10), delta=np.zeros(10), v=np.zeros(10))
    out = aeroharvest("identify", str(old), check=False)
    assert out.returncode == 2 and "holds no case" in out.stderr.strip().splitlines()[-1]
    out = aeroharvest("identify", str(tmp_path), check=False)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr


def test_the_free_decay_from_the_initial_disturbance_on_the_reduced_model(tmp_path):
    """The reduced model (no gust input) decaying from alpha(0) = 0.01 at U* 6: its two pairs are
    the full model's eigenvalues it retains, and identify finds the flutter mode within 0.5 % in
    omega and 5 % in zeta of the full model's eigenvalue (the record starts at tau 0)."""
    path = tmp_path / "rom.npz"
    aeroharvest("lco", "--model", "rom", "--ustar", "6.0", "--t-end", "1200", "--window", "200", "--history", str(path),
                "--json")
    res = identify(path)
    assert res["from"] == 0.0 and res["case"]["gust"] is None
    m = flutter_mode(res)
    assert abs(m["omega_diff_pct"]) <= 0.5 and abs(m["zeta_diff_pct"]) <= 5.0, m
