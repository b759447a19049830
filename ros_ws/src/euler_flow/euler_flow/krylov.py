"""The flow's transfer function H(lambda) = f_w (R_w - lambda I)^-1 C near a centre sigma from a block
Krylov space of the centre's factorisation: the moments of hopf.FlowTransfer's power series, combined
so that they reach past the flow's own eigenvalues near sigma, where the series stops converging.

With Z = R_w - sigma I and d = lambda - sigma,

    X(lambda) = (R_w - lambda I)^-1 C = (I - d Z^-1)^-1 X_0,      X_0 = Z^-1 C   (n x 6),

and the series' terms Z^-(k+1) C span the block Krylov space K_m(Z^-1, X_0).  Block Arnoldi
(classical Gram-Schmidt twice; six solves with the centre's factor a block) gives an orthonormal
basis Q_m of it, with X_0 = Q_1 R_0 and Z^-1 Q_m = Q_m H_m + Q_(m+1) H_(m+1,m) E_m^T.  The Galerkin
(full orthogonalisation) solution in that space,

    X(lambda) ~ Q_m Y(d),      (I - d H_m) Y(d) = E_1 R_0,

matches the series' first m block moments about sigma, and its poles, sigma + 1/eig(H_m), are the
flow's eigenvalues near sigma once the space holds them (a Pade-type form of the series): it
holds on either side of them, where the series converges only inside the nearest.  Its residual is

    C - (R_w - lambda I) Q_m Y = d Z Q_(m+1) H_(m+1,m) E_m^T Y(d),

whose norm, with Z Q_(m+1) = Q' R' (thin QR), is |d| |R' H_(m+1,m) E_m^T Y(d)| at the cost of a
6 x 6m product: BlockKrylov.residual, relative to |C|.  The space grows until that residual is
below `tol` on the whole circle |d| = reach (eight points), so how far a centre reaches is fixed
when it is made and never depends on what it was asked before.  Y(d) and Y'(d) = (I - d H_m)^-1 H_m
Y(d) are two triangular solves in the Schur form H_m = U T U^H.  The adjoint,

    (R_w - lambda I)^-H f_w^H = (I - conj(d) Z^-H)^-1 Z^-H f_w^H,

is the same construction on Z^-H (three transposed solves a block).  Both are made when the centre
is, so the centre then holds the m-dimensional forms alone and lets go of its factorisation.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

#: the eight points of the circle |d| = reach on which the space is grown to tol
_CIRCLE = np.exp(2j * np.pi * np.arange(8) / 8)


class KrylovError(RuntimeError):
    """The space did not reach the circle within its most blocks."""


class BlockKrylov:
    """The Galerkin form of (I - d A)^-1 X_0 on K_m(A, X_0), A = Z^-1 applied by `apply` (module
    docstring); Z (sparse) only for the residual's norm."""

    def __init__(self, X0: np.ndarray, apply, Z, reach: float, tol: float, max_blocks: int):
        n, b = X0.shape
        self.b, self.solves = b, 0
        Q = np.zeros((n, b * (max_blocks + 1)), dtype=complex, order="F")
        H = np.zeros((b * (max_blocks + 1), b * max_blocks), dtype=complex)
        Q[:, :b], R0 = np.linalg.qr(X0)
        scale = np.linalg.norm(Z @ X0)  # |C|, the residual's reference
        for j in range(max_blocks):
            W = apply(Q[:, j * b:(j + 1) * b])
            self.solves += b
            Qj = Q[:, :(j + 1) * b]
            h = np.zeros((Qj.shape[1], b), dtype=complex)
            for _ in range(2):  # classical Gram-Schmidt, twice
                g = (W.conj().T @ Qj).conj().T
                W = W - Qj @ g
                h += g
            Q[:, (j + 1) * b:(j + 2) * b], H[(j + 1) * b:(j + 2) * b, j * b:(j + 1) * b] = np.linalg.qr(W)
            H[:(j + 1) * b, j * b:(j + 1) * b] = h
            self._form(Q, H, R0, Z, j + 1, scale)
            if max(self.residual(reach * z) for z in _CIRCLE) <= tol:
                break
        else:
            raise KrylovError(f"{max_blocks} blocks do not reach |lambda - sigma| = {reach:g} to {tol:g}")
        self.m = j + 1
        self.QU = Q[:, :self.m * b] @ self.U  # the basis in Schur coordinates: X ~ QU Yhat

    def _form(self, Q, H, R0, Z, m: int, scale: float) -> None:
        b = self.b
        self.T, self.U = sla.schur(H[:m * b, :m * b], output="complex")
        self.e = self.U[:b].conj().T @ R0  # U^H E_1 R_0
        Rz = np.linalg.qr(Z @ Q[:, m * b:(m + 1) * b], mode="r")
        self._last = Rz @ H[m * b:(m + 1) * b, (m - 1) * b:m * b] @ self.U[(m - 1) * b:m * b] / scale
        self._I = np.eye(m * b)

    def coefficients(self, d: complex) -> np.ndarray:
        """Yhat(d) = U^H Y(d) = (I - d T)^-1 U^H E_1 R_0."""
        return sla.solve_triangular(self._I - d * self.T, self.e)

    def derivative(self, d: complex, Yhat: np.ndarray) -> np.ndarray:
        """dYhat/dd = (I - d T)^-1 T Yhat."""
        return sla.solve_triangular(self._I - d * self.T, self.T @ Yhat)

    def residual(self, d: complex) -> float:
        """|C - (R_w - lambda I) X(lambda)| / |C| of the Galerkin form (module docstring)."""
        return abs(d) * float(np.linalg.norm(self._last @ self.coefficients(d)))


