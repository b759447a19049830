"""Rung 7, faults at random: short strip-theory co-simulations in a row, each with one fault at a
random moment of the run: SIGKILL, SIGTERM or SIGINT of the launcher or of a random node, a node
stopped with SIGSTOP (and never continued by the test) beyond the peer timeout, or one answer of
flow_node delayed by half the peer timeout.  After each: no process of the run within twice the
peer timeout of the fault, no shared-memory file of it, the recording closed and readable by
rosbags and mcap up to its last committed window with no gap, the cause in run.json, and the
expected status.  The default suite runs one run of each kind; --slow runs thirty."""
import json
import os
import random
import re
import signal
import time

import numpy as np
import pytest
from lifecycle import BASE_DOMAIN, check_run_folder, node_pid, run_pids, start_launcher, wait_for, window_reached

from aero_struct import SectionParams, StripTheory, Transducer
from aero_struct.cosim import FlowPartition, StructurePartition, run_in_process
from aero_struct.nodes.shmclean import shm_names
from analysis import recording

pytestmark = pytest.mark.ros
PEER = 3.0  # the peer timeout of these runs (s): detection takes it, stopping about 1 s more
T_END = 1000.0  # 5000 windows, about 8 s
NODES = ("recorder", "flow_node", "structure_node")
KINDS = ("launcher:SIGKILL", "launcher:SIGTERM", "launcher:SIGINT", "node:SIGKILL", "node:SIGTERM", "node:SIGINT",
         "node:SIGSTOP", "delay")


def domain(offset: int) -> int:
    return 1 + (BASE_DOMAIN + 130 + offset) % 232


def plan(n: int, seed: int) -> list[tuple[str, str, float]]:
    """n faults (kind, node, when): every kind once first (in a random order), then at random; when
    is seconds after the first window, or for a delay the window whose answer is late."""
    rng = random.Random(seed)
    kinds = rng.sample(KINDS, len(KINDS)) + [rng.choice(KINDS) for _ in range(n - len(KINDS))]
    return [(k, rng.choice(NODES), rng.randint(50, 4000) if k == "delay" else rng.uniform(0.1, 2.5)) for k in kinds]


@pytest.fixture(scope="module")
def reference():
    """The undisturbed run, coupled in one process: what a delayed run must reproduce."""
    sec = SectionParams()
    aero = StripTheory(sec)
    part = StructurePartition(sec, Transducer("plunge", 0.2, 1.0), 7.0, aero.structural_terms(), 0.2, 0.01)
    states, _ = run_in_process(part, FlowPartition(aero, 0.2), int(round(T_END / 0.2)))
    return states


def one_run(run_dir, dom: int, kind: str, node: str, when: float, reference) -> dict:
    before = shm_names()
    proc = start_launcher(run_dir, dom, PEER, T_END, (when, PEER / 2) if kind == "delay" else None)
    try:
        wait_for(lambda: window_reached(run_dir, 1) or proc.poll() is not None, 120, "the first window")
        assert proc.poll() is None, (run_dir / "run.json").read_text()
        if kind == "delay":
            proc.wait(120)
            t_fault = time.monotonic()
        else:
            time.sleep(when)
            who, sig = kind.split(":")
            pid = proc.pid if who == "launcher" else node_pid(run_dir, node)
            t_fault = time.monotonic()
            os.kill(pid, getattr(signal, sig))
            proc.wait(120)
        while run_pids(run_dir):  # from the fault (for a delay: from the launcher's end)
            assert time.monotonic() - t_fault < 2 * PEER, f"{kind} {node}: a process left {2 * PEER:g} s after"
            time.sleep(0.02)
        stop_s = time.monotonic() - t_fault
    finally:
        for pid in run_pids(run_dir):
            os.kill(pid, signal.SIGKILL)
    run = check_run_folder(run_dir, before)
    expect = {"launcher:SIGKILL": ("failed", "launcher"), "delay": ("ok", None)}.get(
        kind, ("interrupted", None) if kind.startswith("launcher") else ("failed", node))
    assert run["status"] == expect[0], (kind, node, run["status"], run["end"])
    if kind.startswith("node") and kind != "node:SIGSTOP":
        assert run["failure"]["node"] == node, (kind, run["failure"])
    if kind == "node:SIGSTOP":  # the peer that waited for it names the silence
        peer = {"structure_node": "flow_node"}.get(node, "structure_node")
        fail = run["failure"]
        assert fail["node"] == peer and re.search(r"(for|within) 3 s", fail["cause"]), fail
    if kind == "delay":
        st = recording.committed_states(run_dir / "bag")
        assert len(st) == len(reference)
        np.testing.assert_allclose(np.c_[st.q, st.qd, st.v], reference, rtol=1e-12, atol=1e-15)
    return {"kind": kind, "node": node, "status": run["status"], "cause": run["end"]["cause"],
            "last_window": run["end"]["last_window"], "stop_s": stop_s}


def _chaos(tmp_path, faults, reference) -> None:
    results = []
    for i, (kind, node, when) in enumerate(faults):
        results.append(one_run(tmp_path / f"run{i}", domain(i), kind, node, when, reference))
    counts = {k: sum(r["kind"] == k for r in results) for k in KINDS}
    longest = max(r["stop_s"] for r in results if r["kind"] != "delay")
    print(f"\nchaos: {len(results)} runs, faults {json.dumps(counts)}, leftovers 0 processes and 0 shared-memory "
          f"files, windows lost 0, longest time from the fault to the last process gone {longest:.2f} s")
    for r in results:
        print(f"  {r['kind']:17s} {r['node'] if r['kind'].startswith('node') else '':15s} {r['status']:11s} "
              f"window {r['last_window']:5d}  stopped in {r['stop_s']:.2f} s  {r['cause']}")


def test_one_fault_of_each_kind_leaves_nothing_behind(tmp_path, reference):
    _chaos(tmp_path, plan(len(KINDS), seed=2026), reference)


@pytest.mark.slow
def test_thirty_runs_with_random_faults_leave_nothing_behind(tmp_path, reference):
    _chaos(tmp_path, plan(30, seed=17), reference)
