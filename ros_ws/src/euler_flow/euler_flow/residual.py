"""The semi-discrete Euler residual w' = R(w, q, q') and the generalised loads.

Cell-centred finite volumes on the moving O-mesh (geometry.py).  With Phi_f the flux through
face f along its vector S_f and Vdot the GCL area rate,

  R = -( sum over the outward faces of Phi_f  +  w dV/dtau ) / V,

  Phi = (F(w_L) + F(w_R)) . S / 2  -  (w_L + w_R) vS / 2  -  d,
  F(w) . S = (rho U_n, rho u U_n + p S_x, rho v U_n + p S_y, (E + p) U_n),   U_n = u S_x + v S_y,

with the smooth JST dissipation (docs/euler_model.md), direction by direction,
  nu_k   = ((p_{k+1} - 2 p_k + p_{k-1}) / (p_{k+1} + 2 p_k + p_{k-1}))^2        (squared sensor)
  eps2   = k2 smax(nu_L, nu_R),  smax(a, b) = (a + b + sqrt((a - b)^2 + delta^2)) / 2
  eps4   = k4^2 / (k4 + eps2)                                                 (rational blend)
  lambda = sqrt((U_n(avg) - vS)^2 + (lam_delta |S|)^2) + c(avg) |S|          (smooth |.|)
  d      = lambda [eps2 (w_R - w_L) - eps4 (w_RR - 3 w_R + 3 w_L - w_LL)].
Boundaries: i periodic; at the wall (j-face 0) the exact slip-wall flux
  Phi_wall = (0, p_w S_x, p_w S_y, p_w vS),   p_w = p of the first cell,
with no dissipation through the wall, and mirror ghosts (rho, p kept, velocity relative to the
wall reflected: u_g = u - 2 ((u - x'_f) . n) n) for the dissipation stencils of the cells
next to it; at the far field the characteristic ghost w_g = w_inf + P (w_int - w_inf) twice.
The stencil of a cell is the 9-cell cross of radius 2.  There is no abs/max/where on the
state: R is analytic in (w, q, q') and accepts complex input (complex-step Jacobians).

State layout: w is flat, cell-major, w.reshape(NI, NJ-1, 4)[i, j] = (rho, rho u, rho v, E);
leading batch axes are allowed (w of shape (..., 4 NI (NJ-1))).
"""
from __future__ import annotations

import numba
import numpy as np

from . import farfield
from .geometry import Geometry
from .params import FlowParams


def primitives(W: np.ndarray, gamma: float) -> np.ndarray:
    """Stack (rho, rho u, rho v, E, u, v, p, c) from conserved W (4, ...)."""
    rho, mx, my, E = W[0], W[1], W[2], W[3]
    u, v = mx / rho, my / rho
    p = (gamma - 1.0) * (E - 0.5 * (mx * u + my * v))
    c = np.sqrt(gamma * p / rho)
    return np.stack([rho, mx, my, E, u, v, p, c])


def pressure(W: np.ndarray, gamma: float) -> np.ndarray:
    """p = (gamma - 1) (E - |rho u|^2 / (2 rho)) from conserved W (4, ...)."""
    return (gamma - 1.0) * (W[3] - 0.5 * (W[1] * W[1] + W[2] * W[2]) / W[0])


@numba.njit(cache=True)
def _sensor(pm, p0, pp):
    r = (pp - 2.0 * p0 + pm) / (pp + 2.0 * p0 + pm)
    return r * r


