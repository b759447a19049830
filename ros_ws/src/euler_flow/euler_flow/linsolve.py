"""Sparse LU tuned for the flow Jacobian (docs/euler_model.md, Sparse LU).

The flow unknowns are pre-permuted by a nested dissection of the graph of the cells' stencil (the
cross of radius 2, periodic around the section) by METIS (pymetis), the structural and electrical
unknowns go last, and SuperLU runs with

  splu(P A P^T, permc_spec='NATURAL', diag_pivot_thresh=0.001, options=dict(SymmetricMode=True))

(measured 0.27 s per factorisation on 96x32 against 1.2 s for scipy's default).  The solves
bound the march and the Arnoldi iterations, and which of SuperLU's triangular solves is faster
has changed with scipy: with scipy 1.17, on 96x32, the plain solve of the factor of P A P^T takes
6.7-7.6 ms against 8.9-9.2 ms for the transposed solve of the factor of its transpose (real,
three interleaved rounds of 40), and 16.6-20.2 ms against 16.1-16.4 ms complex (with the scipy
of before, the transposed solve was the faster one in both: 7.5-10 ms against 14-18 ms real).  So
a real matrix is factorised as P A P^T and solved plainly (its T and H solves from the same
factor); a complex one as B = (P A P^T)^T, A x = b being a transposed solve of that factor, and
its T and H solves plain solves of the same factor (A^T y = b is B y = P b, A^H y = b is B
conj(y) = conj(P b)).  A factor of P A P^T for the adjoint solves, as before, costs a second
factorisation (on 96x32, wake, R_w - sigma I: benchmarks/solvers.py --adjoint) for a saving per
solve that would take hundreds of solves to repay.  Never combine a fill-reducing order
with scipy's default threshold 1.0 (measured 4 s to 73 s).  After each factorisation the
relative residual of one random solve is checked; above RELRES_MAX it falls back to scipy's
default (COLAMD, threshold 1.0), which never collapses.

METIS's order has less fill than the geometric nested dissection of before (ORDERINGS; kept for
the benchmark's baseline): on the BDF2 matrix of 64x24 / 96x32 / 128x48, nnz(L+U) 2.14 / 4.86 /
10.60 M against 2.29 / 5.40 / 13.54 M and a solve 1.37 / 5.85-6.32 / 13.76 ms against 1.52 /
7.37 / 17.65 ms.  The geometric one: two radial separators of two cell columns (the stencil has
radius 2) at i = 0, 1 and i = NI/2, NI/2 + 1 open the ring into two blocks; each block is
bisected recursively across its longer index direction by a two-cell-thick separator,
separators last, down to leaves of 16 cells.  METIS's order is deterministic (its default seed):
the same graph gives the same order.

A block of rank one that couples a few rows to many columns is split off and restored by the
Sherman-Morrison identity (SplitLU): the wake far field's inflow, the wake's first two rows driven by the
contour circulation Gamma_B(w) of the 192 cells either side of the contour (96x32), while the wake
drives the 768 unknowns of the two outer rings through the reference.  Factorised whole with the
wake last, every wake column of U filled on the path of the outer cells to the root (96x32:
nnz(L+U) 5.79 M against 4.86 M without the wake); with the inflow split off and the wake first,
the wake's block is triangular with the cells and its coupling to the outer rings fills L by one
dense 768 x 259 block (5.06 M).
"""
from __future__ import annotations

import numpy as np
import pymetis
import scipy.sparse as sp
import scipy.sparse.linalg as spla

#: relative residual of the random check solve above which the tuned LU is replaced.  Healthy
#: factors give ~1e-12 (real BDF2 matrix) and ~1e-10..1e-8 (complex J - sigma I, whose residual
#: reflects its conditioning, not the pivoting); a collapsed factor is off by orders more.
RELRES_MAX = 1e-6
TUNED_OPTIONS = dict(permc_spec="NATURAL", diag_pivot_thresh=0.001, options=dict(SymmetricMode=True))


def _bisect(block: np.ndarray, leaf: int) -> list[np.ndarray]:
    a, b = block.shape
    if a * b <= leaf or min(a, b) < 1 or max(a, b) < 5:
        return [block.ravel()]
    if a >= b:
        m = a // 2
        first, sep, second = block[: m - 1], block[m - 1 : m + 1], block[m + 1 :]
    else:
        m = b // 2
        first, sep, second = block[:, : m - 1], block[:, m - 1 : m + 1], block[:, m + 1 :]
    return _bisect(first, leaf) + _bisect(second, leaf) + [sep.ravel()]


