"""The structure-and-transducer side of the model (paper Eqs. (1)-(2)) for given loads.

With s = (q, q', v) and the generalised loads f from the aerodynamic model,

  q''  = M^-1 [ -C q' - K q - f_nl(q) - kappa e_j v + f ]
  v'   = q_j' - lambda v,        f_nl = (0, beta_alpha alpha^3 / U*^2, 0),

where M, C, K are the normalised structural matrices plus the terms the aerodynamic model
folds into them (strip theory; zero for a flow solver).  The coupled full model and the
structure partition of the co-simulation both use this one class.
"""
from __future__ import annotations

import numpy as np

from .params import SectionParams, check_ustar
from .structure import cubic_coefficient, damping_diagonal, inertia_matrix, normalisation, stiffness_diagonal
from .transducer import Transducer


class SectionDynamics:
    def __init__(self, section: SectionParams, transducer: Transducer, ustar: float,
                 folded: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None):
        self.section, self.transducer = section, transducer
        self.ustar = check_ustar(ustar)
        M_a, C_a, K_a = folded if folded is not None else (np.zeros((3, 3)),) * 3
        self.M = normalisation(section) @ inertia_matrix(section) + M_a
        self.C = np.diag(damping_diagonal(section, self.ustar)) + C_a
        self.K = np.diag(stiffness_diagonal(section, self.ustar)) + K_a
        self.Minv = np.linalg.inv(self.M)
        self.j = transducer.j
        self.kappa = transducer.kappa(section, self.ustar)
        self.lam = transducer.lam(self.ustar)
        self.beta = cubic_coefficient(section, self.ustar)

    def acceleration(self, q, qd, v, f):
        """q'' = M^-1 [ -C q' - K q - f_nl(q) - kappa e_j v + f ]."""
        force = f - self.C @ qd - self.K @ q
        force[1] = force[1] - self.beta * q[1] ** 3
        if self.j is not None:
            force[self.j] = force[self.j] - self.kappa * v
        return self.Minv @ force

    def voltage_rate(self, qd, v):
        """v' = q_j' - lambda v (without a transducer, the dummy v' = -v)."""
        return (qd[self.j] if self.j is not None else 0.0) - self.lam * v

    def rhs(self, s: np.ndarray, f: np.ndarray) -> np.ndarray:
        """s' for s = (q, q', v) under the loads f."""
        q, qd, v = s[0:3], s[3:6], s[6]
        out = np.empty_like(s, dtype=np.result_type(s, f))
        out[0:3] = qd
        out[3:6] = self.acceleration(q, qd, v, f)
        out[6] = self.voltage_rate(qd, v)
        return out

    def blocks(self, q, f_q=None, f_qd=None):
        """Partial derivatives of (q'', v') with respect to q, q' and v.

        f_q, f_qd are the load derivatives of a coupled aerodynamic model (zero when the
        loads are held, as in a partition).  Returns (dqdd_dq, dqdd_dqd, dqdd_dv, dv_dqd).
        """
        Kt = self.K - (f_q if f_q is not None else 0.0)
        Kt = np.array(Kt, dtype=np.result_type(q, float))
        Kt[1, 1] += 3.0 * self.beta * q[1] ** 2
        Ct = self.C - (f_qd if f_qd is not None else 0.0)
        dv = np.zeros(3)
        dvq = np.zeros(3)
        if self.j is not None:
            dv = -self.Minv[:, self.j] * self.kappa
            dvq[self.j] = 1.0
        return -self.Minv @ Kt, -self.Minv @ Ct, dv, dvq

    def jacobian(self, s: np.ndarray) -> np.ndarray:
        """d s'/d s with the loads held (7 x 7)."""
        a_q, a_qd, a_v, v_qd = self.blocks(s[0:3])
        J = np.zeros((7, 7), dtype=a_q.dtype)
        J[0:3, 3:6] = np.eye(3)
        J[3:6, 0:3], J[3:6, 3:6], J[3:6, 6] = a_q, a_qd, a_v
        J[6, 3:6] = v_qd
        J[6, 6] = -self.lam
        return J

    def power(self, v):
        """Instantaneous power chi v^2 / r on the mounting's own reference."""
        return self.transducer.power(v)
