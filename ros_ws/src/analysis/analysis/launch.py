"""`aeroharvest cosim`: start structure_node, flow_node and the recorder as separate processes,
wait for the end, and write DIR/run.json.  Every parameter is checked before anything starts.

The run folder DIR holds params/ (each node's YAML parameter file, so a node can be started
alone on another host with the same file; launch.json, the launch itself), logs/ (each node's
stderr, written by the node), bag/ (the rosbag2 recording, MCAP storage), status/ (each node's
own end), progress.json and run.json (aero_struct.nodes.runfolder: status, cause, last committed
window, each process), checkpoints/ (structure_node's and flow_node's, for analysis.resume) and,
once resumed, history/.  A node that fails stops the run: the others are interrupted (SIGINT, then
SIGCONT for a stopped one; SIGKILL after GRACE_S) and the recorder closes its bag; a node still
alive TEARDOWN_S after writing its end is killed and judged by that end (as is one that its own
limit ended, runfolder.RunSession.limit_teardown); a recording whose recorder was killed is
finalised from its complete chunks; what killed processes left in /dev/shm is removed.  SIGINT,
SIGTERM or SIGHUP of the launcher ends the run the same way.  When the launcher itself is killed,
the nodes notice (their --owner) and stop, and the last of them writes run.json.  `--detach` runs
the launcher in a session of its own (start_detached).
"""
from __future__ import annotations

import json
import os
import random
import re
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
from aero_struct.nodes.parameters import parameter_file
from aero_struct.nodes.runfolder import RUN_JSON, TEARDOWN_S, ProcessId, last_window, node_ends, read_json, write_json
from aero_struct.nodes.runtime import EXIT_SIGNAL, domain_from_env
from aero_struct.nodes.shmclean import clean_shared_memory, shm_names
from aero_struct.nodes.structure_node import StructureConfig
from euler_flow.nodes.flow_node import FlowConfig
from harvester_rom.nodes.rom_node import RomConfig

from . import __version__, recording
from .recording import RecordingError

NODES = ("recorder", "rom_node", "flow_node", "structure_node")
#: Fast DDS profile with quick participant announcements (late joiners are found in ~0.3 s, not ~2.7 s).
FAST_DISCOVERY = Path(protocol.__file__).with_name("fastdds_fastdisc.xml")
EXECUTABLES = {"recorder": "aeroharvest-recorder", "rom_node": "aeroharvest-rom", "flow_node": "aeroharvest-flow",
               "structure_node": "aeroharvest-structure"}
#: The launch specification in the run folder (what `python -m analysis.launch DIR` starts).
LAUNCH_JSON = "params/launch.json"
#: How long the other nodes get to finish after structure_node ended, or to stop after a failure.
GRACE_S = 20.0
#: Signals that end a node after it wrote its end, on which it is judged by that end: the launcher's
#: SIGKILL after TEARDOWN_S, and the node's own SIGALRM after OWN_TEARDOWN_S (runfolder.RunSession
#: .limit_teardown), should the launcher be too slow to look.
AFTER_END = (-signal.SIGKILL, -signal.SIGALRM)


class LaunchError(RuntimeError):
    """The launcher could not start the run (not a user's mistake: exit code 1)."""


def executable(name: str) -> str:
    path = Path(sys.executable).parent / name
    if path.exists():
        return str(path)
    found = shutil.which(name)
    if found is None:
        raise InputError(f"cannot find the node executable {name}; run ./scripts/setup_venv.sh")
    return found


