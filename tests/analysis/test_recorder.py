"""The recorder node on real processes (Fast DDS): what it records, how it ends (end event,
signals, SIGKILL), and replay of its recordings.  The recording files alone (chunk bounds, cut
files, corrupt files) are tested in test_recording.py.

Each test runs the recorder (`aeroharvest-recorder`) as a subprocess on a ROS domain of its own,
with chunks of K messages (and no sim-time bound), and publishes from this process in a private
rclpy context, in batches: after each batch it waits until the recorder's file holds all of the
batch but what can still sit in the open chunk (K - 1 messages).  That keeps fewer messages in
flight than the /clock queue holds, so nothing is lost and the counts are exact: every assertion
below is an equality.  (Waiting for DDS acknowledgements instead costs a heartbeat period, 3 s by
default, per small burst.)
"""
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import analysis
from analysis import recording

BIN = Path(sys.executable).parent
BASE_DOMAIN = int(os.environ.get("ROS_DOMAIN_ID", "100"))
N = 400            # committed states per recording
BATCH = 50         # windows (a clock and a state each) between waits
K = 20             # messages per chunk: BATCH + K - 1 in flight at most, below the protocol's queue depths
START_TIMEOUT = 30.0
PARAMS = {"ustar": 7.0, "mount": "plunge", "chi": 0.2, "r": 1.0, "dt": 0.2, "note": "recorder test"}

pytestmark = pytest.mark.ros
rclpy = pytest.importorskip("rclpy")
from rclpy.signals import SignalHandlerOptions  # noqa: E402

from aero_struct.nodes import protocol as P  # noqa: E402
from aero_struct.nodes.shmclean import clean_shared_memory, shm_names  # noqa: E402


def domain(offset: int) -> int:
    """A domain of its own for each test (1..232), away from the other test modules' offsets."""
    return 1 + (BASE_DOMAIN + 60 + offset) % 232


def state_values(i: int) -> dict:
    """Distinct, exactly representable values for window i."""
    return dict(q=[0.001 * i, -0.5 + i / 1024.0, 0.25 * (i % 7)], qd=[i / 8.0, -i / 16.0, 1.0 + i],
                v=i / 32.0, power=(i / 64.0) ** 2, f=[1.0 + i, 2.0 - i, 3.0 * i],
                coupling_iterations=1 + i % 4, interface_residual=1e-12 * i)


class Recorder:
    """aeroharvest-recorder as a subprocess; stderr collected by a thread."""

    def __init__(self, bag_dir: Path, dom: int, *args: str):
        self.lines: list[str] = []
        self.ready = threading.Event()
        self.proc = subprocess.Popen(
            [str(BIN / "aeroharvest-recorder"), "--bag", str(bag_dir), "--domain-id", str(dom),
             "--metadata-json", json.dumps(PARAMS), "--chunk-messages", str(K), "--chunk-sim-time", "1e9", *args],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        self._t = threading.Thread(target=self._read, daemon=True)
        self._t.start()
        assert self.ready.wait(START_TIMEOUT), f"recorder not ready: {self.lines}"

    def _read(self) -> None:
        for line in self.proc.stderr:
            self.lines.append(line.rstrip("\n"))
            if line.startswith("recorder: ready"):
                self.ready.set()

    def wait(self, timeout: float = 20.0) -> int:
        rc = self.proc.wait(timeout)
        self._t.join(5)
        return rc

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)


class Publisher:
    """The structure side, in a private rclpy context of this process."""

    def __init__(self, dom: int):
        from rosgraph_msgs.msg import Clock

        from aeroharvest_msgs.msg import CommittedState, Event

        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=dom, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node("test_structure", context=self.ctx)
        self.CommittedState, self.Event, self.Clock = CommittedState, Event, Clock
        self.state = self.node.create_publisher(CommittedState, P.STATE, P.DATA_QOS)
        self.clock = self.node.create_publisher(Clock, P.CLOCK, P.CLOCK_QOS)
        self.events = self.node.create_publisher(Event, P.EVENTS, P.LATCHED_QOS)
        self.pubs = (self.state, self.clock, self.events)

    def wait_matched(self, timeout: float = START_TIMEOUT) -> None:
        t0 = time.monotonic()
        while not all(p.get_subscription_count() for p in self.pubs):
            assert time.monotonic() - t0 < timeout, "recorder subscriptions never matched"
            time.sleep(0.01)

    def publish_states(self, first: int, last: int, bag_dir: Path) -> None:
        """Clock + CommittedState for windows first..last, waiting for the recorder every BATCH."""
        from std_msgs.msg import Header

        for i in range(first, last + 1):
            tau = 0.2 * i
            self.clock.publish(self.Clock(clock=P.stamp(tau)))
            self.state.publish(self.CommittedState(header=Header(stamp=P.stamp(tau)), step=i, tau=tau,
                                                   **state_values(i)))
            if i % BATCH == 0 or i == last:
                wait_written(bag_dir, i)

    def wait_acked(self) -> None:
        from rclpy.duration import Duration

        for p in self.pubs:
            assert p.wait_for_all_acked(Duration(seconds=20)), "the recorder did not acknowledge"

    def end(self, step: int, kind: str = "end", node: str = "structure_node") -> None:
        from std_msgs.msg import Header

        self.events.publish(self.Event(header=Header(stamp=P.stamp(0.2 * step)), node=node, kind=kind,
                                       step=step, detail=""))

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


