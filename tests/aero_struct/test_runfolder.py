"""Rung 6 without ROS: the run folder the launcher and the nodes share (aero_struct.nodes.runfolder):
the owner watch, process identity, each node's end, the last node standing writing run.json, and
the removal of the shared-memory files of ended processes, and a node's own limit on its teardown
with the cleaner it leaves behind."""
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from aero_struct.nodes import shmclean
from aero_struct.nodes.runfolder import (
    OWN_TEARDOWN_S,
    PROGRESS_JSON,
    RUN_JSON,
    Owner,
    ProcessId,
    RunSession,
    finish_orphaned,
    node_ends,
    write_json,
)
from aero_struct.nodes.shmclean import clean_shared_memory
from aero_struct.nodes.window import Stopped


def _child(code: str = "import time; time.sleep(60)") -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)


class FakeClock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_the_owner_is_watched_through_its_pidfd():
    p = _child()
    try:
        owner = Owner(p.pid)
        assert not owner.gone()
        p.kill()
        p.wait()
        assert owner.gone()  # and stays gone, whatever process takes the pid later
    finally:
        p.kill()
    assert Owner(2 ** 22 + 1).gone()  # above the kernel's pid limit: no such process


def test_a_zombie_has_ended_and_a_reused_pid_is_another_process():
    me = ProcessId.of(os.getpid())
    assert me.alive() and me.start is not None
    assert not ProcessId(me.pid, me.start + 1).alive()  # the same pid started at another time
    p = _child("pass")
    pid = ProcessId.of(p.pid)
    deadline = time.monotonic() + 30
    while pid.alive() and time.monotonic() < deadline:  # exits at once; not reaped yet: a zombie
        time.sleep(0.01)
    assert not pid.alive() and p.poll() is not None


def test_guard_stops_every_wait_once_the_owner_is_gone_looking_ten_times_a_second():
    p = _child()
    clock = FakeClock()
    s = RunSession("structure_node", None, p.pid, clock=clock)
    s.guard()
    p.kill()
    p.wait()
    clock.t = 0.05
    s.guard()  # looked at 0.05 s ago: not yet
    clock.t = 0.1
    with pytest.raises(Stopped, match=rf"^the launcher \(pid {p.pid}\) is gone$"):
        s.guard()
    RunSession("flow_node").guard()  # a node started alone has no owner


def test_progress_is_written_at_most_once_a_second_and_atomically(tmp_path):
    clock = FakeClock()
    s = RunSession("structure_node", tmp_path, None, clock=clock)
    s.progress(window=1)
    clock.t = 0.5
    s.progress(window=2)
    assert json.loads((tmp_path / PROGRESS_JSON).read_text())["window"] == 1
    s.progress(window=3, final=True)
    assert json.loads((tmp_path / PROGRESS_JSON).read_text())["window"] == 3
    assert sorted(p.name for p in tmp_path.iterdir()) == [PROGRESS_JSON]  # no temporary file left


def _running(tmp_path, nodes: dict, launcher: int) -> None:
    write_json(tmp_path / RUN_JSON, {"status": "running", "started": time.time() - 5.0,
                                     "launcher": {"pid": launcher, "start": None},
                                     "nodes": {k: v.as_dict() for k, v in nodes.items()}})


def test_the_last_node_standing_writes_the_end_of_a_run_whose_launcher_is_gone(tmp_path):
    launcher, flow = _child(), _child()
    try:
        _running(tmp_path, {"recorder": ProcessId.of(os.getpid()), "flow_node": ProcessId.of(flow.pid),
                            "structure_node": ProcessId(2 ** 22 + 1, 1)}, launcher.pid)  # one killed: gone
        launcher.kill()
        launcher.wait()
        RunSession("recorder", tmp_path, launcher.pid).end("stopped", "stopped: the launcher is gone", 3, 41)
        run = json.loads((tmp_path / RUN_JSON).read_text())
        assert run["status"] == "running"  # flow_node still runs: not the last one
        assert node_ends(tmp_path)["recorder"]["last_window"] == 41
        flow.kill()
        flow.wait()
        assert finish_orphaned(tmp_path, "flow_node")
    finally:
        launcher.kill()
        flow.kill()
    run = json.loads((tmp_path / RUN_JSON).read_text())
    assert run["status"] == "failed" and run["failure"]["node"] == "launcher"
    assert run["end"] == {**run["end"], "last_window": 41, "written_by": "flow_node",
                          "cause": f"the launcher (pid {launcher.pid}) ended without ending the run"}
    assert run["nodes"]["structure_node"]["outcome"] == "killed"
    assert run["nodes"]["recorder"]["outcome"] == "stopped"
    assert not finish_orphaned(tmp_path, "flow_node")  # final: written once


def test_a_node_whose_launcher_lives_writes_only_its_own_end(tmp_path):
    _running(tmp_path, {"flow_node": ProcessId.of(os.getpid())}, os.getpid())
    RunSession("flow_node", tmp_path, os.getpid()).end("ok", "", 0, 100)
    assert json.loads((tmp_path / RUN_JSON).read_text())["status"] == "running"
    assert node_ends(tmp_path)["flow_node"]["outcome"] == "ok"


