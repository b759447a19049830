"""Partitioned co-simulation core (no ROS): the structure and flow partitions of one BDF2 window
and the coupling loop between them, in preCICE's vocabulary (time window, iteration,
checkpoint, convergence measure, acceleration).

One time window is one BDF2 step of both partitions.  The structure partition holds
s = (q, q', v) and solves its step for given loads f; the flow partition holds the
aerodynamic state w and solves its step for given motion (q, q') at the new level, then
returns f = f_a(w, q, q').  Both always step from their committed levels, so a repeated
iteration rolls back to the checkpoint by construction.  Serial-implicit coupling iterates a
window until both partitions satisfy the monolithic BDF2 equations of CoupledSystem to its
tolerance: by interface Newton (the default, below), or, for a flow partition that gives no
Jacobian, by a fixed point on the interface loads (plain, Aitken or IQN-ILS) until

    |f_out - f_in| / max(|f_out|, F_FLOOR) <= tol.

Explicit coupling makes one exchange per window with the loads extrapolated from the last two
windows.

Interface Newton (acceleration "newton") solves the window as the monolithic march's Newton
does, with the flow's exact linearisation in place of a black-box quasi-Newton.  The flow
partition answers a motion m = (q, q') with its loads L(m) and the interface Jacobian of its
BDF2 step through the factor its Newton holds,

    dL/dm = f_w dw/dm + (f_q, f_qd),   dw/dm = (I - gamma R_w)^-1 gamma (R_q, R_qd)   (3 x 6),

six solves, made once per factorisation (FlowPartition.interface_jacobian).  The structure starts
from the cubic extrapolation m_0 of its committed levels, and after each exchange k solves its
step under the linearised loads

    f(s) = L(m_k) + dL/dm (m(s) - m_k),

which gives m_{k+1}.  The window is accepted when the loads' predicted change is within the
tolerance, |dL/dm (m_{k+1} - m_k)| <= tol max(|f|, |f|_run, F_FLOOR), as Newton accepts its last
update (|f|_run: the largest loads committed so far, as Newton's tolerance is relative to the
state's largest entry, so that loads passing near zero do not ask for more exchanges);
the flow then commits w(m_k) + dw/dm (m_{k+1} - m_k), the state of the accepted motion to second
order in the update.  With the predictor's error of order dt^4 the first exchange nearly always
suffices: one flow solve a window, as the monolithic march makes one Newton solve a step.
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .aero_model import AeroModel
from .checks import InputError
from .integrate import BDF2, DenseFactor, Newton, TrackedJacobian, identity_like
from .section import SectionDynamics, SectionParams, Transducer

COUPLINGS = ("explicit", "implicit")
ACCELERATIONS = ("none", "aitken", "iqn-ils", "newton")
#: Loads below this magnitude are measured absolutely in the interface residual.
F_FLOOR = 1e-12
#: the implicit coupling's tolerance on the interface residual
IMPLICIT_TOL = 1e-10
#: interface Newton's tolerance on the loads' predicted change (module docstring).  Measured on the
#: flow model (32x10, U* 7, 1500 windows), with a further flow solve at each accepted motion: the
#: loads' true interface residual had median 1.5e-9 of |f| (6e-11 of the run's largest loads) at
#: 1e-5, with 1.017 exchanges a window (1.000 after the first 500); at 1e-6, 7.3e-10 with 1.175;
#: at 1e-7, 5.6e-11 with 1.491.  Its largest, 1.1e-7 of the run's loads at every tolerance, is the
#: flow's own Newton tolerance.  On strip theory the flow is linear, its Jacobian exact, and the
#: accepted window is the monolithic one to round-off at any tolerance.
NEWTON_TOL = 1e-5


def default_tol(accel: str) -> float:
    """The tolerance of a window's iterations: NEWTON_TOL for interface Newton, else IMPLICIT_TOL."""
    return NEWTON_TOL if accel == "newton" else IMPLICIT_TOL


class CouplingError(RuntimeError):
    """The coupling iteration of a window did not converge."""


# -- interface acceleration ----------------------------------------------------------------
class Accelerator:
    """Plain fixed point: f_{k+1} = f_out_k."""

    def reset(self) -> None:
        pass

    def next(self, f_in: np.ndarray, f_out: np.ndarray) -> np.ndarray:
        return f_out.copy()

    def state(self) -> dict:
        """What the accelerator carries from window to window, as arrays (none: each window starts anew)."""
        return {}

    def restore(self, cp: dict) -> None:
        pass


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

    def state(self) -> dict:
        """The columns kept across windows (newest first)."""
        return {"iqn_V": np.array(self.V).reshape(len(self.V), 3), "iqn_W": np.array(self.W).reshape(len(self.W), 3)}

    def restore(self, cp: dict) -> None:
        self.V, self.W = [np.array(v) for v in cp["iqn_V"]], [np.array(w) for w in cp["iqn_W"]]
        self.reset()


