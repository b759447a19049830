"""Exact sparse Jacobians of the flow residual and loads by coloured complex step.

The residual of cell (i, j) depends on the 9-cell cross of radius 2 (residual.py).  The lattice
colouring c(i, j) = (i + 3 j) mod 16 gives no two cells of one colour a common row (no
difference (a, b) of two stencil offsets has a + 3 b = 0 mod 16, and NI is a multiple of 16 so
the periodic wrap keeps the lattice), so 16 colours x 4 components = 64 complex-step seeds
recover R_w exactly:

  dR/dw e_seed = Im R(w + i h e_seed) / h    (h = 1e-30: no subtractive cancellation),
  R_w[(k, a), (nb, m)] = (Im R(w + i h E_{c(nb), m}) / h)[(k, a)]   for nb in the cross of k.

The motion columns use the mesh built from complex q or q' (geometry.py is analytic):
  R_q[:, k] = Im R(w, q + i h e_k, q') / h,   R_qd[:, k] = Im R(w, q, q' + i h e_k) / h,
and likewise f_q for the loads.  f_w is exact by hand: the loads are linear in the wall pressure,
  df_k / dw_(i,0) = -g_k,i dp/dw,   dp/dw = (gamma - 1) (|u|^2/2, -u, -v, 1).

The far-field ghosts (farfield.py) depend on a reference state w_ref per face; the seeds hold it,
and 4 more seeds, one per component of w_ref at every face at once (face i's ghost enters only the
two outer cells of column i), give dR/dw_ref.  With the point-vortex far field the reference is
that of the circulation Gamma of the wall pressures, so R_w = (the coloured part) + b c^T with
  b = dR/dw_ref dw_ref/dGamma   (nonzero on the two outer cell layers),
  c = dGamma/dw_(i,0) = -S_y,i dp/dw   (nonzero on the wall layer);
with the wake far field the reference is that of the wake states (EulerFlow assembles the blocks).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from . import farfield
from .geometry import Geometry
from .params import FlowParams
from .residual import residual, wall_pressure

H_CS = 1e-30
N_COLOURS = 16
#: the 9-cell cross of radius 2 (di, dj)
STENCIL = ((0, 0), (1, 0), (-1, 0), (2, 0), (-2, 0), (0, 1), (0, -1), (0, 2), (0, -2))


def colours(ni: int, ncj: int) -> np.ndarray:
    """c(i, j) = (i + 3 j) mod 16, shape (NI, NJc)."""
    i, j = np.meshgrid(np.arange(ni), np.arange(ncj), indexing="ij")
    return (i + 3 * j) % N_COLOURS


class ColouredJacobian:
    """CSR structure of R_w (4x4 blocks on the radius-2 cross) and its compressed evaluation."""

    def __init__(self, ni: int, ncj: int, batch: int = 4):
        if ni % N_COLOURS:
            raise ValueError(f"NI must be a multiple of {N_COLOURS}")
        self.ni, self.ncj, self.batch = ni, ncj, batch
        self.n = 4 * ni * ncj
        col = colours(ni, ncj)
        rows, cols, gather = [], [], []
        ci, cj = np.meshgrid(np.arange(ni), np.arange(ncj), indexing="ij")
        a = np.arange(4)[:, None]
        m = np.arange(4)[None, :]
        for di, dj in STENCIL:
            nbj = cj + dj
            ok = (nbj >= 0) & (nbj < ncj)
            i0, j0 = ci[ok], cj[ok]
            ni_, nj_ = (i0 + di) % ni, nbj[ok]
            k, nb = i0 * ncj + j0, ni_ * ncj + nj_
            cc = col[ni_, nj_]
            rows.append((4 * k[:, None, None] + a[None]).repeat(4, axis=2).ravel())
            cols.append((4 * nb[:, None, None] + m[None]).repeat(4, axis=1).ravel())
            g = (((cc[:, None, None] * 4 + m[None]) * ni + i0[:, None, None]) * ncj + j0[:, None, None]) * 4 + a[None]
            gather.append(g.ravel())
        rows, cols, gather = np.concatenate(rows), np.concatenate(cols), np.concatenate(gather)
        order = np.lexsort((cols, rows))
        self._indices = cols[order].astype(np.int32)
        self._gather = gather[order]
        self._indptr = np.searchsorted(rows[order], np.arange(self.n + 1)).astype(np.int32)
        seeds = np.zeros((N_COLOURS * 4, ni, ncj, 4))
        for c in range(N_COLOURS):
            for mm in range(4):
                seeds[c * 4 + mm][..., mm] = (col == c)
        self._seeds = seeds.reshape(N_COLOURS * 4, self.n)

    @property
    def nnz(self) -> int:
        return self._indices.size

    def compressed(self, w: np.ndarray, g: Geometry, fp: FlowParams, reference=None) -> np.ndarray:
        """Im R(w + i h E_s; ref) / h for the 64 seeds with the far-field reference held (that of w
        unless given), shape (64, n); where the reference depends on the state (the vortex and wake
        far fields) dR/dref_m for its 4 components m follow as rows 64..67: shape (68, n)."""
        ns = self._seeds.shape[0]
        if reference is None:
            reference = farfield.reference(wall_pressure(w, self.ni, self.ncj, fp.gamma), g, fp)
        coupled = fp.far_field != "freestream"
        out = np.empty((ns + 4 * coupled, self.n))
        for s in range(0, ns, self.batch):
            E = self._seeds[s : s + self.batch]
            out[s : s + self.batch] = residual(w[None, :] + (1j * H_CS) * E, g, fp, reference).imag / H_CS
        if coupled:
            ref4 = reference.reshape(4, 1, -1) + (1j * H_CS) * np.eye(4)[:, :, None]  # (4 seeds, 4, NI)
            out[ns:] = residual(np.broadcast_to(w, (4, self.n)), g, fp, ref4).imag / H_CS
        return out

    def local(self, C: np.ndarray) -> sp.csr_matrix:
        """R_w with the far-field reference held, from the compressed columns C."""
        data = C[: self._seeds.shape[0]].ravel()[self._gather]
        return sp.csr_matrix((data, self._indices, self._indptr), shape=(self.n, self.n))

    def reference_columns(self, C: np.ndarray, dref: np.ndarray) -> sp.csr_matrix:
        """dR/dp (n x K) for parameters p of the reference, from C's reference rows and dref = dref/dp
        (NI, 4, K): face i's ghost enters the residuals of the two outer cells of column i only."""
        j = np.arange(max(self.ncj - 2, 0), self.ncj)
        rows = 4 * (np.arange(self.ni)[:, None] * self.ncj + j[None, :])[..., None] + np.arange(4)  # (NI, 2, 4)
        B = np.einsum("mija,imk->ijak", C[-4:][:, rows], dref).reshape(rows.size, -1)
        return sp.csr_matrix((B.ravel(), (np.repeat(rows.ravel(), B.shape[1]), np.tile(np.arange(B.shape[1]),
                             rows.size))), shape=(self.n, B.shape[1]))

    def assemble(self, C: np.ndarray, w: np.ndarray, g: Geometry, fp: FlowParams) -> sp.csr_matrix:
        """R_w of the ``freestream`` or ``vortex`` far field from the compressed columns C: the local
        part, plus for the vortex the rank-one circulation term b c^T."""
        local = self.local(C)
        if fp.far_field != "vortex":
            return local
        gamma_c = circulation(w, g, fp)
        dref = farfield.vortex_reference(gamma_c + 1j * H_CS, g, fp).imag.T[:, :, None] / H_CS  # (NI, 4, 1)
        return (local + self.reference_columns(C, dref) @ circulation_w(w, g, fp)).tocsr()

    def flow_jacobian(self, w: np.ndarray, g: Geometry, fp: FlowParams) -> sp.csr_matrix:
        return self.assemble(self.compressed(w, g, fp), w, g, fp)


