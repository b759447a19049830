"""Rung 4 on tiny meshes: the shift-invert modes of the coupled flow model against the dense
spectrum, left eigenvectors and the mode table fields, the chi = 0 electrical pole on the
shift-invert path, the U*-independent flow factorisation reused across U*, the transducer shift
directions, and the registry."""
import numpy as np
import pytest

from aero_struct import CoupledSystem, InputError, SectionParams, StripTheory, Transducer
from aero_struct.stability import leading_oscillatory, modes
from euler_flow import EulerFlow
from euler_flow.flutter import flutter_boundary
from euler_flow.registry import case_options, make_aero
from euler_flow.shift_invert import ShiftInvert
from euler_flow.spectrum import FlowEigen

SEC = SectionParams()
U, R = 7.0, 1.0


def _dense(system):
    return np.linalg.eigvals(system.jacobian(system.equilibrium()).toarray())


def test_bordered_solves_equal_direct_solves(flow16):
    """(J - sigma I)^-1 b and (J - sigma I)^-H b through the Schur complement on the 7 structural
    unknowns equal dense solves of the assembled coupled matrix."""
    S = CoupledSystem(SEC, Transducer("plunge", 0.2, R), flow16, U)
    sigma = 0.08j
    op = ShiftInvert(S, FlowEigen(flow16).shifted(sigma))
    A = S.jacobian(S.equilibrium()).toarray() - sigma * np.eye(S.n)
    rng = np.random.default_rng(3)
    b = rng.standard_normal(S.n) + 1j * rng.standard_normal(S.n)
    x, xh = op.solve(b), op.solve_h(b)
    # J - sigma I is ill-conditioned through the 1/vol row scaling (cond ~ 1e6 here): backward-stable
    # solves agree to ~eps cond
    np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=0, atol=1e-9 * np.abs(x).max())
    np.testing.assert_allclose(xh, np.linalg.solve(A.conj().T, b), rtol=0, atol=1e-9 * np.abs(xh).max())


@pytest.mark.parametrize("mount", ["none", "plunge"])
def test_shift_invert_modes_equal_the_dense_spectrum(flow16, mount):
    tr = Transducer() if mount == "none" else Transducer(mount, 0.2, R)
    S = CoupledSystem(SEC, tr, flow16, U)
    fe = FlowEigen(flow16, k=6, tol=1e-14)
    spec = fe.spectrum(S, vectors=True, left=True)
    dense = _dense(S)
    scale = np.abs(dense).max()
    # every eigenvalue found is a dense eigenvalue (ARPACK to tol 1e-14 on an operator of norm ~1/0.01)
    for z in spec.eigenvalues:
        assert np.min(np.abs(dense - z)) <= 1e-10 * scale
    # and about each shift they are the k nearest ones: shift-invert misses none
    for sigma in spec.shifts:
        nearest = dense[np.argsort(np.abs(dense - sigma))[:6]]
        for z in nearest:
            assert np.min(np.abs(spec.eigenvalues - z)) <= 1e-10 * scale
    # left eigenvectors: psi^H J = lambda psi^H, biorthonormal to the right ones
    J = S.jacobian(S.equilibrium())
    for k, z in enumerate(spec.eigenvalues):
        phi, psi = spec.right[:, k], spec.left[:, k]
        assert np.linalg.norm(J @ phi - z * phi) <= 1e-9 * scale * np.linalg.norm(phi)
        assert np.linalg.norm(J.conj().T @ psi - np.conj(z) * psi) <= 1e-9 * scale * np.linalg.norm(psi)
        assert abs(np.vdot(psi, phi) - 1.0) < 1e-10
    # the mode table fields equal those of the dense path (aero_struct.stability.modes)
    dense_modes = modes(S)
    for m in fe.modes(S, k=6):
        d = min(dense_modes, key=lambda x: abs(x.eigenvalue - m.eigenvalue))
        assert abs(d.eigenvalue - m.eigenvalue) <= 1e-10 * scale
        assert d.type == m.type and d.kind == m.kind
        if d.participation["structural"] > 1e-3:  # shares are meaningful for modes with structural motion
            np.testing.assert_allclose(m.shares, d.shares, atol=1e-6)
        for g in d.participation:
            assert m.participation[g] == pytest.approx(d.participation[g], abs=1e-6)


def test_chi_zero_adds_exactly_the_electrical_pole_shift_invert(flow16):
    """Harvester enabled with chi = 0: the leading oscillatory eigenvalue is unchanged and the
    spectrum gains -1/(U* r); everything else found about the shifts is unchanged."""
    pole = -1.0 / (U * R)
    fe = FlowEigen(flow16, k=6, tol=1e-14)
    base_sys = CoupledSystem(SEC, Transducer(), flow16, U)
    shifts = (*fe.default_shifts(base_sys), pole + 0.0j)
    base = fe.spectrum(base_sys, shifts).eigenvalues
    with_t = fe.spectrum(CoupledSystem(SEC, Transducer("plunge", 0.0, R), flow16, U), shifts).eigenvalues
    assert abs(leading_oscillatory(with_t) - leading_oscillatory(base)) < 1e-12
    k = np.argmin(np.abs(with_t - pole))
    assert abs(with_t[k] - pole) < 1e-12
    rest = np.delete(with_t, k)
    # the chi = 0 set about the pole's shift holds one more eigenvalue there, so compare the common part
    common = [z for z in rest if np.min(np.abs(base - z)) < 1e-6]
    assert len(common) >= len(rest) - 1
    for z in common:
        assert np.min(np.abs(base - z)) < 1e-11