def nested_dissection_cells(ni: int, ncj: int, leaf: int = 16) -> np.ndarray:
    """Cell order (flat cell ids i NJc + j) of the geometric nested dissection."""
    ids = np.arange(ni * ncj).reshape(ni, ncj)
    h = ni // 2
    parts = _bisect(ids[2:h], leaf) + _bisect(ids[h + 2 :], leaf)
    parts.append(np.concatenate([ids[0:2].ravel(), ids[h : h + 2].ravel()]))
    order = np.concatenate(parts)
    assert np.array_equal(np.sort(order), np.arange(ni * ncj))
    return order


def stencil_graph(ni: int, ncj: int) -> list[list[int]]:
    """Adjacency of the cells (flat ids i NJc + j) through the residual's stencil: i +- 1, 2
    (periodic) and j +- 1, 2 (within the mesh)."""
    ids = np.arange(ni * ncj).reshape(ni, ncj)
    return [[int(ids[(i + d) % ni, j]) for d in (-2, -1, 1, 2)] + [int(ids[i, j + d]) for d in (-2, -1, 1, 2)
                                                                   if 0 <= j + d < ncj]
            for i in range(ni) for j in range(ncj)]


def metis_cells(ni: int, ncj: int) -> np.ndarray:
    """Cell order of METIS's nested dissection of the stencil graph."""
    order = np.asarray(pymetis.nested_dissection(stencil_graph(ni, ncj))[0])
    assert np.array_equal(np.sort(order), np.arange(ni * ncj))
    return order


#: the cell orderings: METIS's nested dissection (the default) and the geometric one of before
ORDERINGS = {"metis": metis_cells, "geometric": nested_dissection_cells}


def flow_permutation(ni: int, ncj: int, ordering: str = "metis") -> np.ndarray:
    """Unknown order of the flow block (4 unknowns per cell, kept together)."""
    cells = ORDERINGS[ordering](ni, ncj)
    return (4 * cells[:, None] + np.arange(4)[None]).ravel()


def coupled_permutation(flow_perm: np.ndarray, n_before: int = 6, n_after: int = 1) -> np.ndarray:
    """Order of x = (q, q', w, v): flow by ND first, then the structural and electrical unknowns."""
    nw = flow_perm.size
    return np.concatenate([n_before + flow_perm, np.arange(n_before), n_before + nw + np.arange(n_after)])


class TunedLU:
    """LU of a sparse matrix A under the symmetric pre-permutation perm, with .solve(b, trans).

    A x = b is solved as (P A P^T)(P x) = P b.  Real A: on SuperLU's factor of P A P^T, its plain
    solve (and its T and H solves for A^T, A^H).  Complex A (`transposed`): on the factor of
    B = (P A P^T)^T with its transposed solve B^T y = P b, and A^T, A^H solves by the plain solve
    of the same factor (module docstring).
    `transposed` set overrides the choice by type (benchmarks/euler.py measures both).
    """

    def __init__(self, A, perm: np.ndarray, check: bool = True, transposed: bool | None = None):
        A = sp.csc_matrix(A)
        self.shape = A.shape
        self.perm = np.asarray(perm)
        self.fallback = False
        self.transposed = np.iscomplexobj(A.data) if transposed is None else transposed
        Ap = A[self.perm][:, self.perm].tocsc()
        self._lu = spla.splu(Ap.T.tocsc() if self.transposed else Ap, **TUNED_OPTIONS)
        self.relres = None
        if check:
            rng = np.random.default_rng(0)
            b = rng.standard_normal(A.shape[0]).astype(A.dtype)
            x = self.solve(b)
            self.relres = float(np.linalg.norm(A @ x - b) / np.linalg.norm(b))
            if not np.isfinite(self.relres) or self.relres > RELRES_MAX:
                self.fallback = True
                self._lu = spla.splu(A)
                x = self._lu.solve(b)
                self.relres = float(np.linalg.norm(A @ x - b) / np.linalg.norm(b))

    @property
    def nnz(self) -> int:
        return self._lu.L.nnz + self._lu.U.nnz

    def solve(self, b: np.ndarray, trans: str = "N") -> np.ndarray:
        if trans not in ("N", "T", "H"):
            raise ValueError(f"trans must be N, T or H, got {trans!r}")
        if self.fallback:
            return self._lu.solve(b, trans=trans)
        bp = np.ascontiguousarray(b[self.perm])
        if not self.transposed:
            y = self._lu.solve(bp, trans=trans)
        elif trans == "N":
            y = self._lu.solve(bp, trans="T")
        elif trans == "T":
            y = self._lu.solve(bp)
        else:
            y = self._lu.solve(bp.conj()).conj()
        out = np.empty_like(y)
        out[self.perm] = y
        return out


