"""The parser of the `aeroharvest` command line: one sub-parser per command, its options with the
paper's defaults, and argparse errors as one line with exit code 2."""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import fields

from aero_struct import ALPHA0, MOUNTS, SectionParams
from aero_struct.cosim import ACCELERATIONS, COUPLINGS
from aero_struct.integrate import SCHEMES
from euler_flow.params import FAR_FIELDS
from euler_flow.registry import AERO_MODELS
from harvester_rom.tensors import CUBICS

from .. import __version__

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
                        "suffixes :radius=R (far-field radius in b, default 40), :first=H (wall cell height in b, "
                        "default 0.1024/NJ) and :far=H (far-field cell height in b, default square cells)")
    p.add_argument("--far-field", choices=FAR_FIELDS, default=None,
                   help="euler: far-field reference state: wake (default: plus the bound vortex and its shed "
                        "wake, independent of the radius), freestream, or vortex (plus the point vortex of the "
                        "circulation); docs/euler_model.md")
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
    p.add_argument("--basis", default="auto", help="reduced basis: auto (default: paper, or forced on the flow model's "
                   "wake far field), paper, +flap, +electrical, +lag, +all, pairs:N, forced, forced:harmonic "
                   "(docs/rom_method.md)")
    p.add_argument("--basis-at", type=finite, default=None, metavar="U0",
                   help="U* of the eigenvectors (default: the march velocity); operators at the march U*")


def _cubic_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--cubic", choices=CUBICS, default="residual",
                   help="reduced cubic: residual (differences of F, the paper's method; default) or spring (the "
                        "cubic spring's part alone, B_r = 0: what the flow's own cubic terms do)")


def _gust_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--gust", metavar="SPEC", default=None,
                   help="full model: drive the section with a gust w_G/U, e.g. "
                        "1-cos:amp=0.01,length=20,start=10, sine:amp=A,k=K[,start,stop], step:amp=A[,start], "
                        "dryden:sigma=S,scale=L,seed=N or vonkarman:... (lengths in semichords; docs/strip_theory.md)")


def _test_options(p: argparse.ArgumentParser, ustar_help: str, out_help: str) -> None:
    """The options of flutter-test and bifurcation: the model, the case, the U* of the runs, the campaign."""
    p.add_argument("--aero", choices=AERO_MODELS, default="strip", help="aerodynamic model (default strip)")
    p.add_argument("--mach", type=finite, default=None, help="euler: Mach number (default 0.10)")
    p.add_argument("--mesh", default=None, metavar="NIxNJ", help="euler: the mesh label (default 96x32)")
    p.add_argument("--far-field", choices=FAR_FIELDS, default=None, help="euler: far-field reference state")
    p.add_argument("--mount", choices=tuple(MOUNTS), default=PAPER["mount"], help="freedom carrying the transducer")
    p.add_argument("--chi", type=finite, default=PAPER["chi"], help="coupling chi (default 0.2)")
    p.add_argument("--r", type=finite, default=PAPER["r"], help="load resistance (default 1.0)")
    p.add_argument("--ustar", type=finite, nargs="+", required=True, metavar="U", help=ustar_help)
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default the number of cores)")
    p.add_argument("--scheduler", metavar="ADDR", default=None, help="a running Dask scheduler")
    p.add_argument("--out", required=True, metavar="DIR", help=out_help)
    p.add_argument("--json", action="store_true")


