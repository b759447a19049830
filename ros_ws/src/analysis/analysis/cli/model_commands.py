"""The commands that compute on a model: flutter, modes, lco, rom, project and study."""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from aero_struct import InputError
from aero_struct.checks import check_ustar

from ..runs import flutter, project_cycle, rom_lco, run_lco
from . import output
from .case import Case


def cmd_flutter(args) -> int:
    case = Case.from_args(args)
    res = flutter(case.aero, case.section, case.transducer, args.u_range)
    if args.json:
        output.emit_json({**res.as_dict(), **case.record()})
    else:
        print(output.flutter_line(case.model, case.transducer, res))
    return 0 if res.ustar_f is not None else 1


def build_rom(args, case: Case):
    from harvester_rom import build_rom

    basis_at = None if args.basis_at is None else check_ustar(args.basis_at)
    return build_rom(case.system_at, case.ustar, basis=args.basis, basis_at=basis_at, cubic=args.cubic)


def cmd_lco(args) -> int:
    case = Case.from_args(args)
    if args.cubic != "residual" and args.model != "rom":
        raise InputError("--cubic is for the reduced model (--model rom)")
    if args.gust is not None and args.model == "rom":
        raise InputError("--gust is for the full model (--model fom): the reduced model has no gust input")
    system = case.system()
    long_march = system.aero.has_flow_states
    if args.history and not args.history.endswith(".npz"):
        raise InputError(f"--history must name a .npz file, got {args.history!r}")
    if args.checkpoint and not long_march:
        raise InputError("--checkpoint is for the flow model (a strip-theory march takes a fraction of a second)")
    wall = time.perf_counter()
    extra = {}
    if args.model == "rom":
        rom = build_rom(args, case)
        run = rom_lco(rom, args.scheme, args.dt, args.t_end, args.window, args.alpha0)
        extra = {"basis": rom.build["basis"], "basis_at": rom.summary()["basis_at"], "rom_modes": rom.m,
                 "cubic": args.cubic}
    elif long_march:  # minutes long: progress lines (stderr) also with --json
        run = run_lco(system, args.scheme, args.dt, args.t_end, args.window, args.alpha0,
                      progress=output.march_progress, checkpoint=args.checkpoint)
    else:
        run = run_lco(system, args.scheme, args.dt, args.t_end, args.window, args.alpha0,
                      progress=None if args.json else output.march_progress, progress_every=5000)
    wall = time.perf_counter() - wall
    m = run.measure
    if args.history:
        write_history(args.history, run, {**case.record(), "model": args.model, "scheme": args.scheme, "dt": args.dt})
    if args.plot:
        from ..plots import plot_response

        plot_response(run.t, run.q[:, 1], run.q[:, 0], run.v, args.plot, case.label(), (m.t_start, m.t_end))
    if args.json:
        return output.emit_json({**m.as_dict(), **case.record(), "model": args.model, "scheme": args.scheme,
                                 "dt": args.dt, "t_end": args.t_end, "window": args.window, "alpha0": args.alpha0,
                                 "march": dict(run.march.stats), "wall_s": wall, **extra})
    output.lco_table(f"limit cycle ({case.model} {args.model}, U* = {args.ustar:g}, {case.transducer.mount}, chi "
                     f"{case.transducer.chi:g}, r {case.transducer.r:g}, beta {case.section.beta_alpha:g}, "
                     f"{args.scheme} dt {args.dt:g}, {args.t_end:g} tau, last {args.window:g}): {m.status}, "
                     f"{m.cycles} whole cycles", m, wall)
    return 0