def wait_written(bag_dir: Path, n: int, timeout: float = 30.0) -> None:
    """Until the recording's complete chunks hold n - (K - 1) states and as many clocks (read as
    the file is being written): the recorder has received at least that many."""
    t0 = time.monotonic()
    while True:
        topics = recording.info(bag_dir)["topics"]
        if topics.get(P.STATE, 0) >= n - (K - 1) and topics.get(P.CLOCK, 0) >= n - (K - 1):
            return
        assert time.monotonic() - t0 < timeout, f"recorder wrote {topics} of {n}"
        time.sleep(0.005)


def wait_chunks(bag_dir: Path, chunks: int, timeout: float = 30.0) -> dict:
    """Until the recording holds `chunks` complete chunks; its info()."""
    t0 = time.monotonic()
    while True:
        info = recording.info(bag_dir)
        if info["chunks"] >= chunks:
            return info
        assert time.monotonic() - t0 < timeout, f"recorder wrote {info['chunks']} chunks of {chunks}"
        time.sleep(0.005)


def check_states(st: recording.CommittedStates, n: int = N) -> None:
    np.testing.assert_array_equal(st.step, np.arange(1, n + 1))
    np.testing.assert_array_equal(st.tau, 0.2 * np.arange(1, n + 1))
    for key in ("q", "qd", "v", "power", "f", "coupling_iterations", "interface_residual"):
        expect = np.array([state_values(i)[key] for i in range(1, n + 1)])
        np.testing.assert_array_equal(getattr(st, key), expect, err_msg=key)
    assert np.all(np.diff(st.log_time_ns) >= 0)


def git_head() -> str:
    out = subprocess.run(["git", "-C", str(Path(analysis.__file__).parent), "rev-parse", "HEAD"],
                         capture_output=True, text=True)
    return out.stdout.strip() if out.returncode == 0 else "unknown"


# ------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """One recording finalised by the end event (shared by the reading and replay tests)."""
    bag_dir = tmp_path_factory.mktemp("rec") / "bag"
    dom = domain(0)
    rec = Recorder(bag_dir, dom)
    pub = Publisher(dom)
    try:
        pub.wait_matched()
        pub.publish_states(1, N, bag_dir)
        pub.end(N)
        rc = rec.wait(20)
    finally:
        pub.close()
        rec.kill()
    assert rc == 0, rec.lines
    return bag_dir, rec.lines


