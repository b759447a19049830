"""Rung 4: the flow's transfer function from block Krylov spaces of a centre's factorisation
(euler_flow.krylov) against direct sparse solves on 16x6, past the flow eigenvalue nearest the
centre, where the power series of hopf.FlowTransfer cannot converge; its residual estimate against
the true residual; a space that cannot reach its circle says so."""
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from euler_flow.hopf import FlowTransfer
from euler_flow.krylov import BlockKrylov, KrylovError, KrylovTransfer
from euler_flow.shift_invert import ShiftedFlow

SIGMA = -0.02 + 0.05j  # on 16x6 the flow eigenvalue nearest to it is 0.030 away, the next 0.042
REACH, TOL = 0.04, 1e-13


@pytest.fixture(scope="module")
def parts(flow16):
    b = flow16.jacobian_blocks(flow16.w_s, np.zeros(3), np.zeros(3))
    sf = ShiftedFlow(flow16, SIGMA)
    mu = np.linalg.eigvals(b["R_w"].toarray())
    return b, sf, KrylovTransfer(flow16, sf, REACH, TOL, 40), mu[np.argmin(np.abs(mu - SIGMA))]


def _Z(b, lam):
    return (b["R_w"].astype(complex) - lam * sp.identity(b["R_w"].shape[0], format="csc")).tocsc()


def test_the_krylov_form_holds_past_the_flow_s_nearest_eigenvalue(parts):
    """At lambda 1.2 times as far from sigma as the nearest flow eigenvalue mu (beyond the series'
    radius of convergence |mu - sigma|, and 0.006 from mu): H, the right flow vector and the left
    one equal the direct solves to 1e-10, dH/dlambda their central difference to 1e-6 (its own
    truncation, (1e-6 / 0.006)^2)."""
    b, sf, kt, mu = parts
    lam = SIGMA + 1.2 * (mu - SIGMA)
    assert abs(lam - SIGMA) > abs(mu - SIGMA) and abs(lam - SIGMA) < REACH
    assert not FlowTransfer(sf).serves(lam) and kt.serves(lam)
    C = np.hstack([b["R_q"], b["R_qd"]]).astype(complex)

    def direct(z):
        return spla.splu(_Z(b, z)).solve(C)

    X = direct(lam)
    H, dH = kt(lam)
    assert np.abs(H - b["f_w"] @ X).max() <= 1e-10 * np.abs(b["f_w"] @ X).max()
    e = 1e-6
    fd = b["f_w"] @ (direct(lam + e) - direct(lam - e)) / (2 * e)
    assert np.abs(dH - fd).max() <= 1e-6 * np.abs(fd).max()
    s6 = np.array([1.0, 0.5 - 0.2j, 0.1, 0.3j, -0.4, 0.2])
    assert np.linalg.norm(kt.flow_vector(lam, s6) + X @ s6) <= 1e-10 * np.linalg.norm(X @ s6)
    z = np.array([0.3 - 0.1j, 1.0, 0.2j])
    p = -spla.spsolve(_Z(b, lam).conj().T.tocsc(), b["f_w"].conj().T @ z)
    assert np.linalg.norm(kt.left_flow_vector(lam, z) - p) <= 1e-10 * np.linalg.norm(p)


def test_the_residual_estimate_is_the_true_residual(parts):
    """|C - (R_w - lambda I) X| / |C| of the Krylov form: within the reach at most the estimate plus
    round-off (1e-13; measured 2e-15); far outside it (|d| 0.2: 3.6e-9), where truncation dominates, the
    estimate is the true residual to 1 %."""
    b, sf, kt, mu = parts
    C = np.hstack([b["R_q"], b["R_qd"]]).astype(complex)
    for d in (0.01, 0.03j, -0.035 - 0.01j, 0.2):
        lam = SIGMA + d
        X = -np.column_stack([kt.flow_vector(lam, e) for e in np.eye(6)])
        true = np.linalg.norm(C - _Z(b, lam) @ X) / np.linalg.norm(C)
        est = kt.right.residual(d)
        if abs(d) <= REACH:
            assert est <= TOL and true <= est + 1e-13
        else:
            assert est > 1e-9 and true == pytest.approx(est, rel=0.01)


def test_a_space_that_cannot_reach_its_circle_says_so(parts):
    b, sf, kt, mu = parts
    with pytest.raises(KrylovError, match="3 blocks do not reach"):
        BlockKrylov(sf.ZiC, sf.lu.solve, _Z(b, SIGMA), REACH, TOL, 3)
