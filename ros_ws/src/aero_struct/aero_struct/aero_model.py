"""The aerodynamic-model contract (DESIGN.md section 3).

Every aerodynamic model (strip theory here, the Euler solver in euler_flow)
presents the same face to the coupled system:

* ``n``: number of aerodynamic states w, with ``state_names``;
* ``linear``: True when rhs and loads are linear in (w, q, q') with constant
  Jacobian blocks, so the coupled Jacobian is state-independent in the flow part;
* ``structural_terms()``: (M_a, C_a, K_a), aerodynamic terms the model folds into
  the normalised structural matrices (zero for a flow solver);
* ``equilibrium()``: the aerodynamic state of the undeflected section at rest;
* ``initial_state(q0)``: the state that starts the section from rest at q0;
* ``rhs(w, q, qd, tau)``: w' = R(w, q, q');
* ``loads(w, q, qd)``: the generalised loads on (xi, alpha, delta) in the
  normalisation of each structural equation, beyond the folded terms;
* ``jacobian_blocks(w, q, qd)``: dict with R_w, R_q, R_qd, f_w, f_q, f_qd.
"""
from __future__ import annotations

from typing import Protocol

import numpy as np


class AeroModel(Protocol):
    n: int
    state_names: tuple[str, ...]
    linear: bool

    def structural_terms(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...

    def equilibrium(self) -> np.ndarray: ...

    def initial_state(self, q0: np.ndarray) -> np.ndarray: ...

    def rhs(self, w: np.ndarray, q: np.ndarray, qd: np.ndarray, tau: float = 0.0) -> np.ndarray: ...

    def loads(self, w: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray: ...

    def jacobian_blocks(self, w: np.ndarray, q: np.ndarray, qd: np.ndarray) -> dict[str, np.ndarray]: ...
