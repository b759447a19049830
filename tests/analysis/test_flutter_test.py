"""`aeroharvest flutter-test` (analysis.flutter_test): the boundary predicted from identified
subcritical gust responses against the eigen-analysis, and the flutter margin's algebra."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from analysis.flutter_test import flutter_margin, predict

BIN = Path(sys.executable).parent


def test_the_flutter_margin_is_the_hurwitz_determinant_over_a3_squared():
    """F = a2 (a1/a3) - (a1/a3)^2 - a0 = Delta_3 / a3^2 of the quartic with the two pairs' roots: it
    is positive for two damped pairs and vanishes where one pair reaches the imaginary axis."""
    l1, l2 = -0.02 + 0.3j, -0.05 + 0.9j
    a4, a3, a2, a1, a0 = np.poly([l1, l1.conjugate(), l2, l2.conjugate()]).real
    assert a4 == 1.0
    assert flutter_margin(l1, l2) == pytest.approx((a3 * a2 * a1 - a1**2 - a3**2 * a0) / a3**2, rel=1e-12)
    assert flutter_margin(l1, l2) > 0.0
    assert flutter_margin(0.6j, -0.05 + 0.9j) == pytest.approx(0.0, abs=1e-15)
    assert flutter_margin(0.001 + 0.6j, -0.05 + 0.9j) < 0.0


def test_predict_finds_the_roots_beyond_the_last_point():
    """Damping ratio linear in U* and F linear in U*^2: both predictions exact."""
    pts = [{"ustar": u, "flutter_margin": 2.0 * (36.0 - u * u),
            "modes": [{"zeta": 0.3}, {"zeta": 0.1 * (6.5 - u)}]} for u in (4.8, 5.2, 5.6)]
    got = predict(pts)
    assert got["ustar_f_margin"] == pytest.approx(6.0, rel=1e-10)
    assert got["ustar_f_damping"] == pytest.approx(6.5, rel=1e-10) and got["critical_mode"] == "high"


def test_the_flutter_margin_from_three_subcritical_gust_responses(tmp_path):
    """Strip theory, plunge chi 0.2 r 1 (boundary 6.3069), 1-cos gusts at U* 4.8, 5.2 and 5.6 (below
    90 % of it): the margin predicts the boundary within 1 % (measured -0.19 %); the damping
    extrapolation is reported whatever it is (this is hard flutter: the critical mode's damping
    stays flat until the modes veer near U* 5.9, measured +429 %); each point's two modes are the
    eigen-analysis's within 0.1 % in omega."""
    out = subprocess.run([str(BIN / "aeroharvest"), "flutter-test", "--ustar", "4.8", "5.2", "5.6", "--out",
                          str(tmp_path), "--json"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert {"ustar_f_eigen", "ustar_f_damping", "ustar_f_margin", "points"} <= set(res)
    assert res["ustar_f_eigen"] == pytest.approx(6.30694, abs=1e-5)
    assert abs(res["margin_error_pct"]) <= 1.0
    assert res["ustar_f_damping"] is None or res["damping_error_pct"] is not None
    assert [p["ustar"] for p in res["points"]] == [4.8, 5.2, 5.6]
    for p in res["points"]:
        eig = [complex(*e) for e in p["eigen"]]
        for m in p["modes"]:
            e = min(eig, key=lambda z: abs(z.imag - m["omega"]))
            assert abs(m["omega"] / e.imag - 1.0) <= 1e-3
        assert p["flutter_margin"] > 0.0
    assert [p["flutter_margin"] for p in res["points"]] == sorted((p["flutter_margin"] for p in res["points"]),
                                                                   reverse=True)
    png = Path(res["plot"])
    assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(list((tmp_path / "histories").glob("*.npz"))) == 3


@pytest.mark.parametrize("args, words", [
    (["--ustar", "5.0"], "at least two --ustar values"),
    (["--ustar", "5.0", "-1"], "--ustar values must be finite and > 0"),
    (["--ustar", "5.0", "5.5", "--gust", "step:0.01"], "is not KEY=VALUE"),
    (["--ustar", "5.0", "5.5", "--mesh", "32x10"], "options of the flow model"),
])
def test_bad_input_is_one_line_and_exit_code_2(tmp_path, args, words):
    out = subprocess.run([str(BIN / "aeroharvest"), "flutter-test", "--out", str(tmp_path), *args],
                         capture_output=True, text=True, timeout=120)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 1 and words in lines[0], out.stderr


def test_two_tests_in_one_folder_keep_their_own_runs(tmp_path):
    """Two couplings in the same DIR: six histories, and each test's modes are its own case's."""
    from analysis.flutter_test import flutter_test

    for chi in (0.2, 0.5):
        res = flutter_test("strip", "plunge", chi, 1.0, (4.8, 5.6), None, tmp_path, jobs=1, progress=lambda s: None)
        for p in res["points"]:
            eig = [complex(*e) for e in p["eigen"]]
            for m in p["modes"]:
                assert min(abs(z.imag / m["omega"] - 1.0) for z in eig) <= 1e-3
    assert len(list((tmp_path / "histories").glob("*.npz"))) == 4
