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
  circulation (Thomas and Salas, AIAA J. 24, 1986), centred on the quarter chord x_v of the moving
  section.  With d = x_f - x_v and beta = sqrt(1 - M^2) a vortex of circulation Gamma (positive
  clockwise, i.e. for lift) induces

    (u, v) = Gamma K(d),  K(d) = beta (d_y, -d_x) / (2 pi (d_x^2 + beta^2 d_y^2 + delta^2))   (delta = 0),

  and the reference is rho = (c^2/c_inf^2)^(1/(gamma - 1)), p = rho c^2/gamma with
  c^2/c_inf^2 = 1 + (gamma - 1) M^2 (1 - |u|^2)/2 (isentropic, free-stream total enthalpy).
  Gamma = F_y / (rho U b), the Kutta-Joukowski circulation of the instantaneous vertical force
  F_y = -sum_wall (p_w - p_inf) S_y in units of rho U^2 b (= C_L, since c/2 = b).
* ``wake``: the bound vortex and the vortex wake it has shed (WakeLine): the velocity of the bound
  vortex plus that of the wake, convected with the free stream along y = 0 from behind the trailing edge,
  inside the domain and beyond it; the pressure and density by the unsteady Bernoulli equation with
  the bound vortex's velocity and the potential rate of the vortex being shed (WakeLine.potential_rate:
  in linear theory the convected wake's (d/dtau + d/dx) phi vanishes but for it).  The wake's
  circulation values are states of the flow model, so the boundary keeps the memory of the
  circulation's history that the instantaneous vortex lacks.

