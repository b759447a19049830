"""Algebraic O-mesh around NACA 00xx (closed trailing edge) and its finite-volume metrics.

Convention (see params.py): NI nodes = NI cells around, i periodic; NJ node rings, j = 0 the
wall, j = NJ - 1 the far-field circle of radius R; cell (i, j) has the nodes (i, j), (i+1, j),
(i+1, j+1), (i, j+1), i = 0..NI-1, j = 0..NJ-2.  Coordinates in semichords with the origin at
mid-chord, x aft, y up (leading edge x = -1, trailing edge x = +1).

Surface: theta_i = -2 pi i / NI (clockwise from the trailing edge, lower surface first),
  x = cos(theta),  y = sign(sin theta) 2 y_t((1 + cos theta)/2),
  y_t(X) = 5 t (0.2969 sqrt X - 0.1260 X - 0.3516 X^2 + 0.2843 X^3 - 0.1036 X^4)   (per chord,
  the -0.1036 coefficient closes the trailing edge), so (i, j outward) is right-handed.
Far field: (R cos theta_i, R sin theta_i).  Rings: x_ij = x_s + (x_f - x_s) s_j with geometric
stretching s_j = (r^j - 1)/(r^(NJ-1) - 1), r by bisection so that R s_1 = first_height.

Metrics, from the node coordinates only (so they are complex-safe in the mesh motion):
  i-face of cell i (its i - 1/2 face) = edge node (i, j) -> (i, j+1), S = (dy, -dx), along +i;
  j-face of cell j (its j - 1/2 face) = edge node (i, j) -> (i+1, j), S = (-dy, dx), along +j;
  cell area V = (d1 x d2)/2, d1 = x(i+1,j+1) - x(i,j), d2 = x(i,j+1) - x(i+1,j).
Metric closure: S_i[i+1] - S_i[i] + S_j[j+1] - S_j[j] = 0 per cell (edges telescope).
"""
from __future__ import annotations

import numpy as np

from .params import MeshParams


def naca00_half_thickness(X: np.ndarray, t: float) -> np.ndarray:
    """y_t / c at X = x / c for a closed-trailing-edge NACA 00xx of thickness t."""
    return 5.0 * t * (0.2969 * np.sqrt(X) - 0.1260 * X - 0.3516 * X**2 + 0.2843 * X**3 - 0.1036 * X**4)


def stretching_ratio(n: int, length: float, h1: float) -> float:
    """Ratio r of the geometric distribution with n intervals over length whose first is h1."""
    if h1 * n >= length:
        raise ValueError("first height too large for a stretched distribution")
    lo, hi = 1.0 + 1e-12, 2.0
    f = lambda r: length * (r - 1.0) / (r**n - 1.0) - h1  # noqa: E731  (decreasing in r)
    while f(hi) > 0.0:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if f(mid) > 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def o_mesh_nodes(mp: MeshParams) -> np.ndarray:
    """Node coordinates, shape (NI, NJ, 2)."""
    theta = -2.0 * np.pi * np.arange(mp.ni) / mp.ni
    X = 0.5 * (1.0 + np.cos(theta))
    xs = np.cos(theta)
    ys = np.sign(np.sin(theta)) * 2.0 * naca00_half_thickness(X, mp.thickness)
    ys[0] = 0.0  # the trailing edge (closed)
    xf, yf = mp.radius * np.cos(theta), mp.radius * np.sin(theta)
    n = mp.nj - 1
    r = stretching_ratio(n, mp.radius, mp.first_height)
    s = (r ** np.arange(mp.nj) - 1.0) / (r**n - 1.0)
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
