"""Rung 7 on real processes: structure_node, flow_node and the recorder over ROS 2 (Fast DDS),
against the monolithic BDF2 march, the recording's round trip, replay and every fault."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from aero_struct import InputError, SectionParams, Transducer
from aero_struct.nodes.structure_node import StructureConfig
from analysis import recording
from analysis.launch import launch
from analysis.report import analyse
from analysis.runs import run_lco, system_factory
from euler_flow.nodes.flow_node import FlowConfig

pytestmark = pytest.mark.ros

SEC = SectionParams()
TR = Transducer("plunge", 0.2, 1.0)
KEYS = ("alpha", "xi", "v", "power", "period")
BIN = Path(sys.executable).parent
BASE_DOMAIN = int(os.environ.get("ROS_DOMAIN_ID", "100"))
FAULTY_FLOW = Path(__file__).with_name("faulty_flow.py")  # flow_node corrupting one answer


def domain(offset: int) -> int:
    """A domain of its own for each run of this module (1..232), away from the suite's base id."""
    return 1 + (BASE_DOMAIN + 7 + offset) % 232


def configs(t_end=3000.0, coupling="implicit", accel="iqn-ils", peer_timeout=10.0):
    s = StructureConfig(ustar=7.0, mount="plunge", chi=0.2, r=1.0, section=SEC.as_dict(), t_end=t_end,
                        coupling=coupling, accel=accel, peer_timeout=peer_timeout, wait_ready=("recorder",))
    f = FlowConfig(aero="strip", section=SEC.as_dict(), peer_timeout=peer_timeout)
    return s, f


@pytest.fixture(scope="module")
def monolithic():
    return run_lco(system_factory("strip", SEC, TR)(7.0), "bdf2", 0.2).measure


def in_process(n: int, coupling: str, accel: str, ustar: float = 7.0) -> tuple[np.ndarray, np.ndarray]:
    """The committed (q, q', v) and the exchanges of each window of cosim.run_in_process: the same
    partitions as the nodes', no ROS."""
    from aero_struct import StripTheory
    from aero_struct.cosim import FlowPartition, StructurePartition, run_in_process

    aero = StripTheory(SEC)
    part = StructurePartition(SEC, TR, ustar, aero.structural_terms(), 0.2, 0.01)
    return run_in_process(part, FlowPartition(aero, 0.2), n, coupling, accel)


def committed(run_dir: Path) -> np.ndarray:
    st = recording.committed_states(run_dir / "bag")
    return np.column_stack([st.q, st.qd, st.v])


@pytest.fixture(scope="module")
def implicit_run(tmp_path_factory):
    """The module's 3000-tau run, on the default acceleration (interface Newton)."""
    run_dir = tmp_path_factory.mktemp("implicit") / "run"
    record = launch(run_dir, *configs(accel="newton"), domain_id=domain(0), quiet=True)
    assert record["status"] == "ok", record
    return run_dir, record


def test_implicit_cosimulation_reproduces_the_monolithic_cycle_and_its_in_process_run(implicit_run, monolithic):
    """accel newton over ROS: the flow's interface Jacobian in every Loads, the accepted shift in the
    next window's first Motion.  The messages carry float64 exactly, so the distributed run is the
    in-process one (cosim.run_in_process) bit for bit; about one exchange a window."""
    run_dir, record = implicit_run
    res = analyse(run_dir)
    assert res["complete"] and res["gaps"] == 0 and res["windows"] == 15000
    assert res["status"] == "settled"
    for key in KEYS:  # strip theory's flow is linear: its Jacobian is exact (measured 1.5e-13 in process)
        assert res[key] == pytest.approx(getattr(monolithic, key), rel=1e-9), key
    assert res["coupling_iterations_mean"] < 1.02 and res["coupling_iterations_max"] <= 2
    np.testing.assert_array_equal(committed(run_dir), in_process(15000, "implicit", "newton")[0])
    for name, node in record["nodes"].items():
        assert node["exit_code"] == 0 and node["pid"] > 0, name
    saved = json.loads((run_dir / "run.json").read_text())
    assert saved["status"] == "ok" and set(saved["nodes"]) == {"recorder", "flow_node", "structure_node"}


