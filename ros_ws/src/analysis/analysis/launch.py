"""`aeroharvest cosim`: start structure_node, flow_node and the recorder as separate processes,
wait for the end, and write DIR/run.json.  Every parameter is checked before anything starts.

The run folder DIR holds params/ (each node's YAML parameter file, so a node can be started
alone on another host with the same file), logs/ (each node's stderr), bag/ (the rosbag2
recording, MCAP storage) and run.json (command, domain id, each node's PID, exit status and
timings).  A node that fails stops the run: the others are interrupted (the recorder then
finalises its bag) and the launcher prints one line naming the node and the cause.
"""
from __future__ import annotations

import json
import os
import random
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import asdict, replace
from pathlib import Path

import yaml

from aero_struct.checks import InputError
from aero_struct.nodes import protocol
from aero_struct.nodes.runtime import domain_from_env
from aero_struct.nodes.structure_node import StructureConfig
from euler_flow.nodes.flow_node import FlowConfig
from harvester_rom.nodes.rom_node import RomConfig

from . import __version__

NODES = ("recorder", "rom_node", "flow_node", "structure_node")
#: Fast DDS profile with quick participant announcements (late joiners are found in ~0.3 s, not ~2.7 s).
FAST_DISCOVERY = Path(protocol.__file__).with_name("fastdds_fastdisc.xml")
EXECUTABLES = {"recorder": "aeroharvest-recorder", "rom_node": "aeroharvest-rom", "flow_node": "aeroharvest-flow",
               "structure_node": "aeroharvest-structure"}
#: How long the other nodes get to finish after structure_node ended, or to stop after a failure.
GRACE_S = 20.0


def executable(name: str) -> str:
    path = Path(sys.executable).parent / name
    if path.exists():
        return str(path)
    found = shutil.which(name)
    if found is None:
        raise InputError(f"cannot find the node executable {name}; run ./scripts/setup_venv.sh")
    return found


class NodeProcess:
    """One node's process with its stderr copied to a log file; the last line kept for the report."""

    def __init__(self, name: str, cmd: list[str], env: dict, log: Path, echo=None):
        self.name, self.cmd, self.log = name, cmd, log
        self.t_start = time.time()
        self.t_end = None
        self.signalled = False
        self.last_line = ""
        self.fault_line = ""  # the node's own one-line cause ('name: fault: ...' or 'name: error: ...')
        self.proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                     start_new_session=True)
        self._echo = echo
        self._thread = threading.Thread(target=self._pump, daemon=True)
        self._thread.start()

    def _pump(self) -> None:
        with open(self.log, "w") as out:
            for line in self.proc.stderr:
                out.write(line)
                out.flush()
                if line.strip():
                    self.last_line = line.strip()
                    if not self.fault_line and any(self.last_line.startswith(f"{self.name}{m}")
                                                   for m in (": fault: ", ": error: ")):
                        self.fault_line = self.last_line
                if self._echo is not None:
                    self._echo(self.name, line)

    def poll(self):
        code = self.proc.poll()
        if code is not None and self.t_end is None:
            self.t_end = time.time()
        return code

    def signal(self, sig=signal.SIGINT) -> None:
        """Send sig once (a second SIGINT could interrupt the node's own clean shutdown); SIGKILL always."""
        if self.poll() is None and (not self.signalled or sig == signal.SIGKILL):
            self.signalled = True
            try:
                self.proc.send_signal(sig)
            except ProcessLookupError:
                pass

    def finish(self) -> None:
        self._thread.join(timeout=5)

    def own_fault(self) -> bool:
        return bool(self.fault_line)

    def cause(self) -> str:
        if self.fault_line:
            return self.fault_line.split(": ", 2)[2]
        code = self.proc.returncode
        if code is not None and code < 0:
            return f"killed by signal {signal.Signals(-code).name}"
        return f"exited with code {code}" + (f" ({self.last_line})" if self.last_line else "")

    def record(self) -> dict:
        return {"pid": self.proc.pid, "exit_code": self.proc.returncode, "command": self.cmd,
                "log": str(self.log), "started": self.t_start, "ended": self.t_end,
                "wall_s": None if self.t_end is None else self.t_end - self.t_start, "signalled": self.signalled}


def primary_failure(nodes: list[NodeProcess]) -> NodeProcess | None:
    """The node that caused a failed run: the earliest to exit among those that reported a fault or
    error of their own (a line 'name: fault: ...') or died by a signal the launcher did not send;
    failing that, the earliest that failed unasked (e.g. stopped by a peer it could not name)."""
    failed = [n for n in nodes if n.proc.returncode not in (0, None)]
    own = [n for n in failed if n.own_fault() or (n.proc.returncode < 0 and not n.signalled)]
    pool = own or [n for n in failed if not n.signalled]
    return min(pool, key=lambda n: n.t_end or float("inf")) if pool else None