def write_history(path: str, run, case: dict) -> None:
    """The march's history as a .npz (arrays t, xi, alpha, delta, v, power, and case: the case's
    JSON record, what `identify` reads), written atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp.npz")
    np.savez(tmp, t=run.t, xi=run.q[:, 0], alpha=run.q[:, 1], delta=run.q[:, 2], v=run.v, power=run.power,
             case=json.dumps(case))
    os.replace(tmp, path)


def cmd_modes(args) -> int:
    case = Case.from_args(args)
    system = case.system()
    # every mode of a small model; of a flow model the least damped structural ones and the
    # transducer pole (the paper's Table 1)
    ms = system.aero.eigen_analysis().mode_table(system)
    decay = system.decay_rate if case.transducer.j is not None else None
    if args.json:
        out = {"modes": [m.as_dict() for m in ms], **case.record()}
        if decay is not None:
            out["transducer_decay"] = -decay
        return output.emit_json(out)
    output.modes_table(case, ms, decay)
    return 0


def cmd_rom(args) -> int:
    case = Case.from_args(args)
    rom = build_rom(args, case)
    out = {**rom.summary(), **case.record()}
    if args.harmonic:
        full, red = rom.first_harmonic()
        out["first_harmonic"] = {"fom": full.as_dict(), "rom": red.as_dict(), "rom_error_percent": red.errors_pct(full),
                                 "flutter_cubic": rom.flutter_cubic_terms().as_dict()}
    if args.json:
        return output.emit_json(out)
    output.rom_table(out, case.model, rom.build["basis"], args.ustar)
    return 0


def cmd_project(args) -> int:
    case = Case.from_args(args)
    rom = build_rom(args, case)
    out = project_cycle(rom, args.dt, args.t_end, args.window, args.alpha0,
                        progress=output.march_progress if rom.system.aero.has_flow_states else None)
    out.update(case.record(), basis=rom.build["basis"])
    if args.json:
        return output.emit_json(out)
    output.projection_table(out, rom.build["basis"], rom.m, args.ustar)
    return 0


def cmd_study(args) -> int:
    from ..study import strip_study

    return strip_study(args.ustar, args.chi, args.r, Path(args.out))


def cmd_sweep(args) -> int:
    from ..campaign import sweep

    res = sweep(args.spec, args.out, args.jobs, args.retry_failed, args.scheduler)
    counts = {k: res[k] for k in ("total", "ran", "skipped", "ok", "failed", "code")}
    if args.json:
        output.emit_json(counts)
    else:
        print(f"sweep {args.spec}: {res['total']} cases ({res['ran']} run, {res['skipped']} done before), "
              f"{res['ok']} ok, {res['failed']} failed; {Path(args.out) / 'results.csv'}")
    if res["failed"]:
        print(f"aeroharvest: sweep: {res['failed']} of {res['total']} cases failed (their error lines in "
              f"{Path(args.out) / 'results.csv'})", file=sys.stderr)
        return 1
    return 0


def cmd_powermap(args) -> int:
    from .. import powermap as pm

    options = flow_options(args)
    if args.basis is not None and args.model != "rom":
        raise InputError("--basis is for the reduced model (--model rom)")
    if args.set:
        options["set"] = dict(args.set)
    say = (lambda line: None) if args.json else (lambda line: print(line, file=sys.stderr, flush=True))
    wall = time.perf_counter()
    res = pm.power_map(args.aero, args.mount, args.model, args.chi, args.r, args.ustar, args.out, args.jobs,
                       args.scheduler, options, args.refine, say,
                       march=None if args.basis is None else {"basis": args.basis})
    contours = None
    if args.aero != "strip":  # strip theory's map on the same grid, as white contours
        strip = {k: v for k, v in options.items() if k == "set"}
        contours = pm.power_map("strip", args.mount, "fom", res["chi"], res["r"], args.ustar,
                                Path(args.out) / "strip", args.jobs, args.scheduler, strip, 0, say)
    png = pm.plot(res, Path(args.out) / "powermap.png", contours)
    res.update(wall_s=time.perf_counter() - wall, csv=str(Path(args.out) / "powermap.csv"), plot=str(png))
    if args.json:
        output.emit_json(res)
    else:
        output.powermap_lines(res)
    if res["counts"]["failed"]:
        print(f"aeroharvest: powermap: {res['counts']['failed']} of {len(res['rows'])} cells failed (their error lines "
              f"in the stages' results.csv under {args.out})", file=sys.stderr)
        return 1
    return 0


def cmd_reproduce(args) -> int:
    from ..reproduce import reproduce

    euler = flow_options(args, ("mesh", "far_field"))
    if euler and args.aero == "strip":
        raise InputError("--mesh and --far-field are options of the flow model (--aero euler or all)")
    if "mesh" in euler:
        from euler_flow.params import MeshParams

        MeshParams.from_label(args.mesh)  # a bad mesh is refused before any case runs
    res = reproduce(args.aero, args.only, args.out, args.jobs, args.scheduler, euler,
                    say=lambda line: print(line, file=sys.stderr, flush=True))
    if args.json:
        output.emit_json(res)
    if res["failed"]:
        print(f"aeroharvest: reproduce: {res['failed']} of {res['cases']} cases failed (see {res['index']})",
              file=sys.stderr)
        return 1
    return 0


def flow_options(args, names=("mach", "mesh", "far_field")) -> dict:
    """The flow model's options the command line gave (--mach, --mesh, --far-field)."""
    return {k: getattr(args, k) for k in names if getattr(args, k) is not None}


