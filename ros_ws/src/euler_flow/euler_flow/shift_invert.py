"""The shift-invert solves of the coupled flow model, bordered on one factorisation of the flow block.

The coupled Jacobian at the equilibrium, in the order x = (s, w) with s = (q, q', v) the seven
structural and electrical unknowns and w the flow, is

  J = [[A_ss, B], [C, R_w]],   B = rows q'' of M^-1 f_w,   C = columns (q, q') of (R_q, R_qd),

and in tau units R_w, R_q, R_qd, f_w and M do not depend on U*: only the 7 x 7 block A_ss does
(stiffness, transducer coupling kappa, decay lambda).  A shift-invert solve (J - sigma I) x = b
is therefore done against one factorisation of the flow block Z = R_w - sigma I per shift,
reused for every U*, through the Schur complement on the structural unknowns:

  y   = Z^-1 b_w,
  S   = A_ss - sigma I - B Z^-1 C          (7 x 7; Z^-1 C: six solves per shift, once),
  x_s = S^-1 (b_s - B y),     x_w = y - (Z^-1 C) x_s,

and the adjoint solve (J - sigma I)^H x = b from the same factor (SuperLU trans='H'):

  y = Z^-H b_w,   x_s = S^-H (b_s - C^H y),   x_w = y - (Z^-H B^H) x_s.

One application of either operator costs one complex flow solve.  The spectra (spectrum.py), the
flutter search (flutter.py) and the first-harmonic balance of the reduced model
(EulerFlow.shifted_solver) run on these operators.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from aero_struct.coupled import CoupledSystem


class ShiftedFlow:
    """The U*-independent part of one shift sigma: LU of Z = R_w - sigma I, Z^-1 C, Z^-H f_w^H."""

    def __init__(self, flow, sigma: complex):
        self.sigma = complex(sigma)
        b = flow.jacobian_blocks(flow.w_s, np.zeros(3), np.zeros(3))
        n = flow.n
        Z = (sp.csc_matrix(b["R_w"], dtype=complex) - self.sigma * sp.identity(n, dtype=complex, format="csc")).tocsc()
        self.lu = flow.flow_factor(Z)
        self.C = np.hstack([b["R_q"], b["R_qd"]]).astype(complex)  # (n, 6)
        self.f_w = sp.csr_matrix(b["f_w"], dtype=complex)  # (3, n)
        self.ZiC = self.lu.solve(self.C)  # (n, 6)
        self._ZiH_fwH = None
        self.G = self.f_w @ self.ZiC  # f_w Z^-1 C, (3, 6)
        self.solves = 6
        self.n = n

    @property
    def ZiH_fwH(self) -> np.ndarray:
        """Z^-H f_w^H (n, 3), for the adjoint solves only (made on first use)."""
        if self._ZiH_fwH is None:
            self._ZiH_fwH = self.lu.solve(np.ascontiguousarray(self.f_w.conj().T.toarray()), trans="H")
            self.solves += 3
        return self._ZiH_fwH


def structural_block(system: CoupledSystem) -> np.ndarray:
    """A_ss (7 x 7) of the coupled Jacobian at the equilibrium, rows/columns (q, q', v)."""
    b = system.aero.jacobian_blocks(system.aero.equilibrium(), np.zeros(3), np.zeros(3))
    a_q, a_qd, a_v, v_qd = system.dyn.blocks(np.zeros(3), b["f_q"], b["f_qd"])
    A = np.zeros((7, 7))
    A[0:3, 3:6] = np.eye(3)
    A[3:6, 0:3], A[3:6, 3:6], A[3:6, 6] = a_q, a_qd, a_v
    A[6, 3:6] = v_qd
    A[6, 6] = -system.decay_rate
    return A


class ShiftInvert:
    """(J - sigma I)^-1 and (J - sigma I)^-H of one coupled system, bordered on a ShiftedFlow."""

    def __init__(self, system: CoupledSystem, shifted: ShiftedFlow):
        self.system, self.sf = system, shifted
        self.s_idx = system.structure_indices()
        self.iw = system.iw
        self.n = system.n
        self.Minv = system.dyn.Minv
        S = structural_block(system).astype(complex) - shifted.sigma * np.eye(7)
        S[3:6, 0:6] -= self.Minv @ shifted.G
        self.S = S
        self.Sinv = np.linalg.inv(S)
        self.SinvH = self.Sinv.conj().T
        self.solves = 0

    def solve(self, b: np.ndarray) -> np.ndarray:
        """x = (J - sigma I)^-1 b (module docstring)."""
        sf = self.sf
        b = np.asarray(b, dtype=complex)
        y = sf.lu.solve(b[self.iw])
        rs = b[self.s_idx].copy()
        rs[3:6] -= self.Minv @ (sf.f_w @ y)
        xs = self.Sinv @ rs
        x = np.empty(self.n, dtype=complex)
        x[self.s_idx] = xs
        x[self.iw] = y - sf.ZiC @ xs[0:6]
        self.solves += 1
        return x

    def solve_h(self, b: np.ndarray) -> np.ndarray:
        """x = (J - sigma I)^-H b (module docstring)."""
        sf = self.sf
        b = np.asarray(b, dtype=complex)
        y = sf.lu.solve(np.ascontiguousarray(b[self.iw]), trans="H")
        rs = b[self.s_idx].copy()
        rs[0:6] -= sf.C.conj().T @ y
        xs = self.SinvH @ rs
        x = np.empty(self.n, dtype=complex)
        x[self.s_idx] = xs
        x[self.iw] = y - sf.ZiH_fwH @ (self.Minv.conj().T @ xs[3:6])
        self.solves += 1
        return x

    def operator(self, adjoint: bool = False) -> spla.LinearOperator:
        f = self.solve_h if adjoint else self.solve
        return spla.LinearOperator((self.n, self.n), matvec=f, dtype=complex)
