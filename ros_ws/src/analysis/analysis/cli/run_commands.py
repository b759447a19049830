"""The commands of the distributed run and its recordings: cosim, status, stop, report, compare,
replay, repair."""
from __future__ import annotations

import sys
from pathlib import Path

from aero_struct import InputError
from aero_struct.checks import check_ustar

from ..runs import march_steps
from . import output
from .case import Case

#: The options of cosim that --resume takes (the case is the run's own).
RESUME_OPTIONS = ("command", "resume", "t_end", "window", "domain_id", "detach", "json")


def cmd_cosim(args) -> int:
    from aero_struct.nodes.runtime import domain_from_env
    from aero_struct.nodes.structure_node import StructureConfig
    from euler_flow.nodes.flow_node import FlowConfig

    from ..launch import LaunchError, check_namespace, launch

    if args.resume is not None:
        return _resume(args)
    if args.bag is None:
        raise InputError("cosim needs --bag DIR (the folder of a new run) or --resume DIR (a run to continue)")
    args.t_end = 3000.0 if args.t_end is None else args.t_end
    case = Case.from_args(args)  # checks the model's options before anything starts
    section, transducer = case.section.as_dict(), case.transducer
    check_ustar(args.ustar)  # before any node is configured
    march_steps(args.dt, args.t_end, args.window)
    domain_from_env(args.domain_id)
    check_namespace(args.namespace)
    scfg = StructureConfig(ustar=args.ustar, mount=transducer.mount, chi=transducer.chi, r=transducer.r,
                           section=section, dt=args.dt, t_end=args.t_end, alpha0=args.alpha0,
                           coupling=args.coupling, accel=args.accel, tol=args.tol,
                           max_iterations=args.max_iterations, peer_timeout=args.peer_timeout, wait_ready=("recorder",))
    if args.gust is not None and args.twin != "off":
        raise InputError("--gust with --twin: the reduced model has no gust input (--twin off)")
    fcfg = FlowConfig(aero=args.aero, section=section, dt=args.dt, peer_timeout=args.peer_timeout,
                      mach=args.mach, mesh=args.mesh, far_field=args.far_field, gust=args.gust)
    twin = None
    if args.twin != "off":
        from harvester_rom.nodes.rom_node import RomConfig

        twin = RomConfig(aero=args.aero, mach=args.mach, mesh=args.mesh, far_field=args.far_field,
                         ustar=args.ustar, mount=transducer.mount,
                         chi=transducer.chi, r=transducer.r, section=section, dt=args.dt, t_end=args.t_end,
                         alpha0=args.alpha0, basis=args.basis, basis_at=args.basis_at, mode=args.twin,
                         every=args.twin_every, peer_timeout=args.peer_timeout)
    run_dir = Path(args.bag)
    if not args.json:
        print(f"co-simulation ({case.label()}, {args.coupling} coupling"
              f"{', twin ' + args.twin if twin is not None else ''}) in {run_dir}", file=sys.stderr, flush=True)
    try:
        record = launch(run_dir, scfg, fcfg, args.domain_id, quiet=args.json, command=sys.argv, twin=twin,
                        detach=args.detach, namespace=args.namespace, discovery=args.discovery)
    except LaunchError as err:
        print(f"aeroharvest: cosim failed: {err} (logs in {run_dir / 'logs'})", file=sys.stderr)
        return 1
    return _finished(args, run_dir, record)


def _resume(args) -> int:
    """cosim --resume DIR: the run's own case from its last checkpoint (analysis.resume)."""
    from ..launch import LaunchError
    from ..resume import resume
    from .parser import build_parser

    defaults = vars(build_parser().parse_args(["cosim", "--resume", args.resume]))
    given = [k for k, v in vars(args).items() if k not in RESUME_OPTIONS and defaults.get(k) != v]
    if given:
        raise InputError(f"--resume continues the run's own case: --{given[0].replace('_', '-')} cannot be given with "
                         "it (only --t-end, --window, --domain-id, --detach, --json)")
    run_dir = Path(args.resume)
    if not args.json:
        print(f"co-simulation resumed in {run_dir}", file=sys.stderr, flush=True)
    try:
        record = resume(run_dir, args.t_end, args.domain_id, quiet=args.json, command=sys.argv, detach=args.detach)
    except LaunchError as err:
        print(f"aeroharvest: cosim failed: {err} (logs in {run_dir / 'logs'})", file=sys.stderr)
        return 1
    return _finished(args, run_dir, record)


def _finished(args, run_dir: Path, record: dict) -> int:
    """The end of cosim: the detached run's line, the failure's, or the recording's summary."""
    from ..report import analyse

    if args.detach:
        if args.json:
            return output.emit_json(record)
        print(f"co-simulation started in {run_dir} (launcher pid {record['launcher']['pid']}, detached); "
              f"follow it with: aeroharvest status {run_dir}; end it with: aeroharvest stop {run_dir}")
        return 0
    if record["status"] != "ok":
        fail = record["failure"]
        why = f"{fail['node']}: {fail['cause']}" if fail else record["status"]
        print(f"aeroharvest: cosim failed: {why} (recording and logs in {run_dir})", file=sys.stderr)
        return 1
    res = analyse(run_dir, args.window)
    res["run"] = {"wall_s": record["wall_s"], "domain_id": record["domain_id"],
                  "nodes": {k: {"pid": v["pid"], "exit_code": v["exit_code"]} for k, v in record["nodes"].items()}}
    if args.json:
        return output.emit_json(res)
    print(f"co-simulation finished in {record['wall_s']:.1f} s; from the recording {run_dir / 'bag'}:")
    output.report_table(res)
    return 0


