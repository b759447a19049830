"""Partitioned co-simulation core (no ROS): the structure and flow partitions of one BDF2 window
and the coupling loop between them, in preCICE's vocabulary (time window, iteration,
checkpoint, convergence measure, acceleration).

One time window is one BDF2 step of both partitions.  The structure partition holds
s = (q, q', v) and solves its step for given loads f; the flow partition holds the
aerodynamic state w and solves its step for given motion (q, q') at the new level, then
returns f = f_a(w, q, q').  Both always step from their committed levels, so a repeated
iteration rolls back to the checkpoint by construction.  Serial-implicit coupling iterates
on the interface loads until

    |f_out - f_in| / max(|f_out|, F_FLOOR) <= tol,

at which point both partitions satisfy the monolithic BDF2 equations of CoupledSystem to that
tolerance.  Explicit coupling makes one exchange per window with the loads extrapolated from the
last two windows.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .aero_model import AeroModel
from .checks import InputError
from .integrate import BDF2, Newton, TrackedJacobian
from .section import SectionDynamics, SectionParams, Transducer

COUPLINGS = ("explicit", "implicit")
ACCELERATIONS = ("none", "aitken", "iqn-ils")
#: Loads below this magnitude are measured absolutely in the interface residual.
F_FLOOR = 1e-12


class CouplingError(RuntimeError):
    """The coupling iteration of a window did not converge."""


# -- interface acceleration ----------------------------------------------------------------
class Accelerator:
    """Plain fixed point: f_{k+1} = f_out_k."""

    def reset(self) -> None:
        pass

    def next(self, f_in: np.ndarray, f_out: np.ndarray) -> np.ndarray:
        return f_out.copy()


class Aitken(Accelerator):
    """Dynamic Aitken under-relaxation (Irons-Tuck; Kuettler & Wall 2008):

    r_k = f_out_k - f_in_k,  omega_k = -omega_{k-1} r_{k-1}.(r_k - r_{k-1}) / |r_k - r_{k-1}|^2,
    f_{k+1} = f_in_k + omega_k r_k, starting each window from omega_0.
    """

    def __init__(self, omega0: float = 1.0):
        self.omega0 = omega0
        self.reset()

    def reset(self) -> None:
        self.omega, self.r_prev = self.omega0, None

    def next(self, f_in, f_out):
        r = f_out - f_in
        if self.r_prev is not None:
            dr = r - self.r_prev
            den = float(dr @ dr)
            if den > 0.0:
                self.omega = -self.omega * float(self.r_prev @ dr) / den
        self.r_prev = r
        return f_in + self.omega * r


class IQNILS(Accelerator):
    """Interface quasi-Newton with inverse Jacobian by least squares (Degroote et al. 2009):

    V = [r_k - r_{k-1}, ...], W = [f_out_k - f_out_{k-1}, ...],
    alpha = argmin |V alpha + r_k|,  f_{k+1} = f_out_k + W alpha.

    The columns are kept across windows (preCICE's reuse of past time windows; at most as many
    as interface values, the most recent first), so from the second window on the first
    iteration is already a quasi-Newton step; a first window starts with f_out_0.
    """

    def __init__(self, reuse: bool = True):
        self.reuse = reuse
        self.V, self.W = [], []
        self.reset()

    def reset(self) -> None:
        self.r_prev = self.out_prev = None
        if not self.reuse:
            self.V, self.W = [], []

    def next(self, f_in, f_out):
        r = f_out - f_in
        if self.r_prev is not None:
            self.V.insert(0, r - self.r_prev)
            self.W.insert(0, f_out - self.out_prev)
            del self.V[len(r):], self.W[len(r):]
        self.r_prev, self.out_prev = r, f_out.copy()
        if not self.V:
            return f_out.copy()
        V, W = np.column_stack(self.V), np.column_stack(self.W)
        alpha = np.linalg.lstsq(V, -r, rcond=1e-12)[0]
        return f_out + W @ alpha


def make_accelerator(name: str) -> Accelerator:
    if name == "none":
        return Accelerator()
    if name == "aitken":
        return Aitken()
    if name == "iqn-ils":
        return IQNILS()
    raise InputError(f"unknown acceleration {name!r}; choose one of {', '.join(ACCELERATIONS)}")


# -- partitions -------------------------------------------------------------------------------
class StructurePartition:
    """Structure + transducer over one window for given loads (BDF2, modified Newton)."""

    def __init__(self, section: SectionParams, transducer: Transducer, ustar: float,
                 folded: tuple[np.ndarray, np.ndarray, np.ndarray], dt: float, alpha0: float):
        self.dyn = SectionDynamics(section, transducer, ustar, folded)
        s0 = np.zeros(7)
        s0[1] = alpha0
        self.stepper = BDF2(s0, dt)
        self.f_n = self.f_prev = None  # committed loads at levels n and n-1
        self.step = 0

    @property
    def s(self) -> np.ndarray:
        return self.stepper.x

    @property
    def tau(self) -> float:
        return self.stepper.t

    def start(self, f0: np.ndarray) -> None:
        """Loads at the initial state (the flow's answer to the handshake)."""
        self.f_n = np.array(f0, dtype=float)

    def predict_loads(self) -> np.ndarray:
        """Linear extrapolation 2 f_n - f_{n-1} (f_n on the first window)."""
        if self.f_prev is None:
            return self.f_n.copy()
        return 2.0 * self.f_n - self.f_prev

    def trial(self, f: np.ndarray) -> np.ndarray:
        """s at level n+1 under the loads f (repeatable: steps from the committed levels)."""
        F_n = self.dyn.rhs(self.stepper.x, self.f_n) if self.stepper.x_prev is None else None
        return self.stepper.trial(lambda s, t: self.dyn.rhs(s, f), self.dyn.jacobian, F_n)

    def commit(self, s_new: np.ndarray, f_flow: np.ndarray) -> None:
        """Accept s_new; f_flow, the flow's loads at the new level, seeds the next prediction."""
        self.stepper.commit(s_new)
        self.f_prev, self.f_n = self.f_n, np.array(f_flow, dtype=float)
        self.step += 1


class FlowPartition:
    """The aerodynamic model over one window for a given motion at the new level.

    Newton runs with the model's factor of the flow block and its settings (AeroModel.flow_factor,
    newton_options) unless one is given, and keeps its factorisations in the model's factor library
    where it has one (the flow model): Newton takes the kept factor nearest to the committed motion
    when a window is committed, so every trial of a window iterates with the same matrix unless
    Newton stalls.
    """

    def __init__(self, aero: AeroModel, dt: float, newton: Newton | None = None):
        self.aero, self.dt = aero, dt
        self.newton = newton if newton is not None else Newton(aero.flow_factor, **aero.newton_options)
        self.library = aero.factor_library()
        self.stepper = None
        self.q_n = self.qd_n = None

    def start(self, q0: np.ndarray, qd0: np.ndarray) -> np.ndarray:
        """Initialise from the initial motion; return the loads at the initial state."""
        q0, qd0 = np.array(q0, dtype=float), np.array(qd0, dtype=float)
        self.stepper = BDF2(self.aero.initial_state(q0), self.dt, newton=self.newton)
        self.q_n, self.qd_n = q0, qd0
        return self.aero.loads(self.stepper.x, q0, qd0)

    def trial(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray, int, float]:
        """(w_new, loads, Newton iterations, residual) for the motion (q, q') at level n+1."""
        aero, st = self.aero, self.stepper
        F = lambda w, t: aero.rhs(w, q, qd, t)  # noqa: E731
        jac = TrackedJacobian(lambda w: aero.jacobian_blocks(w, q, qd)["R_w"])
        F_n = aero.rhs(st.x, self.q_n, self.qd_n, st.t) if st.x_prev is None else None
        its0 = self.newton.stats["newton_iterations"]
        w_new = st.trial(F, jac, F_n)
        iterations = self.newton.stats["newton_iterations"] - its0
        if self.library is not None and jac.x is not None and st.x_prev is not None:
            self.library.add(jac.x, q, qd, self.newton)  # Newton factorised (BDF2 step)
        # residual of the step's equations at the accepted w_new
        h = self.dt
        if st.x_prev is None:
            G = w_new - 0.5 * h * F(w_new, st.t + h) - st.x - 0.5 * h * F_n
        else:
            G = w_new - (2.0 * h / 3.0) * F(w_new, st.t + h) - (4.0 * st.x - st.x_prev) / 3.0
        return w_new, aero.loads(w_new, q, qd), iterations, float(np.abs(G).max())

    def commit(self, w_new: np.ndarray, q: np.ndarray, qd: np.ndarray) -> None:
        self.stepper.commit(w_new)
        self.q_n, self.qd_n = np.array(q, dtype=float), np.array(qd, dtype=float)
        if self.library is not None:
            self.library.select(self.q_n, self.qd_n, self.newton)


# -- the window ---------------------------------------------------------------------------------
@dataclass
class WindowResult:
    s: np.ndarray  # structure state at the new level
    f: np.ndarray  # loads the committed structure step used
    f_flow: np.ndarray  # the flow's loads for the committed motion
    iterations: int
    residual: float


def interface_residual(f_in: np.ndarray, f_out: np.ndarray) -> float:
    return float(np.linalg.norm(f_out - f_in) / max(np.linalg.norm(f_out), F_FLOOR))


def coupled_window(structure: StructurePartition,
                   exchange: Callable[[int, np.ndarray, np.ndarray], np.ndarray],
                   coupling: str = "implicit", accelerator: Accelerator | None = None,
                   tol: float = 1e-10, max_iterations: int = 50) -> WindowResult:
    """Solve one window: exchange(k, q, q') sends the motion of iteration k and returns the loads.

    The caller commits the flow's last trial and calls structure.commit(result.s, result.f_flow).
    """
    acc = accelerator if accelerator is not None else Accelerator()
    acc.reset()
    f = structure.predict_loads()
    for k in range(max_iterations if coupling == "implicit" else 1):
        s = structure.trial(f)
        f_out = np.asarray(exchange(k, s[0:3], s[3:6]), dtype=float)
        res = interface_residual(f, f_out)
        if coupling == "explicit" or res <= tol:
            return WindowResult(s, f, f_out, k + 1, res)
        f = acc.next(f, f_out)
    raise CouplingError(f"window {structure.step + 1} (tau {structure.tau + structure.stepper.dt:.6g}) did not "
                        f"converge: interface residual {res:.3g} after {max_iterations} iterations (tol {tol:g})")


def run_in_process(structure: StructurePartition, flow: FlowPartition, n_windows: int, coupling: str = "implicit",
                   accel: str = "iqn-ils", tol: float = 1e-10, max_iterations: int = 50
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Both partitions coupled in one process, without ROS (the reference for the distributed run):
    returns the structure states s = (q, q', v) of every level (n + 1, 7) and the exchanges per window."""
    structure.start(flow.start(structure.s[0:3], structure.s[3:6]))
    acc = make_accelerator(accel)
    states, iterations = [structure.s.copy()], []
    for _ in range(n_windows):
        last = {}

        def exchange(k, q, qd):
            w, f, _, _ = flow.trial(q, qd)
            last["flow"] = (w, q, qd)
            return f

        res = coupled_window(structure, exchange, coupling, acc, tol, max_iterations)
        flow.commit(*last["flow"])
        structure.commit(res.s, res.f_flow)
        states.append(structure.s.copy())
        iterations.append(res.iterations)
    return np.array(states), np.array(iterations)