def _test_setup(args) -> tuple[dict, object]:
    """The flow model's options and the progress sink of flutter-test and bifurcation."""
    options = flow_options(args)
    if options and args.aero == "strip":
        raise InputError("--mach, --mesh and --far-field are options of the flow model (--aero euler)")
    return options, (lambda line: None) if args.json else (lambda line: print(line, file=sys.stderr, flush=True))


def cmd_flutter_test(args) -> int:
    from .. import flutter_test as ft

    options, say = _test_setup(args)
    res = ft.flutter_test(args.aero, args.mount, args.chi, args.r, args.ustar, args.gust, args.out, args.jobs,
                          args.scheduler, options, say)
    curves = ft.eigen_curves(res) if args.aero == "strip" else None
    res["plot"] = str(ft.plot(res, Path(args.out) / "flutter_test.png", curves))
    if args.json:
        return output.emit_json(res)

    def fmt(x, pct=None):
        return "--" if x is None else f"{x:.5f}" + ("" if pct is None else f" ({pct:+.2f} %)")

    print(f"flutter test ({args.aero}, {args.mount}, chi {args.chi:g}, r {args.r:g}; "
          f"{'gust ' + res['gust'] if res['gust'] else 'free decay from alpha(0)'})")
    print(f"  {'U*':>6s}  {'lower mode: omega, zeta':<26s} {'higher mode: omega, zeta':<26s} {'margin F':>11s}")
    for p in res["points"]:
        lo, hi = p["modes"]
        print(f"  {p['ustar']:6.3f}  {lo['omega']:.5f} {lo['zeta']:+.5f}         {hi['omega']:.5f} {hi['zeta']:+.5f}"
              f"         {p['flutter_margin']:11.4e}")
    print(f"  boundary: eigen-analysis {fmt(res['ustar_f_eigen'])}; flutter margin "
          f"{fmt(res['ustar_f_margin'], res['margin_error_pct'])}; damping extrapolation "
          f"{fmt(res['ustar_f_damping'], res['damping_error_pct'])}")
    print(f"  figure: {res['plot']}")
    return 0


def cmd_bifurcation(args) -> int:
    from .. import bifurcation as bf

    options, say = _test_setup(args)
    res = bf.bifurcation(args.aero, args.mount, args.chi, args.r, args.ustar, args.out, args.jobs, args.scheduler,
                         options, say)
    res["plot"] = str(bf.plot(res, Path(args.out) / "bifurcation.png"))
    if args.json:
        return output.emit_json(res)
    print(f"bifurcation ({args.aero}, {args.mount}, chi {args.chi:g}, r {args.r:g}; {bf.T_END:g} tau from "
          f"alpha(0) = 0.01)")
    print(f"  {'U*':>6s}  {'status':<8s} {'alpha':>9s} {'xi':>9s} {'v':>9s} {'power_common':>12s}")
    for p in res["points"]:
        vals = [p[k] for k in ("alpha", "xi", "v", "power_common")]
        text = " ".join("--".rjust(9) if x is None else f"{x:9.5f}" for x in vals[:3])
        print(f"  {p['ustar']:6.3f}  {p['status']:<8s} {text} {'--' if vals[3] is None else f'{vals[3]:12.4e}'}")
    u_a, err = res["ustar_f_amplitude"], res["amplitude_error_pct"]
    e = "--" if res["ustar_f_eigen"] is None else f"{res['ustar_f_eigen']:.5f}"
    print(f"  boundary: eigen-analysis {e}; from the amplitudes (alpha^2 linear in U*) "
          + ("--" if u_a is None else f"{u_a:.5f}" + ("" if err is None else f" ({err:+.2f} %)")))
    if res["l1"] is not None:
        print(f"  first Lyapunov coefficient at the boundary {res['l1']:.4e}: "
              f"{'supercritical' if res['supercritical'] else 'not supercritical'}")
    print(f"  figure: {res['plot']}")
    return 0
