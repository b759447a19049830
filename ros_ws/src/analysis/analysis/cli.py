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
from aero_struct.integrate import MarchError
from aero_struct.params import check_ustar
from aero_struct.stability import modes as eigen_modes

from . import __version__
from .runs import AERO_MODELS, SCHEMES, flutter, run_lco, system_factory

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


def build_parser() -> Parser:
    top = Parser(prog="aeroharvest", description="Piezoelectric harvesting from the post-flutter limit cycle "
                 "of a pitch-plunge-flap aerofoil.")
    top.add_argument("--version", action="version", version=f"aeroharvest {__version__}")
    sub = top.add_subparsers(dest="command", required=True, metavar="{flutter,lco,modes,study}")

    p = sub.add_parser("flutter", help="linear flutter boundary")
    _common(p, ustar=False)
    p.add_argument("--u-range", type=finite, nargs=2, default=(3.0, 12.0), metavar=("LOW", "HIGH"),
                   help="U* scanned for the first crossing (default 3 12, step 0.1)")

    p = sub.add_parser("lco", help="march onto the limit cycle and measure it")
    _common(p, ustar=True, lco=True)
    p.add_argument("--model", choices=("fom",), default="fom", help="full model (fom)")
    p.add_argument("--scheme", choices=SCHEMES, default="bdf2")
    p.add_argument("--dt", type=finite, default=0.2, help="time step in tau (default 0.2)")
    p.add_argument("--t-end", type=finite, default=3000.0, help="length of the march (default 3000)")
    p.add_argument("--window", type=finite, default=1000.0, help="measured tail of the march (default 1000)")
    p.add_argument("--alpha0", type=finite, default=ALPHA0, help="initial pitch disturbance in rad (default 0.01)")
    p.add_argument("--plot", metavar="PNG", help="write the response (alpha, xi, v against tau) to this PNG")

    p = sub.add_parser("modes", help="eigenvalues of the coupled Jacobian with their mechanism")
    _common(p, ustar=True)

    p = sub.add_parser("study", help="the strip-theory study at the construction point (the demo)")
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
    return case


def _progress(n: int, tau: float, stats: dict) -> None:
    print(f"  march: step {n}, tau {tau:.1f}, Newton iterations {stats['newton_iterations']}, "
          f"factorisations {stats['factorisations']}", file=sys.stderr, flush=True)


def _fmt_eig(z: complex) -> str:
    return f"{z.real:+.6f} +/- {abs(z.imag):.6f}i" if z.imag != 0.0 else f"{z.real:+.6f}"


# -- commands ------------------------------------------------------------------------
def cmd_flutter(args) -> int:
    section, transducer = _section(args), _transducer(args)
    res = flutter(args.aero, section, transducer, tuple(args.u_range))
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
    system = system_factory(args.aero, section, transducer)(check_ustar(args.ustar))
    wall = time.perf_counter()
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
               "march": {k: v for k, v in run.march.stats.items()}, "wall_s": wall}
        print(json.dumps(out))
        return 0
    print(f"limit cycle ({args.aero} {args.model}, U* = {args.ustar:g}, {transducer.mount}, chi {transducer.chi:g}, "
          f"r {transducer.r:g}, beta {section.beta_alpha:g}, {args.scheme} dt {args.dt:g}, {args.t_end:g} tau, "
          f"last {args.window:g}): {m.status}, {m.cycles} whole cycles")
    rows = [("alpha [rad]", m.alpha), ("xi", m.xi), ("delta [rad]", m.delta), ("v", m.v),
            ("<p> own reference", m.power), ("<p> common reference", m.power_common), ("period", m.period),
            ("xi/alpha amplitude ratio", m.ratio_xi_alpha), ("phase of xi on alpha [deg]", m.phase_xi_alpha_deg),
            ("max |alpha| over the record", m.alpha_max_record)]
    for name, val in rows:
        print(f"  {name:<28s} {val:.6g}")
    print(f"  wall time {wall:.2f} s", file=sys.stderr)
    return 0


def cmd_modes(args) -> int:
    section, transducer = _section(args), _transducer(args)
    system = system_factory(args.aero, section, transducer)(check_ustar(args.ustar))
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


def cmd_study(args) -> int:
    from .study import strip_study

    return strip_study(args.ustar, args.chi, args.r, Path(args.out))


COMMANDS = {"flutter": cmd_flutter, "lco": cmd_lco, "modes": cmd_modes, "study": cmd_study}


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