def _holding(path, how: str) -> subprocess.Popen:
    """A process that holds path as a live Fast DDS participant does: 'lock' (an exclusive flock,
    as on a lock file) or 'map' (mapped, as a segment, no lock)."""
    hold = {"lock": "import fcntl; fcntl.flock(f, fcntl.LOCK_EX)",
            "map": "import mmap; m = mmap.mmap(f.fileno(), 4096)"}[how]
    p = _child(f"import time; f = open({str(path)!r}, 'r+b'); {hold}; print('held', flush=True); time.sleep(60)")
    assert p.stdout.readline().strip() == "held"
    return p


def test_only_the_unused_shared_memory_files_new_since_the_start_are_removed(tmp_path):
    old = {"fastdds_00000000000000aa", "fastdds_00000000000000aa_el"}  # from before the run: kept
    dead = ["fastdds_0123456789abcdef", "fastdds_0123456789abcdef_el"]
    live = ["fastdds_fedcba9876543210", "fastdds_fedcba9876543210_el"]
    port = ["fastdds_port7411", "fastdds_port7411_el", "sem.fastdds_port7411_mutex"]
    port_no_lock = ["fastdds_port7413", "sem.fastdds_port7413_mutex"]
    mapped = ["fastdds_1111111111111111", "fastdds_1111111111111111_el"]  # its lock free, its segment mapped
    other = ["lttng-ust-wait-6"]
    for name in [*old, *dead, *live, *port, *port_no_lock, *mapped, *other]:
        (tmp_path / name).write_bytes(b"\0" * 4096)
    holder, mapper = _holding(tmp_path / live[1], "lock"), _holding(tmp_path / mapped[0], "map")
    try:
        # a group whose lock file is younger than settle_s is looked at once more after settle_s
        # (a group without one has no such grace)
        t0 = time.monotonic()
        removed = clean_shared_memory(old, tmp_path, settle_s=0.5)
        assert time.monotonic() - t0 >= 0.5
    finally:
        for p in (holder, mapper):
            p.kill()
            p.wait()
    assert removed == sorted(dead + port + port_no_lock)
    assert sorted(os.listdir(tmp_path)) == sorted([*old, *live, *mapped, *other])
    assert clean_shared_memory(old, tmp_path, settle_s=0.01) == sorted(mapped + live)  # their processes ended


def test_a_node_whose_teardown_hangs_ends_itself_at_its_own_limit():
    """RunSession.limit_teardown: SIGALRM, by its default action, OWN_TEARDOWN_S after it was armed,
    whatever the process does (here a sleep with SIGINT and SIGTERM ignored, as a stuck teardown)."""
    owner = _child()
    code = ("import signal, time; from aero_struct.nodes.runfolder import RunSession; "
            f"RunSession('flow_node', None, {owner.pid}).limit_teardown(); "
            "[signal.signal(s, signal.SIG_IGN) for s in (signal.SIGINT, signal.SIGTERM)]; "
            "print('armed', flush=True); time.sleep(600)")
    p = _child(code)
    try:
        assert p.stdout.readline().strip() == "armed"
        t0 = time.monotonic()
        p.wait(timeout=OWN_TEARDOWN_S + 30)
        lived = time.monotonic() - t0
    finally:
        p.kill()
        owner.kill()
    assert p.returncode == -signal.SIGALRM
    assert OWN_TEARDOWN_S - 0.5 < lived < OWN_TEARDOWN_S + 5.0, lived


def _cleaner(node: subprocess.Popen, owner: subprocess.Popen, shm_dir, before=()) -> subprocess.Popen:
    """shmclean.py as a node starts it (pidfds of the node and of its launcher passed down)."""
    fds = os.pidfd_open(node.pid), os.pidfd_open(owner.pid)
    try:
        return shmclean.start_cleaner(*fds, 60.0, set(before), shm_dir=shm_dir)
    finally:
        for fd in fds:
            os.close(fd)


def test_the_cleaner_waits_for_its_node_and_removes_the_files_only_once_the_launcher_is_gone(tmp_path):
    dead = ["fastdds_0123456789abcdef", "fastdds_0123456789abcdef_el", "fastdds_port7415", "fastdds_port7415_el"]
    old = ["fastdds_00000000000000aa"]  # there before the node started: kept
    for name in dead + old:
        (tmp_path / name).write_bytes(b"\0" * 4096)
    node, owner = _child(), _child()
    try:
        alive = _cleaner(node, owner, tmp_path, old)  # the launcher alive: it removes them, not the cleaner
        node.kill()
        assert alive.wait(timeout=30) == 0
        assert sorted(os.listdir(tmp_path)) == sorted(dead + old)
        node = _child()
        orphan = _cleaner(node, owner, tmp_path, old)
        owner.kill()
        owner.wait()
        time.sleep(0.5)
        assert orphan.poll() is None and sorted(os.listdir(tmp_path)) == sorted(dead + old)  # the node still runs
        node.kill()
        assert orphan.wait(timeout=30) == 0
    finally:
        node.kill()
        owner.kill()
    assert os.listdir(tmp_path) == old