def circulation(w: np.ndarray, g: Geometry, fp: FlowParams):
    """Gamma of the far field's point vortex from the wall pressures of w (farfield.circulation)."""
    ni, ncj = g.V.shape
    return farfield.circulation(wall_pressure(w, ni, ncj, fp.gamma), g.wall_Sy, fp)


def _wall_rows(w: np.ndarray, g: Geometry, fp: FlowParams, weights: np.ndarray) -> sp.csr_matrix:
    """Rows k of d/dw of -sum_i weights[k, i] (p_i - p_inf) over the wall cells i (k x n sparse)."""
    ni, ncj = g.V.shape
    W = w.reshape(ni, ncj, 4)[:, 0, :]
    rho = W[:, 0]
    u, v = W[:, 1] / rho, W[:, 2] / rho
    dp = (fp.gamma - 1.0) * np.stack([0.5 * (u * u + v * v), -u, -v, np.ones_like(u)], axis=-1)  # (NI, 4)
    vals = -weights[:, :, None] * dp[None]  # (k, NI, 4)
    k = weights.shape[0]
    cols = (4 * (np.arange(ni) * ncj)[:, None] + np.arange(4)[None]).ravel()
    rows = np.repeat(np.arange(k), ni * 4)
    return sp.csr_matrix((vals.ravel(), (rows, np.tile(cols, k))), shape=(k, 4 * ni * ncj))