class InterfaceNewton(Accelerator):
    """Interface Newton (module docstring): coupled_window hands the window to newton_window, whose
    exchange returns (loads, dL/dm); there is no fixed-point update."""

    def next(self, f_in, f_out):
        raise TypeError("interface Newton has no fixed-point update: coupled_window solves it by newton_window")


def make_accelerator(name: str) -> Accelerator:
    if name == "none":
        return Accelerator()
    if name == "aitken":
        return Aitken()
    if name == "iqn-ils":
        return IQNILS()
    if name == "newton":
        return InterfaceNewton()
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
        self.f_scale = 0.0  # the largest |f| committed so far (interface Newton's scale)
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
        self.f_scale = float(np.linalg.norm(self.f_n))

    def predict_loads(self) -> np.ndarray:
        """Linear extrapolation 2 f_n - f_{n-1} (f_n on the first window)."""
        if self.f_prev is None:
            return self.f_n.copy()
        return 2.0 * self.f_n - self.f_prev

    def trial(self, f: np.ndarray) -> np.ndarray:
        """s at level n+1 under the loads f (repeatable: steps from the committed levels)."""
        F_n = self.dyn.rhs(self.stepper.x, self.f_n) if self.stepper.x_prev is None else None
        return self.stepper.trial(lambda s, t: self.dyn.rhs(s, f), self.dyn.jacobian, F_n)

    def predict_motion(self) -> np.ndarray:
        """(q, q') at level n+1 from the committed levels: the cubic extrapolation that starts BDF2's
        Newton; on the first window, the step under the initial loads."""
        if self.stepper.x_prev is None:
            return self.trial(self.f_n)[0:6]
        return self.stepper.predictor()[0:6]

    def trial_linearised(self, f_k: np.ndarray, J: np.ndarray, m_k: np.ndarray) -> np.ndarray:
        """s at level n+1 under the loads f_k + J (m(s) - m_k), linear in the motion m = (q, q')."""
        F_n = self.dyn.rhs(self.stepper.x, self.f_n) if self.stepper.x_prev is None else None
        Minv_J = self.dyn.Minv @ J

        def jac(s):
            out = self.dyn.jacobian(s)
            out[3:6, 0:6] += Minv_J
            return out

        return self.stepper.trial(lambda s, t: self.dyn.rhs(s, f_k + J @ (s[0:6] - m_k)), jac, F_n)

    def commit(self, s_new: np.ndarray, f_flow: np.ndarray) -> None:
        """Accept s_new; f_flow, the flow's loads at the new level, seeds the next prediction."""
        self.stepper.commit(s_new)
        self.f_prev, self.f_n = self.f_n, np.array(f_flow, dtype=float)
        self.f_scale = max(self.f_scale, float(np.linalg.norm(self.f_n)))
        self.step += 1

    def checkpoint(self) -> dict:
        """The partition after a commit, as arrays: its levels, the loads of levels n and n-1, and
        Newton's state with the inverse it holds (7 x 7), so that restore() continues it bit for bit."""
        newton = self.stepper.newton
        return {**self.stepper.state(), **newton.state(), "step": np.array(self.step),
                "newton_inverse": np.zeros((0, 7, 7)) if newton.lu is None else newton.lu.inverse[None],
                "f_n": self.f_n, "f_prev": np.zeros((0, 3)) if self.f_prev is None else self.f_prev[None],
                "f_scale": np.array(self.f_scale)}

    def restore(self, cp: dict) -> None:
        """The state of checkpoint() (in place of start())."""
        self.stepper.restore(cp)
        inv = cp["newton_inverse"]
        self.stepper.newton.restore(cp, DenseFactor.from_inverse(inv[0]) if len(inv) else None)
        self.step, self.f_scale = int(cp["step"]), float(cp["f_scale"])
        self.f_n = np.array(cp["f_n"], dtype=float)
        self.f_prev = np.array(cp["f_prev"][0], dtype=float) if len(cp["f_prev"]) else None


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
        self._interface = weakref.WeakKeyDictionary()  # Newton's factor -> (dL/dm, dw/dm, (w, q, q') of them)
        self._points = weakref.WeakKeyDictionary()  # Newton's factor -> (w, q, q', gamma) it was made at
        self._trial = None  # (w, q, q', dw/dm or None) of the window's last trial
        self.interface_jacobians = 0  # how many were made

    def start(self, q0: np.ndarray, qd0: np.ndarray) -> np.ndarray:
        """Initialise from the initial motion; return the loads at the initial state."""
        q0, qd0 = np.array(q0, dtype=float), np.array(qd0, dtype=float)
        self.stepper = BDF2(self.aero.initial_state(q0), self.dt, newton=self.newton)
        self.q_n, self.qd_n = q0, qd0
        return self.aero.loads(self.stepper.x, q0, qd0)

    def trial(self, q: np.ndarray, qd: np.ndarray, guess: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray, int, float]:
        """(w_new, loads, Newton iterations, Newton's last update) for the motion (q, q') at level n+1;
        guess: Newton's start (default the stepper's predictor).  The last update's max-norm is the
        step's remaining error over Newton's contraction estimate (integrate.Newton); no residual is
        evaluated beyond Newton's own, which would cost one more right-hand side a trial."""
        aero, st = self.aero, self.stepper
        F = lambda w, t: aero.rhs(w, q, qd, t)  # noqa: E731
        jac = TrackedJacobian(lambda w: aero.jacobian_blocks(w, q, qd)["R_w"])
        F_n = aero.rhs(st.x, self.q_n, self.qd_n, st.t) if st.x_prev is None else None
        its0 = self.newton.stats["newton_iterations"]
        w_new = st.trial(F, jac, F_n, guess)
        iterations = self.newton.stats["newton_iterations"] - its0
        if jac.x is not None:  # Newton factorised
            self._points[self.newton.lu] = (jac.x, q, qd, self.newton.gamma)
            if self.library is not None and st.x_prev is not None:  # a BDF2 step's factor
                self.library.add(jac.x, q, qd, self.newton)
        self._trial = (w_new, q, qd, None)
        return w_new, aero.loads(w_new, q, qd), iterations, float(self.newton.last_update)

    def newton_trial(self, q: np.ndarray, qd: np.ndarray):
        """trial and interface_jacobian for interface Newton: (w_new, loads, Newton iterations, last
        update, dL/dm, dw/dm).  A later trial of the window starts from the last one moved by
        dw/dm (its error second order in the motion's change), and Newton carries its contraction
        estimate across trials as the monolithic march does: interface Newton needs no repeatable
        map from motion to loads, where the fixed-point accelerations do."""
        self.newton.carry_contraction = True
        guess = None
        if self._trial is not None and self._trial[3] is not None:
            w0, q0, qd0, dW0 = self._trial
            guess = w0 + dW0 @ np.concatenate([q - q0, qd - qd0])
        w, f, its, update = self.trial(q, qd, guess)
        J, dW = self.interface_jacobian(w, q, qd)
        self._trial = (w, q, qd, dW)
        return w, f, its, update, J, dW

    def interface_jacobian(self, w: np.ndarray, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(dL/dm 3 x 6, dw/dm n x 6) of the window's answer (module docstring) through the factor
        Newton holds, linearised at (w, q, q'): made once per factorisation, at its first use."""
        lu = self.newton.lu
        if lu not in self._interface:
            self._interface_through(lu, self.newton.gamma, w, q, qd)
        return self._interface[lu][0:2]

    def _interface_through(self, lu, gamma: float, w: np.ndarray, q: np.ndarray, qd: np.ndarray) -> None:
        b = self.aero.motion_blocks(w, q, qd)
        Rm = gamma * np.column_stack([b["R_q"], b["R_qd"]])
        dW = np.column_stack([lu.solve(Rm[:, k]) for k in range(6)])
        J = np.asarray(b["f_w"] @ dW) + np.hstack([b["f_q"], b["f_qd"]])
        self._interface[lu] = (J, dW, (w, q, qd))
        self.interface_jacobians += 1

    @property
    def has_trial(self) -> bool:
        return self._trial is not None

    def trial_loads(self) -> np.ndarray:
        """The loads of the window's last trial."""
        w, q, qd, _ = self._trial
        return self.aero.loads(w, q, qd)

    def commit_trial(self, shift: np.ndarray | None = None) -> None:
        """Commit the window's last trial; after a newton_trial with interface Newton's accepted shift,
        moved by dw/dm to the motion (q, q') + shift."""
        w, q, qd, dW = self._trial
        if shift is not None and dW is not None:
            w, q, qd = w + dW @ shift, q + shift[0:3], qd + shift[3:6]
        self.commit(w, q, qd)

    def commit(self, w_new: np.ndarray, q: np.ndarray, qd: np.ndarray) -> None:
        self._trial = None
        self.stepper.commit(w_new)
        self.q_n, self.qd_n = np.array(q, dtype=float), np.array(qd, dtype=float)
        if self.library is not None:
            self.library.select(self.q_n, self.qd_n, self.newton)

    # -- checkpoints ------------------------------------------------------------------------------
    def _factors(self) -> list:
        """Every factor Newton holds or keeps: the library's in its order, then the held one."""
        lus = [k.lu for k in self.library.kept] if self.library is not None else []
        if self.newton.lu is not None and all(self.newton.lu is not lu for lu in lus):
            lus.append(self.newton.lu)
        return lus

    def checkpoint(self) -> dict:
        """The partition after its window's trials, before the last is committed (flow_node writes it
        when the next window's first motion arrives, or at the end of the run), as arrays: the
        committed levels and motion, Newton's state, the last trial, every factor Newton holds or
        keeps by the point it was made at, and the point of each factor's interface Jacobian.
        restore() rebuilds the factors and the Jacobians from their points (the same matrix gives
        the same factor), so that the restored partition continues bit for bit."""
        lus, n = self._factors(), self.stepper.x.size
        pts = [self._points[lu] for lu in lus]
        at = [self._interface[lu][2] if lu in self._interface else None for lu in lus]
        held = next((i for i, lu in enumerate(lus) if lu is self.newton.lu), -1)
        w, q, qd, dW = self._trial if self._trial is not None else (np.zeros(n), np.zeros(3), np.zeros(3), None)
        lib = {} if self.library is None else self.library.arrays(n)
        lib.pop("lib_x", None)  # the factors' own points (factor_w)
        return {**self.stepper.state(), **self.newton.state(), **lib, "q_n": self.q_n, "qd_n": self.qd_n,
                "factor_w": np.array([p[0] for p in pts]).reshape(len(pts), n),
                "factor_q": np.array([p[1] for p in pts]).reshape(len(pts), 3),
                "factor_qd": np.array([p[2] for p in pts]).reshape(len(pts), 3),
                "factor_gamma": np.array([p[3] for p in pts]), "factor_held": np.array(held),
                "jacobian_at": np.array([a is not None for a in at], dtype=bool),
                "jacobian_w": np.array([np.zeros(n) if a is None else a[0] for a in at]).reshape(len(at), n),
                "jacobian_q": np.array([np.zeros(3) if a is None else a[1] for a in at]).reshape(len(at), 3),
                "jacobian_qd": np.array([np.zeros(3) if a is None else a[2] for a in at]).reshape(len(at), 3),
                "interface_jacobians": np.array(self.interface_jacobians),
                "trial": np.array(self._trial is not None), "trial_newton": np.array(dW is not None),
                "trial_w": w, "trial_q": q, "trial_qd": qd}

    def restore(self, cp: dict) -> None:
        """The state of checkpoint() (in place of start())."""
        self.stepper = BDF2(cp["bdf2_x"], self.dt, newton=self.newton)
        self.stepper.restore(cp)
        self.q_n, self.qd_n = np.array(cp["q_n"], dtype=float), np.array(cp["qd_n"], dtype=float)
        lus = []
        for w, q, qd, gamma in zip(cp["factor_w"], cp["factor_q"], cp["factor_qd"], cp["factor_gamma"]):
            R_w = self.aero.jacobian_blocks(w, q, qd)["R_w"]
            lus.append(self.newton.factor(identity_like(R_w) - float(gamma) * R_w))  # as Newton makes it
            self._points[lus[-1]] = (w, q, qd, float(gamma))
        held = int(cp["factor_held"])
        self.newton.restore(cp, lus[held] if held >= 0 else None)
        if self.library is not None:
            kept = iter(lus)
            self.library.restore({**cp, "lib_x": cp["factor_w"][:len(cp["lib_gamma"])]}, lambda x, g: next(kept))
        for i in np.flatnonzero(cp["jacobian_at"]):
            self._interface_through(lus[i], float(cp["factor_gamma"][i]), cp["jacobian_w"][i], cp["jacobian_q"][i],
                                    cp["jacobian_qd"][i])
        self.interface_jacobians = int(cp["interface_jacobians"])
        self._trial = None
        if cp["trial"]:
            dW = self._interface[self.newton.lu][1] if cp["trial_newton"] else None
            self._trial = (np.array(cp["trial_w"]), np.array(cp["trial_q"]), np.array(cp["trial_qd"]), dW)


# -- the window ---------------------------------------------------------------------------------
@dataclass
class WindowResult:
    s: np.ndarray  # structure state at the new level
    f: np.ndarray  # loads the committed structure step used
    f_flow: np.ndarray  # the flow's loads for the committed motion
    iterations: int
    residual: float
    shift: np.ndarray | None = None  # interface Newton: accepted motion less the last one sent (6)


def interface_residual(f_in: np.ndarray, f_out: np.ndarray) -> float:
    return float(np.linalg.norm(f_out - f_in) / max(np.linalg.norm(f_out), F_FLOOR))


def coupled_window(structure: StructurePartition,
                   exchange: Callable[[int, np.ndarray, np.ndarray], np.ndarray],
                   coupling: str = "implicit", accelerator: Accelerator | None = None,
                   tol: float = IMPLICIT_TOL, max_iterations: int = 50) -> WindowResult:
    """Solve one window: exchange(k, q, q') sends the motion of iteration k and returns the loads
    (with interface Newton, the loads and dL/dm: newton_window).

    The caller commits the flow's last trial and calls structure.commit(result.s, result.f_flow).
    """
    acc = accelerator if accelerator is not None else Accelerator()
    if isinstance(acc, InterfaceNewton) and coupling == "implicit":
        return newton_window(structure, exchange, tol, max_iterations)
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


def newton_window(structure: StructurePartition,
                  exchange: Callable[[int, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
                  tol: float = NEWTON_TOL, max_iterations: int = 50) -> WindowResult:
    """Solve one window by interface Newton (module docstring): exchange(k, q, q') sends the motion
    of iteration k and returns (loads, dL/dm).  The caller commits the flow's last trial moved by
    dw/dm result.shift (FlowPartition.commit_trial) and calls structure.commit(result.s, result.f_flow)."""
    m = structure.predict_motion()
    for k in range(max_iterations):
        f_k, J = exchange(k, m[0:3], m[3:6])
        f_k, J = np.asarray(f_k, dtype=float), np.asarray(J, dtype=float)
        s = structure.trial_linearised(f_k, J, m)
        dm = s[0:6] - m
        df = J @ dm
        f = f_k + df
        res = float(np.linalg.norm(df) / max(np.linalg.norm(f), structure.f_scale, F_FLOOR))
        if res <= tol:
            return WindowResult(s, f, f, k + 1, res, dm)
        m = s[0:6]
    raise CouplingError(f"window {structure.step + 1} (tau {structure.tau + structure.stepper.dt:.6g}) did not "
                        f"converge: the loads' predicted change {res:.3g} after {max_iterations} iterations "
                        f"(tol {tol:g})")


def run_in_process(structure: StructurePartition, flow: FlowPartition, n_windows: int, coupling: str = "implicit",
                   accel: str = "newton", tol: float | None = None, max_iterations: int = 50
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Both partitions coupled in one process, without ROS (the reference for the distributed run):
    returns the structure states s = (q, q', v) of every level (n + 1, 7) and the exchanges per window.
    tol: default_tol(accel) unless given."""
    structure.start(flow.start(structure.s[0:3], structure.s[3:6]))
    s0 = structure.s.copy()
    states, iterations, shift = run_windows(structure, flow, n_windows, make_accelerator(accel), coupling,
                                            default_tol(accel) if tol is None else tol, max_iterations)
    flow.commit_trial(shift)
    return np.vstack([s0, states]), iterations


def run_windows(structure: StructurePartition, flow: FlowPartition, n_windows: int, accelerator: Accelerator,
                coupling: str, tol: float, max_iterations: int = 50, shift: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """n_windows windows of both partitions from where they stand (started, or restored from their
    checkpoints), in the order of flow_node and structure_node: the flow's last trial is committed
    when the next window starts, moved by the shift of the window that made it (shift: that of a
    restored flow's pending trial).  Returns the structure states of the windows (n, 7), the
    exchanges per window and the last window's shift, with the flow's last trial left pending."""
    newton = isinstance(accelerator, InterfaceNewton) and coupling == "implicit"

    def exchange(k, q, qd):
        if not newton:
            return flow.trial(q, qd)[1]
        _, f, _, _, J, _ = flow.newton_trial(q, qd)
        return f, J

    states, iterations = [], []
    for _ in range(n_windows):
        if flow.has_trial:
            flow.commit_trial(shift)
        res = coupled_window(structure, exchange, coupling, accelerator, tol, max_iterations)
        shift = res.shift
        structure.commit(res.s, res.f_flow)
        states.append(structure.s.copy())
        iterations.append(res.iterations)
    return np.array(states).reshape(n_windows, 7), np.array(iterations), shift
