"""The studies behind the command line: build a case, find its flutter boundary,
march it onto its limit cycle and measure it.  No printing and no ROS here."""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from aero_struct import ALPHA0, CoupledSystem, InputError, SectionParams, Transducer
from aero_struct.aero_model import AeroModel
from aero_struct.checks import check_finite
from aero_struct.cycles import CycleMeasure, differences, measure_cycle
from aero_struct.integrate import SCHEMES, MarchResult, march_bdf2, march_heun
from aero_struct.stability import FlutterResult
from euler_flow.registry import make_aero

#: Largest march the command line accepts (steps); 3000 tau at dt 0.05 is 60 000.
MAX_STEPS = 10_000_000


def system_factory(aero: str | AeroModel, section: SectionParams, transducer: Transducer,
                   **options) -> Callable[[float], CoupledSystem]:
    """U* -> coupled system, sharing one aerodynamic model (it does not depend on U*): the model
    itself, or the name and options of one (euler_flow.registry.make_aero)."""
    model = make_aero(aero, section, **options) if isinstance(aero, str) else aero
    return lambda ustar: CoupledSystem(section, transducer, model, ustar)


def flutter(aero: AeroModel, section: SectionParams, transducer: Transducer,
            u_range: tuple[float, float] | None = None) -> FlutterResult:
    """The linear flutter boundary by the model's own eigen-analysis (AeroModel.eigen_analysis): its
    scan in U* (or u_range with the scan's step), refined by the Illinois rule."""
    analysis = aero.eigen_analysis()
    lo, hi, du = analysis.scan
    if u_range is not None:
        lo, hi = (check_finite("U* range", u) for u in u_range)
    if not 0.0 < lo < hi:
        raise InputError(f"the U* range must satisfy 0 < low < high, got {lo:g} {hi:g}")
    return analysis.flutter_boundary(section, transducer, lo, hi, du)


def speeds(values, command: str) -> list[float]:
    """The sorted distinct U* of a campaign's runs (at least two, each finite and > 0)."""
    ustars = sorted({float(u) for u in values})
    if not all(math.isfinite(u) and u > 0 for u in ustars):
        raise InputError(f"--ustar values must be finite and > 0, got {ustars}")
    if len(ustars) < 2:
        raise InputError(f"{command} needs at least two --ustar values")
    return ustars


def case_boundary(aero: str, transducer: Transducer, options: dict | None = None
                  ) -> tuple[AeroModel, SectionParams, FlutterResult]:
    """The model named (the paper's section, the flow model's options), the section and the
    eigen-analysis's boundary with this transducer."""
    section = SectionParams()
    model = make_aero(aero, section, **(options or {}))
    return model, section, flutter(model, section, transducer)


@dataclass
class LcoRun:
    measure: CycleMeasure
    t: np.ndarray
    q: np.ndarray  # (N, 3): xi, alpha, delta
    qd: np.ndarray  # (N, 3): their tau-derivatives
    v: np.ndarray
    power: np.ndarray
    march: MarchResult
    extra: np.ndarray | None = None  # (N, k): what run_lco's `extra` recorded per level


def march_steps(dt: float, t_end: float, window: float) -> int:
    """Validate dt, t_end and window; return the number of steps."""
    dt = check_finite("dt", dt)
    t_end = check_finite("t-end", t_end)
    window = check_finite("window", window)
    if dt <= 0.0:
        raise InputError(f"dt must be > 0, got {dt:g}")
    if t_end <= 0.0:
        raise InputError(f"t-end must be > 0, got {t_end:g}")
    n = int(round(t_end / dt))
    if n < 1 or not math.isclose(n * dt, t_end, rel_tol=1e-9):
        raise InputError(f"t-end {t_end:g} is not a whole number of steps of dt {dt:g}")
    if n > MAX_STEPS:
        raise InputError(f"t-end/dt = {n} steps exceeds the limit of {MAX_STEPS}")
    if not 0.0 < window <= t_end:
        raise InputError(f"window must satisfy 0 < window <= t-end ({t_end:g}), got {window:g}")
    return n


