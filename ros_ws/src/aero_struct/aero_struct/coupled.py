"""The coupled electro-aeroelastic full model x' = F(x; U*) (paper Eqs. (1)-(4)).

State x = (q, q', w, v): q = (xi, alpha, delta), w the aerodynamic states of the
model in use, v the scaled transducer voltage.  With M, C, K the normalised
structural matrices plus the terms the aerodynamic model folds into them,

  q''  = M^-1 [ -C q' - K q - f_nl(q) - kappa e_j v + f_a(w, q, q') ]
  w'   = R(w, q, q')
  v'   = q_j' - lambda v
  f_nl = (0, beta_alpha alpha^3 / U*^2, 0)
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .aero_model import AeroModel
from .params import SectionParams, check_ustar
from .structure import cubic_coefficient, damping_diagonal, inertia_matrix, normalisation, stiffness_diagonal
from .transducer import Transducer

#: Default initial disturbance of a march: alpha(0) = 0.01 rad, the rest at rest.
ALPHA0 = 0.01


class CoupledSystem:
    """The coupled full model at one reduced velocity."""

    def __init__(self, section: SectionParams, transducer: Transducer, aero: AeroModel, ustar: float):
        self.section = section
        self.transducer = transducer
        self.aero = aero
        self.ustar = check_ustar(ustar)
        na = aero.n
        self.n = 6 + na + 1
        self.iw = slice(6, 6 + na)
        self.iv = 6 + na
        M_a, C_a, K_a = aero.structural_terms()
        self.M = normalisation(section) @ inertia_matrix(section) + M_a
        self.C = np.diag(damping_diagonal(section, self.ustar)) + C_a
        self.K = np.diag(stiffness_diagonal(section, self.ustar)) + K_a
        self.Minv = np.linalg.inv(self.M)
        self.j = transducer.j
        self.kappa = transducer.kappa(section, self.ustar)
        self.lam = transducer.lam(self.ustar)
        self.beta = cubic_coefficient(section, self.ustar)
        # x'[3:6] gains -M^-1 e_alpha beta alpha^3 from the cubic pitch spring.
        self._b_nl = np.zeros(self.n)
        self._b_nl[3:6] = -self.Minv[:, 1] * self.beta
        self._fast = aero.linear and getattr(aero, "gust", None) is None
        self.A = self.jacobian(self.equilibrium()) if aero.linear else None

    def at(self, ustar: float) -> "CoupledSystem":
        """The same section, transducer and aerodynamic model at another U*."""
        return CoupledSystem(self.section, self.transducer, self.aero, ustar)

    # -- states ---------------------------------------------------------------------
    def equilibrium(self) -> np.ndarray:
        x = np.zeros(self.n)
        x[self.iw] = self.aero.equilibrium()
        return x

    def initial_state(self, alpha0: float = ALPHA0) -> np.ndarray:
        """Start from rest with alpha(0) = alpha0 and everything else at equilibrium."""
        x = self.equilibrium()
        x[1] = alpha0
        x[self.iw] = self.aero.initial_state(x[0:3])
        return x

    def split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        return x[0:3], x[3:6], x[self.iw], x[self.iv]

    # -- right-hand side --------------------------------------------------------------
    def F(self, x: np.ndarray, tau: float = 0.0) -> np.ndarray:
        """x' = F(x); for linear aerodynamics A x + b_nl alpha^3 (the same function)."""
        if self._fast:
            return self.A @ x + self._b_nl * x[1] ** 3
        return self.F_blocks(x, tau)

    def F_blocks(self, x: np.ndarray, tau: float = 0.0) -> np.ndarray:
        """x' = F(x) assembled from the aerodynamic-model contract."""
        q, qd, w, v = self.split(x)
        force = -self.C @ qd - self.K @ q + self.aero.loads(w, q, qd)
        force[1] -= self.beta * q[1] ** 3
        if self.j is not None:
            force[self.j] -= self.kappa * v
        out = np.empty_like(x)
        out[0:3] = qd
        out[3:6] = self.Minv @ force
        out[self.iw] = self.aero.rhs(w, q, qd, tau)
        out[self.iv] = (qd[self.j] if self.j is not None else 0.0) - self.lam * v
        return out

    def jacobian(self, x: np.ndarray):
        """dF/dx, analytic, block by block: dense for a small aerodynamic model, scipy.sparse
        CSC when the model returns a sparse R_w (a flow solver).  Rows/columns (q, q', w, v)."""
        q, qd, w, v = self.split(x)
        b = self.aero.jacobian_blocks(w, q, qd)
        dtype = np.result_type(x, float)
        Kt = (self.K - b["f_q"]).astype(dtype)
        Kt[1, 1] += 3.0 * self.beta * q[1] ** 2
        e_v = np.zeros((3, 1), dtype=dtype)
        row_v = np.zeros((1, 3))
        if self.j is not None:
            e_v[:, 0] = -self.Minv[:, self.j] * self.kappa
            row_v[0, self.j] = 1.0
        blocks = [
            [None, np.eye(3), None, None],
            [-self.Minv @ Kt, -self.Minv @ (self.C - b["f_qd"]), self.Minv @ b["f_w"], e_v],
            [b["R_q"], b["R_qd"], b["R_w"], None],
            [None, row_v, None, np.array([[-self.lam]])],
        ]
        if sp.issparse(b["R_w"]):
            na = self.aero.n
            blocks[0][0], blocks[0][2], blocks[0][3] = sp.csr_matrix((3, 3)), sp.csr_matrix((3, na)), sp.csr_matrix((3, 1))
            blocks[2][3], blocks[3][0], blocks[3][2] = sp.csr_matrix((na, 1)), sp.csr_matrix((1, 3)), sp.csr_matrix((1, na))
            return sp.bmat(blocks, format="csc", dtype=dtype)
        J = np.zeros((self.n, self.n), dtype=dtype)
        J[0:3, 3:6] = np.eye(3)
        J[3:6, 0:3], J[3:6, 3:6], J[3:6, self.iw], J[3:6, self.iv] = blocks[1][0], blocks[1][1], blocks[1][2], e_v[:, 0]
        J[self.iw, 0:3], J[self.iw, 3:6], J[self.iw, self.iw] = b["R_q"], b["R_qd"], b["R_w"]
        J[self.iv, 3:6] = row_v[0]
        J[self.iv, self.iv] = -self.lam
        return J

    # -- outputs ----------------------------------------------------------------------
    def power(self, v):
        """Instantaneous power chi v^2 / r on the mounting's own reference."""
        return self.transducer.power(v)