def circulation_w(w: np.ndarray, g: Geometry, fp: FlowParams) -> sp.csr_matrix:
    """c = dGamma/dw (1 x n; nonzero on the wall layer)."""
    return _wall_rows(w, g, fp, g.wall_Sy[None, :])


#: The bound circulation's contour lies at least this far behind the trailing edge (b): the first
#: j-face line that does (docs/euler_model.md, Far field).
CONTOUR_DISTANCE = 0.5


def contour_layer(x0: np.ndarray) -> int:
    """The j-face line of the bound circulation's contour on the mesh nodes x0 (NI, NJ, 2): the first
    that crosses the line behind the trailing edge (node column i = 0) CONTOUR_DISTANCE or more
    behind it."""
    behind = x0[0, :, 0] - x0[0, 0, 0]  # the far field lies beyond 2 b (MeshParams), so some line does
    return min(int(np.argmax(behind >= CONTOUR_DISTANCE)), x0.shape[1] - 2)  # between two cell layers


def _contour(w: np.ndarray, g: Geometry, layer: int):
    """Velocities (u, v) of the two cell layers either side of the contour (j-faces `layer`), each
    (..., NI, 2), and its face vectors (S_x, S_y), each (NI,), outward."""
    ni, ncj = g.V.shape
    W = w.reshape(w.shape[:-1] + (ni, ncj, 4))[..., :, layer - 1 : layer + 1, :]
    return W[..., 1] / W[..., 0], W[..., 2] / W[..., 0], g.Sjx[:, layer], g.Sjy[:, layer]


def bound_circulation(w: np.ndarray, g: Geometry, layer: int):
    """Gamma_B = -(counterclockwise integral of u . dl) around the section (positive clockwise, as
    the lift's), on the contour of j-faces with the face velocity the mean of its two cells:

      Gamma_B = sum_i (u_f S_y - v_f S_x)_i      (dl = (-S_y, S_x) counterclockwise).

    It is the circulation of everything inside the contour, the section's bound vorticity and the
    wake not yet past the contour, whatever the flow's unsteadiness: what Kelvin's theorem sheds
    across the contour into the wake.  In steady flow it equals the Kutta-Joukowski circulation of
    the lift (circulation() above); in unsteady flow they differ by the lift's non-circulatory and
    wake-induced parts (measured at the flutter frequency on 96x32: by 12 % out of phase)."""
    u, v, Sx, Sy = _contour(w, g, layer)
    return 0.5 * ((u.sum(-1) * Sy).sum(-1) - (v.sum(-1) * Sx).sum(-1))


def bound_circulation_w(w: np.ndarray, g: Geometry, layer: int) -> sp.csr_matrix:
    """dGamma_B/dw (1 x n; nonzero on the two cell layers of the contour)."""
    ni, ncj = g.V.shape
    u, v, Sx, Sy = _contour(w, g, layer)
    rho = w.reshape(ni, ncj, 4)[:, layer - 1 : layer + 1, 0]
    sx, sy = Sx[:, None], Sy[:, None]
    vals = 0.5 * np.stack([(v * sx - u * sy) / rho, sy / rho, -sx / rho, np.zeros_like(rho)], -1)  # (NI, 2, 4)
    cells = np.arange(ni)[:, None] * ncj + np.arange(layer - 1, layer + 1)[None, :]
    cols = (4 * cells[..., None] + np.arange(4)).ravel()
    return sp.csr_matrix((vals.ravel(), (np.zeros(cols.size, int), cols)), shape=(1, 4 * ni * ncj))


def loads_w(w: np.ndarray, g: Geometry, fp: FlowParams) -> sp.csr_matrix:
    """df/dw of the virtual-work loads (3 x n; nonzero on the first cell layer only)."""
    return _wall_rows(w, g, fp, g.wall_g)
