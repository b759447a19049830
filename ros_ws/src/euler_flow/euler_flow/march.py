"""The nonlinear march of the coupled flow model, with progress reports and exact restarts.

BDF2 at a fixed step (aero_struct.integrate.BDF2, trapezoidal first step),
  x_{n+1} - (4/3) x_n + (1/3) x_{n-1} = (2/3) h F(x_{n+1}),
each step solved by modified Newton (aero_struct.integrate.Newton) on the tuned sparse LU of
I - gamma h J, starting from the cubic extrapolation of the last four levels and carrying its
contraction estimate from step to step (Newton's carry_contraction).  Newton refactorises
only when it stalls, and every factorisation is kept in a FactorLibrary (factors.py):
before each step the march takes the kept factor linearised nearest to the current motion (pitch,
flap, plunge rate, pitch rate).  A limit cycle revisits its states, so once the library covers it
the march stops
refactorising: a factorisation costs as much as about 60 Newton iterations on 96x32, where the
3000-tau cycle at U* = 7 made 6 factorisations, all before tau = 1000, and kept 5 (1.22 Newton
iterations per step, 247 s), against 158 factorisations, 1.43 iterations per step and 439 s
keeping only the factor in use (benchmarks/euler.py --march --march-baseline).

The march runs in windows of `window` steps.  After each window it may report progress
(window, tau, Newton iterations, BDF2 residual) and write a checkpoint: both BDF2 levels
x_n, x_{n-1} (and x_{n-2}, x_{n-3}, where Newton starts), tau, the step index, the records so far,
Newton's contraction estimate, and the linearisation point x_J and gamma of every factorisation
kept (the library's and the one Newton holds), with a hash of the case.  A restart rebuilds them
from x_J (the same floating-point operations on the same input), so a restarted run reproduces
the continuous one to the last bit.  The file is written atomically (a temporary
file in the same folder, then os.replace).
"""
from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import scipy.sparse as sp

from aero_struct.checkpoint import read_npz, write_npz
from aero_struct.coupled import CoupledSystem
from aero_struct.integrate import BDF2, MarchError, MarchResult, Newton, TrackedJacobian

from .factors import FactorLibrary

CHECKPOINT_SCHEMA = "euler_flow-march-checkpoint-v2"
#: Newton's relative tolerance and iteration limit on the flow model (march() documents the
#: measurements); flow_node's partition uses the same
NEWTON_RTOL, NEWTON_MAX_ITER = 1e-8, 20


@dataclass(frozen=True)
class Progress:
    """What a march reports after each window."""

    window: int
    step: int
    tau: float
    newton_iterations: int  # in this window
    factorisations: int  # in the whole run so far
    residual: float  # max-norm of the BDF2 residual of the last step of the window
    wall_s: float


def case_hash(system: CoupledSystem, dt: float, newton: dict, x0: np.ndarray) -> str:
    """sha256 of what defines a march: model (cache key of the flow), section, transducer, U*,
    step, Newton options and the initial state."""
    h = hashlib.sha256(CHECKPOINT_SCHEMA.encode())
    h.update(system.aero.fingerprint.encode())
    h.update(json.dumps(system.section.as_dict(), sort_keys=True).encode())
    h.update(repr(system.transducer).encode())
    h.update(repr((float(system.ustar), float(dt), sorted(newton.items()))).encode())
    h.update(np.ascontiguousarray(x0, dtype=float).tobytes())
    return h.hexdigest()[:32]


def read_checkpoint(path: str | os.PathLike) -> dict:
    data = read_npz(path)
    if str(data.get("schema")) != CHECKPOINT_SCHEMA:
        raise ValueError(f"{path}: not a march checkpoint of schema {CHECKPOINT_SCHEMA}")
    return data


