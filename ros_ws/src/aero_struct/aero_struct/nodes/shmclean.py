"""The Fast DDS shared-memory files a run leaves in /dev/shm, and their removal; the standard
library alone, so that it also runs as a script (``python -I -S shmclean.py``) in the moment a
node ends.

A participant killed with SIGKILL (or ended by its own teardown limit, runfolder.RunSession
.limit_teardown) leaves its segment and ports behind; a clean exit leaves nothing.  The launcher
removes them once every node has ended.  A node whose launcher is gone starts this file as a script
as it ends: it waits for the node's process to end (a pidfd passed to it), and then, if the launcher
is gone too (its pidfd, likewise), removes them itself::

    python -I -S shmclean.py --node-fd N --owner-fd M --wait S [--run-dir DIR]   (stdin: JSON list of
                                                                                   the names before)

--run-dir only names the run in the process's command line, as every process of a run does.
"""
from __future__ import annotations

import argparse
import fcntl
import json
import os
import re
import select
import subprocess
import sys
import time
from pathlib import Path

SHM_DIR = Path("/dev/shm")
#: Fast DDS shared-memory files: a participant's segment (fastdds_<16 characters>, its lock _el)
#: and a port (fastdds_portN, its locks _el/_sl and the semaphore sem.fastdds_portN_mutex).
_SEGMENT = re.compile(r"^fastdds_([0-9a-z]{16})(_el|_sl)?$")
_PORT = re.compile(r"^(?:sem\.)?fastdds_port(\d{1,5})(_el|_sl|_mutex)?$")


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


def _mapped(shm_dir: Path, ignore: frozenset[int] = frozenset()) -> set[str]:
    """The names of the files in shm_dir that a live process but those in ignore has mapped (from
    /proc/*/maps)."""
    prefix = f"{shm_dir}/"
    names = set()
    for maps in Path("/proc").glob("[0-9]*/maps"):
        if int(maps.parent.name) in ignore:
            continue
        try:
            text = maps.read_text()
        except OSError:
            continue  # ended meanwhile, or not ours to read
        for line in text.splitlines():
            path = line.split(maxsplit=5)[-1] if line.count(" ") >= 5 else ""
            if path.startswith(prefix):
                names.add(path[len(prefix):].removesuffix(" (deleted)"))
    return names


def clean_shared_memory(before: set[str], shm_dir: Path = SHM_DIR, settle_s: float = 1.0,
                        ignore: frozenset[int] = frozenset()) -> list[str]:
    """Remove the Fast DDS shared-memory files that appeared since `before` (shm_names at the run's
    start) and that no live process uses: a segment or port none of whose files a live process has
    mapped and none of whose lock files (`_el`, `_sl`) a live process holds (Fast DDS's own test,
    as `fastdds shm clean` makes it).  A group whose lock file changed less than settle_s ago is
    looked at again after settle_s (a participant being created locks and maps its files a moment
    after it makes them; the survivors of a killed participant touch its files as they close).
    ignore: processes whose mappings do not count, one that has closed its participants (Fast DDS
    keeps the segments a participant read from mapped until its process ends).  Returns the names
    removed."""
    removed, young = _clean_pass(before, shm_dir, settle_s, ignore)
    if young:
        time.sleep(settle_s)
        removed += _clean_pass(before, shm_dir, settle_s, ignore)[0]
    return sorted(removed)


def _clean_pass(before: set[str], shm_dir: Path, settle_s: float,
                ignore: frozenset[int]) -> tuple[list[str], int]:
    """(names removed, groups left because they are younger than settle_s)."""
    groups: dict[tuple, list[str]] = {}
    for name in shm_names(shm_dir) - set(before):
        m = _SEGMENT.match(name) or _PORT.match(name)
        groups.setdefault((m.re is _PORT, m.group(1)), []).append(name)
    mapped = _mapped(shm_dir, ignore) if groups else set()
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


def clean_after(node_fd: int, owner_fd: int | None, wait_s: float, before: set[str], shm_dir: Path = SHM_DIR) -> None:
    """Once the process of pidfd node_fd has ended (at most wait_s seconds from now), clean_shared_memory
    if the process of pidfd owner_fd has ended too (None: it had before anyone looked); otherwise the
    owner, the launcher, removes the files after every node."""
    select.select([node_fd], [], [], wait_s)
    if owner_fd is None or select.select([owner_fd], [], [], 0)[0]:
        clean_shared_memory(before, shm_dir)


def start_cleaner(node_fd: int, owner_fd: int | None, wait_s: float, before: set[str], run_dir=None,
                  shm_dir: Path | None = None) -> subprocess.Popen:
    """This file as a script, in a process (and session) of its own, for clean_after(node_fd,
    owner_fd, wait_s, before): the pidfds passed down, the names before on its stdin."""
    fds = (node_fd,) if owner_fd is None else (node_fd, owner_fd)
    cmd = [sys.executable, "-I", "-S", __file__, "--node-fd", str(node_fd),
           "--owner-fd", str(-1 if owner_fd is None else owner_fd), "--wait", str(wait_s),
           *(["--shm-dir", str(shm_dir)] if shm_dir is not None else []),
           *(["--run-dir", str(run_dir)] if run_dir is not None else [])]
    cleaner = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, pass_fds=fds,
                               start_new_session=True, text=True)
    cleaner.stdin.write(json.dumps(sorted(before)))
    cleaner.stdin.close()
    return cleaner


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="shmclean.py", description=__doc__.split("\n")[0])
    ap.add_argument("--node-fd", type=int, required=True)
    ap.add_argument("--owner-fd", type=int, default=-1, help="-1: the owner had ended before anyone looked")
    ap.add_argument("--wait", type=float, required=True)
    ap.add_argument("--shm-dir", type=Path, default=SHM_DIR)
    ap.add_argument("--run-dir", default=None)
    a = ap.parse_args(argv)
    before = set(json.loads(sys.stdin.read() or "[]"))
    clean_after(a.node_fd, None if a.owner_fd < 0 else a.owner_fd, a.wait, before, a.shm_dir)
    return 0


if __name__ == "__main__":
    sys.exit(main())
