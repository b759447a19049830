"""Algebraic O-mesh around NACA 00xx (closed trailing edge) and its finite-volume metrics.

Convention (see params.py): NI nodes = NI cells around, i periodic; NJ node rings, j = 0 the
wall, j = NJ - 1 the far-field circle of radius R; cell (i, j) has the nodes (i, j), (i+1, j),
(i+1, j+1), (i, j+1), i = 0..NI-1, j = 0..NJ-2.  Coordinates in semichords with the origin at
mid-chord, x aft, y up (leading edge x = -1, trailing edge x = +1).

Surface: theta_i = -2 pi i / NI (clockwise from the trailing edge, lower surface first),
  x = cos(theta),  y = sign(sin theta) 2 y_t((1 + cos theta)/2),
  y_t(X) = 5 t (0.2969 sqrt X - 0.1260 X - 0.3516 X^2 + 0.2843 X^3 - 0.1036 X^4)   (per chord,
  the -0.1036 coefficient closes the trailing edge), so (i, j outward) is right-handed.
Far field: (R cos theta_i, R sin theta_i).  Rings: x_ij = x_s + (x_f - x_s) s_j with the
two-sided tanh stretching of Vinokur (J. Comput. Phys. 50, 1983) over xi = j/(NJ-1),

  u = 1/2 [1 + tanh(d (xi - 1/2)) / tanh(d/2)],   s = u / (A + (1 - A) u),
  A = sqrt(S1/S0),   sinh(d)/d = 1/sqrt(S0 S1),

whose end slopes ds/dxi are S0 and S1; they are corrected until the first and last intervals are
exactly R s_1 = first_height and R (1 - s_{NJ-2}) = far_height (by default the spacing around the
far-field circle, 2 pi R / NI, so the outer cells are square).  A geometric distribution from the
same first height grows the outer cells to 9.1 b on 96x32 (aspect ratio 3.5) and under-resolves
the flow's wake modes: the second pitch-plunge pair at U* 7 then sits at 0.0766 instead of 0.0860
in frequency (paper 0.0879; 128x48 with square outer cells 0.0870).

Metrics, from the node coordinates only (so they are complex-safe in the mesh motion):
  i-face of cell i (its i - 1/2 face) = edge node (i, j) -> (i, j+1), S = (dy, -dx), along +i;
  j-face of cell j (its j - 1/2 face) = edge node (i, j) -> (i+1, j), S = (-dy, dx), along +j;
  cell area V = (d1 x d2)/2, d1 = x(i+1,j+1) - x(i,j), d2 = x(i,j+1) - x(i+1,j).
Metric closure: S_i[i+1] - S_i[i] + S_j[j+1] - S_j[j] = 0 per cell (edges telescope).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from aero_struct.checks import InputError

from .params import MeshParams

#: x of the leading edge (semichords from mid-chord)
LEADING_EDGE_X = -1.0


def naca00_half_thickness(X: np.ndarray, t: float) -> np.ndarray:
    """y_t / c at X = x / c for a closed-trailing-edge NACA 00xx of thickness t."""
    return 5.0 * t * (0.2969 * np.sqrt(X) - 0.1260 * X - 0.3516 * X**2 + 0.2843 * X**3 - 0.1036 * X**4)


def two_sided_stretching(n: int, h0: float, h1: float) -> np.ndarray:
    """s_0..s_n on [0, 1] (s_0 = 0, s_n = 1) with first interval s_1 = h0 and last 1 - s_{n-1} = h1
    (Vinokur's tanh form, module doc).  The form needs sinh(d)/d > 1, i.e. the ends finer than a
    uniform spacing on average: n^2 h0 h1 < 1."""
    if not (0.0 < h0 and 0.0 < h1 and n * n * h0 * h1 < 1.0):
        raise InputError(f"the first and last heights must be finer than a uniform spacing of the {n} intervals")
    xi = np.arange(n + 1) / n
    S0, S1 = n * h0, n * h1  # first guesses of the end slopes ds/dxi
    for _ in range(200):
        A, B = math.sqrt(S1 / S0), 1.0 / math.sqrt(S0 * S1)
        d = brentq(lambda d: math.sinh(d) / d - B, 1e-12, 2.0 * math.log(2.0 * B) + 2.0, xtol=1e-15)
        u = 0.5 * (1.0 + np.tanh(d * (xi - 0.5)) / math.tanh(0.5 * d))
        s = u / (A + (1.0 - A) * u)
        e0, e1 = s[1] / h0, (1.0 - s[-2]) / h1
        if abs(e0 - 1.0) < 1e-13 and abs(e1 - 1.0) < 1e-13:
            break
        S0, S1 = S0 / e0, S1 / e1
        if S0 * S1 >= 1.0:
            raise InputError(f"the first and last heights cannot be met with {n} intervals")
    else:
        raise InputError(f"the first and last heights cannot be met with {n} intervals (no convergence)")
    s[0], s[-1] = 0.0, 1.0
    return s


def o_mesh_nodes(mp: MeshParams) -> np.ndarray:
    """Node coordinates, shape (NI, NJ, 2)."""
    theta = -2.0 * np.pi * np.arange(mp.ni) / mp.ni
    X = 0.5 * (1.0 + np.cos(theta))
    xs = np.cos(theta)
    ys = np.sign(np.sin(theta)) * 2.0 * naca00_half_thickness(X, mp.thickness)
    ys[0] = 0.0  # the trailing edge (closed)
    xf, yf = mp.radius * np.cos(theta), mp.radius * np.sin(theta)
    s = two_sided_stretching(mp.nj - 1, mp.first_height / mp.radius, mp.far_height / mp.radius)
    nodes = np.empty((mp.ni, mp.nj, 2))
    nodes[..., 0] = xs[:, None] + (xf - xs)[:, None] * s[None, :]
    nodes[..., 1] = ys[:, None] + (yf - ys)[:, None] * s[None, :]
    return nodes


def periodic_i(a: np.ndarray) -> np.ndarray:
    """Append node column i = NI (= i = 0) along axis 0."""
    return np.concatenate([a, a[:1]], axis=0)


def face_normals(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(Six, Siy, Sjx, Sjy): i-faces (NI+1, NJ-1) along +i, j-faces (NI, NJ) along +j.

    i-face i is the edge node (i, j) -> (i, j+1): S = (dy, -dx); j-face j is the edge
    node (i, j) -> (i+1, j): S = (-dy, dx).  Face NI of the i-faces repeats face 0.
    """
    xp = periodic_i(x)
    ei = xp[:, 1:, :] - xp[:, :-1, :]  # radial edges, (NI+1, NJ-1, 2)
    ej = xp[1:, :, :] - xp[:-1, :, :]  # circumferential edges, (NI, NJ, 2)
    return ei[..., 1], -ei[..., 0], -ej[..., 1], ej[..., 0]


def cell_areas(x: np.ndarray) -> np.ndarray:
    """V = (d1 x d2)/2 per cell, shape (NI, NJ-1)."""
    xp = periodic_i(x)
    d1 = xp[1:, 1:, :] - xp[:-1, :-1, :]
    d2 = xp[:-1, 1:, :] - xp[1:, :-1, :]
    return 0.5 * (d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0])


def face_average(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Node field v (NI, NJ, k) averaged to the i-face midpoints (NI+1, NJ-1, k) and j-faces (NI, NJ, k)."""
    vp = periodic_i(v)
    return 0.5 * (vp[:, 1:] + vp[:, :-1]), 0.5 * (vp[1:, :] + vp[:-1, :])


def metric_closure(x: np.ndarray) -> np.ndarray:
    """Sum of the outward face vectors of each cell, shape (NI, NJ-1, 2): zero to round-off."""
    Six, Siy, Sjx, Sjy = face_normals(x)
    cx = Six[1:] - Six[:-1] + Sjx[:, 1:] - Sjx[:, :-1]
    cy = Siy[1:] - Siy[:-1] + Sjy[:, 1:] - Sjy[:, :-1]
    return np.stack([cx, cy], axis=-1)