class NodeProcess:
    """One node's process.  Its stderr goes straight to its log file (so the node keeps its log
    when the launcher is gone); a thread follows the file for the echo and the node's own fault
    line."""

    def __init__(self, name: str, cmd: list[str], env: dict, log: Path, echo=None):
        self.name, self.cmd, self.log = name, cmd, log
        self.t_start = time.time()
        self.t_end = None
        self.signalled = False
        self.end = None  # its own end record, when the launcher killed it after that end was written
        self.last_line = ""
        self.fault_line = ""  # the node's own one-line cause ('name: fault: ...' or 'name: error: ...')
        with open(log, "w") as err:
            self.proc = subprocess.Popen(cmd, env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                         stderr=err, start_new_session=True)
        self.id = ProcessId.of(self.proc.pid)
        self._echo = echo
        self._thread = threading.Thread(target=self._follow, daemon=True)
        self._thread.start()

    def _follow(self) -> None:
        with open(self.log) as f:
            while True:
                line = f.readline()
                if not line:
                    if self.proc.poll() is not None:
                        rest = f.read()
                        for tail in rest.splitlines(keepends=True):
                            self._line(tail)
                        return
                    time.sleep(0.05)
                    continue
                self._line(line)

    def _line(self, line: str) -> None:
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
        """Send sig once (a second SIGINT could interrupt the node's own clean shutdown), and SIGCONT
        after it, so a stopped node wakes to handle it; SIGKILL always."""
        if self.poll() is None and (not self.signalled or sig == signal.SIGKILL):
            self.signalled = True
            try:
                self.proc.send_signal(sig)
                if sig != signal.SIGKILL:
                    self.proc.send_signal(signal.SIGCONT)
            except ProcessLookupError:
                pass

    def own_end(self, ends: dict[str, dict]) -> dict | None:
        """This process's end record among ends (status/NODE.json written by this pid), if written."""
        end = ends.get(self.name)
        return end if end and end.get("pid") == self.proc.pid else None

    def kill(self, end: dict | None) -> None:
        """SIGKILL; a node that had written its end (end) is then judged by that end, not by the kill."""
        if self.poll() is None:
            self.end = end
            self.signal(signal.SIGKILL)

    def limited(self, end: dict | None) -> None:
        """A node that its own teardown limit ended (SIGALRM) after it had written end is judged by that end."""
        if end is not None and self.poll() == -signal.SIGALRM:
            self.end = end

    @property
    def code(self) -> int | None:
        """The exit code the run is judged by: the process's, or for a node killed after writing its
        end (hung in its teardown: AFTER_END), the exit code that end gives."""
        code = self.poll()
        return self.end["exit_code"] if code in AFTER_END and self.end is not None else code

    def killed_after_end(self) -> bool:
        return self.end is not None and self.proc.returncode in AFTER_END

    def finish(self) -> None:
        self._thread.join(timeout=5)

    def own_fault(self) -> bool:
        return bool(self.fault_line)

    def cause(self) -> str:
        if self.fault_line:
            return self.fault_line.split(": ", 2)[2]
        code = self.code
        if code is not None and code < 0:
            return f"killed by signal {signal.Signals(-code).name}"
        if code == EXIT_SIGNAL:
            return "stopped by a signal the launcher did not send (exit code 130)"
        return f"exited with code {code}" + (f" ({self.last_line})" if self.last_line else "")

    def record(self) -> dict:
        return {**self.id.as_dict(), "exit_code": self.proc.returncode, "command": self.cmd, "log": str(self.log),
                "started": self.t_start, "ended": self.t_end,
                "wall_s": None if self.t_end is None else self.t_end - self.t_start, "signalled": self.signalled,
                "killed_after_end": self.killed_after_end()}


def primary_failure(nodes: list[NodeProcess]) -> NodeProcess | None:
    """The node that caused a failed run: the earliest to exit among those that reported a fault or
    error of their own (a line 'name: fault: ...') or died by (or were stopped by) a signal the
    launcher did not send; failing that, the earliest that failed unasked (e.g. stopped by a peer it
    could not name)."""
    failed = [n for n in nodes if n.code not in (0, None)]
    unasked = [n for n in failed if not n.signalled and (n.code < 0 or n.code == EXIT_SIGNAL)]
    own = [n for n in failed if n.own_fault() or n in unasked]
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
        files[name].write_text(yaml.safe_dump(parameter_file(cfg), sort_keys=False))
    files["run"].write_text(json.dumps(run_params, indent=2))
    return files


