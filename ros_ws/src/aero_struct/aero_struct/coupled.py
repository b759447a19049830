"""The coupled electro-aeroelastic full model x' = F(x; U*) (paper Eqs. (1)-(4)).

State x = (q, q', w, v): q = (xi, alpha, delta), w the aerodynamic states of the
model in use, v the scaled transducer voltage.  The section's equations are those of
SectionDynamics with the loads f_a(w, q, q') of the aerodynamic model; w' = R(w, q, q').
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .aero_model import AeroModel
from .section import SectionDynamics, SectionParams, Transducer

#: Default initial disturbance of a march: alpha(0) = 0.01 rad, the rest at rest.
ALPHA0 = 0.01


class CoupledSystem:
    """The coupled full model at one reduced velocity."""

    def __init__(self, section: SectionParams, transducer: Transducer, aero: AeroModel, ustar: float):
        self.section = section
        self.transducer = transducer
        self.aero = aero
        self.dyn = SectionDynamics(section, transducer, ustar, aero.structural_terms())
        self.ustar = self.dyn.ustar
        na = aero.n
        self.n = 6 + na + 1
        self.iw = slice(6, 6 + na)
        self.iv = 6 + na
        self.j = transducer.j
        self.decay_rate = self.dyn.decay_rate
        # x'[3:6] gains -M^-1 e_alpha beta alpha^3 from the cubic pitch spring.
        self.b_nl = np.zeros(self.n)
        self.b_nl[3:6] = -self.dyn.Minv[:, 1] * self.dyn.beta
        self._fast = aero.linear and aero.gust is None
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

    def structure_indices(self) -> np.ndarray:
        """Indices of the structure and transducer states s = (q, q', v) in x = (q, q', w, v)."""
        return np.r_[0:6, self.iv]

    def split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        return x[0:3], x[3:6], x[self.iw], x[self.iv]

    # -- right-hand side --------------------------------------------------------------
    def F(self, x: np.ndarray, tau: float = 0.0) -> np.ndarray:
        """x' = F(x); for linear aerodynamics A x + b_nl alpha^3 (the same function)."""
        if self._fast:
            return self.A @ x + self.b_nl * x[1] ** 3
        return self.F_blocks(x, tau)

    def polynomial(self) -> tuple[np.ndarray, np.ndarray] | None:
        """F as x' = G [x; z^2; z^3] with z = Q x, the form harvester_rom.compiled marches, where F is
        A x + b_nl alpha^3 (linear aerodynamics without a gust, A dense): G = [A | 0 | b_nl],
        Q = e_alpha^T.  None for any other model."""
        if not self._fast or sp.issparse(self.A):
            return None
        G = np.zeros((self.n, self.n + 2))
        G[:, : self.n] = self.A
        G[:, self.n + 1] = self.b_nl
        Q = np.zeros((1, self.n))
        Q[0, 1] = 1.0
        return G, Q

    def F_blocks(self, x: np.ndarray, tau: float = 0.0) -> np.ndarray:
        """x' = F(x) assembled from the aerodynamic-model contract."""
        q, qd, w, v = self.split(x)
        out = np.empty_like(x)
        out[0:3] = qd
        out[3:6] = self.dyn.acceleration(q, qd, v, self.aero.loads(w, q, qd))
        out[self.iw] = self.aero.rhs(w, q, qd, tau)
        out[self.iv] = self.dyn.voltage_rate(qd, v)
        return out

    def jacobian(self, x: np.ndarray):
        """dF/dx, analytic, block by block: dense for a small aerodynamic model, scipy.sparse
        CSC when the model returns a sparse R_w (a flow solver).  Rows/columns (q, q', w, v)."""
        q, qd, w, v = self.split(x)
        b = self.aero.jacobian_blocks(w, q, qd)
        a_q, a_qd, a_v, v_qd = self.dyn.blocks(q, b["f_q"], b["f_qd"])
        a_w = self.dyn.Minv @ b["f_w"]
        lam = np.array([[-self.decay_rate]])
        if sp.issparse(b["R_w"]):
            na = self.aero.n
            z = sp.csr_matrix
            return sp.bmat([
                [z((3, 3)), sp.identity(3), z((3, na)), z((3, 1))],
                [a_q, a_qd, a_w, a_v[:, None]],
                [b["R_q"], b["R_qd"], b["R_w"], z((na, 1))],
                [z((1, 3)), v_qd[None, :], z((1, na)), lam],
            ], format="csc")
        J = np.zeros((self.n, self.n), dtype=a_q.dtype)
        J[0:3, 3:6] = np.eye(3)
        J[3:6, 0:3], J[3:6, 3:6], J[3:6, self.iw], J[3:6, self.iv] = a_q, a_qd, a_w, a_v
        J[self.iw, 0:3], J[self.iw, 3:6], J[self.iw, self.iw] = b["R_q"], b["R_qd"], b["R_w"]
        J[self.iv, 3:6] = v_qd
        J[self.iv, self.iv] = -self.decay_rate
        return J

    def equilibrium_jacobian(self):
        """A = dF/dx at the equilibrium: the stored A of a linear model, else assembled (sparse for a
        flow model)."""
        return self.A if self.A is not None else self.jacobian(self.equilibrium())

    # -- outputs ----------------------------------------------------------------------
    def power(self, v):
        """Instantaneous power chi v^2 / r on the mounting's own reference."""
        return self.dyn.power(v)
