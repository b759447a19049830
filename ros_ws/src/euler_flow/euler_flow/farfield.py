"""The far-field boundary: the ghost state of the outer cell layer (docs/euler_model.md, Far field).

Linear characteristic condition about a reference state w_ref of each far-field face,

  w_g = w_ref + P (w_int - w_ref),
  P = (dw/dV) R_p diag(s(lambda_k)) L_p (dV/dw)   at the free stream,
  lambda = (v_n, v_n, v_n + c, v_n - c),  v_n = u_inf . n - x'_f . n  (relative to the face),
  s(l) = (1 + l / sqrt(l^2 + eps^2)) / 2  (smooth selector of the outgoing waves, eps = far_eps c),

in primitive variables V = (rho, u, v, p) with the characteristic rows
  L_p = [(1, 0, 0, -1/c^2), (0, -n_y, n_x, 0), (0, n_x, n_y, 1/(rho c)), (0, -n_x, -n_y, 1/(rho c))]
and R_p = L_p^-1.  The reference state is chosen by FlowParams.far_field:

* ``freestream``: w_ref = w_inf.
* ``vortex``: the free stream plus the compressible point vortex of the section's instantaneous
  circulation (Thomas and Salas, AIAA J. 24, 1986; Usab and Murman 1983), centred on the quarter
  chord x_v of the moving section, with r, theta the polar coordinates of the face midpoint about
  x_v and beta = sqrt(1 - M^2):

    u = 1 + Gamma beta sin(theta) / (2 pi r (1 - M^2 sin^2 theta)),
    v =   - Gamma beta cos(theta) / (2 pi r (1 - M^2 sin^2 theta)),
    rho = (c^2 / c_inf^2)^(1 / (gamma - 1)),  p = rho c^2 / gamma,
    c^2 / c_inf^2 = 1 + (gamma - 1) M^2 (1 - u^2 - v^2) / 2   (isentropic, free-stream total enthalpy),

  Gamma = F_y / (rho U b) the Kutta-Joukowski circulation of the instantaneous vertical force
  F_y = -sum_wall (p_w - p_inf) S_y in units of rho U^2 b (= C_L, since 1/2 c = b), positive for
  lift (clockwise).  The vortex removes the O(c/R) error of the lift of a truncated domain.

Gamma couples every far-field ghost to the wall pressures: the residual's Jacobian is the local
(9-cell cross) part with Gamma held, plus the rank-one term dR/dGamma dGamma/dw (jacobian.py).
Everything here is analytic in (w, q, q') (complex-safe).
"""
from __future__ import annotations

import numpy as np

from .params import FlowParams

#: Quarter chord of the section at rest (semichords, origin at mid-chord): where the vortex sits.
QUARTER_CHORD = (-0.5, 0.0)


def projectors(nx, ny, vgn, fp: FlowParams) -> np.ndarray:
    """P (NI, 4, 4) of the linear characteristic condition (equation in the module docstring)."""
    g = fp.gamma
    rho, u, v, c = 1.0, 1.0, 0.0, fp.c_inf
    q2 = u * u + v * v
    dwdV = np.array([[1, 0, 0, 0], [u, rho, 0, 0], [v, 0, rho, 0], [0.5 * q2, rho * u, rho * v, 1 / (g - 1)]], float)
    dVdw = np.array(
        [[1, 0, 0, 0], [-u / rho, 1 / rho, 0, 0], [-v / rho, 0, 1 / rho, 0],
         [(g - 1) * 0.5 * q2, -(g - 1) * u, -(g - 1) * v, g - 1]],
        float,
    )
    nf = nx.shape[0]
    dtype = np.result_type(nx, ny, vgn, float)
    z, o = np.zeros(nf, dtype), np.ones(nf, dtype)
    L = np.stack(
        [
            np.stack([o, z, z, -o / c**2], -1),
            np.stack([z, -ny, nx, z], -1),
            np.stack([z, nx, ny, o / (rho * c)], -1),
            np.stack([z, -nx, -ny, o / (rho * c)], -1),
        ],
        1,
    )  # (nf, 4 waves, 4 prims)
    Rp = np.stack(
        [
            np.stack([o, z, z, z], -1),
            np.stack([z, -ny, nx, z], -1),
            np.stack([o * rho / (2 * c), nx / 2, ny / 2, o * rho * c / 2], -1),
            np.stack([o * rho / (2 * c), -nx / 2, -ny / 2, o * rho * c / 2], -1),
        ],
        2,
    )  # (nf, 4 prims, 4 waves)
    vn = u * nx + v * ny - vgn
    lam = np.stack([vn, vn, vn + c, vn - c], -1)
    eps = fp.far_eps * c
    s = 0.5 * (1.0 + lam / np.sqrt(lam * lam + eps * eps))
    Pp = np.einsum("fpk,fk,fkq->fpq", Rp, s, L)
    return np.einsum("ap,fpq,qb->fab", dwdV, Pp, dVdw)


def circulation(p_wall: np.ndarray, wall_Sy: np.ndarray, fp: FlowParams) -> np.ndarray:
    """Gamma = F_y = -sum_wall (p_w - p_inf) S_y (rho U b), p_wall of shape (..., NI)."""
    return -(p_wall - fp.p_inf) @ wall_Sy


def vortex_state(gamma_c: np.ndarray, far_r: tuple, fp: FlowParams) -> np.ndarray:
    """Conserved reference state (4, ..., NI) of the free stream plus the compressible point vortex
    of circulation gamma_c (shape (...)) at the far-field faces, far_r = (dx, dy) from the vortex."""
    dx, dy = far_r
    r2 = dx * dx + dy * dy
    m2 = fp.mach**2
    # sin(theta) = dy / r, cos(theta) = dx / r: k = Gamma beta / (2 pi r^2 (1 - M^2 sin^2 theta))
    k = np.asarray(gamma_c)[..., None] * (fp.prandtl_glauert() / (2.0 * np.pi)) / (r2 - m2 * dy * dy)
    u, v = 1.0 + k * dy, -k * dx
    q2 = u * u + v * v
    c2 = 1.0 + 0.5 * (fp.gamma - 1.0) * m2 * (1.0 - q2)  # (c / c_inf)^2
    rho = c2 ** (1.0 / (fp.gamma - 1.0))
    p = rho * c2 * fp.p_inf  # p = rho c^2 / gamma with c_inf^2 = 1 / M^2
    return np.stack([rho, rho * u, rho * v, p / (fp.gamma - 1.0) + 0.5 * rho * q2])


def ghost(W_last: np.ndarray, p_wall: np.ndarray, g, fp: FlowParams, gamma_c=None) -> np.ndarray:
    """w_g (4, ..., NI) from the last cell layer W_last (4, ..., NI); gamma_c, if given, replaces the
    circulation of the wall pressures p_wall (..., NI) (the Jacobian's local part holds it)."""
    if fp.far_field == "freestream":
        ref = np.array(fp.w_inf).reshape((4,) + (1,) * (W_last.ndim - 1))
    else:
        if gamma_c is None:
            gamma_c = circulation(p_wall, g.wall_Sy, fp)
        ref = vortex_state(np.broadcast_to(gamma_c, W_last.shape[1:-1]), g.far_r, fp)
    return ref + np.einsum("iab,b...i->a...i", g.far_P, W_last - ref)