@pytest.mark.parametrize("coupling, accel", [("implicit", "iqn-ils"), ("explicit", "none")])
def test_the_other_couplings_distributed_are_their_in_process_runs(tmp_path, coupling, accel):
    """IQN-ILS (its columns reused across windows) and explicit coupling (one exchange, the loads
    extrapolated) over ROS: 300 tau, bit for bit the in-process run, whose agreement with the
    monolithic march test_cosim_core.py measures (IQN-ILS to 1e-8 over 120 tau; explicit to second
    order in dt)."""
    record = launch(tmp_path / "run", *configs(t_end=300.0, coupling=coupling, accel=accel), quiet=True,
                    domain_id=domain(1 if coupling == "explicit" else 8))
    assert record["status"] == "ok", record
    states, its = in_process(1500, coupling, accel)
    np.testing.assert_array_equal(committed(tmp_path / "run"), states)
    # the same exchanges, window by window (explicit: one each; IQN-ILS about two, test_cosim_core.py)
    np.testing.assert_array_equal(recording.committed_states(tmp_path / "run" / "bag").coupling_iterations[1:], its)


def test_the_recording_has_one_state_per_window_and_opens_with_rosbags_and_mcap(implicit_run):
    run_dir, _ = implicit_run
    bdir = run_dir / "bag"
    st = recording.committed_states(bdir)
    np.testing.assert_array_equal(st.step, np.arange(15001))
    np.testing.assert_allclose(st.tau, 0.2 * st.step, rtol=1e-12)
    from rosbags.highlevel import AnyReader

    with AnyReader([bdir]) as reader:
        conns = [c for c in reader.connections if c.topic == "/aeroharvest/state"]
        states = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=conns)]
    assert len(states) == 15001
    assert states[-1].step == 15000 and states[-1].q[1] == st.q[-1, 1]
    from mcap.reader import make_reader

    with open(recording.mcap_path(bdir), "rb") as fh:
        summary = make_reader(fh).get_summary()
    counts = {summary.channels[k].topic: v for k, v in summary.statistics.channel_message_counts.items()}
    assert counts["/aeroharvest/state"] == 15001
    assert counts["/aeroharvest/motion"] == counts["/aeroharvest/loads"]  # every exchange recorded


@pytest.mark.parametrize("namespace", [None, "case_r"])
def test_replay_republishes_the_recording_with_sim_time(implicit_run, namespace):
    import rclpy
    from rclpy.experimental import EventsExecutor

    from aero_struct.nodes import protocol
    from aeroharvest_msgs.msg import CommittedState

    run_dir, _ = implicit_run
    dom = domain(2 if namespace is None else 3)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=dom)
    node = rclpy.create_node("replay_listener", context=ctx)
    ex = EventsExecutor(context=ctx)
    ex.add_node(node)
    got = []
    # keep-all, as a subscriber that must lose nothing takes it (protocol.keep_all): with keep-last
    # 5000 a listener slower than the replay loses states (seen on a loaded CI machine: 268 missing)
    topic = protocol.STATE if namespace is None else f"/{namespace}{protocol.STATE}"
    node.create_subscription(CommittedState, topic, got.append, protocol.keep_all(protocol.DATA_QOS))
    try:
        proc = subprocess.Popen([str(BIN / "aeroharvest"), "replay", str(run_dir), "--topics", protocol.STATE,
                                 "--domain-id", str(dom), *(["--namespace", namespace] if namespace else [])],
                                stderr=subprocess.PIPE, text=True)
        deadline, seen, quiet_until = time.monotonic() + 300, 0, time.monotonic() + 60.0
        while len(got) < 15001 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.1)
            if len(got) > seen:  # still arriving
                seen, quiet_until = len(got), time.monotonic() + 10.0
            if proc.poll() is not None and time.monotonic() > quiet_until:  # replay done, nothing more for 10 s
                break
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 0, err
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    st = recording.committed_states(run_dir / "bag")
    assert [m.step for m in got] == list(range(15001))
    np.testing.assert_array_equal(np.array([m.q for m in got]), st.q)
    assert protocol.tau_of(got[-1].header.stamp) == pytest.approx(3000.0, abs=1e-9)


