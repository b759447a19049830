"""Rung 3: the coloured complex-step Jacobian (flow block, motion columns, load rows), the coupled
Jacobian with the transducer, and the tuned sparse LU."""
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from aero_struct import CoupledSystem, SectionParams, Transducer
from euler_flow import EulerFlow
from euler_flow.geometry import MeshMotion
from euler_flow.jacobian import H_CS, ColouredJacobian, loads_w
from euler_flow.linsolve import SplitLU, TunedLU, flow_permutation
from euler_flow.params import FlowParams, MeshParams, MotionParams
from euler_flow.residual import residual, virtual_work_loads

FP = FlowParams(mach=0.10, far_field="vortex")  # the coloured part and the rank-one circulation term
SEC = SectionParams()
Q = np.array([0.02, 0.03, 0.05])
QD = np.array([0.01, -0.02, 0.04])


def _perturbed_state(mp, seed=0, amp=1e-2):
    rng = np.random.default_rng(seed)
    w = np.tile(np.array(FP.w_inf), mp.n_cells)
    return w * (1.0 + amp * rng.standard_normal(w.size))


@pytest.mark.parametrize("far_field", ["freestream", "vortex"])
def test_coloured_equals_dense_complex_step(far_field):
    """16 colours x 4 components recover every column of R_w (no missing or mixed couplings); with
    the point-vortex far field the rank-one circulation term adds the wall-to-far-field couplings."""
    fp = FlowParams(mach=0.10, far_field=far_field)
    mp = MeshParams.from_label("16x6")
    g = MeshMotion(mp, MotionParams(), fp).geometry(Q, QD)
    w = _perturbed_state(mp)
    J = ColouredJacobian(mp.ni, mp.ncj).flow_jacobian(w, g, fp).toarray()
    n = w.size
    dense = np.empty((n, n))
    for k in range(n):
        e = np.zeros(n)
        e[k] = H_CS
        dense[:, k] = residual(w + 1j * e, g, fp).imag / H_CS
    assert np.abs(J - dense).max() <= 1e-15 * np.abs(dense).max()
    # the far-field rows depend on the wall cells exactly when the far field carries the circulation
    wall_cols = (4 * (np.arange(mp.ni) * mp.ncj)[:, None] + np.arange(4)).ravel()
    far_rows = (4 * (np.arange(mp.ni) * mp.ncj + mp.ncj - 1)[:, None] + np.arange(4)).ravel()
    assert (np.abs(dense[np.ix_(far_rows, wall_cols)]).max() > 0) == (far_field == "vortex")


def test_jacobian_vector_against_directional_complex_step_and_central_differences():
    mp = MeshParams.from_label("32x10")
    g = MeshMotion(mp, MotionParams(), FP).geometry(Q, QD)
    w = _perturbed_state(mp, seed=1)
    J = ColouredJacobian(mp.ni, mp.ncj).flow_jacobian(w, g, FP)
    rng = np.random.default_rng(2)
    v = rng.standard_normal(w.size) * np.abs(w)
    Jv = J @ v
    cs = residual(w + 1j * H_CS * v, g, FP).imag / H_CS
    # complex step has no cancellation: agreement to round-off
    assert np.abs(Jv - cs).max() <= 1e-13 * np.abs(cs).max()
    h = 1e-6
    cd = (residual(w + h * v, g, FP) - residual(w - h * v, g, FP)) / (2 * h)
    # central differences: truncation O(h^2) and cancellation O(eps |R| / h) ~ 1e-8 relative
    assert np.abs(Jv - cd).max() <= 1e-6 * np.abs(cs).max()