@numba.njit(cache=True)
def _face_kernel(P, along_i, Sx, Sy, vS, k2, k4, lam_delta2, smax_delta2, out):
    """out[:, b, a, c] = Phi of face (a, c) of batch b (the module docstring's Phi and d): the
    stencil LL, L, R, RR is P[:, b, a + k, c] (along_i) or P[:, b, a, c + k], k = 0..3."""
    si = 1 if along_i else 0
    sj = 1 - si
    for b in range(out.shape[1]):
        for a in range(out.shape[2]):
            for c in range(out.shape[3]):
                a1, c1 = a + si, c + sj
                a2, c2 = a + 2 * si, c + 2 * sj
                a3, c3 = a + 3 * si, c + 3 * sj
                pL, pR = P[6, b, a1, c1], P[6, b, a2, c2]
                nuL = _sensor(P[6, b, a, c], pL, pR)
                nuR = _sensor(pL, pR, P[6, b, a3, c3])
                sx, sy, vs = Sx[a, c], Sy[a, c], vS[a, c]
                UL = P[4, b, a1, c1] * sx + P[5, b, a1, c1] * sy
                UR = P[4, b, a2, c2] * sx + P[5, b, a2, c2] * sy
                # central flux of the moving face
                VL, VR = UL - vs, UR - vs  # normal velocities relative to the moving face
                f0 = 0.5 * (P[0, b, a1, c1] * VL + P[0, b, a2, c2] * VR)
                f1 = 0.5 * (P[1, b, a1, c1] * VL + P[1, b, a2, c2] * VR + (pL + pR) * sx)
                f2 = 0.5 * (P[2, b, a1, c1] * VL + P[2, b, a2, c2] * VR + (pL + pR) * sy)
                f3 = 0.5 * (P[3, b, a1, c1] * VL + P[3, b, a2, c2] * VR + pL * UL + pR * UR)
                # smooth JST dissipation
                S2 = sx * sx + sy * sy
                Un = 0.5 * (UL + UR) - vs
                lam = np.sqrt(Un * Un + lam_delta2 * S2) + 0.5 * (P[7, b, a1, c1] + P[7, b, a2, c2]) * np.sqrt(S2)
                dn = nuL - nuR
                eps2 = 0.5 * k2 * (nuL + nuR + np.sqrt(dn * dn + smax_delta2))
                eps4 = k4 * k4 / (k4 + eps2)
                d2, d4 = lam * eps2, lam * eps4
                for m, f in ((0, f0), (1, f1), (2, f2), (3, f3)):
                    wll, wl, wr, wrr = P[m, b, a, c], P[m, b, a1, c1], P[m, b, a2, c2], P[m, b, a3, c3]
                    out[m, b, a, c] = f - (d2 * (wr - wl) - d4 * (wrr - 3.0 * wr + 3.0 * wl - wll))


def _faces(P, nF, axis, Sx, Sy, vS, fp: FlowParams):
    """Fluxes through nF consecutive faces of the padded stack P (8, ..., NI', NJ') along axis
    (-2: i, -1: j), shape (4, ..., nF, NJ') or (4, ..., NI', nF); the face vectors and grid fluxes
    (Sx, Sy, vS) have the shape of one batch entry of the result.

    Face f = 0..nF-1 has L = P[f+1], R = P[f+2], LL = P[f], RR = P[f+3]; P holds nF + 3 entries.
    Compiled (numba, once per checkout, for real and complex input): the numpy form spent 0.5 ms a
    call on its temporaries.
    """
    dtype = np.result_type(P, Sx, Sy, vS)
    batch, (n0, n1) = P.shape[1:-2], P.shape[-2:]
    P4 = np.ascontiguousarray(P, dtype).reshape(8, -1, n0, n1)
    Sx, Sy, vS = (np.ascontiguousarray(s, dtype) for s in (Sx, Sy, vS))
    shape = (nF, n1) if axis == -2 else (n0, nF)
    out = np.empty((4, P4.shape[1]) + shape, dtype)
    _face_kernel(P4, axis == -2, Sx, Sy, vS, fp.k2, fp.k4, fp.lam_delta**2, fp.smax_delta**2, out)
    return out.reshape((4,) + batch + shape)


def _mirror(Qc, g: Geometry, gamma):
    """Slip-wall mirror of the primitive stack Qc (8, ..., NI, 1)."""
    rho, u, v, p, c = Qc[0], Qc[4], Qc[5], Qc[6], Qc[7]
    nx, ny = g.wall_n
    a = (u - g.wall_v[0]) * nx + (v - g.wall_v[1]) * ny
    ug, vg = u - 2.0 * a * nx, v - 2.0 * a * ny
    E = p / (gamma - 1.0) + 0.5 * rho * (ug * ug + vg * vg)
    return np.stack([rho, rho * ug, rho * vg, E, ug, vg, p, c])