def run_lco(system: CoupledSystem, scheme: str = "bdf2", dt: float = 0.2, t_end: float = 3000.0,
            window: float = 1000.0, alpha0: float = ALPHA0, progress=None, progress_every: int = 0,
            checkpoint: str | None = None, extra: Callable[[np.ndarray], np.ndarray] | None = None) -> LcoRun:
    """March from rest with alpha(0) = alpha0 and measure the cycle in the last `window`.
    The flow model marches through euler_flow.march (tuned LU, progress, checkpoint/restart);
    strip theory (CoupledSystem.polynomial) through harvester_rom.compiled, the marches of
    aero_struct.integrate step for step in compiled loops (about 30 times faster; progress, if
    asked, once at the end); a model with a gust through aero_struct.integrate itself.
    extra: x -> array, recorded at every level beside the structural states (LcoRun.extra), so
    that nothing of the flow's n states need be kept."""
    n = march_steps(dt, t_end, window)
    if scheme not in SCHEMES:
        raise InputError(f"unknown scheme {scheme!r}; choose one of {', '.join(SCHEMES)}")
    x0 = system.initial_state(check_finite("alpha0", alpha0))
    cols = system.structure_indices()
    if extra is None:
        record = lambda x: x[cols]  # noqa: E731
    else:
        record = lambda x: np.concatenate((x[cols], extra(x)))  # noqa: E731
    if system.aero.has_flow_states:
        if scheme != "bdf2":
            raise InputError("the euler model marches with bdf2 only (an explicit scheme is unstable on it)")
        from euler_flow.march import march

        report = None
        if progress is not None:
            def report(p):
                progress(p.step, p.tau, {"newton_iterations": p.newton_iterations, "factorisations": p.factorisations,
                                         "residual": p.residual, "wall_s": p.wall_s})
        res = march(system, dt, n, x0=x0, progress=report, checkpoint=checkpoint, record=record)
    elif (poly := system.polynomial()) is not None:  # strip theory: the same steps, compiled
        from harvester_rom import compiled

        res = (compiled.march_bdf2 if scheme == "bdf2" else compiled.march_heun)(*poly, x0, dt, n)
        res = replace(res, y=res.y[:, cols] if extra is None else np.array([record(x) for x in res.y]))
        if progress is not None and scheme == "bdf2":
            progress(n, res.t[-1], res.stats)
    elif scheme == "bdf2":
        res = march_bdf2(system.F, system.jacobian, x0, dt, n, record=record,
                         progress=progress, progress_every=progress_every)
    else:
        res = march_heun(system.F, x0, dt, n, record=record)
    q, qd, v = res.y[:, 0:3], res.y[:, 3:6], res.y[:, 6]
    power = system.power(v)
    m = measure_cycle(res.t, q[:, 1], q[:, 0], q[:, 2], v, power, window,
                      system.transducer.common_factor(system.section))
    return LcoRun(measure=m, t=res.t, q=q, qd=qd, v=v, power=power, march=res,
                  extra=None if extra is None else res.y[:, 7:])


def rom_lco(rom, scheme: str = "heun", dt: float = 0.05, t_end: float = 3000.0, window: float = 1000.0,
            alpha0: float = ALPHA0) -> LcoRun:
    """March a harvester_rom reduced model and measure its cycle like the full model's."""
    march_steps(dt, t_end, window)
    if scheme not in SCHEMES:
        raise InputError(f"unknown scheme {scheme!r}; choose one of {', '.join(SCHEMES)}")
    run = rom.march(t_end=t_end, dt=dt, scheme=scheme, alpha0=check_finite("alpha0", alpha0))
    system = rom.system
    m = measure_cycle(run.t, run.q[:, 1], run.q[:, 0], run.q[:, 2], run.v, run.power, window,
                      system.transducer.common_factor(system.section))
    return LcoRun(measure=m, t=run.t, q=run.q, qd=run.qd, v=run.v, power=run.power, march=run.march)


def project_cycle(rom, dt: float = 0.2, t_end: float = 3000.0, window: float = 1000.0,
                  alpha0: float = ALPHA0, progress=None) -> dict:
    """Paper section 4.7: march the full model at the ROM's U* (rom.system, BDF2), project its state at
    every level onto the ROM's basis (the best the basis can represent: x_e + V W (x - x_e), recorded as the coordinates
    W (x - x_e), so a flow model's states are never all kept) and march the ROM; all measured
    like the full model and given as percent differences from it."""
    from harvester_rom import outputs

    system = rom.system
    run = run_lco(system, "bdf2", dt, t_end, window, alpha0, progress=progress, extra=rom.basis.coordinates)
    factor = system.transducer.common_factor(system.section)
    pr = outputs(system, run.t, run.extra, rom.basis)
    projected = measure_cycle(pr.t, pr.q[:, 1], pr.q[:, 0], pr.q[:, 2], pr.v, pr.power, window, factor).as_dict()
    fom = run.measure.as_dict()
    rom_m = rom_lco(rom, "bdf2", dt, t_end, window, alpha0).measure.as_dict()
    return {"fom": fom, "projected": projected, "rom": rom_m, "projected_error_percent": differences(projected, fom),
            "rom_error_percent": differences(rom_m, fom), "note": "phase errors in degrees, the others in percent"}
