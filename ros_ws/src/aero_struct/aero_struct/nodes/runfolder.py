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
:func:`clean_shared_memory` removes what processes killed during a run left in /dev/shm.
"""
from __future__ import annotations

import fcntl
import json
import os
import re
import select
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from .window import Stopped

RUN_JSON, PROGRESS_JSON, STATUS_DIR = "run.json", "progress.json", "status"
SHM_DIR = Path("/dev/shm")
#: Fast DDS shared-memory files: a participant's segment (fastdds_<16 characters>, its lock _el)
#: and a port (fastdds_portN, its locks _el/_sl and the semaphore sem.fastdds_portN_mutex).
_SEGMENT = re.compile(r"^fastdds_([0-9a-z]{16})(_el|_sl)?$")
_PORT = re.compile(r"^(?:sem\.)?fastdds_port(\d{1,5})(_el|_sl|_mutex)?$")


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
    """The process whose end ends this one (the launcher), watched through a pidfd."""

    def __init__(self, pid: int):
        self.pid = int(pid)
        try:
            self._fd = os.pidfd_open(self.pid)
        except ProcessLookupError:
            self._fd = None  # gone before we looked

    def gone(self) -> bool:
        if self._fd is None:
            return True
        return bool(select.select([self._fd], [], [], 0)[0])  # a pidfd reads ready once the process has ended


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


def shm_names(shm_dir: Path = SHM_DIR) -> set[str]:
    """The names of the Fast DDS files in shm_dir now."""
    try:
        return {n for n in os.listdir(shm_dir) if _SEGMENT.match(n) or _PORT.match(n)}
    except FileNotFoundError:
        return set()


def _locked_by_someone(path: Path) -> bool:
    """Whether a live process holds a lock on path (Fast DDS's own test: try to take it)."""
    try:
        with open(path, "ab") as f:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    return False


def _mapped(shm_dir: Path) -> set[str]:
    """The names of the files in shm_dir that a live process has mapped (from /proc/*/maps)."""
    prefix = f"{shm_dir}/"
    names = set()
    for maps in Path("/proc").glob("[0-9]*/maps"):
        try:
            text = maps.read_text()
        except OSError:
            continue  # ended meanwhile, or not ours to read
        for line in text.splitlines():
            path = line.split(maxsplit=5)[-1] if line.count(" ") >= 5 else ""
            if path.startswith(prefix):
                names.add(path[len(prefix):].removesuffix(" (deleted)"))
    return names


def clean_shared_memory(before: set[str], shm_dir: Path = SHM_DIR, settle_s: float = 1.0) -> list[str]:
    """Remove the Fast DDS shared-memory files that appeared since `before` (shm_names at the run's
    start) and that no live process uses: a segment or port none of whose files a live process has
    mapped and none of whose lock files (`_el`, `_sl`) a live process holds (Fast DDS's own test,
    as `fastdds shm clean` makes it).  A group whose lock file changed less than settle_s ago is
    looked at again after settle_s (a participant being created locks and maps its files a moment
    after it makes them; the survivors of a killed participant touch its files as they close).
    Returns the names removed."""
    removed, young = _clean_pass(before, shm_dir, settle_s)
    if young:
        time.sleep(settle_s)
        removed += _clean_pass(before, shm_dir, settle_s)[0]
    return sorted(removed)


def _clean_pass(before: set[str], shm_dir: Path, settle_s: float) -> tuple[list[str], int]:
    """(names removed, groups left because they are younger than settle_s)."""
    groups: dict[tuple, list[str]] = {}
    for name in shm_names(shm_dir) - set(before):
        m = _SEGMENT.match(name) or _PORT.match(name)
        groups.setdefault((m.re is _PORT, m.group(1)), []).append(name)
    mapped = _mapped(shm_dir) if groups else set()
    removed, young = [], 0
    now = time.time()
    for (is_port, key), names in groups.items():
        locks = [shm_dir / f"fastdds_{'port' if is_port else ''}{key}{s}" for s in ("_el", "_sl")]
        try:
            if any(now - lk.stat().st_ctime < settle_s for lk in locks if lk.exists()):
                young += 1
                continue
        except FileNotFoundError:
            continue  # its owner removed it meanwhile
        if mapped.intersection(names) or any(lk.exists() and _locked_by_someone(lk) for lk in locks):
            continue
        for name in names:
            try:
                (shm_dir / name).unlink()
                removed.append(name)
            except FileNotFoundError:
                pass
    return removed, young