FAULTS = [
    ("wrong-step", "structure_node", "step 41 where step 40"),
    ("wrong-iteration", "structure_node", "iteration 1 where 0"),
    ("duplicate", "structure_node", "received twice (duplicate)"),
    ("nan", "structure_node", "non-finite loads"),
    ("silent", "structure_node", "no loads from flow_node for step 40"),
]


@pytest.mark.parametrize("fault, node, words", FAULTS, ids=[f[0] for f in FAULTS])
def test_faults_stop_the_run_cleanly(tmp_path, fault, node, words):
    """faulty_flow.py, in place of aeroharvest-flow, corrupts its answer to window 40."""
    run_dir = tmp_path / "run"
    faulty = [sys.executable, str(FAULTY_FLOW), "--fault", fault, "--at", "40"]
    dom = domain(14 + [f[0] for f in FAULTS].index(fault))  # 14..18: a domain for each fault
    record = launch(run_dir, *configs(t_end=100.0, peer_timeout=2.0), domain_id=dom, quiet=True,
                    commands={"flow_node": faulty})
    assert record["nodes"]["flow_node"]["command"][:len(faulty)] == faulty
    assert record["status"] == "failed"
    assert record["failure"]["node"] == node and words in record["failure"]["cause"], record["failure"]
    assert all(n["exit_code"] is not None for n in record["nodes"].values())  # every node has exited
    st = recording.committed_states(run_dir / "bag")  # readable up to the last committed window
    np.testing.assert_array_equal(st.step, np.arange(40))


#: The recorder, then a hang after its end is written, as rclpy's teardown once hung (SIGINT ignored).
HANGING_RECORDER = """
import signal, sys, time
from analysis.nodes.recorder import main
rc = main(sys.argv[1:])
signal.signal(signal.SIGINT, signal.SIG_IGN)
signal.signal(signal.SIGTERM, signal.SIG_IGN)
time.sleep(600)
sys.exit(rc)
"""


def test_a_node_that_hangs_after_writing_its_end_is_killed_and_judged_by_that_end(tmp_path):
    run_dir = tmp_path / "run"
    record = launch(run_dir, *configs(t_end=20.0), domain_id=domain(19), quiet=True,
                    commands={"recorder": [sys.executable, "-c", HANGING_RECORDER]})
    rec = record["nodes"]["recorder"]
    # killed by the launcher TEARDOWN_S after its end, or by its own limit a second later if the launcher looked late
    assert rec["exit_code"] in (-signal.SIGKILL, -signal.SIGALRM), rec
    assert rec["killed_after_end"] and rec["outcome"] == "ok", rec
    assert record["status"] == "ok" and record["failure"] is None, record
    assert not any(n["killed_after_end"] for name, n in record["nodes"].items() if name != "recorder")
    assert record["end"]["recording"] == "closed by the recorder"
    st = recording.committed_states(run_dir / "bag")  # the bag it closed before its end is whole
    np.testing.assert_array_equal(st.step, np.arange(101))
    assert _pids(run_dir) == []


def test_the_launcher_refuses_a_command_for_an_unknown_node(tmp_path):
    with pytest.raises(InputError, match=r"^commands: unknown node 'flow'; known: recorder, rom_node, flow_node, "):
        launch(tmp_path / "run", *configs(t_end=1.0), commands={"flow": ["true"]})
    assert not (tmp_path / "run").exists()  # refused before anything starts


def _pids(run_dir: Path) -> list[int]:
    out = subprocess.run(["pgrep", "-f", str(run_dir)], capture_output=True, text=True)
    return [int(p) for p in out.stdout.split()]


def test_killing_the_flow_node_mid_run(tmp_path):
    run_dir = tmp_path / "run"
    cmd = [str(BIN / "aeroharvest"), "cosim", "--ustar", "7", "--mount", "plunge", "--chi", "0.2", "--r", "1",
           "--t-end", "1000", "--window", "500", "--bag", str(run_dir), "--domain-id", str(domain(4))]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    log = run_dir / "logs" / "structure_node.log"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and "window 500 " not in (log.read_text() if log.exists() else ""):
        time.sleep(0.05)
    flow = subprocess.run(["pgrep", "-f", f"aeroharvest-flow --ros-args --params-file {run_dir}"],
                          capture_output=True, text=True)
    os.kill(int(flow.stdout.split()[0]), signal.SIGKILL)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1
    lines = err.strip().splitlines()
    assert lines[-1].startswith("aeroharvest: cosim failed: flow_node: killed by signal SIGKILL"), err
    assert _pids(run_dir) == []  # every process is gone
    rep = subprocess.run([str(BIN / "aeroharvest"), "report", str(run_dir), "--window", "50", "--json"],
                         capture_output=True, text=True, timeout=60)
    assert rep.returncode == 0, rep.stderr
    res = json.loads(rep.stdout)
    assert not res["complete"] and res["gaps"] == 0 and res["windows"] >= 500


