"""Rung 7 on real processes: runs that leave nothing behind.  The launcher killed, a detached run
followed with `status` and ended with `stop`, a killed recorder whose recording the launcher
finalises; after each, no process of the run, no shared-memory file of it, the recording closed
and readable, and the run folder naming how the run ended."""
import json
import os
import signal
import subprocess
import sys
import time

import pytest
from lifecycle import (
    BASE_DOMAIN,
    BIN,
    HANGING_FLOW,
    check_run_folder,
    node_pid,
    run_pids,
    start_launcher,
    still_up,
    wait_for,
    window_reached,
)

from aero_struct.nodes.runfolder import OWN_TEARDOWN_S, ProcessId, node_ends
from aero_struct.nodes.shmclean import shm_names
from aero_struct.nodes.structure_node import RECORDER_LAG
from analysis import recording

pytestmark = pytest.mark.ros
PEER = 10.0  # the default peer timeout


def domain(offset: int) -> int:
    return 1 + (BASE_DOMAIN + 120 + offset) % 232


def aeroharvest(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / "aeroharvest"), *args], capture_output=True, text=True, timeout=timeout)


def cosim(run_dir, dom: int, *extra: str) -> list[str]:
    return [str(BIN / "aeroharvest"), "cosim", "--t-end", "3000", "--bag", str(run_dir), "--domain-id", str(dom),
            *extra]


