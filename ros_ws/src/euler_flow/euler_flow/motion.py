"""Mesh motion: rigid pitch and plunge of the whole mesh plus a smooth flap deformation.

All rotations are clockwise by their angle (x aft, y up), which is nose-up for alpha and
trailing-edge-down for delta:  Rot(t) (a, b) = (a cos t + b sin t, -a sin t + b cos t).

  flap:   X(delta)  = x_h + Rot(omega(x0) delta) (x0 - x_h),            x_h  = (c, 0)
  rigid:  x(q)      = x_ea + Rot(alpha) (X(delta) - x_ea) + (0, -xi),    x_ea = (a_h, 0)

(plunge xi = h/b positive down).  The flap weight omega(x0) = S((x - c)/blend_x) G(d/blend_r)
is 1 on the wall aft of the hinge and 0 ahead of it, with S a C2 quintic step over
[-blend_x, blend_x] and G = 1 - S at distance d from the wall node of the same i, so the
deformation decays to zero within blend_r of the flap and the far field moves rigidly.  The
weight is a fixed real field of the reference mesh; x(q) is analytic in q (complex-safe).

Derivatives (closed form, used for the grid velocities x' = sum_k dx/dq_k q_k' and the virtual
displacements of the loads):
  dx/dxi    = (0, -1)
  dx/dalpha = Rot'(alpha) (X - x_ea)
  dx/ddelta = Rot(alpha) omega Rot'(omega delta) (x0 - x_h),
  Rot'(t) (a, b) = (-a sin t + b cos t, -a cos t - b sin t).
"""
from __future__ import annotations

import numpy as np

from .params import MotionParams


def smooth_step(t: np.ndarray) -> np.ndarray:
    """C2 quintic step: 0 for t <= -1, 1 for t >= 1, u^3 (10 - 15 u + 6 u^2) with u = (t + 1)/2."""
    u = np.clip(0.5 * (np.asarray(t, dtype=float) + 1.0), 0.0, 1.0)
    return u**3 * (10.0 - 15.0 * u + 6.0 * u * u)


def flap_weight(x0: np.ndarray, mp: MotionParams) -> np.ndarray:
    """omega(x0) on the reference nodes (NI, NJ): chordwise step at the hinge times the wall decay."""
    d = np.hypot(x0[..., 0] - x0[:, :1, 0], x0[..., 1] - x0[:, :1, 1])
    step = smooth_step((x0[..., 0] - mp.c_hinge) / mp.blend_x)
    decay = 1.0 - smooth_step(2.0 * d / mp.blend_r - 1.0)
    return step * decay


def _rot(t, a, b):
    c, s = np.cos(t), np.sin(t)
    return a * c + b * s, -a * s + b * c


def _drot(t, a, b):
    c, s = np.cos(t), np.sin(t)
    return -a * s + b * c, -a * c - b * s


def rigid_point(point, mp: MotionParams, q) -> tuple:
    """x(q) of a point that moves with the rigid section (no flap): x_ea + Rot(alpha) (x0 - x_ea) + (0, -xi)."""
    rx, ry = _rot(q[1], point[0] - mp.a_h, point[1])
    return mp.a_h + rx, ry - q[0]


def node_motion(x0: np.ndarray, weight: np.ndarray, mp: MotionParams, q) -> tuple[np.ndarray, np.ndarray]:
    """Node positions x(q), shape (NI, NJ, 2), and dx/dq, shape (3, NI, NJ, 2)."""
    xi, alpha, delta = q[0], q[1], q[2]
    ax, ay = x0[..., 0] - mp.c_hinge, x0[..., 1]
    t = weight * delta
    fx, fy = _rot(t, ax, ay)
    Xx, Xy = fx + mp.c_hinge, fy
    dfx, dfy = _drot(t, ax, ay)
    dfx, dfy = weight * dfx, weight * dfy
    ex, ey = Xx - mp.a_h, Xy
    rx, ry = _rot(alpha, ex, ey)
    dtype = np.result_type(x0, q[0], q[1], q[2], float)
    x = np.empty(x0.shape, dtype=dtype)
    x[..., 0] = mp.a_h + rx
    x[..., 1] = ry - xi
    dx = np.zeros((3,) + x0.shape, dtype=dtype)
    dx[0, ..., 1] = -1.0
    dx[1, ..., 0], dx[1, ..., 1] = _drot(alpha, ex, ey)
    dx[2, ..., 0], dx[2, ..., 1] = _rot(alpha, dfx, dfy)
    return x, dx