def _plain(cfg) -> dict:
    """A config as plain data (tuples as lists) for YAML and JSON."""
    return json.loads(json.dumps(asdict(cfg)))


def prepare(run_dir: Path, configs: dict, run_params: dict) -> dict[str, Path]:
    if run_dir.exists() and any(run_dir.iterdir()):
        raise InputError(f"the run folder {run_dir} exists and is not empty")
    (run_dir / "params").mkdir(parents=True, exist_ok=True)
    (run_dir / "logs").mkdir(exist_ok=True)
    files = {"run": run_dir / "params" / "run.json"}
    for name, cfg in configs.items():
        files[name] = run_dir / "params" / f"{name.removesuffix('_node')}.yaml"
        files[name].write_text(yaml.safe_dump({name: _plain(cfg)}, sort_keys=False))
    files["run"].write_text(json.dumps(run_params, indent=2))
    return files


def launch(run_dir: Path, structure: StructureConfig, flow: FlowConfig, domain_id: int | None = None,
           quiet: bool = False, command: list[str] | None = None, twin: RomConfig | None = None,
           commands: dict[str, list[str]] | None = None) -> dict:
    """Run the co-simulation (and the twin, if given); return the run record (also run_dir/run.json).
    structure_node is made to wait for the recorder (and the twin) before its first window.

    commands: node name -> the command (argv list) that starts that node instead of its console
    script of EXECUTABLES, e.g. {"flow_node": [sys.executable, "my_flow.py"]}; the launcher appends
    the node's own arguments (--params FILE; the recorder's --bag DIR --metadata-json FILE)."""
    commands = dict(commands or {})
    unknown = sorted(set(commands) - set(NODES))
    if unknown:
        raise InputError(f"commands: unknown node {unknown[0]!r}; known: {', '.join(NODES)}")
    domain = domain_from_env(domain_id if domain_id is not None else os.environ.get("ROS_DOMAIN_ID"))
    if domain is None:
        domain = random.randint(1, 200)
    waits = ("recorder",) + (("rom_node",) if twin is not None else ())
    structure = replace(structure, wait_ready=waits, wait_done=("rom_node",) if twin is not None else ())
    configs = {"structure_node": structure, "flow_node": flow, **({"rom_node": twin} if twin is not None else {})}
    run_params = {**{k: _plain(v) for k, v in configs.items()}, "version": __version__, "domain_id": domain}
    files = prepare(run_dir, configs, run_params)
    env = dict(os.environ)
    env.pop("RMW_IMPLEMENTATION", None)
    env["ROS_DOMAIN_ID"] = str(domain)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("FASTDDS_DEFAULT_PROFILES_FILE", str(FAST_DISCOVERY))

    def echo(name, line):
        if not quiet and name == "structure_node":
            sys.stderr.write(line)

    def start(name: str) -> list[str]:
        return list(commands[name]) if name in commands else [executable(EXECUTABLES[name])]

    cmds = {"recorder": start("recorder") + ["--bag", str(run_dir / "bag"), "--metadata-json", str(files["run"])]}
    for name in configs:
        cmds[name] = start(name) + ["--params", str(files[name])]
    t0 = time.time()
    nodes: list[NodeProcess] = []
    interrupted = False
    try:
        for name in (n for n in NODES if n in cmds):
            nodes.append(NodeProcess(name, cmds[name], env, run_dir / "logs" / f"{name}.log", echo))
        structure_proc = nodes[-1]
        deadline = None
        while any(n.poll() is None for n in nodes):
            failed = [n for n in nodes if n.poll() not in (0, None)]
            if failed:
                for n in nodes:
                    n.signal()
                deadline = deadline or time.time() + GRACE_S
            elif structure_proc.poll() == 0 and deadline is None:
                deadline = time.time() + GRACE_S
            if deadline is not None and time.time() > deadline:
                for n in nodes:
                    n.signal(signal.SIGKILL)
            time.sleep(0.05)
    except KeyboardInterrupt:
        interrupted = True
        for n in nodes:
            n.signal()
        for n in nodes:
            try:
                n.proc.wait(timeout=GRACE_S)
            except subprocess.TimeoutExpired:
                n.proc.kill()
    for n in nodes:
        n.proc.wait()
        n.poll()
        n.finish()
    culprit = primary_failure(nodes)
    ok = culprit is None and not interrupted and all(n.proc.returncode == 0 for n in nodes)
    record = {
        "command": command or [], "domain_id": domain, "run_dir": str(run_dir), "started": t0,
        "wall_s": time.time() - t0, "status": "ok" if ok else ("interrupted" if interrupted else "failed"),
        "failure": None if culprit is None else {"node": culprit.name, "cause": culprit.cause()},
        "nodes": {n.name: n.record() for n in nodes},
    }
    (run_dir / "run.json").write_text(json.dumps(record, indent=2))
    return record
