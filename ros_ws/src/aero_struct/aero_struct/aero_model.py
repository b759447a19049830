"""The aerodynamic-model contract: the f_a of Eq. (1) and the w' = R of the paper's Eq. (3).

Strip theory (strip.StripTheory) and the Euler flow model (euler_flow.model.EulerFlow) both subclass
AeroModel.  It names everything a caller uses, so nothing outside a model probes it with getattr or
hasattr.

The model's equations (every model defines them):

* ``n``, ``state_names``: the aerodynamic states w;
* ``structural_terms()``: (M_a, C_a, K_a), the aerodynamic terms the model folds into the normalised
  structural matrices (strip theory's non-circulatory and quasi-steady terms; zero for a flow solver);
* ``equilibrium()``: w of the undeflected section at rest; ``initial_state(q0)``: the w that starts
  the section from rest at q0;
* ``rhs(w, q, qd, tau)``: w' = R(w, q, q'); ``loads(w, q, qd)``: the generalised loads on
  (xi, alpha, delta) in the normalisation of each structural equation, beyond the folded terms;
* ``jacobian_blocks(w, q, qd)``: dict with R_w, R_q, R_qd, f_w, f_q, f_qd.

Its capabilities' first, ``motion_blocks(w, q, qd)``: the same dict less R_w, what the flow
partition's interface Jacobian needs beside the factor it holds (cosim.FlowPartition); by default
taken from jacobian_blocks, where a model with a dear R_w computes only these.

Its capabilities, here with the defaults of a small dense model (strip theory):

* ``linear``: rhs and loads are linear in (w, q, q') with constant blocks, so the coupled Jacobian
  is stored once (CoupledSystem.A) and F = A x + b_nl alpha^3;
* ``has_flow_states``: the states are a flow field (thousands of them): a sparse Jacobian, no dense
  eigen-solve, minutes-long marches that report progress and checkpoint;
* ``gust``: the gust input tau -> w_G/U the model is driven by, or None;
* ``fingerprint``: what identifies the model's discretisation (a march checkpoint's case hash);
* ``newton_options``: rtol and max_iter of Newton (integrate.Newton) on the model's BDF2 steps;
* ``coupled_factor`` and ``flow_factor``: the LU factory (A -> object with .solve) of Newton's matrix
  I - gamma J for the coupled state x = (q, q', w, v) and for the flow block alone (the
  co-simulation's flow partition);
* ``factor_library()``: a store of Newton's factorisations matched to the motion (euler_flow.factors)
  where factorisations are dear, else None;
* ``shifted_solver(system, sigma)``: one factorisation of A - sigma I, A the coupled Jacobian at
  the equilibrium, with ``.solve(b)`` = (A - sigma I)^-1 b and ``.solve_h(b)`` = (A - sigma I)^-H b;
* ``eigen_analysis()``: the model's eigen-analysis (stability.DenseEigenAnalysis here; the flow
  model's shift-invert one): its flutter scan, flutter_boundary, mode_table and the eigensolver
  the reduced model is built with;
* ``norm_weights()``: the weights of w in the structural fraction of the reduced model's mode
  selection, or None where the model has none (the selection then uses the scale-free
  participation);
* ``far_field_states()``: the indices of w that are states of the far-field boundary rather than
  of the flow about the section (the flow model's wake line), or None where there are none; the
  reduced model's basis refuses a mode that lives mostly there.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Callable

import numpy as np
import scipy.linalg

from .integrate import default_factor


class AeroModel(ABC):
    n: int
    state_names: tuple[str, ...]
    linear: bool = False
    has_flow_states: bool = False
    gust: Callable[[float], float] | None = None
    fingerprint: str = ""
    newton_options: dict = {}
    coupled_factor = staticmethod(default_factor)
    flow_factor = staticmethod(default_factor)

    # -- the model's equations --------------------------------------------------------------------
    @abstractmethod
    def structural_terms(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...

    @abstractmethod
    def equilibrium(self) -> np.ndarray: ...

    @abstractmethod
    def initial_state(self, q0: np.ndarray) -> np.ndarray: ...

    @abstractmethod
    def rhs(self, w: np.ndarray, q: np.ndarray, qd: np.ndarray, tau: float = 0.0) -> np.ndarray: ...

    @abstractmethod
    def loads(self, w: np.ndarray, q: np.ndarray, qd: np.ndarray) -> np.ndarray: ...

    @abstractmethod
    def jacobian_blocks(self, w: np.ndarray, q: np.ndarray, qd: np.ndarray) -> dict: ...

    # -- capabilities -----------------------------------------------------------------------------
    def motion_blocks(self, w: np.ndarray, q: np.ndarray, qd: np.ndarray) -> dict:
        """R_q, R_qd, f_w, f_q, f_qd at (w, q, q') (jacobian_blocks less R_w)."""
        blocks = dict(self.jacobian_blocks(w, q, qd))
        del blocks["R_w"]
        return blocks

    def factor_library(self, capacity: int = 16):
        """None: factorisations of a small model are cheap, Newton keeps only the one in use."""
        return None

    def shifted_solver(self, system, sigma: complex) -> DenseShifted:
        """The dense LU of A - sigma I, A the coupled Jacobian at the equilibrium."""
        return DenseShifted(np.asarray(system.equilibrium_jacobian()) - sigma * np.eye(system.n))

    def eigen_analysis(self):
        """The dense eigen-analysis of the whole coupled Jacobian."""
        from .stability import DenseEigenAnalysis

        return DenseEigenAnalysis(self)

    def norm_weights(self) -> np.ndarray | None:
        return None

    def far_field_states(self) -> np.ndarray | None:
        return None


class DenseShifted:
    """solve(b) = M^-1 b and solve_h(b) = M^-H b on one dense LU of M (AeroModel.shifted_solver)."""

    def __init__(self, M: np.ndarray):
        self.lu = scipy.linalg.lu_factor(np.asarray(M, dtype=complex))

    def solve(self, b: np.ndarray) -> np.ndarray:
        return scipy.linalg.lu_solve(self.lu, np.asarray(b, dtype=complex))

    def solve_h(self, b: np.ndarray) -> np.ndarray:
        return scipy.linalg.lu_solve(self.lu, np.asarray(b, dtype=complex), trans=2)
