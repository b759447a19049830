"""The `aeroharvest` command line.

  aeroharvest flutter --aero strip --mount {none,plunge,pitch,flap} [--chi X --r X] [--set N=V ...] [--json]
  aeroharvest lco     --aero strip --model fom --ustar U --mount M --chi X --r X [--beta B]
                      [--scheme {bdf2,heun}] [--dt DT] [--t-end T] [--window W] [--set ...] [--json]
  aeroharvest modes   --aero strip --ustar U --mount M --chi X --r X [--set ...] [--json]
  aeroharvest study   [--ustar U --chi X --r X] [--out DIR]

Bad input exits with code 2 and one line on stderr; a march that fails exits 1.
Tables and JSON go to stdout, progress lines to stderr.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import fields
from pathlib import Path

import aero_struct
from aero_struct import ALPHA0, MOUNTS, InputError, SectionParams, Transducer
from aero_struct.cosim import ACCELERATIONS, COUPLINGS
from aero_struct.cycles import COMPARED
from aero_struct.integrate import MarchError
from aero_struct.params import check_ustar
from aero_struct.stability import modes as eigen_modes
from euler_flow.registry import AERO_MODELS
from harvester_rom.model import CUBICS

from . import __version__
from .runs import SCHEMES, flutter, march_steps, rom_lco, run_lco, system_factory

PAPER = {"ustar": 7.0, "mount": "plunge", "chi": 0.2, "r": 1.0, "beta": 100.0}
SET_NAMES = tuple(f.name for f in fields(SectionParams))


class Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        sys.stderr.write(f"aeroharvest: error: {message}\n")
        raise SystemExit(2)


def finite(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return x


def assignment(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep:
        raise argparse.ArgumentTypeError(f"--set expects NAME=VALUE, got {text!r}")
    if name not in SET_NAMES:
        raise argparse.ArgumentTypeError(f"unknown parameter {name!r} in --set; known: {', '.join(SET_NAMES)}")
    return name, finite(value)


def _common(p: argparse.ArgumentParser, ustar: bool, lco: bool = False) -> None:
    p.add_argument("--aero", choices=AERO_MODELS, default="strip", help="aerodynamic model (default strip)")
    p.add_argument("--mach", type=finite, default=None, help="euler: Mach number (default 0.10)")
    p.add_argument("--mesh", default=None, metavar="NIxNJ",
                   help="euler: NI cells around, NJ node rings (default 96x32, the paper's mesh); "
                        "NIxNJ:far=H sets the far-field cell height H in b (default square cells)")
    if ustar:
        p.add_argument("--ustar", type=finite, default=PAPER["ustar"], help="reduced velocity U* (default 7.0)")
    p.add_argument("--mount", choices=tuple(MOUNTS), default=PAPER["mount"] if ustar else "none",
                   help="freedom carrying the transducer")
    p.add_argument("--chi", type=finite, default=PAPER["chi"], help="coupling chi (default 0.2)")
    p.add_argument("--r", type=finite, default=PAPER["r"], help="load resistance r = R C_p omega_alpha (default 1.0)")
    p.add_argument("--set", type=assignment, action="append", default=[], metavar="NAME=VALUE",
                   help="override a section parameter: " + ", ".join(SET_NAMES))
    if lco:
        p.add_argument("--beta", type=finite, default=None, help="cubic pitch spring beta_alpha (default 100)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")


def _basis_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--basis", default="paper", help="reduced basis: paper, +flap, +electrical, +lag, +all, pairs:N")
    p.add_argument("--basis-at", type=finite, default=None, metavar="U0",
                   help="U* of the eigenvectors (default: the march velocity); operators at the march U*")


def _cubic_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--cubic", choices=CUBICS, default="residual",
                   help="reduced cubic: residual (differences of F, the paper's method; default) or spring (the "
                        "cubic spring's part alone, B_r = 0: what the flow's own cubic terms do)")


def build_parser() -> Parser:
    top = Parser(prog="aeroharvest", description="Piezoelectric harvesting from the post-flutter limit cycle "
                 "of a pitch-plunge-flap aerofoil.")
    top.add_argument("--version", action="version", version=f"aeroharvest {__version__}")
    sub = top.add_subparsers(dest="command", required=True, metavar="{flutter,lco,modes,rom,project,cosim,compare,report,replay,study}")

    p = sub.add_parser("flutter", help="linear flutter boundary")
    _common(p, ustar=False)
    p.add_argument("--u-range", type=finite, nargs=2, default=None, metavar=("LOW", "HIGH"),
                   help="U* scanned for the first crossing (default: strip 3 12 in steps of 0.1, "
                        "euler 5.5 10 in steps of 0.5)")

    p = sub.add_parser("lco", help="march onto the limit cycle and measure it")
    _common(p, ustar=True, lco=True)
    p.add_argument("--model", choices=("fom", "rom"), default="fom", help="full model (fom) or reduced model (rom)")
    _basis_options(p)
    _cubic_option(p)
    p.add_argument("--scheme", choices=SCHEMES, default="bdf2")
    p.add_argument("--dt", type=finite, default=0.2, help="time step in tau (default 0.2)")
    p.add_argument("--t-end", type=finite, default=3000.0, help="length of the march (default 3000)")
    p.add_argument("--window", type=finite, default=1000.0, help="measured tail of the march (default 1000)")
    p.add_argument("--alpha0", type=finite, default=ALPHA0, help="initial pitch disturbance in rad (default 0.01)")
    p.add_argument("--plot", metavar="PNG", help="write the response (alpha, xi, v against tau) to this PNG")
    p.add_argument("--checkpoint", metavar="FILE", default=None,
                   help="euler: checkpoint file (both BDF2 levels) written every 500 steps; an existing one of "
                        "the same case is continued")

    p = sub.add_parser("rom", help="build the reduced model and report its modes and tensors")
    _common(p, ustar=True, lco=True)
    _basis_options(p)
    _cubic_option(p)
    p.add_argument("--harmonic", action="store_true",
                   help="also the first-harmonic cycle of the cubic spring on the full model and on the basis, and "
                        "the flutter pair's cubic split into direct and slaved quadratic terms (no march; euler: "
                        "one complex factorisation per frequency, about 20 s on 96x32)")

    p = sub.add_parser("project", help="project the full model's settled cycle onto a basis (what it can represent)")
    _common(p, ustar=True, lco=True)
    _basis_options(p)
    _cubic_option(p)
    p.add_argument("--dt", type=finite, default=0.2)
    p.add_argument("--t-end", type=finite, default=3000.0)
    p.add_argument("--window", type=finite, default=1000.0)
    p.add_argument("--alpha0", type=finite, default=ALPHA0)

    p = sub.add_parser("modes", help="eigenvalues of the coupled Jacobian with their mechanism")
    _common(p, ustar=True)

    p = sub.add_parser("cosim", help="distributed co-simulation over ROS 2 (structure, flow, recorder)")
    _common(p, ustar=True, lco=True)
    p.add_argument("--dt", type=finite, default=0.2, help="window = BDF2 step in tau (default 0.2)")
    p.add_argument("--t-end", type=finite, default=3000.0, help="length of the run (default 3000)")
    p.add_argument("--window", type=finite, default=1000.0, help="measured tail for the summary (default 1000)")
    p.add_argument("--alpha0", type=finite, default=ALPHA0, help="initial pitch disturbance in rad (default 0.01)")
    p.add_argument("--coupling", choices=COUPLINGS, default="implicit")
    p.add_argument("--accel", choices=ACCELERATIONS, default="iqn-ils", help="interface acceleration (implicit)")
    p.add_argument("--tol", type=finite, default=1e-10, help="interface residual tolerance (default 1e-10)")
    p.add_argument("--max-iterations", type=int, default=50, help="coupling iterations per window (default 50)")
    p.add_argument("--peer-timeout", type=finite, default=10.0, help="seconds a node waits for its peer (default 10)")
    p.add_argument("--bag", required=True, metavar="DIR", help="run folder: params/, logs/, bag/, run.json")
    p.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: the environment's, else random)")
    p.add_argument("--twin", choices=("off", "free", "assimilate"), default="off",
                   help="run rom_node, the reduced model, live beside the full model")
    p.add_argument("--twin-every", type=int, default=10, help="assimilate: re-project every N windows (default 10)")
    _basis_options(p)

    p = sub.add_parser("compare", help="the twin against the full model, from a recording")
    p.add_argument("dir", metavar="DIR", help="run folder of aeroharvest cosim --twin, or its bag/ directory")
    p.add_argument("--window", type=finite, default=None, help="measured tail (default 1000, or the whole run)")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("report", help="limit cycle, power and coupling statistics from a recording")
    p.add_argument("dir", metavar="DIR", help="run folder of aeroharvest cosim, or its bag/ directory")
    p.add_argument("--window", type=finite, default=None, help="measured tail (default 1000, or the whole run)")
    p.add_argument("--plot", metavar="PNG", default=None, help="response PNG (default DIR/report.png)")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("replay", help="republish a recording with /clock in sim time")
    p.add_argument("dir", metavar="DIR", help="run folder of aeroharvest cosim, or its bag/ directory")
    p.add_argument("--rate", type=finite, default=None, help="sim time (tau) per wall second (default: as fast as possible)")
    p.add_argument("--topics", nargs="+", default=None, help="only these topics (default all)")
    p.add_argument("--domain-id", type=int, default=None)

    p = sub.add_parser("study", help="the strip-theory study at the construction point")
    p.add_argument("--ustar", type=finite, default=PAPER["ustar"])
    p.add_argument("--chi", type=finite, default=PAPER["chi"])
    p.add_argument("--r", type=finite, default=PAPER["r"])
    p.add_argument("--out", default="results", help="folder for the PNG and JSON (default results)")
    return top


# -- helpers -------------------------------------------------------------------------
def _section(args) -> SectionParams:
    values = dict(args.set)
    beta = getattr(args, "beta", None)
    if beta is not None:
        if "beta_alpha" in values and values["beta_alpha"] != beta:
            raise InputError("--beta and --set beta_alpha disagree")
        values["beta_alpha"] = beta
    return SectionParams().with_values(**values)


def _aero_options(args) -> dict:
    """--mach and --mesh for the flow model (strip theory takes none: the registry refuses them)."""
    opts = {k: getattr(args, k, None) for k in ("mach", "mesh")}  # None: unset (euler_flow.registry.make_aero)
    if args.aero == "euler" and not (getattr(args, "json", False)):
        opts["progress"] = lambda it, res, cfl: print(f"  euler steady state: Newton iteration {it}, residual "
                                                      f"{res:.2e} of the initial, CFL {cfl:.3g}", file=sys.stderr,
                                                      flush=True)
    return opts


def _transducer(args) -> Transducer:
    """The transducer of the case; chi and r are validated even where the mounting is none."""
    return Transducer(args.mount, args.chi, args.r)


def _case(args, section: SectionParams, transducer: Transducer) -> dict:
    case = {"aero": args.aero, "mount": transducer.mount,
            "chi": transducer.chi if transducer.j is not None else None,
            "r": transducer.r if transducer.j is not None else None,
            "section": section.as_dict(), "version": __version__, "aero_struct_version": aero_struct.__version__}
    if hasattr(args, "ustar"):
        case["ustar"] = args.ustar
    if args.aero == "euler":
        from euler_flow.registry import EULER_DEFAULTS

        case.update({k: getattr(args, k) if getattr(args, k) is not None else v for k, v in EULER_DEFAULTS.items()})
    return case


def _progress(n: int, tau: float, stats: dict) -> None:
    res = f", BDF2 residual {stats['residual']:.2e}" if "residual" in stats else ""
    wall = f", {stats['wall_s']:.1f} s" if "wall_s" in stats else ""
    print(f"  march: step {n}, tau {tau:.1f}, Newton iterations {stats['newton_iterations']}, "
          f"factorisations {stats['factorisations']}{res}{wall}", file=sys.stderr, flush=True)


def _fmt_eig(z: complex) -> str:
    return f"{z.real:+.6f} +/- {abs(z.imag):.6f}i" if z.imag != 0.0 else f"{z.real:+.6f}"


# -- commands ------------------------------------------------------------------------
def cmd_flutter(args) -> int:
    section, transducer = _section(args), _transducer(args)
    res = flutter(args.aero, section, transducer, args.u_range, **_aero_options(args))
    if args.json:
        print(json.dumps({**res.as_dict(), **_case(args, section, transducer)}))
    elif res.ustar_f is None:
        print(f"no flutter boundary found: {res.message}")
    else:
        tag = "no transducer" if transducer.j is None else \
            f"{transducer.mount} mounting, chi {transducer.chi:g}, r {transducer.r:g}"
        print(f"flutter ({args.aero}, {tag}): U*_F = {res.ustar_f:.6f}, omega_F = {res.omega_f:.6f} per unit tau "
              f"({res.spectra} spectra)")
    return 0 if res.ustar_f is not None else 1


def cmd_lco(args) -> int:
    section, transducer = _section(args), _transducer(args)
    if args.checkpoint and args.aero != "euler":
        raise InputError("--checkpoint is for the euler model (a strip-theory march takes about a second)")
    if args.cubic != "residual" and args.model != "rom":
        raise InputError("--cubic is for the reduced model (--model rom)")
    system_at = system_factory(args.aero, section, transducer, **_aero_options(args))
    system = system_at(check_ustar(args.ustar))
    wall = time.perf_counter()
    extra = {}
    if args.model == "rom":
        rom = _build_rom(args, system_at)
        run = rom_lco(rom, args.scheme, args.dt, args.t_end, args.window, args.alpha0)
        extra = {"basis": args.basis, "basis_at": rom.summary()["basis_at"], "rom_modes": rom.m, "cubic": args.cubic}
    elif args.aero == "euler":
        # minutes long: progress lines (stderr) also with --json
        run = run_lco(system, args.scheme, args.dt, args.t_end, args.window, args.alpha0,
                      progress=_progress, checkpoint=args.checkpoint)
    else:
        run = run_lco(system, args.scheme, args.dt, args.t_end, args.window, args.alpha0,
                      progress=None if args.json else _progress, progress_every=5000)
    wall = time.perf_counter() - wall
    m = run.measure
    if args.plot:
        from .plots import plot_response

        plot_response(run.t, run.q[:, 1], run.q[:, 0], run.v, args.plot,
                      f"{args.aero}, U* = {args.ustar:g}, {transducer.mount}, chi {transducer.chi:g}, r {transducer.r:g}",
                      (m.t_start, m.t_end))
    if args.json:
        out = {**m.as_dict(), **_case(args, section, transducer), "model": args.model, "scheme": args.scheme,
               "dt": args.dt, "t_end": args.t_end, "window": args.window, "alpha0": args.alpha0,
               "march": {k: v for k, v in run.march.stats.items()}, "wall_s": wall, **extra}
        print(json.dumps(out))
        return 0
    print(f"limit cycle ({args.aero} {args.model}, U* = {args.ustar:g}, {transducer.mount}, chi {transducer.chi:g}, "
          f"r {transducer.r:g}, beta {section.beta_alpha:g}, {args.scheme} dt {args.dt:g}, {args.t_end:g} tau, "
          f"last {args.window:g}): {m.status}, {m.cycles} whole cycles")
    for name, key in LCO_ROWS + (("max |alpha| over the record", "alpha_max_record"),):
        print(f"  {name:<28s} {getattr(m, key):.6g}")
    print(f"  wall time {wall:.2f} s", file=sys.stderr)
    return 0


def cmd_modes(args) -> int:
    section, transducer = _section(args), _transducer(args)
    system = system_factory(args.aero, section, transducer, **_aero_options(args))(check_ustar(args.ustar))
    if args.aero == "euler":
        from euler_flow.eigen import mode_table

        ms = mode_table(system)  # the least damped structural modes and the transducer pole (Table 1)
    else:
        ms = eigen_modes(system)
    if args.json:
        out = {"modes": [m.as_dict() for m in ms], **_case(args, section, transducer)}
        if transducer.j is not None:
            out["transducer_decay"] = -system.lam
        print(json.dumps(out))
        return 0
    print(f"modes ({args.aero}, U* = {args.ustar:g}, {transducer.mount}, chi {transducer.chi:g}, r {transducer.r:g}); "
          f"shares of plunge/pitch/flap in the structural part")
    print(f"  {'eigenvalue':<26s} {'type':<5s} {'kind':<12s} plunge  pitch   flap")
    for m in ms:
        print(f"  {_fmt_eig(m.eigenvalue):<26s} {m.type:<5s} {m.kind:<12s} {m.shares[0]:.3f}   {m.shares[1]:.3f}   "
              f"{m.shares[2]:.3f}")
    if transducer.j is not None:
        print(f"  (-1/(U* r) = {-system.lam:+.6f})")
    return 0


def _build_rom(args, system_at):
    from harvester_rom import build_rom

    basis_at = None if args.basis_at is None else check_ustar(args.basis_at)
    return build_rom(system_at, check_ustar(args.ustar), basis=args.basis, basis_at=basis_at, cubic=args.cubic)


def cmd_rom(args) -> int:
    section, transducer = _section(args), _transducer(args)
    rom = _build_rom(args, system_factory(args.aero, section, transducer, **_aero_options(args)))
    out = {**rom.summary(), **_case(args, section, transducer)}
    if args.harmonic:
        full, red = rom.first_harmonic()
        out["first_harmonic"] = {"fom": full.as_dict(), "rom": red.as_dict(), "rom_error_percent": red.errors_pct(full),
                                 "flutter_cubic": rom.flutter_cubic_terms().as_dict()}
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"reduced model ({args.aero}, basis {args.basis} at U* = {out['basis_at']:g}, operators at U* = "
          f"{args.ustar:g}): {out['m']} coordinates, built in {1e3 * out['build_s']:.1f} ms")
    print(f"  biorthonormality error {out['biorthonormality_error']:.2e}, max|B_r|/max|C_r| {out['b_over_c']:.2e}")
    print(f"  {'role':<12s} {'eigenvalue':<26s} {'type':<5s} plunge  pitch   flap")
    for mode in out["modes"]:
        z = complex(mode["real"], mode["imag"])
        sh = mode["shares"]
        print(f"  {mode['role']:<12s} {_fmt_eig(z):<26s} {mode['type']:<5s} {sh['plunge']:.3f}   {sh['pitch']:.3f}"
              f"   {sh['flap']:.3f}")
    if args.harmonic:
        h = out["first_harmonic"]
        print("  first-harmonic cycle of the cubic spring (no march); the basis's difference in percent")
        print(f"  {'quantity':<24s} {'full model':>12s} {'basis':>12s} {'difference':>11s}")
        for label, key in (row for row in LCO_ROWS if row[1] != "power_common"):
            print(f"  {label:<24s} {h['fom'][key]:12.6g} {h['rom'][key]:12.6g} {h['rom_error_percent'][key]:+11.2f}")
        c = {k: complex(*v) for k, v in h["flutter_cubic"].items()}
        print(f"  cubic of the flutter pair on the full model (psi^H ...): direct {c['direct']:.4e} (spring "
              f"{c['spring']:.4e}, flow {c['flow']:.4e}); slaved quadratic, not in the ROM, {c['slaved']:.4e} = "
              f"{c['slaved_over_flow']:.3f} x flow")
    return 0


def cmd_project(args) -> int:
    from .runs import project_cycle

    section, transducer = _section(args), _transducer(args)
    rom = _build_rom(args, system_factory(args.aero, section, transducer, **_aero_options(args)))
    out = project_cycle(rom, args.dt, args.t_end, args.window, args.alpha0,
                        progress=_progress if args.aero == "euler" else None)
    out.update(_case(args, section, transducer), basis=args.basis)
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"projection of the full model's cycle onto the basis {args.basis} ({rom.m} coordinates), U* = "
          f"{args.ustar:g}; differences from the full model in percent (the phase in degrees)")
    print(f"  {'quantity':<24s} {'full model':>12s} {'projected':>11s} {'reduced march':>14s}")
    for key in COMPARED:
        print(f"  {key:<24s} {out['fom'][key]:12.6g} {out['projected_error_percent'][key]:+11.2f} "
              f"{out['rom_error_percent'][key]:+14.2f}")
    return 0


LCO_ROWS = (("alpha [rad]", "alpha"), ("xi", "xi"), ("delta [rad]", "delta"), ("v", "v"),
            ("<p> own reference", "power"), ("<p> common reference", "power_common"), ("period", "period"),
            ("xi/alpha amplitude ratio", "ratio_xi_alpha"), ("phase of xi on alpha [deg]", "phase_xi_alpha_deg"))


def _print_report(res: dict) -> None:
    print(f"  windows {res['windows']} of {res['windows_expected']}"
          f"{'' if res['complete'] else ' (incomplete)'}, gaps {res['gaps']}, coupling iterations mean "
          f"{res['coupling_iterations_mean']:.3f} max {res['coupling_iterations_max']}, "
          f"interface residual max {res['interface_residual_max']:.2e}")
    if "wall_per_window_s" in res:
        print(f"  wall time per window {1e3 * res['wall_per_window_s']:.3f} ms, "
              f"round trip median {1e3 * res['round_trip_median_s']:.3f} ms")
    print(f"  limit cycle over the last {res['window']:g}: {res['status']}, {res['cycles']} whole cycles")
    for name, key in LCO_ROWS:
        print(f"  {name:<28s} {res[key]:.6g}")


def cmd_cosim(args) -> int:
    from aero_struct.nodes.runtime import domain_from_env
    from aero_struct.nodes.structure_node import StructureConfig
    from euler_flow.nodes.flow_node import FlowConfig

    from .launch import launch
    from .report import analyse

    section, transducer = _section(args), _transducer(args)
    check_ustar(args.ustar)
    march_steps(args.dt, args.t_end, args.window)
    domain_from_env(args.domain_id)
    scfg = StructureConfig(ustar=args.ustar, mount=transducer.mount, chi=transducer.chi, r=transducer.r,
                           section=section.as_dict(), dt=args.dt, t_end=args.t_end, alpha0=args.alpha0,
                           coupling=args.coupling, accel=args.accel, tol=args.tol,
                           max_iterations=args.max_iterations, peer_timeout=args.peer_timeout, wait_ready=("recorder",))
    fcfg = FlowConfig(aero=args.aero, section=section.as_dict(), dt=args.dt, peer_timeout=args.peer_timeout,
                      mach=args.mach, mesh=args.mesh)
    twin = None
    if args.twin != "off":
        from harvester_rom.nodes.rom_node import RomConfig

        twin = RomConfig(aero=args.aero, mach=args.mach, mesh=args.mesh, ustar=args.ustar, mount=transducer.mount,
                         chi=transducer.chi, r=transducer.r, section=section.as_dict(), dt=args.dt, t_end=args.t_end, alpha0=args.alpha0,
                         basis=args.basis, basis_at=args.basis_at, mode=args.twin, every=args.twin_every,
                         peer_timeout=args.peer_timeout)
    run_dir = Path(args.bag)
    if not args.json:
        print(f"co-simulation ({args.aero}, U* = {args.ustar:g}, {transducer.mount}, chi {transducer.chi:g}, "
              f"r {transducer.r:g}, {args.coupling} coupling) in {run_dir}", file=sys.stderr, flush=True)
    record = launch(run_dir, scfg, fcfg, args.domain_id, quiet=args.json, command=sys.argv, twin=twin)
    if record["status"] != "ok":
        fail = record["failure"]
        why = f"{fail['node']}: {fail['cause']}" if fail else record["status"]
        print(f"aeroharvest: cosim failed: {why} (recording and logs in {run_dir})", file=sys.stderr)
        return 1
    res = analyse(run_dir, args.window)
    res["run"] = {"wall_s": record["wall_s"], "domain_id": record["domain_id"],
                  "nodes": {k: {"pid": v["pid"], "exit_code": v["exit_code"]} for k, v in record["nodes"].items()}}
    if args.json:
        print(json.dumps(res))
    else:
        print(f"co-simulation finished in {record['wall_s']:.1f} s; from the recording {run_dir / 'bag'}:")
        _print_report(res)
    return 0


def cmd_compare(args) -> int:
    from .report import bag_dir, compare

    try:
        res = compare(bag_dir(args.dir), args.window)
    except (FileNotFoundError, ValueError) as err:
        raise InputError(str(err)) from None
    if args.json:
        print(json.dumps(res))
        return 0
    print(f"twin ({res['mode']}, basis {res['basis']}) against the full model, from the recording "
          f"(last {res['window']:g}; twin windows {res['twin_windows']} of {res['windows']}, max lag "
          f"{res['max_lag_windows']} windows)")
    print(f"  {'quantity':<24s} {'full model':>12s} {'twin':>12s} {'difference':>11s}")
    for key in COMPARED:
        unit = " deg" if key == "phase_xi_alpha_deg" else " %"
        print(f"  {key:<24s} {res['fom'][key]:12.6g} {res['rom'][key]:12.6g} {res['difference'][key]:+10.2f}{unit}")
    return 0


def cmd_report(args) -> int:
    from .report import analyse, bag_dir, plot

    try:
        bdir = bag_dir(args.dir)
        res = analyse(bdir, args.window)
    except (FileNotFoundError, ValueError) as err:
        raise InputError(str(err)) from None
    png = Path(args.plot) if args.plot else bdir.parent / "report.png"
    plot(bdir, png, args.window)
    res["plot"] = str(png)
    if args.json:
        print(json.dumps(res))
    else:
        print(f"recording {bdir}:")
        _print_report(res)
        print(f"  response plot {png}")
    return 0


def cmd_replay(args) -> int:
    from .report import bag_dir

    try:
        bdir = bag_dir(args.dir)
    except FileNotFoundError as err:
        raise InputError(str(err)) from None
    if args.rate is not None and args.rate <= 0.0:
        raise InputError(f"--rate must be > 0, got {args.rate:g}")
    from .replay import replay

    n = replay(bdir, rate=args.rate, topics=args.topics, domain_id=args.domain_id)
    print(f"replayed {n} messages from {bdir}", file=sys.stderr)
    return 0


def cmd_study(args) -> int:
    from .study import strip_study

    return strip_study(args.ustar, args.chi, args.r, Path(args.out))


COMMANDS = {"flutter": cmd_flutter, "lco": cmd_lco, "modes": cmd_modes, "rom": cmd_rom, "project": cmd_project,
            "cosim": cmd_cosim, "compare": cmd_compare, "report": cmd_report,
            "replay": cmd_replay, "study": cmd_study}


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except InputError as err:
        print(f"aeroharvest: error: {err}", file=sys.stderr)
        return 2
    except MarchError as err:
        print(f"aeroharvest: march failed: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("aeroharvest: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