def launch(run_dir: Path, structure: StructureConfig, flow: FlowConfig, domain_id: int | None = None,
           quiet: bool = False, command: list[str] | None = None, twin: RomConfig | None = None,
           commands: dict[str, list[str]] | None = None, detach: bool = False, namespace: str | None = None,
           discovery: str | None = None) -> dict:
    """Run the co-simulation (and the twin, if given); return the run record (also run_dir/run.json).
    structure_node is made to wait for the recorder (and the twin) before its first window.

    commands: node name -> the command (argv list) that starts that node instead of its console
    script of EXECUTABLES, e.g. {"flow_node": [sys.executable, "my_flow.py"]}; the launcher appends
    the node's own arguments (--ros-args --params-file FILE --; the recorder's --bag DIR --metadata-json FILE; and
    --run-dir DIR --owner PID).  detach: start the launcher in a session of its own (no terminal,
    its output in DIR/logs/launcher.log) and return once it has started the nodes, with
    run.json's first record (status 'running').  namespace: every node in /NAMESPACE (its topics
    with it; the recording holds them by their protocol names and the namespace in its metadata).
    discovery: 'localhost' or 'subnet' (ROS_AUTOMATIC_DISCOVERY_RANGE); None: the environment's, else
    localhost, so that a run does not listen on the network unless asked."""
    commands = dict(commands or {})
    check_namespace(namespace)
    if discovery not in (None, *DISCOVERY):
        raise InputError(f"discovery {discovery!r}: choose one of {', '.join(DISCOVERY)}")
    unknown = sorted(set(commands) - set(NODES))
    if unknown:
        raise InputError(f"commands: unknown node {unknown[0]!r}; known: {', '.join(NODES)}")
    domain = domain_from_env(domain_id if domain_id is not None else os.environ.get("ROS_DOMAIN_ID"))
    if domain is None:
        domain = random.randint(1, 200)
    waits = ("recorder",) + (("rom_node",) if twin is not None else ())
    structure = replace(structure, wait_ready=waits, wait_done=("rom_node",) if twin is not None else ())
    configs = {"structure_node": structure, "flow_node": flow, **({"rom_node": twin} if twin is not None else {})}
    run_params = {**{k: _plain(v) for k, v in configs.items()}, "version": __version__, "domain_id": domain,
                  "namespace": namespace or ""}
    ns = ["-r", f"__ns:=/{namespace}"] if namespace else []
    files = prepare(run_dir, configs, run_params)

    def start(name: str) -> list[str]:
        return list(commands[name]) if name in commands else [executable(EXECUTABLES[name])]

    # the recorder stops on its own only after the nodes' own timeouts would have fired
    cmds = {"recorder": start("recorder") + [
        "--bag", str(run_dir / "bag"), "--metadata-json", str(files["run"]),
        "--startup-timeout", f"{2 * structure.startup_timeout + 30:g}",
        "--idle-timeout", f"{2 * structure.peer_timeout + 5:g}", "--ros-args", *ns, "--"]}
    for name in configs:
        cmds[name] = start(name) + ["--ros-args", "--params-file", str(files[name]), *ns, "--"]
    spec = {"command": command or [], "domain_id": domain, "discovery": discovery, "quiet": quiet or detach,
            "nodes": {n: cmds[n] for n in NODES if n in cmds}}
    write_json(run_dir / LAUNCH_JSON, spec)
    if detach:
        return start_detached(run_dir)
    return supervise(run_dir)


_NAMESPACE = re.compile(r"[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*")


def check_namespace(namespace: str | None) -> None:
    """A ROS namespace without its leading slash: name tokens (a letter, then letters, digits or _)
    joined by /."""
    if namespace is not None and not _NAMESPACE.fullmatch(namespace):
        raise InputError(f"--namespace {namespace!r}: ROS names joined by / (each a letter, then letters, digits or _)")


#: --discovery: ROS_AUTOMATIC_DISCOVERY_RANGE of the nodes
DISCOVERY = ("localhost", "subnet")


def node_env(domain: int, discovery: str | None = None) -> dict:
    """The nodes' environment: this one, on the run's domain, discovery as asked (else as the
    environment sets it, else on this host only), the fast-discovery profile unless another is
    set, no stray RMW_IMPLEMENTATION."""
    env = dict(os.environ)
    env.pop("RMW_IMPLEMENTATION", None)
    env["ROS_DOMAIN_ID"] = str(domain)
    if discovery is not None:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = discovery.upper()
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("FASTDDS_DEFAULT_PROFILES_FILE", str(FAST_DISCOVERY))
    return env


