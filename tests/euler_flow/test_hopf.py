"""Rung 4: the flutter boundary as a Hopf point (euler_flow.hopf) on a tiny mesh, against the dense
spectrum of the coupled Jacobian, the flow's transfer function against direct solves, the
continuation from a neighbouring cell, and the fall-back to the scan."""
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from aero_struct import CoupledSystem, SectionParams, Transducer
from aero_struct.stability import flutter_boundary as dense_boundary
from euler_flow import EulerFlow, hopf
from euler_flow.flutter import flutter_boundary as scan_boundary
from euler_flow.hopf import FlowTransfer, HopfSolver, hopf_boundary
from euler_flow.shift_invert import ShiftedFlow

SEC = SectionParams()


def _dense(system):
    return np.linalg.eigvals(system.jacobian(system.equilibrium()).toarray())


def test_the_series_is_the_flow_resolvent(flow16):
    """H(lambda) = f_w (R_w - lambda I)^-1 C and its derivative from the power series about sigma
    equal the direct sparse solve at lambda (relative 1e-11) and its central difference (1e-6)."""
    sigma = 0.085j
    tf = FlowTransfer(ShiftedFlow(flow16, sigma))
    b = flow16.jacobian_blocks(flow16.w_s, np.zeros(3), np.zeros(3))
    C = np.hstack([b["R_q"], b["R_qd"]])

    def direct(lam):
        Z = (b["R_w"].astype(complex) - lam * sp.identity(flow16.n, format="csc")).tocsc()
        return b["f_w"] @ spla.splu(Z).solve(C.astype(complex))

    lam = sigma + 0.002 - 0.003j
    H, dH = tf(lam)
    ref = direct(lam)
    assert np.abs(H - ref).max() <= 1e-11 * np.abs(ref).max()
    e = 1e-5
    fd = (direct(lam + e) - direct(lam - e)) / (2 * e)
    assert np.abs(dH - fd).max() <= 1e-6 * np.abs(fd).max()


@pytest.mark.parametrize("mount, chi, r, far_field", [
    ("none", 0.0, 1.0, "freestream"),
    ("pitch", 0.5, 10.0, "freestream"),  # the strip start is 25 % off the baseline here
    ("flap", 0.5, 10.0, "freestream"),
    ("plunge", 0.2, 1.0, "wake"),  # the wake's loop modes near the flutter frequency
])
def test_the_hopf_point_is_the_dense_boundary(mount, chi, r, far_field):
    """U*_F and omega_F of the Hopf solve equal the dense spectra's boundary (the scan and Illinois
    rule on every eigenvalue, to 1e-10) to 1e-8; the dense spectrum at U*_F holds i omega_F to 1e-9
    and no oscillatory eigenvalue with a positive real part; the mode crosses from stable to
    unstable; the full eigenproblem's residual is at round-off."""
    flow = EulerFlow(SEC, mach=0.10, mesh="16x6", far_field=far_field)
    tr = Transducer(mount, chi, r)
    at = lambda u: CoupledSystem(SEC, tr, flow, u)  # noqa: E731
    res, point = hopf_boundary(flow, SEC, tr, 5.0, 12.0)
    ref = dense_boundary(at, 5.0, 12.0, 0.25, spectrum=_dense)
    assert res.ustar_f == pytest.approx(ref.ustar_f, abs=1e-8)
    assert res.omega_f == pytest.approx(ref.omega_f, abs=1e-8)
    lam = _dense(at(res.ustar_f))
    assert np.abs(lam - 1j * res.omega_f).min() <= 1e-9
    osc = lam[lam.imag > 1e-3]
    assert osc.real.max() <= 1e-9
    assert point.crossing > 0.0 and point.residual <= 1e-10
    assert res.search["method"] == "hopf" and res.search["restarts"] == 0


def test_a_cell_continued_from_its_neighbour_keeps_the_centre(flow16):
    """r 1 -> 1.2 (plunge, chi 0.2) started from the neighbour's Hopf point: Newton stays on the
    neighbour's centre (no factorisation of its own) and lands where a fresh start lands (1e-10)."""
    hs = HopfSolver(flow16)
    _, first = hopf_boundary(flow16, SEC, Transducer("plunge", 0.2, 1.0), 5.0, 12.0, solver=hs)
    nxt = Transducer("plunge", 0.2, 1.2)
    cont, point = hopf_boundary(flow16, SEC, nxt, 5.0, 12.0, solver=hs, start=first, verify=False)
    fresh, _ = hopf_boundary(flow16, SEC, nxt, 5.0, 12.0, verify=False)
    assert point.centres == [first.centres[-1]] and cont.search["factorisations"] == 0
    assert cont.ustar_f == pytest.approx(fresh.ustar_f, abs=1e-10)
    assert cont.ustar_f != pytest.approx(first.ustar, abs=1e-4)  # the cell moved the boundary


def test_the_range_is_honoured_as_the_scan_honours_it(flow16):
    below, _ = hopf_boundary(flow16, SEC, Transducer(), 9.0, 12.0)  # U*_F 8.21 on 16x6
    above, _ = hopf_boundary(flow16, SEC, Transducer(), 3.0, 5.0)
    assert below.ustar_f is None and below.message == "already unstable at U* = 9"
    assert above.ustar_f is None and above.message == "no flutter for U* in [3, 5]"


def test_the_analysis_falls_back_to_the_scan(flow16, monkeypatch):
    """Where Newton cannot start (no strip-theory boundary to start from), the analysis scans, says
    why in result.search, and finds the same boundary to the scan's tolerance."""
    monkeypatch.setattr(hopf, "strip_start", lambda section, transducer: None)
    res = flow16.eigen_analysis().flutter_boundary(SEC, Transducer(), 5.0, 10.0, 0.5)
    assert res.search == {"method": "scan", "hopf_failed": "strip theory has no flutter boundary to start from"}
    ref = scan_boundary(flow16, SEC, Transducer(), 5.0, 10.0, 0.5, 1e-6)
    assert res.ustar_f == pytest.approx(ref.ustar_f, abs=1e-6)
    monkeypatch.undo()
    assert flow16.eigen_analysis().flutter_boundary(SEC, Transducer(), 5.0, 10.0, 0.5).search["method"] == "hopf"