def test_a_killed_launcher_stops_every_node_and_the_run_folder_says_how_it_ended(tmp_path):
    """The issue's case: `aeroharvest cosim` killed with SIGKILL in the middle of a run."""
    run_dir, before = tmp_path / "run", shm_names()
    proc = subprocess.Popen(cosim(run_dir, domain(0)), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        # structure_node runs at most RECORDER_LAG windows ahead of what the recorder has written, so
        # at this window the recording holds window 500 whatever the recorder's lag (it lagged the
        # structure by 430 windows in one run of this test that waited for window 500 alone)
        wait_for(lambda: window_reached(run_dir, 500 + RECORDER_LAG), 120, f"window {500 + RECORDER_LAG}")
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
        took = wait_for(lambda: not run_pids(run_dir), 2 * PEER, lambda: f"every node gone (up: {still_up(run_dir)})")
    finally:
        for pid in run_pids(run_dir):
            os.kill(pid, signal.SIGKILL)
    run = check_run_folder(run_dir, before)
    gone = f"the launcher (pid {proc.pid}) is gone"
    assert run["status"] == "failed" and run["failure"] == {
        "node": "launcher", "cause": f"the launcher (pid {proc.pid}) ended without ending the run"}
    assert run["end"]["written_by"] in ("recorder", "flow_node", "structure_node")
    for name, node in run["nodes"].items():
        assert (node["outcome"], node["cause"], node["exit_code"]) == ("stopped", f"stopped: {gone}", 3), name
        log = (run_dir / "logs" / f"{name}.log").read_text().strip().splitlines()
        assert log[-1] == f"{name}: stopped: {gone}", (name, log[-3:])
    assert recording.info(run_dir / "bag")["end"]["reason"] == f"stopped: {gone}"
    assert run["end"]["last_window"] >= 500
    assert run["nodes"]["structure_node"]["last_window"] == run["end"]["last_window"]
    rep = aeroharvest("report", str(run_dir), "--window", "50", "--json")
    assert rep.returncode == 0, rep.stderr
    res = json.loads(rep.stdout)
    assert not res["complete"] and res["gaps"] == 0 and res["windows"] == run["end"]["last_window"]
    assert res["run_end"] == {"status": "failed", "cause": run["failure"]["cause"],
                              "last_window": run["end"]["last_window"]}
    print(f"launcher SIGKILL: every node gone {took:.2f} s after; last committed window {run['end']['last_window']}")


def test_a_node_stuck_in_its_teardown_after_the_launcher_was_killed_ends_itself_and_leaves_nothing(tmp_path):
    """flow_node's rclpy teardown never returns (HANGING_FLOW: its DDS participant alive, SIGINT and
    SIGTERM ignored), and no launcher is left to kill it: its own limit ends it OWN_TEARDOWN_S after
    its end (SIGALRM), and the cleaner it started then removes the shared memory its participant
    held.  Before that limit such a node stayed up for good."""
    run_dir, before = tmp_path / "run", shm_names()
    proc = start_launcher(run_dir, domain(3), PEER, 3000.0, flow=[sys.executable, "-c", HANGING_FLOW])
    try:
        wait_for(lambda: window_reached(run_dir, 300), 120, "window 300")
        flow = ProcessId.of(node_pid(run_dir, "flow_node"))
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
        wait_for(lambda: "flow_node" in node_ends(run_dir), 2 * PEER, "flow_node's end written")
        wait_for(lambda: not flow.alive(), OWN_TEARDOWN_S + PEER, lambda: f"flow_node gone (up: {still_up(run_dir)})")
        gone = time.time()
        wait_for(lambda: not run_pids(run_dir), PEER,
                 lambda: f"every process of the run gone (up: {still_up(run_dir)})")
    finally:
        for pid in run_pids(run_dir):
            os.kill(pid, signal.SIGKILL)
    lived = gone - node_ends(run_dir)["flow_node"]["ended"]
    assert OWN_TEARDOWN_S - 0.2 < lived < OWN_TEARDOWN_S + 5.0, lived  # its own limit, not more (+ a slow poll)
    run = check_run_folder(run_dir, before)  # no shared-memory file left: the cleaner removed the participant's
    assert run["status"] == "failed" and run["failure"]["node"] == "launcher"
    assert {name: n["outcome"] for name, n in run["nodes"].items()} == dict.fromkeys(run["nodes"], "stopped")
    assert run["nodes"]["flow_node"]["exit_code"] == 3  # judged by its end
    print(f"flow_node stuck in its teardown: gone {lived:.2f} s after its end, nothing left")


def test_a_detached_run_is_followed_with_status_and_ended_with_stop(tmp_path):
    run_dir, before = tmp_path / "run", shm_names()
    t0 = time.monotonic()
    out = subprocess.run(cosim(run_dir, domain(1), "--detach", "--json"), capture_output=True, text=True, timeout=120)
    started = time.monotonic() - t0
    try:
        assert out.returncode == 0, out.stderr
        rec = json.loads(out.stdout)
        launcher = rec["launcher"]["pid"]
        assert rec["status"] == "running" and os.getsid(launcher) == launcher  # a session of its own
        wait_for(lambda: window_reached(run_dir, 200), 120, "window 200")
        st = json.loads(aeroharvest("status", str(run_dir), "--json").stdout)
        assert st["status"] == "running" and st["windows"] == 15000 and st["windows_done"] >= 200
        assert st["expected_end_in_s"] > 0 and st["launcher"]["alive"]
        assert all(n["alive"] for n in st["nodes"].values()) and set(st["nodes"]) == {
            "recorder", "flow_node", "structure_node"}
        time.sleep(1.5)
        later = json.loads(aeroharvest("status", str(run_dir), "--json").stdout)
        assert later["windows_done"] > st["windows_done"]
        text = aeroharvest("status", str(run_dir)).stdout
        assert text.startswith(f"run {run_dir}: running for ") and " of 15000 " in text and "expected end in" in text
        stop = aeroharvest("stop", str(run_dir), "--json")
        assert stop.returncode == 0, stop.stderr
        st = json.loads(stop.stdout)
        assert st["status"] == "interrupted" and st["cause"] == "the launcher received SIGTERM"
        assert not st["launcher"]["alive"] and not any(n["alive"] for n in st["nodes"].values())
        wait_for(lambda: not run_pids(run_dir), 2 * PEER,
                 lambda: f"every process of the run gone (up: {still_up(run_dir)})")
    finally:
        for pid in run_pids(run_dir):
            os.kill(pid, signal.SIGKILL)
    run = check_run_folder(run_dir, before)
    assert run["end"]["recording"] == "closed by the recorder" and run["end"]["last_window"] > later["windows_done"]
    assert (run_dir / "logs" / "launcher.log").read_text().strip().splitlines()[-1] == (
        "aeroharvest: run interrupted: the launcher received SIGTERM")
    again = aeroharvest("stop", str(run_dir))  # already ended: says so, changes nothing
    assert again.returncode == 0
    assert again.stdout.startswith(f"run {run_dir}: interrupted (the launcher received SIGTERM)")
    print(f"--detach returned in {started:.2f} s")


def test_status_and_stop_refuse_a_folder_that_is_not_a_run(tmp_path):
    for command in ("status", "stop"):
        out = aeroharvest(command, str(tmp_path))
        assert out.returncode == 2
        assert out.stderr.strip().splitlines() == [
            f"aeroharvest: error: {tmp_path} is not a run folder of aeroharvest cosim (no run.json)"]


def test_a_killed_recorder_leaves_a_recording_the_launcher_finalises(tmp_path):
    run_dir, before = tmp_path / "run", shm_names()
    proc = subprocess.Popen(cosim(run_dir, domain(2)), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        wait_for(lambda: window_reached(run_dir, 300), 120, "window 300")
        os.kill(node_pid(run_dir, "recorder"), signal.SIGKILL)
        _, err = proc.communicate(timeout=60)
    finally:
        for pid in run_pids(run_dir):
            os.kill(pid, signal.SIGKILL)
    assert proc.returncode == 1
    assert err.strip().splitlines()[-1].startswith("aeroharvest: cosim failed: recorder: killed by signal SIGKILL")
    assert run_pids(run_dir) == []
    run = check_run_folder(run_dir, before)  # the killed recorder's shared memory removed too
    assert run["end"]["recording"] == "finalised by the launcher" and run["end"]["shm_files_removed"] > 0
    assert recording.info(run_dir / "bag")["end"]["reason"] == "repaired"
    assert not (run_dir / ".bag.repairing").exists()
