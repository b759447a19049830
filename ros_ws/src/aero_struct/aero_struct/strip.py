"""Incompressible unsteady strip theory of the pitch-plunge-flap section
(Theodorsen 1935 with Jones' Wagner approximation; Lee, Price & Wong 1999),
as docs/strip_theory.md gives it.

Loads on (xi, alpha, delta), per m U^2 after the division by each freedom's inertia:

  f_a = D s [ -(Mnc q'' + Cnc q' + Knc q) + R C[Q] ],   s = 1/(pi mu),
  Q   = rq0 . q + rq1 . q'                      (3/4-chord downwash / U)
  C[Q] = phi0 Q + sum_k psi_k eps_k I_k,         phi0 = 1 - psi1 - psi2,
  I_k = rq0 . w^(k) + rq1 . (q - eps_k w^(k))   (from rest; see initial_state)
  w_i^(k)' = q_i - eps_k w_i^(k)                 (six Wagner states)
  g_k' = w_G(tau) - epsK_k g_k                   (two Kussner states, gust w_G/U)

The non-circulatory and quasi-steady parts are folded into the structural matrices:

  M_a = D s Mnc
  C_a = D s (Cnc - phi0 R rq1^T)
  K_a = D s (Knc - phi0 R rq0^T - Sigma R rq1^T),     Sigma = sum_k psi_k eps_k
  W_k = D s psi_k eps_k R (rq0 - eps_k rq1)^T        (loads of the Wagner states)
  gust load = D s R sum_k psiK_k epsK_k g_k          (Kussner, phi_K(0) = 0)

None of them depends on U* in the tau domain.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from .aero_model import AeroModel
from .section import SectionParams, normalisation
from .theodorsen import theodorsen_functions

#: Jones' approximation of the Wagner function: phi = 1 - psi1 e^(-eps1 tau) - psi2 e^(-eps2 tau).
WAGNER_PSI = (0.165, 0.335)
WAGNER_EPS = (0.0455, 0.3)
#: Jones-type Kussner function: phi_K = 1 - 0.5 e^(-0.13 tau) - 0.5 e^(-tau).
KUSSNER_PSI = (0.5, 0.5)
KUSSNER_EPS = (0.13, 1.0)


class StripTheory(AeroModel):
    """Strip-theory aerodynamic model with 6 Wagner and 2 Kussner states (aero_model.AeroModel with
    the dense defaults: linear, no flow field).

    State order: w = (w_xi^1, w_xi^2, w_alpha^1, w_alpha^2, w_delta^1, w_delta^2, g1, g2),
    w_i^k the lag state of freedom i with exponent eps_k.  gust: tau -> w_G/U drives the Kussner
    states (None: they stay inert, as in the paper).
    """

    n = 8
    state_names = ("w_xi_1", "w_xi_2", "w_alpha_1", "w_alpha_2", "w_delta_1", "w_delta_2", "g_1", "g_2")
    linear = True
    fingerprint = "strip-theory"

    def __init__(self, section: SectionParams, gust: Callable[[float], float] | None = None):
        self.section = section
        self.gust = gust
        p = section
        a, c = p.a_h, p.c
        T = theodorsen_functions(c, a)
        pi = math.pi
        self.T = T
        Mnc = np.array(
            [
                [pi, -pi * a, -T.T1],
                [-pi * a, pi * (1.0 / 8.0 + a * a), -(T.T7 + (c - a) * T.T1)],
                [-T.T1, 2.0 * T.T13, -T.T3 / pi],
            ]
        )
        Cnc = np.array(
            [
                [0.0, pi, -T.T4],
                [0.0, pi * (0.5 - a), T.T1 - T.T8 - (c - a) * T.T4 + 0.5 * T.T11],
                [0.0, -2.0 * T.T9 - T.T1 + T.T4 * (a - 0.5), -T.T4 * T.T11 / (2.0 * pi)],
            ]
        )
        Knc = np.array(
            [
                [0.0, 0.0, 0.0],
                [0.0, 0.0, T.T4 + T.T10],
                [0.0, 0.0, (T.T5 - T.T4 * T.T10) / pi],
            ]
        )
        #: circulatory load per unit downwash, on (xi, alpha, delta) = (-Lift, M_alpha, M_beta)
        self.R = np.array([-2.0 * pi, 2.0 * pi * (a + 0.5), -T.T12])
        #: 3/4-chord downwash Q = rq0 . q + rq1 . q'
        self.rq0 = np.array([0.0, 1.0, T.T10 / pi])
        self.rq1 = np.array([1.0, 0.5 - a, T.T11 / (2.0 * pi)])

        s = 1.0 / (pi * p.mu)
        D = normalisation(p)
        psi, eps = np.array(WAGNER_PSI), np.array(WAGNER_EPS)
        phi0 = 1.0 - psi.sum()
        Sigma = float(psi @ eps)
        DR = D @ self.R * s
        self._M_a = s * D @ Mnc
        self._C_a = s * D @ Cnc - phi0 * np.outer(DR, self.rq1)
        self._K_a = s * D @ Knc - phi0 * np.outer(DR, self.rq0) - Sigma * np.outer(DR, self.rq1)

        # Loads of the lag states: column 2 i + k multiplies w_i^(k); columns 6, 7 the Kussner states.
        W = np.zeros((3, self.n))
        for k in range(2):
            Wk = psi[k] * eps[k] * np.outer(DR, self.rq0 - eps[k] * self.rq1)
            W[:, k:6:2] = Wk
        W[:, 6] = KUSSNER_PSI[0] * KUSSNER_EPS[0] * DR
        W[:, 7] = KUSSNER_PSI[1] * KUSSNER_EPS[1] * DR
        self._W = W

        # Lag dynamics w' = A_w w + B_q q (+ gust input on the Kussner states).
        self._A_w = np.diag(np.r_[np.tile(eps, 3), KUSSNER_EPS] * -1.0)
        B_q = np.zeros((self.n, 3))
        for i in range(3):
            B_q[2 * i : 2 * i + 2, i] = 1.0
        self._B_q = B_q
        self._eps = eps

    # -- contract ---------------------------------------------------------------
    def structural_terms(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self._M_a, self._C_a, self._K_a

    def equilibrium(self) -> np.ndarray:
        return np.zeros(self.n)

    def initial_state(self, q0: np.ndarray) -> np.ndarray:
        """Lag state that starts the section from rest at displacement q0.

        Duhamel's integral from tau = 0 gives I_k = rq0.w + rq1.(q - eps_k w) - e^(-eps_k tau) rq1.q(0)
        (Lee's initial-condition forcing).  Because the Wagner states obey the linear
        w' = q - eps_k w, the decaying term is reproduced exactly by starting each set
        w^(k) at w0^(k) with (rq0 - eps_k rq1) . w0^(k) = -rq1 . q(0); the minimum-norm
        choice is used.  The march then stays autonomous with no explicit forcing.
        """
        w0 = np.zeros(self.n)
        target = -float(self.rq1 @ np.asarray(q0, dtype=float))
        for k, e in enumerate(self._eps):
            d = self.rq0 - e * self.rq1
            w0[k:6:2] = target * d / float(d @ d)
        return w0

    def rhs(self, w: np.ndarray, q: np.ndarray, qd: np.ndarray, tau: float = 0.0) -> np.ndarray:
        wd = self._A_w @ w + self._B_q @ q
        if self.gust is not None:
            wd[6:8] += self.gust(tau)
        return wd

    def loads(self, w: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return self._W @ w

    def norm_weights(self) -> np.ndarray:
        """eps_k for each Wagner state w_i^(k), 1 for the Kussner states: without them the Wagner
        entries dominate the norm of the coupled modes (the structural fraction of the flutter pair
        would be 0.009)."""
        return np.r_[np.tile(self._eps, 3), 1.0, 1.0]

    def jacobian_blocks(self, w=None, q=None, qd=None) -> dict[str, np.ndarray]:
        z3 = np.zeros((3, 3))
        return {
            "R_w": self._A_w,
            "R_q": self._B_q,
            "R_qd": np.zeros((self.n, 3)),
            "f_w": self._W,
            "f_q": z3,
            "f_qd": z3,
        }