Everything here is analytic in (w, q, q') (complex-safe).
"""
from __future__ import annotations

import math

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
    L = np.zeros((nf, 4, 4), dtype)  # (nf, 4 waves, 4 prims)
    L[:, 0, 0], L[:, 0, 3] = 1.0, -1.0 / c**2
    L[:, 1, 1], L[:, 1, 2] = -ny, nx
    L[:, 2, 1], L[:, 2, 2], L[:, 2, 3] = nx, ny, 1.0 / (rho * c)
    L[:, 3, 1], L[:, 3, 2], L[:, 3, 3] = -nx, -ny, 1.0 / (rho * c)
    Rp = np.zeros((nf, 4, 4), dtype)  # (nf, 4 prims, 4 waves) = L^-1
    Rp[:, 0, 0], Rp[:, 0, 2], Rp[:, 0, 3] = 1.0, rho / (2 * c), rho / (2 * c)
    Rp[:, 1, 1], Rp[:, 1, 2], Rp[:, 1, 3] = -ny, nx / 2, -nx / 2
    Rp[:, 2, 1], Rp[:, 2, 2], Rp[:, 2, 3] = nx, ny / 2, -ny / 2
    Rp[:, 3, 2], Rp[:, 3, 3] = rho * c / 2, rho * c / 2
    vn = u * nx + v * ny - vgn
    lam = np.stack([vn, vn, vn + c, vn - c], -1)
    eps = fp.far_eps * c
    s = 0.5 * (1.0 + lam / np.sqrt(lam * lam + eps * eps))
    return dwdV @ (Rp @ (s[..., None] * L)) @ dVdw  # matmul: einsum's three-operand path took 4 times as long


def circulation(p_wall: np.ndarray, wall_Sy: np.ndarray, fp: FlowParams) -> np.ndarray:
    """Gamma = F_y = -sum_wall (p_w - p_inf) S_y (rho U b), p_wall of shape (..., NI)."""
    return -(p_wall - fp.p_inf) @ wall_Sy


def induced(strength, dx, dy, fp: FlowParams, delta: float = 0.0):
    """(u, v) = strength K(d) of compressible line vortices (module docstring); broadcasting."""
    k = strength * (fp.prandtl_glauert() / (2.0 * np.pi)) / (dx * dx + (1.0 - fp.mach**2) * dy * dy + delta * delta)
    return k * dy, -k * dx


def _state(u, v, ub, vb, fp: FlowParams, phi_t=0.0) -> np.ndarray:
    """Conserved (4, ...) with velocity (1 + u, v) and rho, p isentropic by the unsteady Bernoulli
    equation with velocity (1 + ub, vb) and potential rate phi_t:
    c^2 / c_inf^2 = 1 + (gamma - 1) M^2 ((1 - |1 + ub, vb|^2) / 2 - phi_t)."""
    u, ub = 1.0 + u, 1.0 + ub
    c2 = 1.0 + (fp.gamma - 1.0) * fp.mach**2 * (0.5 * (1.0 - ub * ub - vb * vb) - phi_t)  # (c / c_inf)^2
    rho = c2 ** (1.0 / (fp.gamma - 1.0))
    p = rho * c2 * fp.p_inf  # p = rho c^2 / gamma with c_inf^2 = 1 / M^2
    return np.stack([rho, rho * u, rho * v, p / (fp.gamma - 1.0) + 0.5 * rho * (u * u + v * v)])


def vortex_reference(gamma_c, g, fp: FlowParams) -> np.ndarray:
    """The ``vortex`` reference (4, ..., NI) for circulations gamma_c of shape (...)."""
    dx, dy = g.far_x[0] - g.vortex_x[0], g.far_x[1] - g.vortex_x[1]
    u, v = induced(np.asarray(gamma_c)[..., None], dx, dy, fp)
    return _state(u, v, u, v, fp)


def reference(p_wall: np.ndarray, g, fp: FlowParams) -> np.ndarray:
    """The ``freestream`` reference (4, 1) or the ``vortex`` one (4, ..., NI) of the wall pressures
    (..., NI); ghost() broadcasts either against the state's batch axes."""
    if fp.far_field == "freestream":
        return np.array(fp.w_inf).reshape(4, 1)
    if fp.far_field == "vortex":
        return vortex_reference(circulation(p_wall, g.wall_Sy, fp), g, fp)
    raise ValueError("the wake far field's reference comes from its wake states (WakeLine.reference)")


def ghost(W_last: np.ndarray, ref: np.ndarray, g) -> np.ndarray:
    """w_g (4, ..., NI) from the last cell layer W_last (4, ..., NI) about the reference ref
    (4, ..., NI), whose batch axes may be fewer (a reference held for a batch of states)."""
    if ref.ndim < W_last.ndim:
        ref = ref.reshape(ref.shape[:1] + (1,) * (W_last.ndim - ref.ndim) + ref.shape[1:])
    return ref + np.einsum("iab,b...i->a...i", g.far_P, W_last - ref)


class WakeLine:
    """The shed vortex wake as circulation values g_k(tau) ~ Gamma_B(tau - (xi_k - x_s)/U) at the
    centres xi_k = x_s + (k + 1/2) dxi of N cells of the line y = 0 from x_s, where the bound
    circulation's contour crosses it (jacobian.bound_circulation; a quarter chord behind the trailing
    edge), convected by the free stream (U = 1) with second-order upwind finite volumes and the
    inflow Gamma = Gamma_B, the circulation inside the contour (Kelvin: what crosses the contour is
    what the circulation inside loses; the wake inside the contour is resolved by the cells):

      g_k' = -(G_{k+1/2} - G_{k-1/2}) / dxi,   G_{-1/2} = Gamma,  G_{1/2} = 2 g_0 - Gamma,
      G_{k+1/2} = 3/2 g_k - 1/2 g_{k-1}   (k >= 1: upwind linear extrapolation to the face).

    The line runs LENGTH_WAVES flutter wavelengths beyond the far field (its eigenvalues, -2/dxi
    and -1.5/dxi, stay clear of the flutter frequencies).  Vortices of the reference: the bound
    vortex at x_v of strength s_B = 3/2 g_0 - 1/2 g_1 (Gamma at x_s, second order);
    at each xi_k the wake vortex of strength H_{k+1/2} - H_{k-1/2} (H_{-1/2} = s_B,
    H_{k+1/2} = (g_k + g_{k+1})/2, H_{N-1/2} = g_{N-1}), desingularised by the far-field cell height
    delta (the boundary's resolution of the sheet); and at the end of the line the rest of the wake
    as one vortex of strength m - g_{N-1}, with m the circulation's mean over MEAN_TIME (a last state,
    m' = (g_{N-1} - m) / MEAN_TIME): the rest's oscillations cancel in the induction, what is left is
    the mean's departure from the last value (zero in steady flow, -g_{N-1} for an oscillation).  In
    steady flow every value is Gamma, the wake vortices vanish and the reference is the ``vortex`` one.
    """

    DXI = 1.0  # b
    LENGTH_WAVES = 3.0
    WAVELENGTH = 73.0  # b, 2 pi U / omega_F at omega_F = 0.086
    MEAN_TIME = 20.0 * WAVELENGTH  # tau: twenty flutter periods

    def __init__(self, radius: float, far_height: float, x_start: float):
        self.x_start = x_start
        self.delta = far_height
        n = int(math.ceil((radius + self.LENGTH_WAVES * self.WAVELENGTH - x_start) / self.DXI))
        self.n = n + 1  # the values g_0..g_{N-1} and the mean m
        self.xi = x_start + (np.arange(n) + 0.5) * self.DXI
        self.x_end = x_start + n * self.DXI
        # (g, m)' = D (g, m) + e Gamma
        k = np.arange(2, n)
        D = np.zeros((n + 1, n + 1))
        D[0, 0] = -2.0
        D[1, 1], D[1, 0] = -1.5, 2.5
        D[k, k], D[k, k - 1], D[k, k - 2] = -1.5, 2.0, -0.5
        D /= self.DXI
        D[n, n], D[n, n - 1] = -1.0 / self.MEAN_TIME, 1.0 / self.MEAN_TIME
        self.D = D
        self.e = np.zeros(n + 1)
        self.e[0], self.e[1] = 2.0 / self.DXI, -1.0 / self.DXI
        # strengths s = S (g, m): row 0 the bound vortex, 1 + k the wake vortex at xi_k, N + 1 the rest
        H = np.zeros((n + 1, n + 1))  # H_{k-1/2}, k = 0..N
        H[0, 0], H[0, 1] = 1.5, -0.5
        k = np.arange(1, n)
        H[k, k - 1], H[k, k] = 0.5, 0.5
        H[n, n - 1] = 1.0
        rest = np.zeros((1, n + 1))
        rest[0, n - 1], rest[0, n] = -1.0, 1.0
        self.S = np.vstack([H[:1], H[1:] - H[:-1], rest])

    def rhs(self, gw: np.ndarray, gamma_c) -> np.ndarray:
        """(g, m)' of the wake states gw (..., N + 1) for the circulation gamma_c (...)."""
        return gw @ self.D.T + np.asarray(gamma_c)[..., None] * self.e

    def reference(self, gw: np.ndarray, g, fp: FlowParams) -> np.ndarray:
        """The ``wake`` reference (4, ..., NI) of the wake states gw (..., N + 1)."""
        s = gw @ self.S.T  # (..., N + 2) vortex strengths
        fx, fy = g.far_x
        xs = np.append(self.xi, self.x_end)
        ub, vb = induced(s[..., :1], fx - g.vortex_x[0], fy - g.vortex_x[1], fp)
        uw, vw = induced(1.0, fx[:, None] - xs[None, :], fy[:, None], fp, self.delta)  # (NI, N + 1)
        u = ub + s[..., 1:] @ uw.T
        v = vb + s[..., 1:] @ vw.T
        return _state(u, v, ub, vb, fp, self.potential_rate(gw, fx, fy, g, fp))

    def potential_rate(self, gw: np.ndarray, fx, fy, g, fp: FlowParams):
        """phi_t of the vortex system at the far-field points (fx, fy): -Gamma' (theta_B - theta_s) / (2 pi).

        In linear theory the pressure is -rho (d/dtau + d/dx) phi.  The wake's vortices are convected
        with the free stream, so their (d/dtau + d/dx) phi cancels along the line but for the vortex
        entering it at x_s, -Gamma' dtau (Kelvin), whose potential adds +Gamma' theta_s / (2 pi); the
        bound vortex adds d/dx phi_B (its velocity, in the isentropic pressure) and
        -Gamma' theta_B / (2 pi).  theta is the Prandtl-Glauert angle atan2(beta d_y, d_x) (the
        potential of induced()); theta_B - theta_s, the angle between the two points' vectors, is
        small and continuous in the fluid.  Gamma' = (2 g_0 - 3 g_1 + g_2) / dxi, the rate of the
        circulation the wake carries away (second order, from the values at delays 1/2, 3/2, 5/2 dxi).
        """
        rate = (2.0 * gw[..., 0] - 3.0 * gw[..., 1] + gw[..., 2]) / self.DXI
        beta = fp.prandtl_glauert()
        ax, ay = fx - self.x_start, beta * fy  # from the line's start
        bx, by = fx - g.vortex_x[0], beta * (fy - g.vortex_x[1])  # from the bound vortex
        dtheta = np.arctan((ax * by - ay * bx) / (ax * bx + ay * by))
        return -rate[..., None] * dtheta / (2.0 * np.pi)