@pytest.mark.parametrize("far_field, offset", [("freestream", 5), ("wake", 7)])
def test_the_euler_backend_of_flow_node_reproduces_the_monolithic_march(tmp_path, far_field, offset):
    """Also with the wake far field, whose flow state holds the wake's circulation values."""
    s, _ = configs(t_end=40.0)
    f = FlowConfig(aero="euler", mesh="16x6", far_field=far_field, section=SEC.as_dict())
    record = launch(tmp_path / "run", s, f, domain_id=domain(offset), quiet=True)
    assert record["status"] == "ok", record
    st = recording.committed_states(tmp_path / "run" / "bag")
    mono = run_lco(system_factory("euler", SEC, TR, mesh="16x6", far_field=far_field)(7.0), "bdf2", 0.2, 40.0, 20.0)
    # both solve the same BDF2 equations; the flow march's Newton tolerance is 1e-8 relative (measured 7e-8
    # on plunge displacements of 0.01 after 200 windows)
    np.testing.assert_allclose(st.q, mono.q, rtol=0, atol=1e-6)
    np.testing.assert_allclose(st.v, mono.v, rtol=0, atol=1e-6)


def test_interface_newton_on_the_euler_backend(tmp_path):
    s = StructureConfig(ustar=7.0, mount="plunge", chi=0.2, r=1.0, section=SEC.as_dict(), t_end=40.0, accel="newton",
                        wait_ready=("recorder",))
    f = FlowConfig(aero="euler", mesh="16x6", section=SEC.as_dict())
    record = launch(tmp_path / "run", s, f, domain_id=domain(9), quiet=True)
    assert record["status"] == "ok", record
    st = recording.committed_states(tmp_path / "run" / "bag")
    mono = run_lco(system_factory("euler", SEC, TR, mesh="16x6")(7.0), "bdf2", 0.2, 40.0, 20.0)
    # as the IQN-ILS run above: the flow's Newton tolerance, 1e-8 relative
    np.testing.assert_allclose(st.q, mono.q, rtol=0, atol=1e-6)
    np.testing.assert_allclose(st.v, mono.v, rtol=0, atol=1e-6)
    assert st.coupling_iterations[1:].max() <= 2


@pytest.mark.slow  # the paper mesh: the flow node loads (or computes) its steady state first
def test_the_euler_backend_runs_on_the_paper_mesh(tmp_path):
    """On 96x32 the flow node needs the march's Newton settings (rtol 1e-8, 20 iterations): at the
    default 1e-10 and 8 Newton failed in the second window.  50 windows, every one converged."""
    s, _ = configs(t_end=10.0)
    record = launch(tmp_path / "run", s, FlowConfig(aero="euler", section=SEC.as_dict()), domain_id=domain(6),
                    quiet=True)
    assert record["status"] == "ok", record
    res = analyse(tmp_path / "run", window=5.0)
    assert res["windows"] == res["windows_expected"] == 50 and res["gaps"] == 0
    assert res["interface_residual_max"] < 1e-10