def _fluxes(w: np.ndarray, g: Geometry, fp: FlowParams, reference=None):
    """Conserved W (4, ..., NI, NJc) and the face fluxes Fi (4, ..., NI+1, NJc), Fj (4, ..., NI, NJc+1)."""
    ni, ncj = g.V.shape
    W = np.moveaxis(w.reshape(w.shape[:-1] + (ni, ncj, 4)), -1, 0)
    gam = fp.gamma
    Q = primitives(W, gam)
    if reference is None:
        reference = farfield.reference(Q[6][..., 0], g, fp)
    Qg = primitives(farfield.ghost(W[..., -1], reference, g), gam)[..., None]
    Pj = np.concatenate([_mirror(Q[..., 1:2], g, gam), _mirror(Q[..., 0:1], g, gam), Q, Qg, Qg], axis=-1)
    Pi = np.concatenate([Q[..., -2:, :], Q, Q[..., :2, :]], axis=-2)
    Fi = _faces(Pi, ni + 1, -2, g.Six, g.Siy, g.vSi, fp)  # faces i = 0..NI
    Fj = _faces(Pj[..., 1:], ncj, -1, g.Sjx[:, 1:], g.Sjy[:, 1:], g.vSj[:, 1:], fp)  # faces j = 1..NJc
    pw = Q[6][..., 0:1]
    zero = np.zeros_like(pw)
    Fw = np.stack([zero, pw * g.Sjx[:, 0:1], pw * g.Sjy[:, 0:1], pw * g.vSj[:, 0:1]])
    return W, Fi, np.concatenate([Fw, Fj], axis=-1)  # faces j = 0..NJc


def _cells(X: np.ndarray, shape) -> np.ndarray:
    """(4, ..., NI, NJc) -> the flat cell-major layout of w."""
    return np.moveaxis(X, 0, -1).reshape(shape)


def residual(w: np.ndarray, g: Geometry, fp: FlowParams, reference=None) -> np.ndarray:
    """R(w; geometry) (module docstring); w of shape (..., n), returns the same shape.  The far
    field's reference state (4, ..., NI) is that of w's wall pressures (farfield.reference) unless
    given; the wake far field's must be given (farfield.WakeLine.reference)."""
    W, Fi, Fj = _fluxes(w, g, fp, reference)
    div = Fi[..., 1:, :] - Fi[..., :-1, :] + Fj[..., 1:] - Fj[..., :-1]
    return _cells(-(div + W * g.Vdot) / g.V, w.shape)


def flux_magnitude(w: np.ndarray, g: Geometry, fp: FlowParams) -> np.ndarray:
    """sum over the faces of |Phi_f| + |w dV/dtau| per cell and equation, the layout of w: the size
    of the terms whose sum is the net flux V R, so eps times it is the round-off V R can reach."""
    W, Fi, Fj = _fluxes(w, g, fp)
    mag = np.abs(Fi[..., 1:, :]) + np.abs(Fi[..., :-1, :]) + np.abs(Fj[..., 1:]) + np.abs(Fj[..., :-1])
    return _cells(mag + np.abs(W * g.Vdot), w.shape)


def wall_pressure(w: np.ndarray, ni: int, ncj: int, gamma: float) -> np.ndarray:
    """p of the first cell layer (the wall pressure of the slip-wall flux), shape (..., NI)."""
    W = np.moveaxis(w.reshape(w.shape[:-1] + (ni, ncj, 4))[..., 0, :], -1, 0)
    return pressure(W, gamma)


def virtual_work_loads(w: np.ndarray, g: Geometry, fp: FlowParams) -> np.ndarray:
    """f_k = -sum_f (p_f - p_inf) S_f . dx_f/dq_k, in units of rho U^2 b (xi) and rho U^2 b^2
    (alpha, delta), so f = (-F_y, M_ea nose up, hinge moment trailing edge down) (loads.py)."""
    ni, ncj = g.V.shape
    pw = wall_pressure(w, ni, ncj, fp.gamma)
    return -(pw - fp.p_inf) @ g.wall_g.T
