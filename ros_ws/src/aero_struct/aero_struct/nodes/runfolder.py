"""The run folder as the launcher and the nodes share it, and the end of a run, without ROS.

A run folder (``aeroharvest cosim --bag DIR``) holds, besides params/, logs/ and bag/:

* ``run.json``: written by the launcher when the nodes have started (status ``running``, the
  launcher's and each node's process) and again at the end (status ``ok``, ``failed`` or
  ``interrupted``, the failure, ``end``: its cause, the last committed window, who wrote it);
* ``status/NODE.json``: each node's own end (outcome, one-line cause, exit code, last window),
  written by the node as it exits;
* ``progress.json``: structure_node's progress about once a second (window, tau, wall time).

A node started by the launcher is given ``--owner PID`` (the launcher) and ``--run-dir DIR``. It
watches its owner through a pidfd (no PID reuse can fool it): when the owner is gone it stops
with ``stopped: the launcher (pid N) is gone``, and the last node of the run to exit writes the
final run.json itself (:meth:`RunSession.end`), so a run folder always says how its run ended.
:func:`clean_shared_memory` (shmclean.py) removes what processes killed during a run left in
/dev/shm.  A node ends within OWN_TEARDOWN_S of writing its end whatever rclpy's teardown does, and
leaves no shared memory behind when its launcher is gone (:meth:`RunSession.limit_teardown`).
"""
from __future__ import annotations

import fcntl
import json
import os
import select
import signal
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from . import shmclean
from .shmclean import shm_names
from .window import Stopped

RUN_JSON, PROGRESS_JSON, STATUS_DIR = "run.json", "progress.json", "status"
#: How long a node may take to exit after writing its end (rclpy's teardown) before the launcher
#: kills it; a node killed so is judged by the end it wrote (its bag closed, its checkpoint written before).
TEARDOWN_S = 5.0
#: A node's own limit on the same, a second after the launcher's: what ends a teardown that does not
#: return when no launcher is left to kill it (RunSession.limit_teardown).
OWN_TEARDOWN_S = TEARDOWN_S + 1.0


def write_json(path: Path, obj) -> None:
    """Write obj as JSON atomically (a reader sees the old file or the new one, never a part)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(obj, indent=2))
    os.replace(tmp, path)


def read_json(path: Path) -> dict | None:
    """The JSON object in path, or None where there is none (missing or not JSON)."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def _stat(pid: int) -> tuple[str, int] | None:
    """(state, start time in clock ticks since boot) of a process from /proc, None if there is none."""
    try:
        text = Path(f"/proc/{int(pid)}/stat").read_text()
    except (OSError, ValueError):
        return None
    fields = text[text.rindex(")") + 2:].split()
    return fields[0], int(fields[19])


@dataclass(frozen=True)
class ProcessId:
    """A process as (pid, start time): a later process that reuses the pid is not taken for it."""

    pid: int
    start: int | None

    @classmethod
    def of(cls, pid: int) -> ProcessId:
        st = _stat(pid)
        return cls(int(pid), None if st is None else st[1])

    @classmethod
    def from_dict(cls, d: dict | None) -> ProcessId | None:
        return None if not d or d.get("pid") is None else cls(int(d["pid"]), d.get("start"))

    def as_dict(self) -> dict:
        return {"pid": self.pid, "start": self.start}

    def alive(self) -> bool:
        """Running (or stopped), not ended: a zombie, whose parent has not reaped it yet, has ended."""
        st = _stat(self.pid)
        return st is not None and st[1] == self.start and st[0] not in ("Z", "X")


class Owner:
    """The process whose end ends this one (the launcher), watched through a pidfd (fd)."""

    def __init__(self, pid: int):
        self.pid = int(pid)
        try:
            self.fd = os.pidfd_open(self.pid)
        except ProcessLookupError:
            self.fd = None  # gone before we looked

    def gone(self) -> bool:
        if self.fd is None:
            return True
        return bool(select.select([self.fd], [], [], 0)[0])  # a pidfd reads ready once the process has ended


