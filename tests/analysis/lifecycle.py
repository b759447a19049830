"""What the run-lifecycle tests share (test_run_lifecycle.py, test_chaos.py): the processes of a
run, its progress, the shared-memory files, and the checks of a run folder after any end."""
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from aero_struct.nodes.shmclean import shm_names
from analysis import recording

BIN = Path(sys.executable).parent
BASE_DOMAIN = int(os.environ.get("ROS_DOMAIN_ID", "100"))
#: launch() in a process of its own, as `aeroharvest cosim` runs it, optionally with commands in place of
#: some nodes' (launch(commands=...)): python -c LAUNCHER RUN_DIR DOMAIN PEER_TIMEOUT T_END [COMMANDS_JSON]
LAUNCHER = """
import json, sys
from aero_struct import SectionParams
from aero_struct.nodes.structure_node import StructureConfig
from analysis.launch import launch
from euler_flow.nodes.flow_node import FlowConfig
run_dir, dom, peer, t_end = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
sec = SectionParams().as_dict()
cmds = json.loads(sys.argv[5]) if len(sys.argv) > 5 else {}
rec = launch(__import__("pathlib").Path(run_dir), StructureConfig(section=sec, t_end=t_end, peer_timeout=peer),
             FlowConfig(section=sec, peer_timeout=peer), dom, quiet=True, commands=cmds)
sys.exit(0 if rec["status"] == "ok" else 1)
"""
#: flow_node whose rclpy teardown never returns (NodeRuntime.close hangs, its DDS participant alive,
#: SIGINT and SIGTERM ignored): what a node stuck in rclpy's teardown looks like from outside
HANGING_FLOW = """
import signal, sys, time
from aero_struct.nodes import runtime
def hang(self):
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    time.sleep(600)
runtime.NodeRuntime.close = hang
from euler_flow.nodes.flow_node import main
sys.exit(main(sys.argv[1:]))
"""
FAULTY_FLOW = Path(__file__).with_name("faulty_flow.py")


def run_pids(run_dir: Path) -> list[int]:
    """Every process whose command line names the run folder."""
    out = subprocess.run(["pgrep", "-f", str(run_dir)], capture_output=True, text=True)
    return [int(p) for p in out.stdout.split() if int(p) != os.getpid()]


def still_up(run_dir: Path) -> str:
    """The processes of the run still up, each with its state and the last lines of its node's log:
    what a failed wait for their end names."""
    names = {}
    try:
        names = {n["pid"]: name for name, n in json.loads((run_dir / "run.json").read_text())["nodes"].items()}
    except (OSError, ValueError, KeyError):
        pass
    lines = []
    for pid in run_pids(run_dir):
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
            wchan = Path(f"/proc/{pid}/wchan").read_text()
        except OSError:
            continue
        name = names.get(pid, "?")
        log = run_dir / "logs" / f"{name}.log"
        tail = log.read_text().strip().splitlines()[-3:] if log.is_file() else []
        lines.append(f"{name} (pid {pid}, state {state}, wchan {wchan}): {tail}")
    return "; ".join(lines) or "none"


def node_pid(run_dir: Path, name: str) -> int:
    return json.loads((run_dir / "run.json").read_text())["nodes"][name]["pid"]


def wait_for(predicate, timeout: float, what, step: float = 0.02) -> float:
    """Seconds until predicate() held; AssertionError(what) after timeout (what: a string, or a
    callable giving it then)."""
    t0 = time.monotonic()
    while not predicate():
        assert time.monotonic() - t0 < timeout, f"{what() if callable(what) else what} within {timeout:g} s"
        time.sleep(step)
    return time.monotonic() - t0


def window_reached(run_dir: Path, n: int) -> bool:
    try:
        return json.loads((run_dir / "progress.json").read_text())["window"] >= n
    except (OSError, ValueError, KeyError):
        return False


def start_launcher(run_dir: Path, dom: int, peer: float, t_end: float, delay: tuple | None = None,
                   flow: list[str] | None = None) -> subprocess.Popen:
    """The launcher in a process of its own; delay (AT, SECONDS): flow_node delays its answer at
    window AT by SECONDS (faulty_flow.py); flow: flow_node's command instead."""
    args = [sys.executable, "-c", LAUNCHER, str(run_dir), str(dom), f"{peer:g}", f"{t_end:g}"]
    if delay is not None:
        flow = [sys.executable, str(FAULTY_FLOW), "--fault", "delay", "--at", str(delay[0]),
                "--seconds", f"{delay[1]:g}"]
    if flow is not None:
        args.append(json.dumps({"flow_node": flow}))
    return subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def check_run_folder(run_dir: Path, shm_before: set[str]) -> dict:
    """After any end of a run: run.json final with a cause, the recording closed (by the recorder or
    finalised by the launcher), read alike by rosbags and by the mcap reader, its committed states
    0..last with no gap, last = run.json's last committed window; no shared-memory file of the run
    left.  Returns run.json."""
    run = json.loads((run_dir / "run.json").read_text())
    assert run["status"] in ("ok", "failed", "interrupted"), run["status"]
    assert run["end"]["cause"], run["end"]
    bag = run_dir / "bag"
    info = recording.info(bag)
    assert info["finalised"] and info["status"] == "closed", info
    st = recording.committed_states(bag)
    np.testing.assert_array_equal(st.step, np.arange(len(st)))  # no gap
    assert run["end"]["last_window"] == st.step[-1], (run["end"], st.step[-1])
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == "/aeroharvest/state"]
        assert sum(1 for _ in reader.messages(connections=conns)) == len(st)
    with open(recording.mcap_path(bag), "rb") as fh:
        summary = make_reader(fh).get_summary()
    counts = {summary.channels[k].topic: v for k, v in summary.statistics.channel_message_counts.items()}
    assert counts["/aeroharvest/state"] == len(st)
    assert shm_names() - shm_before == set(), shm_names() - shm_before
    return run