def march(
    system: CoupledSystem,
    dt: float,
    n_steps: int,
    *,
    x0: np.ndarray | None = None,
    x_prev: np.ndarray | None = None,
    older: list | tuple = (),
    factor: Callable | None = None,
    window: int = 500,
    progress: Callable[[Progress], None] | None = None,
    checkpoint: str | os.PathLike | None = None,
    restart: bool = True,
    stop_after: int | None = None,
    record: Callable[[np.ndarray], np.ndarray] | None = None,
    rtol: float = NEWTON_RTOL,
    atol: float = 1e-13,
    max_iter: int = NEWTON_MAX_ITER,
    keep_factors: int = 16,
) -> MarchResult:
    """March n_steps of BDF2 from x0 (default system.initial_state(): alpha(0) = 0.01); with x_prev
    (the level one step before x0) it continues a BDF2 run, else it starts with the trapezoidal step;
    older (x_{n-2}, x_{n-3} of that run, MarchResult.older) makes the continuation take its exact steps.

    factor: sparse LU factory for the Newton matrix (default the flow's tuned LU, system.aero.coupled_factor).
    rtol, atol, max_iter: Newton's acceptance |d| <= atol + rtol max|x| (aero_struct.integrate.Newton).
    The max-norm is set by the flow's energy (|E| = 178 at M = 0.1), whose slow-converging near-wall
    cells decide the iteration count while the structural states converge 100x faster: rtol = 1e-8
    moves xi, alpha by 2e-6 relative over 300 tau of the cycle against rtol = 1e-11 (measured on 32x10,
    2.4 instead of 3.7-4.5 iterations per step; on 96x32 1.6e-6 over 150 tau against rtol = 1e-10, 2.5
    instead of 3.9 iterations per step), far below the 1e-4 effect of halving dt.
    keep_factors: capacity of the FactorLibrary (1: keep only the factor in use).
    checkpoint: file written after every window; with restart=True an existing checkpoint of the
    same case (same hash) is continued.  stop_after: stop after that many windows of this call
    (an interruption, for tests).  Returns MarchResult with t, y = record(x) per level (default
    (q, q', v)), the final levels and stats (newton_iterations, factorisations, steps, wall_s, restarted_at).
    """
    x0 = system.initial_state() if x0 is None else np.asarray(x0, dtype=float)
    factor = factor if factor is not None else system.aero.coupled_factor
    idx = system.structure_indices()
    rec = record if record is not None else (lambda x: x[idx])
    opts = dict(rtol=rtol, atol=atol, max_iter=max_iter, keep_factors=keep_factors)
    chash = case_hash(system, dt, opts, x0 if x_prev is None else np.concatenate([x0, x_prev]))
    jac = TrackedJacobian(system.jacobian)
    newton = Newton(factor, rtol, atol, max_iter, carry_contraction=True)
    library = FactorLibrary(keep_factors)
    first = np.asarray(rec(x0))
    Y = np.empty((n_steps + 1,) + first.shape)
    Y[0] = first
    step0 = 0
    stepper = BDF2(x0, dt, 0.0, x_prev, newton, older)
    restarted_at = None
    ident = sp.identity(system.n, format="csc")

    def rebuild(x_J, gamma):  # the same J(x_J) and gamma give the same LU
        return factor(ident - gamma * jac(x_J))

    if checkpoint is not None and restart and Path(checkpoint).is_file():
        cp = read_checkpoint(checkpoint)
        if str(cp["case"]) != chash:
            raise ValueError(f"{checkpoint}: checkpoint of another case (hash {cp['case']} != {chash})")
        step0 = int(cp["step"])
        if step0 > n_steps:
            raise ValueError(f"{checkpoint}: checkpoint at step {step0} is beyond n_steps = {n_steps}")
        Y[: step0 + 1] = cp["records"][: step0 + 1]
        stepper = BDF2(cp["x"], dt, float(cp["tau"]), cp["x_prev"] if cp["has_prev"] else None, newton,
                       list(cp["older"]))
        newton.stats["newton_iterations"] = int(cp["newton_iterations"])
        newton.stats["factorisations"] = int(cp["factorisations"])
        newton.eta = float(cp["eta"])
        library.restore(cp, rebuild)
        if cp["has_lu"]:
            c = library.current
            held = (c is not None and np.array_equal(library.kept[c].x_J, cp["x_J"])
                    and library.kept[c].gamma == float(cp["gamma"]))
            newton.lu = library.kept[c].lu if held else rebuild(cp["x_J"], float(cp["gamma"]))
            newton.gamma = float(cp["gamma"])
            newton._ident = ident
            jac.x = np.array(cp["x_J"])
        restarted_at = step0
    wall0 = time.perf_counter()
    step = step0
    windows_done = 0
    while step < n_steps:
        n_end = min(n_steps, (step // window + 1) * window)
        it0 = newton.stats["newton_iterations"]
        x_nm1 = None
        while step < n_end:
            x_nm1 = stepper.x_prev
            x_n = stepper.x
            made = newton.stats["factorisations"]
            if stepper.x_prev is not None:
                library.select(stepper.x[0:3], stepper.x[3:6], newton)
            stepper.commit(stepper.trial(system.F, jac))
            step += 1
            if newton.stats["factorisations"] != made and x_nm1 is not None:
                library.add(jac.x, jac.x[0:3], jac.x[3:6], newton)  # a BDF2 factorisation (not the trapezoidal one)
            Y[step] = rec(stepper.x)
        # BDF2 (or trapezoidal) residual of the last step, in the scale of F
        Fx = system.F(stepper.x, stepper.t)
        if x_nm1 is None:
            res = np.abs((stepper.x - x_n) / dt - 0.5 * (Fx + system.F(x_n, stepper.t - dt))).max()
        else:
            res = np.abs((1.5 * stepper.x - 2.0 * x_n + 0.5 * x_nm1) / dt - Fx).max()
        windows_done += 1
        if checkpoint is not None:
            held = newton.lu is not None and jac.x is not None
            write_npz(
                checkpoint, schema=np.array(CHECKPOINT_SCHEMA), case=np.array(chash), step=np.array(step),
                tau=np.array(stepper.t), x=stepper.x, x_prev=stepper.x if stepper.x_prev is None else stepper.x_prev,
                has_prev=np.array(stepper.x_prev is not None), records=Y[: step + 1],
                older=np.array(stepper.older).reshape(len(stepper.older), stepper.x.size),
                has_lu=np.array(held), x_J=library.held_point(newton, jac.x) if held else stepper.x,
                gamma=np.array(newton.gamma or 0.0),
                newton_iterations=np.array(newton.stats["newton_iterations"]), eta=np.array(newton.eta),
                factorisations=np.array(newton.stats["factorisations"]), dt=np.array(dt),
                **library.arrays(stepper.x.size),
            )
        if progress is not None:
            progress(Progress(window=step // window if step % window == 0 else step // window + 1, step=step,
                              tau=float(stepper.t), newton_iterations=newton.stats["newton_iterations"] - it0,
                              factorisations=newton.stats["factorisations"], residual=float(res),
                              wall_s=time.perf_counter() - wall0))
        if not np.isfinite(res):
            raise MarchError(f"non-finite residual at tau = {stepper.t:.6g}")
        if stop_after is not None and windows_done >= stop_after and step < n_steps:
            break
    t = dt * np.arange(step + 1)
    stats = {**newton.stats, "steps": step, "wall_s": time.perf_counter() - wall0, "restarted_at": restarted_at,
             "complete": step == n_steps, "factors_kept": len(library.kept)}
    return MarchResult(t=t, y=Y[: step + 1], x=stepper.x, x_prev=stepper.x_prev, stats=stats,
                       older=list(stepper.older))