def test_end_event_closes_the_recording_with_one_state_per_window(recorded):
    bag_dir, lines = recorded
    assert lines[-1].startswith(f"recorder: closed {bag_dir}") and "end from structure_node" in lines[-1]
    info = recording.info(bag_dir)
    assert info["finalised"] and not info["truncated"] and info["status"] == "closed"
    assert info["end"]["reason"] == f"end from structure_node at step {N}"
    assert info["topics"][P.STATE] == N and info["topics"][P.CLOCK] == N
    assert set(info["topics"]) == set(P.TOPIC_TYPES)
    # the recorder's ready event and RunInfo, a clock and a state per window, the end event: in
    # chunks of K, the last one closed by the end
    assert info["message_count"] == 2 * N + 3 and info["chunks"] == -(-(2 * N + 3) // K)
    check_states(recording.committed_states(bag_dir))
    # the stream: log order, publish time = the sim-time stamp, per-topic sequence without gaps
    seen = {}
    for m in recording.read_raw(bag_dir, [P.STATE, P.CLOCK]):
        seen.setdefault(m.topic, []).append((m.sequence, m.publish_time_ns))
    for topic in (P.STATE, P.CLOCK):
        seq, pub = zip(*seen[topic])
        assert list(seq) == list(range(1, N + 1))
        assert list(pub) == [round(0.2 * i * 1e9) for i in range(1, N + 1)]
    events = [(m.node, m.kind) for _, _, m in recording.read_messages(bag_dir, [P.EVENTS])]
    assert ("recorder", "ready") in events and events[-1] == ("structure_node", "end")


def test_the_recording_opens_with_rosbags_and_with_the_mcap_reader(recorded):
    bag_dir, _ = recorded
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import Reader

    with Reader(bag_dir) as r:
        counts = {c.topic: c.msgcount for c in r.connections}
        assert counts[P.STATE] == N and counts[P.CLOCK] == N
        assert r.message_count == sum(counts.values())
    with AnyReader([bag_dir]) as r:  # also checks the stored RIHS01 hashes against the schemas
        conns = [c for c in r.connections if c.topic == P.STATE]
        states = [r.deserialize(raw, c.msgtype) for c, _, raw in r.messages(connections=conns)]
    assert [s.step for s in states] == list(range(1, N + 1))
    assert all(list(s.q) == state_values(s.step)["q"] for s in states)

    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(recording.mcap_path(bag_dir), "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        by_topic = {summary.channels[k].topic: v for k, v in summary.statistics.channel_message_counts.items()}
        assert by_topic[P.STATE] == N and by_topic[P.CLOCK] == N
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert summary.statistics.chunk_count == len(summary.chunk_indexes) == -(-(2 * N + 3) // K)
        assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
        assert sum(1 for _ in reader.iter_messages()) == summary.statistics.message_count == 2 * N + 3
        decoded = [(m.log_time, d.step, list(d.f)) for _, _, m, d in reader.iter_decoded_messages(topics=[P.STATE])]
    assert [d[1] for d in decoded] == list(range(1, N + 1))
    assert all(d[2] == state_values(d[1])["f"] for d in decoded)
    with open(recording.mcap_path(bag_dir), "rb") as fh:
        meta = {m.name: m.metadata for m in make_reader(fh).iter_metadata()}
    assert json.loads(meta["aeroharvest"]["parameters"]) == PARAMS
    assert "serialized_metadata" in meta["rosbag2"]


def test_the_run_information_is_in_the_mcap_metadata_and_in_metadata_yaml(recorded):
    bag_dir, _ = recorded
    meta = recording.run_metadata(bag_dir)
    assert meta["parameters"] == PARAMS
    assert meta["version"] == analysis.__version__
    assert meta["git_commit"] == git_head()
    import yaml

    custom = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["custom_data"]
    assert json.loads(custom["aeroharvest.parameters"]) == PARAMS
    assert custom["aeroharvest.version"] == analysis.__version__
    assert custom["aeroharvest.git_commit"] == meta["git_commit"]
    assert custom["aeroharvest.status"] == "closed"


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_signal_finalises_the_recording(tmp_path, sig):
    bag_dir = tmp_path / "bag"
    dom = domain(1 if sig == signal.SIGTERM else 2)
    rec = Recorder(bag_dir, dom)
    pub = Publisher(dom)
    try:
        pub.wait_matched()
        pub.publish_states(1, N, bag_dir)
        rec.proc.send_signal(sig)
        rc = rec.wait(20)
    finally:
        pub.close()
        rec.kill()
    assert rc == 130, rec.lines  # stopped by a signal, as every node: the launcher sees a recording cut short
    info = recording.info(bag_dir)
    assert info["finalised"] and info["end"]["reason"] == "signal" and info["status"] == "closed"
    check_states(recording.committed_states(bag_dir))
    from rosbags.rosbag2 import Reader

    with Reader(bag_dir) as r:
        assert {c.topic: c.msgcount for c in r.connections}[P.STATE] == N


KILL_AT = 408  # windows published before the kill


def test_a_sigkill_loses_at_most_the_open_chunk_and_repair_keeps_the_rest(tmp_path):
    """The recorder receives 2 + 2 KILL_AT messages (its own ready event and RunInfo, then a clock
    and a state per window), acknowledged to the publisher; once its file holds every chunk it
    can close, it is killed: exactly the open chunk (818 mod 20 = 18 messages, < K) is lost."""
    bag_dir = tmp_path / "bag"
    dom = domain(3)
    before = shm_names()
    rec = Recorder(bag_dir, dom)
    pub = Publisher(dom)
    total = 2 + 2 * KILL_AT
    try:
        pub.wait_matched()
        pub.publish_states(1, KILL_AT, bag_dir)
        pub.wait_acked()
        on_disk = wait_chunks(bag_dir, total // K)
        rec.proc.send_signal(signal.SIGKILL)
        assert rec.wait(10) == -signal.SIGKILL
    finally:
        pub.close()
        rec.kill()
        # what the killed recorder left: this process, its publisher closed, keeps the recorder's
        # segment mapped (Fast DDS's view of what it read), so its mappings do not count
        clean_shared_memory(before, settle_s=0.0, ignore=frozenset({os.getpid()}))
    assert shm_names() - before == set()
    info = recording.info(bag_dir)
    assert info["chunks"] == on_disk["chunks"] == total // K == 40
    assert info["message_count"] == K * (total // K) and total - info["message_count"] == total % K == 18
    assert info["truncated"] and not info["finalised"] and info["status"] == "recording" and info["end"] is None
    st = recording.committed_states(bag_dir)
    assert st.truncated and len(st) >= KILL_AT - (total % K)
    check_states(st, len(st))
    assert recording.run_metadata(bag_dir)["parameters"] == PARAMS
    # seeking readers need the footer: they refuse the file; repair() writes a finalised copy
    from rosbags.rosbag2 import Reader

    with pytest.raises(Exception, match="magic"):
        with Reader(bag_dir):
            pass
    fixed = tmp_path / "fixed"
    info_fixed = recording.repair(bag_dir, fixed)
    assert info_fixed["finalised"] and info_fixed["message_count"] == info["message_count"]
    assert info_fixed["topics"] == info["topics"]
    with Reader(fixed) as r:
        assert {c.topic: c.msgcount for c in r.connections}[P.STATE] == len(st)
    check_states(recording.committed_states(fixed), len(st))
    assert recording.run_metadata(fixed)["parameters"] == PARAMS


@pytest.fixture()
def subscriber():
    """A subscriber on the state and /clock topics in a private context; yields (spin, got)."""
    from rclpy.experimental import EventsExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile
    from rosgraph_msgs.msg import Clock

    from aeroharvest_msgs.msg import CommittedState

    made = []

    def make(dom):
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=dom, signal_handler_options=SignalHandlerOptions.NO)
        node = rclpy.create_node("test_replay_listener", context=ctx)
        ex = EventsExecutor(context=ctx)
        ex.add_node(node)
        got = {"state": [], "clock": []}
        # KEEP_ALL (history is not part of QoS matching): a listener that holds what it acknowledged
        keep_all = {"history": HistoryPolicy.KEEP_ALL}
        node.create_subscription(CommittedState, P.STATE, got["state"].append,
                                 QoSProfile(**keep_all, reliability=P.DATA_QOS.reliability,
                                            durability=P.DATA_QOS.durability))
        node.create_subscription(Clock, P.CLOCK, lambda m: got["clock"].append(P.tau_of(m.clock)),
                                 QoSProfile(**keep_all, reliability=P.CLOCK_QOS.reliability,
                                            durability=P.CLOCK_QOS.durability))
        made.append((ctx, node, ex))
        return ex, got

    yield make
    for ctx, node, ex in made:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        ex.shutdown()


def run_replay(bag_dir: Path, dom: int, ex, got, **kw):
    """replay() in a subprocess while this process spins the subscriber; returns (rc, wall_s, stderr)."""
    code = ("import sys, json; from analysis.replay import replay; "
            f"replay({str(bag_dir)!r}, domain_id={dom}, **json.loads(sys.argv[1]))")
    proc = subprocess.Popen([sys.executable, "-c", code, json.dumps(kw)], stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    while proc.poll() is None and time.monotonic() - t0 < 60:
        ex.spin_once(timeout_sec=0.01)
    wall = time.monotonic() - t0
    t1 = time.monotonic()
    while len(got["state"]) < N and time.monotonic() - t1 < 5:  # anything still in flight
        ex.spin_once(timeout_sec=0.01)
    if proc.poll() is None:
        proc.kill()
    return proc.wait(10), wall, proc.stderr.read()


def test_replay_republishes_every_state_in_order_with_identical_values(recorded, subscriber):
    bag_dir, _ = recorded
    dom = domain(4)
    ex, got = subscriber(dom)
    rc, _, err = run_replay(bag_dir, dom, ex, got)
    assert rc == 0, err
    states = got["state"]
    assert [s.step for s in states] == list(range(1, N + 1))
    for s in states:
        v = state_values(s.step)
        assert s.tau == 0.2 * s.step and P.tau_of(s.header.stamp) == pytest.approx(s.tau, abs=1e-9)
        for key in ("q", "qd", "f"):
            assert list(getattr(s, key)) == v[key], key
        assert (s.v, s.power, s.coupling_iterations, s.interface_residual) == \
            (v["v"], v["power"], v["coupling_iterations"], v["interface_residual"])
    # /clock from the recorded sim time, in order
    assert got["clock"] == pytest.approx([0.2 * i for i in range(1, N + 1)], abs=1e-9)


def test_replay_at_a_rate_follows_sim_time(recorded, subscriber):
    bag_dir, _ = recorded
    dom = domain(5)
    ex, got = subscriber(dom)
    rate = 0.2 * N / 1.5  # the whole recording in 1.5 s of wall time
    rc, wall, err = run_replay(bag_dir, dom, ex, got, rate=rate, topics=[P.STATE])
    assert rc == 0, err
    assert [s.step for s in got["state"]] == list(range(1, N + 1))
    assert wall >= 1.5 * 0.9  # paced by sim time (an upper bound would depend on the machine's load)
    # /clock was not replayed: synthesised from the states' stamps
    assert got["clock"] and got["clock"] == sorted(got["clock"]) and got["clock"][-1] == pytest.approx(0.2 * N)


def test_recorder_rejects_bad_arguments_with_one_line(tmp_path):
    (tmp_path / "exists").mkdir()
    for args, text in ((["--bag", str(tmp_path / "exists")], "already exists"),
                       (["--bag", str(tmp_path / "b"), "--metadata-json", "{not json"], "--metadata-json"),
                       (["--bag", str(tmp_path / "b"), "--topics", "/nope"], "not a protocol topic"),
                       (["--bag", str(tmp_path / "b"), "--domain-id", "300"], "0..232"),
                       (["--bag", str(tmp_path / "b"), "--chunk-messages", "0"], "--chunk-messages must be >= 1"),
                       (["--bag", str(tmp_path / "b"), "--chunk-sim-time", "0"], "--chunk-sim-time > 0"),
                       (["--bag", str(tmp_path / "b"), "--idle-timeout", "0"], "--idle-timeout must be > 0")):
        out = subprocess.run([str(BIN / "aeroharvest-recorder"), *args], capture_output=True, text=True, timeout=60)
        assert out.returncode == 2, (args, out.stderr)
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and text in lines[0], (args, out.stderr)
    assert not (tmp_path / "b").exists()


def _end_record(bag_dir: Path) -> dict:
    return recording.info(bag_dir)["end"]


def test_a_run_that_never_starts_ends_the_recording_after_its_startup_timeout(tmp_path):
    t0 = time.monotonic()
    rec = Recorder(tmp_path / "bag", domain(20), "--startup-timeout", "2", "--run-dir", str(tmp_path))
    assert rec.wait(30) == 3
    assert 2.0 <= time.monotonic() - t0 < 20.0
    assert rec.lines[-1] == "recorder: stopped: no committed window within 2 s"
    assert recording.info(tmp_path / "bag")["finalised"]
    assert _end_record(tmp_path / "bag")["reason"] == "stopped: no committed window within 2 s"
    end = json.loads((tmp_path / "status" / "recorder.json").read_text())
    assert (end["outcome"], end["exit_code"], end["last_window"]) == ("stopped", 3, None)


def test_a_run_gone_silent_ends_the_recording_after_its_idle_timeout(tmp_path):
    bag_dir = tmp_path / "bag"
    rec = Recorder(bag_dir, domain(21), "--idle-timeout", "1.5", "--run-dir", str(tmp_path))
    pub = Publisher(domain(21))
    try:
        pub.wait_matched()
        pub.publish_states(1, 30, bag_dir)
        pub.wait_acked()
        assert rec.wait(30) == 3  # nothing after window 30
    finally:
        pub.close()
        rec.kill()
    assert rec.lines[-1] == "recorder: stopped: no message for 1.5 s (after window 30)"
    check_states(recording.committed_states(bag_dir), 30)
    assert json.loads((tmp_path / "status" / "recorder.json").read_text())["last_window"] == 30


def test_the_recording_ends_when_its_owner_is_gone_after_what_was_sent(tmp_path):
    """--owner: the launcher's pid; once it is gone the recorder records what still arrives, then closes."""
    bag_dir = tmp_path / "bag"
    owner = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    rec = Recorder(bag_dir, domain(22), "--owner", str(owner.pid), "--run-dir", str(tmp_path))
    pub = Publisher(domain(22))
    try:
        pub.wait_matched()
        pub.publish_states(1, 40, bag_dir)
        owner.kill()
        owner.wait()
        pub.publish_states(41, 60, bag_dir)  # sent as the nodes stop: still recorded
        assert rec.wait(30) == 3
    finally:
        pub.close()
        rec.kill()
        owner.kill()
    assert rec.lines[-1] == f"recorder: stopped: the launcher (pid {owner.pid}) is gone"
    check_states(recording.committed_states(bag_dir), 60)
    assert _end_record(bag_dir)["reason"] == f"stopped: the launcher (pid {owner.pid}) is gone"