def test_flow_factorisation_reused_across_ustar(flow16):
    """The shifted flow factorisation depends on sigma only: spectra at several U* reuse one per shift
    and equal the dense spectra."""
    fe = FlowEigen(flow16, k=6, tol=1e-14)
    shifts = (0.03j, 0.15j)
    for u in (5.0, 6.0, 7.0):
        S = CoupledSystem(SEC, Transducer("pitch", 0.5, 10.0), flow16, u)
        dense = _dense(S)
        for z in fe.spectrum(S, shifts, warm_start=True).eigenvalues:
            assert np.min(np.abs(dense - z)) <= 1e-10 * np.abs(dense).max()
    assert fe.factorisations == len(shifts)


def test_the_kept_eigen_analysis_gives_each_cell_what_a_fresh_one_gives(flow16, monkeypatch):
    """The mode table reuses the flow model's kept FlowEigen (its shifts factorised once, the last
    KEEP_SHIFTS kept): cell by cell the same modes, bit for bit, as a fresh FlowEigen."""
    from euler_flow import modes as m

    monkeypatch.setattr(m, "KEEP_SHIFTS", 4)
    monkeypatch.setattr(m, "_ARNOLDI", type(m._ARNOLDI)())
    for mount, chi, r in (("plunge", 0.2, 1.0), ("pitch", 0.5, 3.0), ("plunge", 1.0, 0.3), ("plunge", 0.2, 1.0)):
        system = CoupledSystem(SEC, Transducer(mount, chi, r), flow16, 7.0)
        kept = m.mode_table(system)
        fresh = m.mode_table(system, eigen=FlowEigen(flow16, **m.TABLE_EIGEN))
        assert [x.eigenvalue for x in kept] == [y.eigenvalue for y in fresh]
        assert [x.participation for x in kept] == [y.participation for y in fresh]
    fe = m.arnoldi_eigen(flow16)
    # 3 frequencies and 3 poles, and the first cell's pole again: it had been dropped
    assert len(fe._shifted) == 4 and fe.factorisations == 7


def test_transducer_shift_directions_small_mesh(flow16):
    """chi = 0.5, r = 10: plunge lowers the boundary and pitch raises it by tens of percent (the
    strip-theory directions, tests/aero_struct).  On 16x6 the boundary itself is 30 % high (8.21: the
    coarse mesh under-resolves the lift), but these two shifts act through the plunge and pitch of the
    flutter mode and hold already.  The flap shift is a weak effect of the hinge moment (0.3 % on 96x32)
    and 16x6 puts only three cells on each side of the flap, where it comes out +0.2 %: the flap
    direction is checked on the paper mesh (test_euler_paper_mesh, slow)."""
    base = flutter_boundary(flow16, SEC, Transducer(), 5.0, 10.0, 0.5, 1e-5)
    assert base.ustar_f is not None and base.message == ""
    shift = {m: flutter_boundary(flow16, SEC, Transducer(m, 0.5, 10.0), 5.0, 14.0, 0.5, 1e-5).ustar_f - base.ustar_f
             for m in ("plunge", "pitch")}
    assert shift["plunge"] < 0.0
    assert shift["pitch"] / base.ustar_f > 0.1


def test_registry(tmp_path, monkeypatch):
    monkeypatch.setenv("AEROHARVEST_CACHE", str(tmp_path))
    # the case options of each model, with the paper's defaults for the flow model and the wake far field
    assert case_options("strip", mach=None, mesh=None) == {}
    assert case_options("euler") == {"mach": 0.10, "mesh": "96x32", "far_field": "wake"}
    assert case_options("euler", mesh="64x24", far_field="freestream") == {"mach": 0.10, "mesh": "64x24",
                                                                          "far_field": "freestream"}
    with pytest.raises(InputError, match="strip theory takes no options, got mach"):
        case_options("strip", mach=0.2)
    with pytest.raises(InputError, match="unknown aerodynamic model 'panel'; choose one of strip, euler"):
        case_options("panel")
    assert isinstance(make_aero("strip", SEC), StripTheory)
    a = make_aero("euler", SEC, mach=0.10, mesh="16x6")
    assert isinstance(a, EulerFlow) and not a.from_cache and a.flow.mach == 0.10 and a.mesh.label == "16x6"
    b = make_aero("euler", SEC, mesh="16x6")  # the default Mach number is the paper's 0.10
    assert b.from_cache  # steady state and Jacobian come from the disk cache
    np.testing.assert_array_equal(a.w_s, b.w_s)
    with pytest.raises(InputError):
        make_aero("strip", SEC, mach=0.1)
    with pytest.raises(InputError):
        make_aero("euler", SEC, mesh="16x6", machh=0.1)
    with pytest.raises(InputError):
        make_aero("panel", SEC)


def test_flutter_search_with_the_wake_far_field_sees_past_its_loop_modes():
    """The wake far field's loop modes (damping -0.03, spaced 2 pi / line length) can be the four
    eigenvalues nearest the search's shift: on 32x10 from U* 4 a 4-eigenvalue search finds no
    flutter; the analysis' 12 find the boundary, the same as from the default scan's start."""
    from euler_flow.params import FlowParams

    flow = EulerFlow(SEC, mesh="32x10", flow=FlowParams(mach=0.10, far_field="wake"), use_cache=False)
    narrow = flutter_boundary(flow, SEC, Transducer(), 4.0, 14.0, 0.5, 1e-6)
    assert narrow.ustar_f is None
    wide = flow.eigen_analysis().flutter_boundary(SEC, Transducer(), 4.0, 14.0, 0.5)
    default = flow.eigen_analysis().flutter_boundary(SEC, Transducer(), 5.5, 10.0, 0.5)
    assert wide.message == "" and wide.ustar_f == pytest.approx(default.ustar_f, rel=1e-8)
