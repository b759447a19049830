"""Where a co-simulation stands, from its run folder alone (`aeroharvest status`), and stopping it
cleanly (`aeroharvest stop`).  No ROS: it reads run.json, progress.json and status/ (written by
the launcher and the nodes, aero_struct.nodes.runfolder) and looks at the processes they name."""
from __future__ import annotations

import os
import signal
import time
from pathlib import Path

from aero_struct import InputError
from aero_struct.nodes.runfolder import PROGRESS_JSON, RUN_JSON, ProcessId, last_window, node_ends, read_json

from .launch import LAUNCH_JSON


def _run_record(run_dir: Path) -> dict:
    run = read_json(run_dir / RUN_JSON)
    if run is None:
        if (run_dir / LAUNCH_JSON).is_file():
            raise InputError(f"{run_dir}: the run has not started its nodes yet (no run.json)")
        raise InputError(f"{run_dir} is not a run folder of aeroharvest cosim (no run.json)")
    return run


def run_state(run_dir: str | Path) -> dict:
    """The run's status ('running', 'ok', 'failed', 'interrupted'; 'abandoned' where run.json says
    running but the launcher and every node are gone), its cause, progress (windows done of all,
    tau, wall time, the expected end while it runs; a resumed run's wall time and rate are those since
    its resume, resumed_from its window) and each process alive or not."""
    run_dir = Path(run_dir)
    run = _run_record(run_dir)
    ends = node_ends(run_dir)
    launcher = ProcessId.from_dict(run.get("launcher"))
    procs = {name: ProcessId.from_dict(n) for name, n in run.get("nodes", {}).items()}
    alive = {name: p is not None and p.alive() for name, p in procs.items()}
    status = run["status"]
    launcher_alive = launcher is not None and launcher.alive()
    if status == "running" and not launcher_alive and not any(alive.values()):
        status = "abandoned"
    prog = read_json(run_dir / PROGRESS_JSON) or {}
    done, total, since = prog.get("window"), prog.get("windows"), prog.get("since", 0)  # since: a resume's window
    per_window = prog["wall_s"] / (done - since) if done and done > since else None
    state = {
        "run_dir": str(run_dir), "status": status, "cause": (run.get("end") or {}).get("cause"),
        "failure": run.get("failure"), "windows_done": done, "windows": total, "tau": prog.get("tau"),
        "last_window": (run.get("end") or {}).get("last_window", last_window(ends)),
        "wall_s": (run.get("wall_s") if status != "running" else time.time() - run["started"]),
        "wall_per_window_s": per_window, "expected_end_in_s": None,
        "resumed_from": (run.get("resumed") or {}).get("window"),
        "launcher": {"pid": None if launcher is None else launcher.pid, "alive": launcher_alive},
        "nodes": {name: {"pid": None if p is None else p.pid, "alive": alive[name],
                         "outcome": ends.get(name, {}).get("outcome")} for name, p in procs.items()},
    }
    if status == "running" and per_window is not None and total:
        # from the last progress line: the windows left at the rate so far, less the time since that line
        state["expected_end_in_s"] = max(0.0, (total - done) * per_window - (time.time() - prog["time"]))
    return state


def _signal(p: ProcessId, *sigs) -> None:
    for sig in sigs:
        try:
            os.kill(p.pid, sig)
        except ProcessLookupError:
            return


def stop_run(run_dir: str | Path, timeout: float = 60.0) -> dict:
    """End a running co-simulation cleanly: SIGTERM to its launcher, which interrupts the nodes
    (the recorder closes its bag) and writes run.json; if the launcher is gone, SIGINT to each node
    that still runs.  Returns run_state once run.json is final, or after timeout seconds (its
    status then still 'running')."""
    run_dir = Path(run_dir)
    state = run_state(run_dir)
    if state["status"] != "running":
        return state
    run = _run_record(run_dir)
    launcher = ProcessId.from_dict(run["launcher"])
    if launcher.alive():
        _signal(launcher, signal.SIGTERM)
    else:
        for n in run.get("nodes", {}).values():
            p = ProcessId.from_dict(n)
            if p.alive():
                _signal(p, signal.SIGINT, signal.SIGCONT)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        state = run_state(run_dir)
        if state["status"] != "running" and not state["launcher"]["alive"]:
            return state
        time.sleep(0.1)
    return state