def test_a_gust_drives_the_cosimulation_as_it_drives_the_monolithic_march_and_is_recorded(tmp_path):
    """U* 6 (below the boundary), the section at rest, a 1-cos gust (amp 0.01, 20 b, from tau 10) as
    flow_node's input: the committed motion equals the monolithic BDF2 march with the same gust to
    1e-6 of its largest pitch (the coupling's tolerance), and the recording holds the gust of every
    window, w_G/U at the window's tau to the bit; `identify` on the recording finds the flutter mode
    (the least damped pitch-plunge pair) within 0.5 % in omega and 5 % in zeta of its eigenvalue."""
    from aero_struct.gust import parse_gust
    from analysis.recording.reader import read_messages

    spec = "1-cos:amp=0.01,length=20,start=10"
    s = StructureConfig(ustar=6.0, mount="plunge", chi=0.2, r=1.0, section=SEC.as_dict(), t_end=1200.0, alpha0=0.0,
                        wait_ready=("recorder",))
    f = FlowConfig(aero="strip", section=SEC.as_dict(), gust=spec)
    record = launch(tmp_path / "run", s, f, domain_id=domain(20), quiet=True)
    assert record["status"] == "ok", record
    bag = tmp_path / "run" / "bag"
    st = recording.committed_states(bag)
    gust = parse_gust(spec)
    mono = run_lco(system_factory("strip", SEC, TR, gust=gust)(6.0), "bdf2", 0.2, t_end=1200.0, window=100.0,
                   alpha0=0.0)
    scale = np.abs(mono.q[:, 1]).max()
    assert scale > 1e-3  # the gust moved the section
    assert np.abs(st.q - mono.q).max() <= 1e-6 * scale
    msgs = [m for _, _, m in read_messages(bag, ["/aeroharvest/gust"])]
    assert [m.step for m in msgs] == list(range(1, 6001))
    assert all(m.w_g == gust(m.tau) and m.tau == pytest.approx(0.2 * m.step, rel=1e-12) for m in msgs)
    assert max(m.w_g for m in msgs) == pytest.approx(0.01, rel=1e-3)
    from analysis.identify import identify

    res = identify(tmp_path / "run")
    assert res["from"] == pytest.approx(29.8) and res["case"]["gust"] == spec  # the free response after the gust
    eig = [complex(*e) for e in res["eigen"]]
    flutter = max((z for z in eig if z.imag < 0.3), key=lambda z: z.real)  # not the flap pair (0.67i)
    mode = next(m for m in res["modes"] if m["eigen_imag"] == flutter.imag)
    assert abs(mode["omega_diff_pct"]) <= 0.5 and abs(mode["zeta_diff_pct"]) <= 5.0, mode


def test_cosim_refuses_a_gust_the_twin_cannot_take(tmp_path):
    out = subprocess.run([str(BIN / "aeroharvest"), "cosim", "--gust", "step:amp=0.01", "--bag", str(tmp_path / "run"),
                          "--twin", "free"], capture_output=True, text=True, timeout=120)
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 1 and "--gust with --twin" in lines[0], out.stderr
    assert not (tmp_path / "run").exists()


def test_two_namespaced_cosimulations_share_a_domain(tmp_path):
    """`cosim --namespace`: two runs at once on one domain, /case_a at U* 7 and /case_b at U* 7.5,
    each equal bit for bit to the same run alone, which is its in-process run (the module's 3000-tau
    run shows it: test_implicit_cosimulation_...), and each recording holds its own run only: one
    state per window, its own nodes' RunInfo with its own U*, its namespace in the run's metadata."""
    from aero_struct.nodes import protocol

    cases = {"case_a": 7.0, "case_b": 7.5}

    def cosim(name, ustar, dom, *extra):
        return subprocess.Popen([str(BIN / "aeroharvest"), "cosim", "--ustar", str(ustar), "--t-end", "200",
                                 "--window", "100", "--bag", str(tmp_path / name), "--domain-id", str(dom), "--json",
                                 *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    procs = [cosim(ns, u, domain(21), "--namespace", ns) for ns, u in cases.items()]  # at once, one domain
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    for ns, u in cases.items():
        shared = recording.committed_states(tmp_path / ns / "bag")
        np.testing.assert_array_equal(shared.step, np.arange(1001))
        np.testing.assert_array_equal(committed(tmp_path / ns), in_process(1000, "implicit", "newton", u)[0])
        infos = [(m.node, json.loads(m.parameters_json)) for _, _, m in
                 recording.read_messages(tmp_path / ns / "bag", topics=[protocol.RUN_INFO])]
        assert sorted(n for n, _ in infos) == ["flow_node", "recorder", "structure_node"]  # its own, once each
        info = dict(infos)
        assert info["structure_node"]["ustar"] == u and info["recorder"]["structure_node"]["ustar"] == u
        assert info["recorder"]["namespace"] == ns