class KrylovTransfer:
    """hopf.FlowTransfer's face (H and dH/dlambda, the right and left flow vectors) from block Krylov
    spaces about the centre of a ShiftedFlow that reach |lambda - sigma| = reach to tol."""

    def __init__(self, flow, shifted, reach: float, tol: float, max_blocks: int):
        self.sigma, self.reach, self.tol = shifted.sigma, reach, tol
        b = flow.jacobian_blocks(flow.w_s, np.zeros(3), np.zeros(3))
        Z = (sp.csr_matrix(b["R_w"], dtype=complex) - self.sigma * sp.identity(flow.n, dtype=complex, format="csr"))
        lu = shifted.lu
        self.right = BlockKrylov(shifted.ZiC, lu.solve, Z, reach, tol, max_blocks)
        self.left = BlockKrylov(shifted.ZiH_fwH, lambda V: lu.solve(np.ascontiguousarray(V), trans="H"),
                                Z.conj().T.tocsr(), reach, tol, max_blocks)
        self.FU = shifted.f_w @ self.right.QU  # f_w Q_m U (3 x 6m)
        self.solves = shifted.solves + self.right.solves + self.left.solves

    def serves(self, lam: complex) -> bool:
        """Whether both forms' residuals at lam are within tol."""
        d = lam - self.sigma
        return max(self.right.residual(d), self.left.residual(np.conj(d))) <= self.tol

    def __call__(self, lam: complex) -> tuple[np.ndarray, np.ndarray]:
        """(H(lam), dH/dlambda(lam))."""
        d = lam - self.sigma
        Y = self.right.coefficients(d)
        return self.FU @ Y, self.FU @ self.right.derivative(d, Y)

    def flow_vector(self, lam: complex, s6: np.ndarray) -> np.ndarray:
        """w = -(R_w - lam I)^-1 C s6 (s6 = (q, q'))."""
        return -(self.right.QU @ (self.right.coefficients(lam - self.sigma) @ s6))

    def left_flow_vector(self, lam: complex, z3: np.ndarray) -> np.ndarray:
        """p_w = -(R_w - lam I)^-H f_w^H z3."""
        return -(self.left.QU @ (self.left.coefficients(np.conj(lam - self.sigma)) @ z3))