def cmd_status(args) -> int:
    from ..runstate import run_state

    st = run_state(Path(args.dir))
    if args.json:
        return output.emit_json(st)
    output.status_lines(st)
    return 0


def cmd_stop(args) -> int:
    from ..runstate import stop_run

    st = stop_run(Path(args.dir), args.timeout)
    if args.json:
        output.emit_json(st)
    else:
        output.status_lines(st)
    if st["status"] == "running":
        print(f"aeroharvest: stop: the run in {args.dir} did not end within {args.timeout:g} s", file=sys.stderr)
        return 1
    return 0


def _recording(path: str) -> Path:
    """The recording directory of a run folder (or the recording itself); one line if there is none."""
    from ..report import bag_dir

    try:
        return bag_dir(path)
    except FileNotFoundError as err:
        raise InputError(str(err)) from None


def _measured(args, measure, draw, png_name: str):
    """(bag dir, PNG, result) of measure(recording, window), drawn by draw(recording, png, result)
    to --plot or DIR/png_name."""
    from ..report import RunRecording

    bdir = _recording(args.dir)
    run = RunRecording(bdir)
    try:
        res = measure(run, args.window)
    except ValueError as err:  # an InputError (a recording that cannot be read) passes as it is
        raise InputError(str(err)) from None
    png = Path(args.plot) if args.plot else bdir.parent / png_name
    draw(run, png, res)
    res["plot"] = str(png)
    return bdir, png, res


def cmd_report(args) -> int:
    from aero_struct.nodes.runfolder import RUN_JSON, read_json

    from ..report import analyse, plot

    bdir, png, res = _measured(args, analyse, plot, "report.png")
    run = read_json(bdir.parent / RUN_JSON) or {}
    if run.get("end"):  # the run folder says how the run ended
        res["run_end"] = {"status": run["status"], "cause": run["end"]["cause"],
                          "last_window": run["end"]["last_window"]}
    if args.json:
        return output.emit_json(res)
    print(f"recording {bdir}:")
    if "run_end" in res:
        end = res["run_end"]
        print(f"  run {end['status']} ({end['cause']}), last committed window {end['last_window']}")
    output.report_table(res)
    print(f"  response plot {png}")
    return 0


def cmd_compare(args) -> int:
    from ..report import compare, plot_compare

    _, png, res = _measured(args, compare, plot_compare, "compare.png")
    if args.json:
        return output.emit_json(res)
    output.compare_table(res)
    print(f"  twin beside the full model: {png}")
    return 0


def cmd_replay(args) -> int:
    from ..launch import check_namespace
    from ..replay import replay

    bdir = _recording(args.dir)
    if args.rate is not None and args.rate <= 0.0:
        raise InputError(f"--rate must be > 0, got {args.rate:g}")
    check_namespace(args.namespace)
    n = replay(bdir, rate=args.rate, topics=args.topics, domain_id=args.domain_id, namespace=args.namespace)
    print(f"replayed {n} messages from {bdir}", file=sys.stderr)
    return 0


def cmd_repair(args) -> int:
    from .. import recording

    bdir = _recording(args.dir)
    if Path(args.out).exists():
        raise InputError(f"{args.out} already exists")
    info = recording.repair(bdir, args.out)
    if args.json:
        return output.emit_json(info)
    print(f"repaired {bdir} into {args.out}: {info['message_count']} messages, finalised {info['finalised']}")
    return 0


def cmd_identify(args) -> int:
    from ..identify import identify, plot

    res = identify(args.dir, args.t_from, args.t_to, args.order, args.noise)
    if args.plot:
        res["plot"] = str(plot(res, args.plot))
    if args.json:
        return output.emit_json(res)
    noise = "" if args.noise is None else f", noise at {args.noise:g} dB"
    print(f"identified from {res['source']} ({res['samples']} samples every {res['step']:g} tau over "
          f"[{res['from']:g}, {res['to']:g}]{noise}): order {res['order']}")
    print(f"  {'omega':>9s} {'zeta':>9s} {'share':>8s}   {'eigen-analysis':<24s} {'d omega %':>9s} {'d zeta %':>9s}")
    for m in res["modes"]:
        eig = "--" if m["eigen_imag"] is None else f"{m['eigen_real']:+.6f} {m['eigen_imag']:+.6f}i"
        dw = "" if m["omega_diff_pct"] is None else f"{m['omega_diff_pct']:+9.3f} {m['zeta_diff_pct']:+9.2f}"
        print(f"  {m['omega']:9.6f} {m['zeta']:+9.5f} {m['share']:8.1e}   {eig:<24s} {dw}")
    if args.plot:
        print(f"  stabilisation diagram: {res['plot']}")
    return 0