def build_parser() -> Parser:
    top = Parser(prog="aeroharvest", description="Piezoelectric harvesting from the post-flutter limit cycle "
                 "of a pitch-plunge-flap aerofoil.")
    top.add_argument("--version", action="version", version=f"aeroharvest {__version__}")
    sub = top.add_subparsers(dest="command", required=True)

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
    p.add_argument("--history", metavar="NPZ",
                   help="write the history (t, xi, alpha, delta, v, power and the case) to this .npz")
    _gust_option(p)
    p.add_argument("--checkpoint", metavar="FILE", default=None,
                   help="flow model: checkpoint file (both BDF2 levels) written every 500 steps; an existing one of "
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
    p.add_argument("--t-end", type=finite, default=None,
                   help="length of the run (default 3000; with --resume the run's own)")
    p.add_argument("--window", type=finite, default=1000.0, help="measured tail for the summary (default 1000)")
    p.add_argument("--alpha0", type=finite, default=ALPHA0, help="initial pitch disturbance in rad (default 0.01)")
    _gust_option(p)
    p.add_argument("--coupling", choices=COUPLINGS, default="implicit")
    p.add_argument("--accel", choices=ACCELERATIONS, default="newton",
                   help="implicit coupling: interface Newton with the flow's Jacobian (default), or the "
                        "fixed point plain, Aitken-relaxed or IQN-ILS-accelerated")
    p.add_argument("--tol", type=finite, default=None,
                   help="interface residual tolerance (default 1e-10; with --accel newton the loads' predicted "
                        "change, default 1e-5)")
    p.add_argument("--max-iterations", type=int, default=50, help="coupling iterations per window (default 50)")
    p.add_argument("--peer-timeout", type=finite, default=10.0, help="seconds a node waits for its peer (default 10)")
    p.add_argument("--bag", metavar="DIR", help="run folder of a new run: params/, logs/, bag/, run.json ...")
    p.add_argument("--resume", metavar="DIR",
                   help="continue the run in DIR from its last checkpoint (a run that stopped, or with a later "
                        "--t-end one that finished); the case is the run's own")
    p.add_argument("--domain-id", type=int, default=None,
                   help="ROS_DOMAIN_ID (default: the environment's, else random)")
    p.add_argument("--twin", choices=("off", "free", "assimilate"), default="off",
                   help="run rom_node, the reduced model, live beside the full model")
    p.add_argument("--twin-every", type=int, default=10, help="assimilate: re-project every N windows (default 10)")
    p.add_argument("--discovery", choices=("localhost", "subnet"), default=None,
                   help="where the nodes look for each other: this host (default, unless ROS_AUTOMATIC_DISCOVERY_RANGE "
                        "says otherwise) or the local subnet, for nodes on other hosts")
    p.add_argument("--namespace", default=None, metavar="NAME",
                   help="run every node (and topic) in the ROS namespace /NAME, so that runs share a domain")
    p.add_argument("--detach", action="store_true",
                   help="start the run in a session of its own and return at once (see status, stop)")
    _basis_options(p)

    p = sub.add_parser("status", help="where a co-simulation stands: progress, expected end, each process")
    p.add_argument("dir", metavar="DIR", help="run folder of aeroharvest cosim")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("stop", help="end a running co-simulation cleanly (the recording closed)")
    p.add_argument("dir", metavar="DIR", help="run folder of aeroharvest cosim")
    p.add_argument("--timeout", type=finite, default=60.0, help="seconds to wait for the end (default 60)")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("compare", help="the twin against the full model, from a recording")
    p.add_argument("dir", metavar="DIR", help="run folder of aeroharvest cosim --twin, or its bag/ directory")
    p.add_argument("--window", type=finite, default=None, help="measured tail (default 1000, or the whole run)")
    p.add_argument("--plot", metavar="PNG", default=None,
                   help="the twin beside the full model (default DIR/compare.png)")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("report", help="limit cycle, power and coupling statistics from a recording")
    p.add_argument("dir", metavar="DIR", help="run folder of aeroharvest cosim, or its bag/ directory")
    p.add_argument("--window", type=finite, default=None, help="measured tail (default 1000, or the whole run)")
    p.add_argument("--plot", metavar="PNG", default=None, help="response PNG (default DIR/report.png)")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("identify", help="the modes of a recorded free response (ERA), beside the eigen-analysis")
    p.add_argument("dir", metavar="DIR", help="run folder of aeroharvest cosim (or its bag/), or an lco --history .npz")
    p.add_argument("--from", dest="t_from", type=finite, default=None, metavar="T0",
                   help="start of the free response in tau (default: where the gust ends, else the start)")
    p.add_argument("--to", dest="t_to", type=finite, default=None, metavar="T1", help="its end (default: the end)")
    p.add_argument("--order", type=int, default=None, help="model order (default: the singular values', at most 24)")
    p.add_argument("--noise", type=finite, default=None, metavar="SNR_DB",
                   help="add white measurement noise at this signal-to-noise ratio in dB first")
    p.add_argument("--plot", metavar="PNG", default=None, help="write the stabilisation diagram to this PNG")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("replay", help="republish a recording with /clock in sim time")
    p.add_argument("dir", metavar="DIR", help="run folder of aeroharvest cosim, or its bag/ directory")
    p.add_argument("--rate", type=finite, default=None,
                   help="sim time (tau) per wall second (default: as fast as possible)")
    p.add_argument("--topics", nargs="+", default=None, help="only these topics (default all)")
    p.add_argument("--domain-id", type=int, default=None)
    p.add_argument("--namespace", default=None, metavar="NAME", help="republish under /NAME (default: the root)")

    p = sub.add_parser("repair", help="write a finalised copy of a recording whose recorder was killed")
    p.add_argument("dir", metavar="DIR", help="run folder of aeroharvest cosim, or its bag/ directory")
    p.add_argument("out", metavar="OUT", help="the new recording directory (must not exist)")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("sweep", help="a campaign: every case of a SPEC (YAML), cached, on a process pool")
    p.add_argument("spec", metavar="SPEC", help="YAML: command, fixed options, axes (analysis/campaign.py)")
    p.add_argument("--out", required=True, metavar="DIR", help="cases/, results.csv, results.jsonl")
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default the number of cores)")
    p.add_argument("--retry-failed", action="store_true", help="run the failed cases again")
    p.add_argument("--scheduler", metavar="ADDR", default=None,
                   help="a running Dask scheduler, e.g. tcp://HOST:8786 (instead of the local pool)")
    p.add_argument("--json", action="store_true", help="the counts as JSON on stdout")

    p = sub.add_parser("powermap", help="the mean power over (chi, r): stability, limit cycles, optimum, PNG")
    p.add_argument("--aero", choices=AERO_MODELS, default="strip", help="aerodynamic model (default strip)")
    p.add_argument("--mach", type=finite, default=None, help="euler: Mach number (default 0.10)")
    p.add_argument("--mesh", default=None, metavar="NIxNJ", help="euler: the mesh label (default 96x32)")
    p.add_argument("--far-field", choices=FAR_FIELDS, default=None, help="euler: far-field reference state")
    p.add_argument("--mount", choices=("plunge", "pitch", "flap"), default="plunge")
    p.add_argument("--model", choices=("fom", "rom"), default="fom", help="full or reduced model (rebuilt per cell)")
    p.add_argument("--basis", default=None, help="--model rom: the basis (default auto: paper, or forced on the wake "
                   "far field)")
    p.add_argument("--ustar", type=finite, default=PAPER["ustar"], help="reduced velocity U* (default 7.0)")
    p.add_argument("--chi", type=finite, nargs="+", default=None,
                   help="couplings (default 0.05 0.1 0.2 0.3 0.4 0.5 0.75 1.0; flap 0.1 0.3 0.5 1.0)")
    p.add_argument("--r", type=finite, nargs="+", default=None,
                   help="load resistances (default 10^(k/4), k = -4..8; flap 10^(k/2), k = -2..4)")
    p.add_argument("--set", type=assignment, action="append", default=[], metavar="NAME=VALUE")
    p.add_argument("--refine", type=int, default=40, metavar="N",
                   help="evaluations of the continuous maximisation from the best cell (default 40; 0: none)")
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default the number of cores)")
    p.add_argument("--scheduler", metavar="ADDR", default=None, help="a running Dask scheduler")
    p.add_argument("--out", required=True, metavar="DIR", help="powermap.csv, powermap.png and the campaigns")
    p.add_argument("--json", action="store_true")

    p = sub.add_parser("flutter-test", help="the boundary predicted from identified subcritical gust responses")
    _test_options(p, "the subcritical U* of the runs", "the runs, their histories and flutter_test.png")
    p.add_argument("--gust", metavar="SPEC", default=None,
                   help="the exciting gust (default 1-cos:amp=0.01,length=20,start=10)")

    p = sub.add_parser("bifurcation", help="cycle amplitude against U* above the boundary, the boundary from it")
    _test_options(p, "the U* of the runs, above the boundary", "the runs and bifurcation.png")

    p = sub.add_parser("reproduce", help="every table and figure of the paper's results, as campaigns")
    p.add_argument("--aero", choices=("strip", "euler", "all"), default="all",
                   help="strip theory, the flow model or both (default all)")
    p.add_argument("--only", nargs="+", default=None, metavar="NAME",
                   help="only these: modes, baseline, flutter, power, lco, variants, span, shape, response")
    p.add_argument("--mesh", default=None, metavar="NIxNJ", help="euler: the mesh (default 96x32, the paper's)")
    p.add_argument("--far-field", choices=FAR_FIELDS, default=None, help="euler: far-field reference state")
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default the number of cores)")
    p.add_argument("--scheduler", metavar="ADDR", default=None, help="a running Dask scheduler")
    p.add_argument("--out", required=True, metavar="DIR", help="tables (.csv, .md), figures (.png), index.md")
    p.add_argument("--json", action="store_true", help="the files written and the counts as JSON on stdout")

    p = sub.add_parser("study", help="the strip-theory study at the construction point")
    p.add_argument("--ustar", type=finite, default=PAPER["ustar"])
    p.add_argument("--chi", type=finite, default=PAPER["chi"])
    p.add_argument("--r", type=finite, default=PAPER["r"])
    p.add_argument("--out", default="results", help="folder for the PNG and JSON (default results)")
    sub.metavar = "{" + ",".join(sub.choices) + "}"
    return top