class _Interrupts:
    """While armed, the first SIGINT, SIGTERM or SIGHUP raises KeyboardInterrupt; every one is noted
    in names.  Outside the main thread the handlers stay as they are."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

    def __init__(self):
        self.names: list[str] = []
        self.armed = True
        self._old = {}

    def _handler(self, signum, frame):
        self.names.append(signal.Signals(signum).name)
        if self.armed and len(self.names) == 1:
            raise KeyboardInterrupt

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self._old = {sig: signal.signal(sig, self._handler) for sig in self.SIGNALS}
        return self

    def __exit__(self, *exc):
        for sig, h in self._old.items():
            signal.signal(sig, h)


def supervise(run_dir: Path) -> dict:
    """Start the nodes of a prepared run folder, wait for the end, finish the recording if its
    recorder could not, remove what killed processes left in /dev/shm, and write run.json."""
    run_dir = Path(run_dir)
    spec = read_json(run_dir / LAUNCH_JSON)
    quiet = spec["quiet"]
    env = node_env(spec["domain_id"], spec["discovery"])
    shm_before = shm_names()
    me = str(os.getpid())

    def echo(name, line):
        if not quiet and name == "structure_node":
            sys.stderr.write(line)

    t0 = time.time()
    record = {"command": spec["command"], "domain_id": spec["domain_id"], "run_dir": str(run_dir), "started": t0,
              "status": "running", "launcher": ProcessId.of(os.getpid()).as_dict(),
              **({"resumed": spec["resumed"]} if "resumed" in spec else {})}
    nodes: list[NodeProcess] = []
    with _Interrupts() as interrupts:
        try:
            for name, cmd in spec["nodes"].items():
                nodes.append(NodeProcess(name, cmd + ["--run-dir", str(run_dir), "--owner", me], env,
                                         run_dir / "logs" / f"{name}.log", echo))
            write_json(run_dir / RUN_JSON, {**record, "nodes": {n.name: n.record() for n in nodes}})
            structure_proc = nodes[-1]
            deadline = None
            while any(n.poll() is None for n in nodes):
                ends = node_ends(run_dir)
                for n in nodes:
                    own = n.own_end(ends)
                    n.limited(own)
                    if own is not None and time.time() > own["ended"] + TEARDOWN_S:
                        n.kill(own)
                failed = [n for n in nodes if n.code not in (0, None)]
                if failed:
                    for n in nodes:
                        n.signal()
                    deadline = deadline or time.time() + GRACE_S
                elif structure_proc.poll() == 0 and deadline is None:
                    deadline = time.time() + GRACE_S
                if deadline is not None and time.time() > deadline:
                    for n in nodes:
                        n.kill(n.own_end(ends))
                time.sleep(0.05)
        except KeyboardInterrupt:
            for n in nodes:
                n.signal()
            for n in nodes:
                try:
                    n.proc.wait(timeout=GRACE_S)
                except subprocess.TimeoutExpired:
                    n.proc.kill()
        interrupts.armed = False  # from here on a signal is only noted: the run's end is written
        for n in nodes:
            n.proc.wait()
            n.poll()
            n.finish()
        ends = node_ends(run_dir)
        for n in nodes:
            n.limited(n.own_end(ends))
        repaired, recorded = _finish_recording(run_dir / "bag", "recorder" not in ends)
        removed = clean_shared_memory(shm_before)
    signals = interrupts.names
    culprit = primary_failure(nodes)
    ok = culprit is None and not signals and all(n.code == 0 for n in nodes)
    if ok:
        cause = "completed"
    elif signals:
        cause = f"the launcher received {signals[0]}"
    else:
        cause = f"{culprit.name}: {culprit.cause()}" if culprit else "a node failed"
    record.update(wall_s=time.time() - t0, status="ok" if ok else ("interrupted" if signals else "failed"),
                  failure=None if culprit is None else {"node": culprit.name, "cause": culprit.cause()},
                  nodes={n.name: {**n.record(), **{k: ends.get(n.name, {}).get(k) for k in ("outcome", "last_window")}}
                         for n in nodes},
                  end={"cause": cause, "last_window": last_window(ends) if recorded is None else recorded,
                       "written_by": "launcher", "time": time.time(), "recording": repaired,
                       "shm_files_removed": len(removed)})
    write_json(run_dir / RUN_JSON, record)
    return record


def _finish_recording(bag: Path, read_last: bool) -> tuple[str, int | None]:
    """How the recording was finished ('closed by the recorder', 'finalised by the launcher' when
    its recorder was killed: the repaired copy replaces it, the open chunk lost; 'none'; or why it
    could not be finalised) and, when finalised here or when read_last (the recorder wrote no end of
    its own), the last committed window the recording holds."""
    if not bag.exists():
        return "none", None
    try:
        how = "finalised by the launcher" if recording.finalise(bag) is not None else "closed by the recorder"
        if how == "closed by the recorder" and not read_last:
            return how, None
        steps = recording.committed_states(bag).step
        return how, int(steps[-1]) if len(steps) else None
    except RecordingError as err:
        return f"not finalised: {err}", None


def start_detached(run_dir: Path, timeout: float = 60.0) -> dict:
    """`python -m analysis.launch DIR` in a session of its own; its record once run.json says running."""
    log = run_dir / "logs" / "launcher.log"
    with open(log, "w") as out:
        proc = subprocess.Popen([sys.executable, "-m", "analysis.launch", str(run_dir)], stdin=subprocess.DEVNULL,
                                stdout=out, stderr=out, start_new_session=True)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        rec = read_json(run_dir / RUN_JSON)
        if rec is not None:
            return rec
        if proc.poll() is not None:
            lines = log.read_text().strip().splitlines()
            raise LaunchError(f"the detached launcher exited with code {proc.returncode}"
                              + (f": {lines[-1]}" if lines else ""))
        time.sleep(0.05)
    proc.kill()
    raise LaunchError(f"the detached launcher did not start the nodes within {timeout:g} s")


def main(argv: list[str] | None = None) -> int:
    """python -m analysis.launch DIR: supervise a prepared run folder (what --detach starts)."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1 or not (Path(args[0]) / LAUNCH_JSON).is_file() or (Path(args[0]) / RUN_JSON).exists():
        sys.stderr.write("usage: python -m analysis.launch RUN_DIR (a folder prepared by aeroharvest cosim, "
                         "not yet started)\n")
        return 2
    record = supervise(Path(args[0]))
    sys.stderr.write(f"aeroharvest: run {record['status']}: {record['end']['cause']}\n")
    return 0 if record["status"] == "ok" else 1


if __name__ == "__main__":
    sys.exit(main())
