"""The node runtime: two NodeRuntime instances on one domain exchange latched events, its wait
loop runs the real executor, close() leaves no rclpy context alive; and its helpers."""
import os
import signal
import subprocess
from pathlib import Path

import pytest
import rclpy

from aero_struct.nodes import protocol, runtime
from aero_struct.nodes.runtime import EXIT_FAULT, NodeRuntime, message_class, node_main, run_node
from aero_struct.nodes.window import LoadsGate, PeerTimeout
from aeroharvest_msgs.msg import Event

pytestmark = pytest.mark.ros

BASE_DOMAIN = int(os.environ.get("ROS_DOMAIN_ID", "100"))
START_TIMEOUT = 30.0


def domain(offset: int) -> int:
    """A domain of its own for each test (1..232), away from the other test modules' offsets."""
    return 1 + (BASE_DOMAIN + 90 + offset) % 232


def _events(rt: NodeRuntime) -> list[tuple]:
    return [(ev.node, ev.kind, ev.step, ev.detail, protocol.tau_of(ev.header.stamp)) for ev in rt.peer_events]


def test_two_runtimes_exchange_latched_events_and_close_every_context():
    dom = domain(0)
    a = NodeRuntime("runtime_a", dom)
    b = None
    try:
        a.event("ready", 7, "before b existed", tau=1.5)
        b = NodeRuntime("runtime_b", dom)  # joins late: the event is latched (transient local)
        b.wait.until(lambda: b.peer_events, START_TIMEOUT, "no event from runtime_a")
        assert _events(b) == [("runtime_a", "ready", 7, "before b existed", 1.5)]
        b.event("end", 15000, "{}", tau=3000.0)
        a.wait.until(lambda: a.peer_events, START_TIMEOUT, "no event from runtime_b")
        assert _events(a) == [("runtime_b", "end", 15000, "{}", 3000.0)]  # never its own events
        assert _events(b) == [("runtime_a", "ready", 7, "before b existed", 1.5)]
        with pytest.raises(PeerTimeout, match=r"^nothing within 0.2 s$"):
            a.wait.until(lambda: False, 0.2, "nothing")
    finally:
        for rt in (b, a):
            if rt is not None:
                rt.close()
    assert not a.context.ok() and not b.context.ok()
    assert not rclpy.ok()  # the runtime never touched the default context


class _Signalling:
    """An executor whose spin_once receives SIGINT in the middle of a callback's delivery."""

    def __init__(self):
        self.delivered: list = []

    def spin_once(self, timeout_sec: float) -> None:
        os.kill(os.getpid(), signal.SIGINT)
        self.delivered.append("message")  # the callback runs to its end: nothing is lost


def test_a_signal_during_a_spin_ends_the_wait_after_it_and_loses_no_callback():
    rt = NodeRuntime("runtime_signal", domain(1))
    real, old = rt.executor, signal.signal(signal.SIGINT, runtime.SIGNALS.handler)
    try:
        rt.executor = fake = _Signalling()
        with pytest.raises(KeyboardInterrupt):
            rt.wait.until(lambda: False, 10.0, "nothing")
        assert fake.delivered == ["message"] and runtime.SIGNALS.pending == "SIGINT"
    finally:
        signal.signal(signal.SIGINT, old)
        runtime.SIGNALS.pending = None
        rt.executor = real
        rt.close()
    with pytest.raises(KeyboardInterrupt):  # outside a spin it is raised at once
        runtime.SIGNALS.handler(signal.SIGINT, None)
    runtime.SIGNALS.at_once = False  # the recorder's mode: noted wherever it arrives, raised by check()
    try:
        runtime.SIGNALS.handler(signal.SIGTERM, None)
        assert runtime.SIGNALS.pending == "SIGTERM"
        with pytest.raises(KeyboardInterrupt):
            runtime.SIGNALS.check()
    finally:
        runtime.SIGNALS.at_once, runtime.SIGNALS.pending = True, None


def test_a_fault_of_the_window_protocol_exits_with_one_line(capsys):
    rc = run_node("structure_node", lambda: LoadsGate().accept(40, 0, 41, 0, [0.0, 0.0, 0.0]))
    assert rc == EXIT_FAULT
    assert capsys.readouterr().err == "structure_node: fault: loads carry step 41 where step 40 was expected\n"


def test_node_command_line_errors_are_one_line_with_exit_code_2(capsys):
    with pytest.raises(SystemExit) as err:
        node_main("aeroharvest-test", "test_node", "doc", None, None, argv=["--params", "old.yaml"])
    assert err.value.code == 2
    assert capsys.readouterr().err == "aeroharvest-test: error: unrecognized arguments: --params old.yaml\n"


def test_message_classes_by_type_name():
    assert message_class(protocol.TOPIC_TYPES[protocol.EVENTS]) is Event
    with pytest.raises(AttributeError):
        message_class("aeroharvest_msgs/msg/NoSuchMessage")
    with pytest.raises(ValueError):
        message_class("aeroharvest_msgs/Event")


def test_the_git_revision_is_that_of_this_checkout():
    here = str(Path(runtime.__file__).parent)
    head = subprocess.run(["git", "-C", here, "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    status = subprocess.run(["git", "-C", here, "status", "--porcelain", "--untracked-files=no"],
                            capture_output=True, text=True).stdout.strip()
    assert runtime.git_commit() == head and len(head) == 40
    assert runtime.git_revision() == (head, "true" if status else "false")