def test_motion_columns_and_load_rows_against_central_differences(flow16):
    fl = flow16
    w = fl.w_s * (1.0 + 1e-3 * np.random.default_rng(3).standard_normal(fl.n))
    b = fl.jacobian_blocks(w, Q, QD)
    h = 1e-6
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        dRq = (fl.rhs(w, Q + e, QD) - fl.rhs(w, Q - e, QD)) / (2 * h)
        dRqd = (fl.rhs(w, Q, QD + e) - fl.rhs(w, Q, QD - e)) / (2 * h)
        dfq = (fl.loads(w, Q + e, QD) - fl.loads(w, Q - e, QD)) / (2 * h)
        assert np.abs(b["R_q"][:, k] - dRq).max() <= 1e-6 * max(np.abs(dRq).max(), 1.0)
        assert np.abs(b["R_qd"][:, k] - dRqd).max() <= 1e-6 * max(np.abs(dRqd).max(), 1.0)
        assert np.abs(b["f_q"][:, k] - dfq).max() <= 1e-6 * max(np.abs(dfq).max(), 1e-6)
    v = np.random.default_rng(4).standard_normal(fl.n) * np.abs(w)
    dfw = (fl.loads(w + h * v, Q, QD) - fl.loads(w - h * v, Q, QD)) / (2 * h)
    assert np.abs(b["f_w"] @ v - dfw).max() <= 1e-7 * np.abs(dfw).max()
    # the loads do not depend on q'
    assert not b["f_qd"].any()
    assert np.array_equal(fl.loads(w, Q, QD), fl.loads(w, Q, 0 * QD))


def test_load_rows_exact_against_complex_step():
    mp = MeshParams.from_label("16x6")
    g = MeshMotion(mp, MotionParams(), FP).geometry(Q, QD)
    w = _perturbed_state(mp, seed=5)
    v = np.random.default_rng(6).standard_normal(w.size)
    cs = virtual_work_loads(w + 1j * H_CS * v, g, FP).imag / H_CS
    assert np.abs(loads_w(w, g, FP) @ v - cs).max() <= 1e-14 * np.abs(cs).max()


@pytest.mark.parametrize("mount", ["plunge", "pitch", "flap"])
def test_coupled_jacobian_against_central_differences(flow16, mount):
    """CoupledSystem.jacobian (sparse CSC from the Euler blocks) against central differences of F,
    every column: q, q', w and the transducer's v."""
    S = CoupledSystem(SEC, Transducer(mount, 0.2, 1.0), flow16, 7.0)
    rng = np.random.default_rng(7)
    x = S.equilibrium()
    x[:6] = 0.01 * rng.standard_normal(6)
    x[S.iw] *= 1.0 + 1e-3 * rng.standard_normal(flow16.n)
    x[S.iv] = 0.02
    J = S.jacobian(x)
    assert sp.issparse(J) and J.shape == (S.n, S.n)
    J = J.toarray()
    D = np.empty_like(J)
    for k in range(S.n):
        h = 1e-6 * max(1.0, abs(x[k]))
        e = np.zeros(S.n)
        e[k] = h
        D[:, k] = (S.F(x + e) - S.F(x - e)) / (2 * h)
    scale = np.abs(D).max()
    assert np.abs(J - D).max() <= 1e-8 * scale
    # the transducer row and column are linear: exact to round-off
    assert np.abs(J[:, S.iv] - D[:, S.iv]).max() <= 1e-9 * max(np.abs(D[:, S.iv]).max(), 1.0)
    assert np.abs(J[S.iv] - D[S.iv]).max() <= 1e-9


def test_chi_zero_adds_exactly_the_electrical_pole(flow16):
    """With chi = 0 the dense spectrum is the baseline spectrum plus -1/(U* r), mode for mode."""
    u, r = 7.0, 1.0
    base_system = CoupledSystem(SEC, Transducer(), flow16, u)
    base = np.linalg.eigvals(base_system.jacobian(base_system.equilibrium()).toarray())
    S = CoupledSystem(SEC, Transducer("plunge", 0.0, r), flow16, u)
    with_t = np.linalg.eigvals(S.jacobian(S.equilibrium()).toarray())
    # baseline carries the decoupled dummy pole v' = -v; replace it by -1/(U* r)
    base = np.delete(base, np.argmin(np.abs(base + 1.0)))
    expect = np.sort_complex(np.append(base, -1.0 / (u * r)))
    got = np.sort_complex(with_t)
    scale = np.abs(got).max()
    assert np.abs(np.sort_complex(got) - expect).max() <= 1e-10 * scale
    assert np.min(np.abs(with_t + 1.0 / (u * r))) <= 1e-12


