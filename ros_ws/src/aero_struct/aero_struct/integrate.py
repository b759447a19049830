"""Time marching of x' = F(x): BDF2 with modified Newton, and Heun's scheme.

BDF2 (fixed step h):   x_{n+1} - (4/3) x_n + (1/3) x_{n-1} = (2/3) h F(x_{n+1}).
It starts with one step of the implicit trapezoidal rule
x_1 - x_0 = (h/2) (F(x_0) + F(x_1)), which is second order like BDF2.  Each step is
solved by modified Newton (class Newton).  The same BDF2 stepper serves the monolithic
march and each partition of the co-simulation.

The Newton iteration of each BDF2 step starts from the polynomial extrapolation of the committed
levels (degree up to PREDICTOR_DEGREE): it only sets where Newton starts, not the solution, and a
cubic predictor is 200x closer than the linear one on the flow model, so that most steps of a
limit cycle converge in one Newton iteration (euler_flow.march).

Heun (explicit trapezoid): x* = x_n + h F(x_n), x_{n+1} = x_n + (h/2)(F(x_n) + F(x*)).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

#: The time-marching schemes of the command line (BDF2 first: the default).
SCHEMES = ("bdf2", "heun")


class MarchError(RuntimeError):
    """The march could not continue (Newton failure or a non-finite state)."""


@dataclass
class MarchResult:
    t: np.ndarray
    y: np.ndarray  # recorded outputs, one row per time level
    x: np.ndarray  # final state x_N
    x_prev: np.ndarray | None  # x_{N-1}: with x it restarts BDF2 exactly
    stats: dict = field(default_factory=dict)
    older: list = field(default_factory=list)  # x_{N-2}, x_{N-3}: Newton's starting guess on a restart


class DenseFactor:
    """Inverse of a small dense Newton matrix I - gamma h J.

    That matrix is within O(h) of the identity, so its explicit inverse (from an LU
    factorisation) is as accurate as the triangular solves and costs one mat-vec.
    """

    def __init__(self, A: np.ndarray):
        self._inv = sla.lu_solve(sla.lu_factor(A, check_finite=False), np.eye(A.shape[0], dtype=A.dtype))

    @classmethod
    def from_inverse(cls, inv: np.ndarray) -> DenseFactor:
        """The factor whose inverse is inv (a checkpoint's copy of .inverse)."""
        self = cls.__new__(cls)
        self._inv = np.array(inv)
        return self

    @property
    def inverse(self) -> np.ndarray:
        return self._inv

    def solve(self, b: np.ndarray) -> np.ndarray:
        return self._inv @ b


class SparseFactor:
    """SuperLU of a sparse matrix (options as for scipy.sparse.linalg.splu)."""

    def __init__(self, A, **options):
        self._lu = spla.splu(sp.csc_matrix(A), **options)

    def solve(self, b: np.ndarray) -> np.ndarray:
        return self._lu.solve(b)


def default_factor(A):
    return SparseFactor(A) if sp.issparse(A) else DenseFactor(A)


def identity_like(J):
    return sp.identity(J.shape[0], format="csc", dtype=J.dtype) if sp.issparse(J) else np.eye(J.shape[0])


class Newton:
    """Modified Newton for y - gamma F(y) = rhs, keeping its factorised matrix between solves.

    The matrix I - gamma J is factorised at the first solve and kept while Newton converges;
    a solve that stalls (contraction worse than 0.5, or max_iter iterations) refactorises at
    its current iterate and retries once.  An update d is accepted when the remaining error
    eta |d|, eta = rho/(1 - rho) for the contraction rho, is below atol + rtol max|y|
    (Hairer & Wanner, Solving ODEs II, IV.8): from the second iteration rho is the one observed in
    this solve.  At the first, eta = 1 (accept |d| below the tolerance), or with
    carry_contraction (as RADAU5) the last observed eta relaxed towards 1 as eta^0.8 at every
    solve, so that a run of one-iteration solves soon measures rho again.  Carrying it makes the
    answer depend on the solver's history at the tolerance level, so the co-simulation partitions,
    whose interface iterations need a repeatable map from motion to loads, leave it off.
    """

    def __init__(self, factor: Callable = default_factor, rtol: float = 1e-10, atol: float = 1e-13,
                 max_iter: int = 8, carry_contraction: bool = False):
        self.factor, self.rtol, self.atol, self.max_iter = factor, rtol, atol, max_iter
        self.carry_contraction = carry_contraction
        self.lu = None
        self.gamma = None
        self.eta = 1.0  # rho/(1 - rho) of the last observed contraction (1: none observed)
        self.last_update = math.nan  # max-norm of the last accepted solve's last update
        self._ident = None
        self.stats = {"newton_iterations": 0, "factorisations": 0, "split_steps": 0}

    def solve(self, F, jac, y: np.ndarray, rhs: np.ndarray, gamma: float, t: float) -> np.ndarray:
        tol = self.atol + self.rtol * np.abs(y).max()
        refactored = False
        eta = max(self.eta, 1e-16) ** 0.8 if self.carry_contraction else 1.0
        while True:
            if self.lu is None or self.gamma != gamma:
                J = jac(y)
                if self._ident is None or self._ident.shape != J.shape:
                    self._ident = identity_like(J)
                self.lu = self.factor(self._ident - gamma * J)
                self.gamma = gamma
                self.stats["factorisations"] += 1
                refactored = True
            yk = y.copy()
            prev = None
            nd = np.inf
            for _ in range(self.max_iter):
                d = self.lu.solve(yk - gamma * F(yk, t) - rhs)
                yk -= d
                self.stats["newton_iterations"] += 1
                nd = np.abs(d).max()
                if not math.isfinite(nd):
                    break
                if prev is not None:
                    rho = nd / prev
                    if rho > 0.5:
                        break
                    eta = rho / (1.0 - rho)
                if eta * nd <= tol:
                    self.eta, self.last_update = eta, nd
                    return yk
                prev = nd
            if refactored:
                raise MarchError(f"Newton did not converge at tau = {t:.6g} (last update {nd:.3g})")
            if np.all(np.isfinite(yk)):
                y = yk
            self.lu = None
            eta = 1.0


    def state(self) -> dict:
        """Newton's own state for a checkpoint (arrays named newton_*; its factor is the caller's)."""
        s = self.stats
        return {"newton_gamma": np.array(np.nan if self.gamma is None else self.gamma),
                "newton_eta": np.array(self.eta), "newton_last_update": np.array(self.last_update),
                "newton_carry": np.array(self.carry_contraction),
                "newton_stats": np.array([s["newton_iterations"], s["factorisations"], s["split_steps"]])}

    def restore(self, cp: dict, lu=None) -> None:
        """The state of a checkpoint (state()), holding the factor lu (None: none held)."""
        gamma = float(cp["newton_gamma"])
        self.gamma = None if math.isnan(gamma) else gamma
        self.eta, self.last_update = float(cp["newton_eta"]), float(cp["newton_last_update"])
        self.carry_contraction = bool(cp["newton_carry"])
        self.stats.update(zip(("newton_iterations", "factorisations", "split_steps"), map(int, cp["newton_stats"])))
        self.lu = lu


class TrackedJacobian:
    """jac(x) that remembers its last linearisation point x (the point of Newton's factor)."""

    def __init__(self, jac: Callable[[np.ndarray], object]):
        self.jac, self.x = jac, None

    def __call__(self, x):
        self.x = np.array(x, dtype=float)
        return self.jac(x)


#: degree of the polynomial extrapolation that starts Newton (1: linear 2 x_n - x_{n-1})
PREDICTOR_DEGREE = 3
#: The most substeps a step Newton fails on (the first, or a BDF2 step) is split into (BDF2._start).
START_SPLIT_MAX = 64
#: coefficients of x_n, x_{n-1}, ... in the extrapolation of degree p: (-1)^k C(p+1, k+1)
EXTRAPOLATION = {k: np.array(c) for k, c in {1: (2.0, -1.0), 2: (3.0, -3.0, 1.0), 3: (4.0, -6.0, 4.0, -1.0)}.items()}


class BDF2:
    """A BDF2 stepper holding the two committed levels x_n, x_{n-1} (x_prev None: not started).

    trial() computes the next level from the committed ones without committing, so it can be
    repeated within a window (the rollback of a coupling iteration); commit() accepts it.
    The first step is the trapezoidal rule, which needs F at the old level (F_n).
    `older` holds x_{n-2}, x_{n-3} (newest first) for Newton's starting guess only; a restart
    that passes them (and x_prev) takes exactly the steps of the continuous march.
    """

    def __init__(self, x0: np.ndarray, dt: float, t0: float = 0.0, x_prev: np.ndarray | None = None,
                 newton: Newton | None = None, older: list[np.ndarray] | tuple = ()):
        self.x = np.array(x0, dtype=float)
        self.x_prev = None if x_prev is None else np.array(x_prev, dtype=float)
        self.older = [] if x_prev is None else [np.array(o, dtype=float) for o in older][: PREDICTOR_DEGREE - 1]
        self.dt, self.t = dt, t0
        self.newton = newton if newton is not None else Newton()

    def predictor(self) -> np.ndarray:
        """Extrapolation of the committed levels to t_{n+1} (degree 1 to PREDICTOR_DEGREE)."""
        levels = [self.x, self.x_prev, *self.older]
        return EXTRAPOLATION[len(levels) - 1] @ np.array(levels)

    def trial(self, F, jac, F_n: np.ndarray | None = None, guess: np.ndarray | None = None) -> np.ndarray:
        """Level n+1 with x' = F(x, t) at t_{n+1}; F_n = F at level n (first step only); guess: where
        a BDF2 step's Newton starts (default the predictor)."""
        h, t1 = self.dt, self.t + self.dt
        if self.x_prev is None:
            x_new = self._start(F, jac, F(self.x, self.t) if F_n is None else F_n)
        else:
            start = self.predictor() if guess is None else guess
            try:
                x_new = self.newton.solve(F, jac, start, (4.0 * self.x - self.x_prev) / 3.0, 2.0 * h / 3.0, t1)
            except MarchError:
                x_new = self._start(F, jac, F(self.x, self.t), 2)
        if not np.isfinite(x_new).all():
            raise MarchError(f"the state became non-finite at tau = {t1:.6g}")
        return x_new

    def _start(self, F, jac, F_n: np.ndarray, parts: int = 1) -> np.ndarray:
        """The step from x_n as a fresh march of `parts` substeps: the first by the trapezoidal rule,
        Newton started from x_n (on a stiff system the explicit guess x_n + h F_n is far off), the
        rest by BDF2.  With parts = 1 this is the first step of every march.  Where Newton fails,
        the step is taken again in twice as many substeps, up to START_SPLIT_MAX (counted in
        Newton's stats as split_steps); a BDF2 step Newton fails on is retaken so from x_n.  The
        start from rest with alpha(0) is impulsive for a flow model (the wall turns, the flow has
        not): on flow meshes finer than 96x32 its first steps can be beyond one Newton solve
        (measured on 96x48 and 128x48 with geometric rings: the first and the second step).  BDF2
        substeps after the first damp the stiff flow modes that the trapezoidal rule alone would leave
        ringing."""
        split = parts > 1
        while True:
            h = self.dt / parts
            try:
                x = self.newton.solve(F, jac, self.x, self.x + 0.5 * h * F_n, 0.5 * h, self.t + h)
                x_prev, t = self.x, self.t + h
                for _ in range(parts - 1):
                    x, x_prev = self.newton.solve(F, jac, 2.0 * x - x_prev, (4.0 * x - x_prev) / 3.0, 2.0 * h / 3.0,
                                                  t + h), x
                    t += h
                if split:
                    self.newton.stats["split_steps"] += 1
                return x
            except MarchError:
                if parts >= START_SPLIT_MAX:
                    raise
                parts *= 2
                split = True

    def state(self) -> dict:
        """The committed levels for a checkpoint (arrays named bdf2_*): a stepper restored from them
        takes exactly the steps this one would."""
        n = self.x.size
        return {"bdf2_t": np.array(self.t), "bdf2_x": self.x,
                "bdf2_x_prev": np.zeros((0, n)) if self.x_prev is None else self.x_prev[None, :],
                "bdf2_older": np.array(self.older).reshape(len(self.older), n)}

    def restore(self, cp: dict) -> None:
        self.t, self.x = float(cp["bdf2_t"]), np.array(cp["bdf2_x"], dtype=float)
        self.x_prev = np.array(cp["bdf2_x_prev"][0], dtype=float) if len(cp["bdf2_x_prev"]) else None
        self.older = [np.array(o, dtype=float) for o in cp["bdf2_older"]]

    def commit(self, x_new: np.ndarray) -> None:
        if self.x_prev is not None:
            self.older = [self.x_prev, *self.older][: PREDICTOR_DEGREE - 1]
        self.x_prev, self.x = self.x, x_new
        self.t += self.dt


def march_bdf2(
    F: Callable[[np.ndarray, float], np.ndarray],
    jac: Callable[[np.ndarray], np.ndarray],
    x0: np.ndarray,
    dt: float,
    n_steps: int,
    *,
    t0: float = 0.0,
    x_prev: np.ndarray | None = None,
    older: list | tuple = (),
    record: Callable[[np.ndarray], np.ndarray] | None = None,
    factor: Callable = default_factor,
    rtol: float = 1e-10,
    atol: float = 1e-13,
    max_iter: int = 8,
    progress: Callable[[int, float, dict], None] | None = None,
    progress_every: int = 0,
) -> MarchResult:
    """March n_steps of BDF2 from x0 at t0 (x_prev = x at t0 - dt continues a BDF2 run, and with
    older = the result's .older it takes exactly the continuous run's steps)."""
    rec = record if record is not None else (lambda x: x)
    stepper = BDF2(x0, dt, t0, x_prev, Newton(factor, rtol, atol, max_iter), older)
    first = np.asarray(rec(stepper.x))
    Y = np.empty((n_steps + 1,) + first.shape)
    Y[0] = first
    t = t0 + dt * np.arange(n_steps + 1)
    stats = stepper.newton.stats
    wall0 = time.perf_counter()
    for n in range(1, n_steps + 1):
        stepper.commit(stepper.trial(F, jac))
        Y[n] = rec(stepper.x)
        if progress is not None and progress_every and n % progress_every == 0:
            progress(n, t[n], stats)
    stats = {**stats, "steps": n_steps, "wall_s": time.perf_counter() - wall0}
    return MarchResult(t=t, y=Y, x=stepper.x, x_prev=stepper.x_prev, stats=stats, older=list(stepper.older))


def march_heun(
    F: Callable[[np.ndarray, float], np.ndarray],
    x0: np.ndarray,
    dt: float,
    n_steps: int,
    *,
    t0: float = 0.0,
    record: Callable[[np.ndarray], np.ndarray] | None = None,
) -> MarchResult:
    """March n_steps of Heun's explicit trapezoid from x0 at t0."""
    rec = record if record is not None else (lambda x: x)
    x = np.array(x0, dtype=float)
    first = np.asarray(rec(x))
    Y = np.empty((n_steps + 1,) + first.shape)
    Y[0] = first
    t = t0 + dt * np.arange(n_steps + 1)
    wall0 = time.perf_counter()
    half = 0.5 * dt
    for n in range(1, n_steps + 1):
        f0 = F(x, t[n - 1])
        f1 = F(x + dt * f0, t[n])
        x = x + half * (f0 + f1)
        Y[n] = rec(x)
    if not np.all(np.isfinite(x)):
        raise MarchError("the state became non-finite (Heun is explicit: reduce dt)")
    return MarchResult(t=t, y=Y, x=x, x_prev=None, stats={"steps": n_steps, "wall_s": time.perf_counter() - wall0})