class SplitLU:
    """LU of A with its block B = A[rows, cols], of rank one, split off:

      A = A0 + u v^T,  B = u_R v_C^T  (u zero outside rows, v outside cols),  A0 = A less B,

    u and v from B's column and row through its largest entry (B = u v^T checked to 1e-12 of B's
    largest entry; a B of higher rank is refused).  A0 is factorised by TunedLU under ``perm``, and
    A solved by the Sherman-Morrison identity:

      A x = b:    x = x0 - z (v . x0) / (1 + v . z),            x0 = A0^-1 b,  z = A0^-1 u;
      A^T y = b:  y = y0 - z_T (u . y0) / (1 + u . z_T),        y0 = A0^-T b,  z_T = A0^-T v;
      A^H y = b:  y = y0 - z_H (u* . y0) / (1 + u* . z_H),      y0 = A0^-H b,  z_H = A0^-H v*.

    z costs one solve at the factorisation, z_T (or z_H) one more at the first transposed (or
    adjoint) solve; a solve then costs one of A0 and O(n).  The relative residual of one random
    solve of A is checked as in TunedLU; above RELRES_MAX the whole of A falls back to scipy's
    default LU.
    """

    def __init__(self, A, perm: np.ndarray, rows: np.ndarray, cols: np.ndarray, check: bool = True,
                 transposed: bool | None = None):
        A = sp.csr_matrix(A)
        self.shape = A.shape
        rows, cols = np.asarray(rows), np.asarray(cols)
        B = A[rows][:, cols].toarray()
        i, j = np.unravel_index(np.argmax(np.abs(B)), B.shape)
        u_r, v_c = B[:, j], (B[i, :] / B[i, j] if B[i, j] != 0 else np.zeros(cols.size))  # a zero block: u = 0
        if np.abs(B - np.outer(u_r, v_c)).max() > 1e-12 * np.abs(B[i, j]):
            raise ValueError("SplitLU: the split block is not of rank one")
        self.u = np.zeros(A.shape[0], dtype=A.dtype)
        self.v = np.zeros(A.shape[1], dtype=A.dtype)
        self.u[rows], self.v[cols] = u_r, v_c
        A0 = (A - sp.csr_matrix((B.ravel(), (np.repeat(rows, cols.size), np.tile(cols, rows.size))),
                                shape=A.shape)).tocsc()
        A0.eliminate_zeros()
        self.lu0 = TunedLU(A0, perm, check=False, transposed=transposed)
        self.transposed, self.fallback = self.lu0.transposed, False
        self._fallback = None
        self._z = {}  # "N", "T", "H" -> (z, the vector it is dotted with, 1 + that . z), made at the first such solve
        self.relres = None
        if check:
            b = np.random.default_rng(0).standard_normal(A.shape[0]).astype(A.dtype)
            self.relres = float(np.linalg.norm(A @ self.solve(b) - b) / np.linalg.norm(b))
            if not np.isfinite(self.relres) or self.relres > RELRES_MAX:
                self.fallback = True
                self._fallback = spla.splu(A.tocsc())
                self.relres = float(np.linalg.norm(A @ self._fallback.solve(b) - b) / np.linalg.norm(b))

    @property
    def nnz(self) -> int:
        return self.lu0.nnz

    def solve(self, b: np.ndarray, trans: str = "N") -> np.ndarray:
        if trans not in ("N", "T", "H"):
            raise ValueError(f"trans must be N, T or H, got {trans!r}")
        if self._fallback is not None:
            return self._fallback.solve(b, trans=trans)
        y0 = self.lu0.solve(b, trans)
        if trans not in self._z:
            col, dot = {"N": (self.u, self.v), "T": (self.v, self.u), "H": (self.v.conj(), self.u.conj())}[trans]
            z = self.lu0.solve(col, trans)
            self._z[trans] = z, dot, 1.0 + dot @ z
        z, dot, k = self._z[trans]
        return y0 - np.multiply.outer(z, (dot @ y0) / k)  # b of one or several columns


class TunedFactory:
    """Callable A -> TunedLU(A, perm[, transposed]), or SplitLU(A, perm, *split) where ``split`` =
    (rows, cols) is given: pass as ``factor=`` to aero_struct.integrate.march_bdf2."""

    def __init__(self, perm: np.ndarray, transposed: bool | None = None, split=None):
        self.perm, self.transposed, self.split = perm, transposed, split

    def __call__(self, A) -> TunedLU | SplitLU:
        if self.split is None:
            return TunedLU(A, self.perm, transposed=self.transposed)
        return SplitLU(A, self.perm, *self.split, transposed=self.transposed)