def test_tuned_lu_solves_and_transposes():
    mp = MeshParams.from_label("32x10")
    g = MeshMotion(mp, MotionParams(), FP).geometry(Q, QD)
    w = _perturbed_state(mp, seed=8)
    J = ColouredJacobian(mp.ni, mp.ncj).flow_jacobian(w, g, FP)
    perm = flow_permutation(mp.ni, mp.ncj)
    assert np.array_equal(np.sort(perm), np.arange(w.size))
    rng = np.random.default_rng(9)
    A = (sp.identity(w.size) * (1.5 / 0.2) - J).tocsc()
    lu = TunedLU(A, perm)
    assert not lu.fallback and lu.relres < 1e-10
    b = rng.standard_normal(w.size)
    assert np.linalg.norm(A @ lu.solve(b) - b) <= 1e-10 * np.linalg.norm(b)
    assert np.linalg.norm(A.T @ lu.solve(b, trans="T") - b) <= 1e-10 * np.linalg.norm(b)
    forced = TunedLU(A, perm, transposed=True)  # the other path of a real matrix gives the same solve
    assert not lu.transposed and forced.transposed
    assert np.linalg.norm(forced.solve(b) - lu.solve(b)) <= 1e-10 * np.linalg.norm(lu.solve(b))
    Ac = (J - 0.08j * sp.identity(w.size)).tocsc()
    luc = TunedLU(Ac, perm)
    assert luc.transposed
    bc = b + 1j * rng.standard_normal(w.size)
    # J - sigma I is ill-conditioned (1/vol row scaling over decades, eigenvalues near sigma):
    # backward-stable solves give relative residuals ~ eps cond, measured 1e-8 here
    rn = np.linalg.norm(Ac @ luc.solve(bc) - bc) / np.linalg.norm(bc)
    assert rn <= 1e-6
    xh = luc.solve(bc, trans="H")
    rh = np.linalg.norm(Ac.conj().T @ xh - bc) / np.linalg.norm(bc)
    assert rh <= 1e-6
    rt = np.linalg.norm(Ac.T @ luc.solve(bc, trans="T") - bc) / np.linalg.norm(bc)
    assert rt <= 1e-6



