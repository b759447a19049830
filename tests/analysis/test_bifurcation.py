"""`aeroharvest bifurcation` (analysis.bifurcation): the boundary from the cycle amplitudes above it,
against the eigen-analysis, and the first Lyapunov coefficient's verdict."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from analysis.bifurcation import amplitude_boundary

BIN = Path(sys.executable).parent


def test_the_amplitude_line_is_exact_on_the_normal_form():
    u = np.array([6.4, 6.6, 6.8, 7.0])
    u_f, slope = amplitude_boundary(u, np.sqrt(0.004 * (u - 6.3)))
    assert u_f == pytest.approx(6.3, rel=1e-12) and slope == pytest.approx(0.004, rel=1e-12)


def test_the_boundary_from_four_cycles_above_it_on_strip_theory(tmp_path):
    """Plunge chi 0.2 r 1 (boundary 6.30694), cycles at U* 6.4 to 7.0: the line through alpha^2
    crosses zero within 1 % of the boundary (measured +0.18 %; from 6.35 to 6.5, +0.02 %), and the
    first Lyapunov coefficient there is negative: supercritical, as the cycles growing from it say."""
    out = subprocess.run([str(BIN / "aeroharvest"), "bifurcation", "--ustar", "6.4", "6.6", "6.8", "7.0", "--out",
                          str(tmp_path), "--json"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    assert res["ustar_f_eigen"] == pytest.approx(6.30694, abs=1e-5)
    assert abs(res["amplitude_error_pct"]) <= 1.0 and res["slope"] > 0.0
    assert res["l1"] < 0.0 and res["supercritical"] is True
    assert [p["status"] for p in res["points"]] == ["settled"] * 4
    alpha = [p["alpha"] for p in res["points"]]
    assert alpha == sorted(alpha) and alpha[-1] == pytest.approx(0.05239, rel=1e-3)  # the U* 7 cycle
    png = Path(res["plot"])
    assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("args, words", [
    (["--ustar", "6.5"], "at least two --ustar values"),
    (["--ustar", "6.5", "inf"], "not a finite number"),
])
def test_bad_input_is_one_line_and_exit_code_2(tmp_path, args, words):
    out = subprocess.run([str(BIN / "aeroharvest"), "bifurcation", "--out", str(tmp_path), *args],
                         capture_output=True, text=True, timeout=120)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 1 and words in lines[0], out.stderr
