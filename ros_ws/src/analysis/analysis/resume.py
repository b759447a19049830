"""`aeroharvest cosim --resume DIR [--t-end T]`: continue a co-simulation that stopped (a node
killed, a fault, Ctrl-C, the launcher killed) or extend one that finished, from its checkpoints.

The window it continues from is the newest that structure_node and flow_node both have a
checkpoint of (aero_struct.nodes.checkpoints) and that the recording holds; a twin (rom_node)
retraces its windows up to there from the recorded full-model states.  The recording is cut
after that window (recording.truncate) and continued by the recorder in a further MCAP file of the
same bag, so that it holds every window once.  What the earlier run left (run.json, status/, logs/)
moves to DIR/history/K/ (K = 1, 2, ... for each earlier start); params/ is rewritten with the
window to continue from and the new end, launch.json with the recorder's --continue-after, and
run.json of the resumed run says where it continued (`resumed`).
"""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import yaml

from aero_struct.checkpoint import write_npz
from aero_struct.checks import InputError
from aero_struct.nodes import protocol
from aero_struct.nodes.checkpoints import folder, resume_window
from aero_struct.nodes.runfolder import RUN_JSON, STATUS_DIR, ProcessId, read_json, write_json
from aero_struct.nodes.runtime import domain_from_env
from aero_struct.nodes.structure_node import StructureConfig
from euler_flow.nodes.flow_node import FlowConfig
from harvester_rom.nodes.rom_node import RETRACE, RomConfig

from . import recording
from .launch import LAUNCH_JSON, start_detached, supervise

#: The nodes whose checkpoints a resume needs (the twin retraces its windows from the recording).
STATEFUL = ("structure_node", "flow_node")
CONFIGS = {"structure_node": StructureConfig, "flow_node": FlowConfig, "rom_node": RomConfig}
HISTORY = "history"


def _parameters(path: Path) -> tuple[dict, dict]:
    """(the file's mapping, its ros__parameters) of a parameter file written by the launcher."""
    data = yaml.safe_load(path.read_text())
    (key, body), = data.items()
    return data, body["ros__parameters"]


def _alive(run: dict) -> list[str]:
    procs = {"launcher": run.get("launcher"), **run.get("nodes", {})}
    return [name for name, p in procs.items() if (ProcessId.from_dict(p) or ProcessId(0, None)).alive()]


def plan(run_dir: Path, t_end: float | None = None) -> dict:
    """Where the run in run_dir continues: window, t_end, and why it cannot (InputError, one line)."""
    spec = read_json(run_dir / LAUNCH_JSON)
    run = read_json(run_dir / RUN_JSON)
    if spec is None or run is None:
        raise InputError(f"--resume {run_dir}: not the folder of a co-simulation that has started (no {LAUNCH_JSON} "
                         f"and {RUN_JSON})")
    alive = _alive(run)
    if alive:
        raise InputError(f"--resume {run_dir}: the run is still running ({', '.join(alive)} alive); "
                         f"end it first with aeroharvest stop {run_dir}")
    _, sp = _parameters(run_dir / "params" / "structure.yaml")
    dt, planned = float(sp.get("dt", StructureConfig.dt)), float(sp.get("t_end", StructureConfig.t_end))
    bag = run_dir / "bag"
    recording.finalise(bag)
    steps = recording.committed_states(bag).step
    last = int(steps[-1]) if len(steps) else 0
    window = resume_window(run_dir, STATEFUL, last)
    if window is None:
        raise InputError(f"--resume {run_dir}: no window up to the recording's last ({last}) has a checkpoint of both "
                         f"{' and '.join(STATEFUL)}")
    t_end = planned if t_end is None else float(t_end)
    if not t_end > window * dt * (1 + 1e-12):
        raise InputError(f"--resume {run_dir}: it continues from window {window} (tau {window * dt:g}); give a "
                         f"--t-end beyond it (the run's is {planned:g})")
    return {"window": window, "t_end": t_end, "tau": window * dt, "recorded": last, "spec": spec, "run": run}


def resume(run_dir: str | Path, t_end: float | None = None, domain_id: int | None = None, quiet: bool = False,
           command: list[str] | None = None, detach: bool = False) -> dict:
    """Continue the run in run_dir (module docstring); its run record, as launch() returns it."""
    run_dir = Path(run_dir)
    p = plan(run_dir, t_end)
    window, spec = p["window"], p["spec"]
    domain = domain_from_env(domain_id) if domain_id is not None else spec["domain_id"]
    new = {}
    for name in (n for n in CONFIGS if n in spec["nodes"]):  # checked before anything is moved or cut
        path = run_dir / "params" / f"{name.removesuffix('_node')}.yaml"
        data, params = _parameters(path)
        params = {**params, "resume_window": window, **({"t_end": p["t_end"]} if name != "flow_node" else {})}
        CONFIGS[name].from_dict(params)
        new[path] = {next(iter(data)): {"ros__parameters": params}}
    bag = run_dir / "bag"
    stamp = recording.truncate(bag, window, protocol.WINDOW_TOPICS)["cut"]["publish_time_ns"]
    if "rom_node" in spec["nodes"]:  # the full-model states the twin retraces, and its own windows recorded
        full, twin = recording.committed_states(bag), recording.committed_states(bag, topic=protocol.TWIN_STATE)
        if not np.array_equal(full.step, np.arange(window + 1)):
            raise InputError(f"--resume {run_dir}: the recording does not hold every window 0..{window} for the twin")
        write_npz(folder(run_dir, "rom_node") / RETRACE, step=full.step, tau=full.tau,
                  s=np.column_stack([full.q, full.qd, full.v]), published=np.array(twin.step[-1] if len(twin) else -1))
    earlier_starts = run_dir / HISTORY
    history = earlier_starts / str(len(list(earlier_starts.iterdir())) + 1 if earlier_starts.is_dir() else 1)
    history.mkdir(parents=True)
    for moved in (RUN_JSON, STATUS_DIR, "logs", "progress.json"):
        if (run_dir / moved).exists():
            shutil.move(str(run_dir / moved), str(history / moved))
    (run_dir / "logs").mkdir()
    for path, data in new.items():
        path.write_text(yaml.safe_dump(data, sort_keys=False))
    recorder = list(spec["nodes"]["recorder"])
    for option in ("--continue-after", "--continue-stamp"):  # an earlier resume's
        if option in recorder:
            i = recorder.index(option)
            del recorder[i:i + 2]
    at = recorder.index("--ros-args") if "--ros-args" in recorder else len(recorder)
    spec["nodes"]["recorder"] = (recorder[:at] + ["--continue-after", str(window), "--continue-stamp", str(stamp)]
                                 + recorder[at:])
    run = p["run"]
    earlier = list(spec.get("resumed", {}).get("earlier", []))
    earlier.append({"history": str(history), "status": run.get("status"), "end": run.get("end"),
                    "wall_s": run.get("wall_s")})
    spec.update(domain_id=domain, quiet=quiet or detach, command=command or [],
                resumed={"window": window, "tau": p["tau"], "t_end": p["t_end"], "recorded": p["recorded"],
                         "earlier": earlier})
    write_json(run_dir / LAUNCH_JSON, spec)
    return start_detached(run_dir) if detach else supervise(run_dir)