@pytest.mark.parametrize("far_field", ["wake", "vortex"])
def test_the_flow_blocks_part_of_rank_one_split_off_solves_as_the_whole_with_less_fill(far_field):
    """The tuned LU splits off the flow block's part of rank one (linsolve.SplitLU): the wake's
    inflow e dGamma_B/dw, with the wake first, or the point vortex's circulation term b c^T.  Every
    solve, N, T and H, real and complex, is the whole matrix's.  What is left to factorise is the
    free stream's cells (the same stencil, the same order) and, for the wake, its n_w states coupled
    to the outer rows: the fill is at most the free stream's factor plus n_w (outer rows + n_w),
    a dense block of L and a dense wake block; the whole matrix, the wake last, exceeds that
    (32x10: split 292 357 / 225 021, bound 358 406 / 225 021, whole 457 888 / 388 189 for the
    wake / the vortex)."""
    flow = EulerFlow(SEC, mesh="32x10", flow=FlowParams(mach=0.10, far_field=far_field), use_cache=False)
    free = EulerFlow(SEC, mesh="32x10", flow=FlowParams(mach=0.10, far_field="freestream"), use_cache=False)
    rows, cols = flow.lu_split()
    Rw = flow.jacobian_blocks(flow.w_s, Q, QD)["R_w"].tocsr()
    Rf = free.jacobian_blocks(free.w_s, Q, QD)["R_w"]
    n_w = flow.n - flow.nc
    outer = np.unique(Rw[: flow.nc, flow.nc :].nonzero()[0]).size
    sv = np.linalg.svd(Rw[rows][:, cols].toarray(), compute_uv=False)
    assert sv[0] > 0 and sv[1] <= 1e-12 * sv[0]  # of rank one
    if far_field == "wake":  # only the inflow rows see the cells
        assert np.array_equal(rows, flow.nc + np.array([0, 1])) and Rw[flow.nc + 2:, : flow.nc].nnz == 0
    rng = np.random.default_rng(11)
    whole = np.concatenate([flow_permutation(flow.ni, flow.ncj), np.arange(flow.nc, flow.n)])
    for c, shift in ((-1.0, 1.5 / 0.2), (1.0, 0.08j)):  # the BDF2 matrix 7.5 I - R_w, and R_w - 0.08i I
        A = (c * (Rw - shift * sp.identity(flow.n))).tocsc()
        lu = flow.flow_factor(A)
        assert isinstance(lu, SplitLU) and not lu.fallback
        bound = TunedLU((c * (Rf - shift * sp.identity(free.n))).tocsc(), free.flow_perm).nnz + n_w * (outer + n_w)
        assert lu.nnz <= bound < TunedLU(A, whole).nnz
        b = rng.standard_normal(flow.n) + (1j * rng.standard_normal(flow.n) if np.iscomplexobj(A.data) else 0)
        for trans, M in (("N", A), ("T", A.T), ("H", A.conj().T)):
            x = lu.solve(b, trans)
            exact = spla.spsolve(M.tocsc(), b)
            # the complex J - sigma I is ill-conditioned (test above): 1e-8 of the solution
            assert np.linalg.norm(x - exact) <= 1e-8 * np.linalg.norm(exact)
            several = np.column_stack([b, 2.0 * b])  # several right-hand sides at once, column by column
            one_by_one = np.column_stack([x, 2.0 * x])
            assert np.linalg.norm(lu.solve(several, trans) - one_by_one) <= 1e-12 * np.linalg.norm(one_by_one)


def test_a_split_block_of_rank_two_is_refused_and_a_zero_block_splits_nothing():
    rows, cols, b = np.array([0, 1]), np.array([4, 5]), np.arange(1.0, 7.0)
    A = sp.lil_matrix(2.0 * np.eye(6))
    assert np.array_equal(SplitLU(A.tocsc(), np.arange(6), rows, cols).solve(b), b / 2.0)
    A[0, 4], A[1, 5] = 1.0, 1.0  # rows 0, 1 against columns 4, 5: the identity, of rank two
    with pytest.raises(ValueError, match="not of rank one"):
        SplitLU(A.tocsc(), np.arange(6), rows, cols)


def test_wake_far_field_flow_block_and_motion_columns_exact():
    """With the wake far field the flow block holds the cells, the wake's circulation values and
    their couplings (the reference's dependence on the wake states, the wake's inflow Gamma(w)):
    all of it, and dR/dq, against dense complex step of the model's right-hand side."""
    flow = EulerFlow(SEC, mesh="16x6:radius=8", flow=FlowParams(mach=0.10, far_field="wake"), use_cache=False)
    assert flow.n == flow.nc + flow.wake.n and flow.state_names[-1] == f"wake_gamma[{flow.wake.n - 1}]"
    rng = np.random.default_rng(3)
    w = flow.w_s * (1.0 + 1e-3 * rng.standard_normal(flow.n))
    w[flow.nc:] = 0.05 * rng.standard_normal(flow.wake.n)
    b = flow.jacobian_blocks(w, Q, QD)
    eye = np.eye(flow.n)
    dense = np.stack([flow.rhs(w + 1j * H_CS * eye[k], Q, QD).imag / H_CS for k in range(flow.n)], axis=1)
    assert np.abs(b["R_w"].toarray() - dense).max() <= 1e-15 * np.abs(dense).max()
    Rq = np.stack([flow.rhs(w, Q + 1j * H_CS * np.eye(3)[k], QD).imag / H_CS for k in range(3)], axis=1)
    assert np.array_equal(b["R_q"], Rq)
    # the loads see the cells only
    assert b["f_w"].shape == (3, flow.n) and b["f_w"][:, flow.nc:].nnz == 0