@contextmanager
def _locked(run_dir: Path):
    status = Path(run_dir) / STATUS_DIR
    status.mkdir(exist_ok=True)
    with open(status / ".lock", "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield status
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def node_ends(run_dir: Path) -> dict[str, dict]:
    """Each node's own end record (status/NODE.json) that exists."""
    status = Path(run_dir) / STATUS_DIR
    ends = (read_json(p) for p in sorted(status.glob("*.json"))) if status.is_dir() else ()
    return {e["node"]: e for e in ends if e and "node" in e}


def last_window(ends: dict[str, dict]) -> int | None:
    """The run's last committed window: the recording's (the recorder's last state), else structure_node's."""
    for name in ("recorder", "structure_node"):
        if ends.get(name, {}).get("last_window") is not None:
            return int(ends[name]["last_window"])
    return None


class RunSession:
    """What a node started by the launcher knows of its run: the owner to watch, the folder to
    write its end (and, for structure_node, its progress) into.  Without an owner and a folder (a
    node started alone) every method does nothing."""

    CHECK_S = 0.1  # how often guard() looks at the owner
    PROGRESS_S = 1.0  # how often progress() writes

    def __init__(self, name: str, run_dir: str | Path | None = None, owner: int | None = None, clock=time.monotonic):
        self.name, self.clock = name, clock
        self.run_dir = None if run_dir is None else Path(run_dir)
        self.owner = None if owner is None else Owner(owner)
        self.shm_before = set() if owner is None else shm_names()  # before this node's participant
        self._checked = self._written = -float("inf")

    def owner_gone(self) -> bool:
        return self.owner is not None and self.owner.gone()

    def guard(self) -> None:
        """Stopped once the owner is gone (looked at every CHECK_S seconds): every wait of the node calls it."""
        now = self.clock()
        if now - self._checked >= self.CHECK_S:
            self._checked = now
            if self.owner_gone():
                raise Stopped(f"the launcher (pid {self.owner.pid}) is gone")

    def progress(self, **fields) -> None:
        """DIR/progress.json with fields and the time, at most every PROGRESS_S seconds (force with final=True)."""
        now = self.clock()
        if self.run_dir is not None and (fields.get("final") or now - self._written >= self.PROGRESS_S):
            self._written = now
            write_json(self.run_dir / PROGRESS_JSON, {"node": self.name, "time": time.time(), **fields})

    def end(self, outcome: str, cause: str, exit_code: int, last: int | None) -> None:
        """Write this node's end; if the owner is gone and every other node of the run has ended,
        write the run's final run.json too (the last node standing)."""
        if self.run_dir is None:
            return
        record = {"node": self.name, "pid": os.getpid(), "outcome": outcome, "cause": cause, "exit_code": exit_code,
                  "last_window": last, "ended": time.time()}
        with _locked(self.run_dir) as status:
            write_json(status / f"{self.name}.json", record)
            if self.owner_gone():
                finish_orphaned(self.run_dir, self.name)

    def limit_teardown(self) -> None:
        """For a node started by the launcher, once its end is written: SIGALRM ends the process
        OWN_TEARDOWN_S from now whatever it is doing (its default action, so no Python need run: a
        teardown stuck holding the interpreter's lock ends too; the launcher judges such a node by its
        end), and a cleaner (shmclean.py, a process of its own) waits for this process to end and, if
        the launcher is gone by then, removes the shared-memory files that no live process uses.
        Without it, a node whose teardown did not return after its launcher had been killed stayed
        up for good.  Call it from the main thread."""
        if self.owner is None:
            return
        signal.signal(signal.SIGALRM, signal.SIG_DFL)
        signal.setitimer(signal.ITIMER_REAL, OWN_TEARDOWN_S)
        me = os.pidfd_open(os.getpid())
        try:
            shmclean.start_cleaner(me, self.owner.fd, OWN_TEARDOWN_S + 2.0, self.shm_before, self.run_dir)
        except OSError as err:  # the launcher, if alive, still removes them
            print(f"{self.name}: cannot start the shared-memory cleaner: {err}", file=sys.stderr, flush=True)
        finally:
            os.close(me)


def finish_orphaned(run_dir: Path, by: str) -> bool:
    """Write the final run.json of a run whose launcher is gone, once every node has ended (its end
    record written, or its process gone); False while one still runs or when run.json is final."""
    run_file = Path(run_dir) / RUN_JSON
    run = read_json(run_file)
    if run is None or run.get("status") != "running":
        return False
    ends = node_ends(run_dir)
    nodes = run.get("nodes", {})
    if any(name not in ends and (ProcessId.from_dict(n) or ProcessId(0, None)).alive() for name, n in nodes.items()):
        return False
    pid = run.get("launcher", {}).get("pid")
    cause = f"the launcher (pid {pid}) ended without ending the run"
    for name, n in nodes.items():
        own = ends.get(name, {})
        n.update(exit_code=own.get("exit_code"), outcome=own.get("outcome", "killed"),
                 cause=own.get("cause", "ended without writing its end (killed)"), last_window=own.get("last_window"))
    run.update(status="failed", failure={"node": "launcher", "cause": cause}, wall_s=time.time() - run["started"],
               end={"cause": cause, "last_window": last_window(ends), "written_by": by, "time": time.time()})
    write_json(run_file, run)
    return True
