"""The window protocol's checks and the timeout loop without ROS: plain values, a fake clock."""
import math
import subprocess
import sys

import numpy as np
import pytest

from aero_struct.nodes.window import (
    ITERATE,
    LATE,
    NEXT,
    REPEAT,
    START,
    Fault,
    LoadsGate,
    MotionGate,
    PeerTimeout,
    Stopped,
    Waiter,
)

Q, QD = [0.0, 0.01, 0.0], [0.0, 0.0, 0.0]


class FakeExecutor:
    """A clock and a spin_once: each spin moves the clock on by its timeout and delivers what is
    due by then (times and ticks are binary fractions, so every sum is exact)."""

    def __init__(self, due=()):
        self.now = 0.0
        self.due = sorted(due)  # (time, message)
        self.inbox: list = []
        self.spins: list[float] = []

    def clock(self) -> float:
        return self.now

    def spin_once(self, timeout: float) -> None:
        self.spins.append(timeout)
        self.now += timeout
        while self.due and self.due[0][0] <= self.now:
            self.inbox.append(self.due.pop(0)[1])

    def waiter(self) -> Waiter:
        return Waiter(self.spin_once, self.clock, tick=0.25)


def test_the_module_does_not_import_rclpy():
    code = "import sys, aero_struct.nodes.window; print('rclpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and out.stdout == "False\n", out.stderr


# -- the structure side ------------------------------------------------------------------------
def test_loads_gate_accepts_the_answer_and_any_handshake_attempt():
    g = LoadsGate()
    assert g.accept(0, 3, 0, 1, [1.0, 2.0, 3.0]) is True  # attempt 1 answered while attempt 3 waits
    assert g.accept(1, 0, 1, 0, [1.0, 2.0, 3.0]) is True
    assert g.accept(1, 1, 1, 1, [1.0, 2.0, 3.0]) is True
    assert g.seen == {(0, 1), (1, 0), (1, 1)}


def test_loads_gate_ignores_late_handshake_answers():
    g = LoadsGate()
    assert g.accept(0, 2, 0, 2, [0.0, 0.0, 0.0]) is True
    assert g.accept(5, 0, 0, 0, [0.0, 0.0, 0.0]) is False
    assert g.accept(5, 0, 0, 2, [math.nan, 0.0, 0.0]) is False  # not even a repeat of the answered one
    assert g.seen == {(0, 2)}


@pytest.mark.parametrize("expect, got, f, message", [
    ((40, 0), (41, 0), [1.0, 2.0, 3.0], "loads carry step 41 where step 40 was expected"),
    ((40, 0), (39, 0), [1.0, 2.0, 3.0], "loads carry step 39 where step 40 was expected"),
    ((40, 0), (40, 1), [1.0, 2.0, 3.0], "loads for step 40 carry iteration 1 where 0 was expected"),
    ((40, 2), (40, 1), [1.0, 2.0, 3.0], "loads for step 40 carry iteration 1 where 2 was expected"),
    ((40, 0), (40, 0), [math.nan, 2.0, 3.0], "non-finite loads from flow_node at step 40 iteration 0"),
    ((40, 3), (40, 3), [1.0, 2.0, -math.inf], "non-finite loads from flow_node at step 40 iteration 3"),
    ((0, 3), (0, 1), [1.0, math.nan, 3.0], "non-finite loads from flow_node at step 0 iteration 1"),
], ids=["step-ahead", "step-behind", "iteration-ahead", "iteration-behind", "nan", "inf", "nan-handshake"])
def test_loads_gate_faults(expect, got, f, message):
    with pytest.raises(Fault) as err:
        LoadsGate().accept(*expect, *got, f)
    assert str(err.value) == message and type(err.value) is Fault


def test_loads_gate_refuses_a_duplicate_before_anything_else():
    g = LoadsGate()
    assert g.accept(40, 0, 40, 0, [1.0, 2.0, 3.0])
    with pytest.raises(Fault, match=r"^loads for step 40 iteration 0 received twice \(duplicate\)$"):
        g.accept(40, 1, 40, 0, [1.0, 2.0, 3.0])
    g = LoadsGate()
    assert g.accept(0, 4, 0, 4, [0.0, 0.0, 0.0])
    with pytest.raises(Fault, match=r"^loads for step 0 iteration 4 received twice \(duplicate\)$"):
        g.accept(0, 5, 0, 4, [0.0, 0.0, 0.0])


# -- the flow side -----------------------------------------------------------------------------
def test_motion_gate_follows_the_handshake_and_the_windows():
    g = MotionGate(0.2)
    assert not g.started
    assert g.accept(0, 0, Q, QD) == START and g.started
    np.testing.assert_array_equal(g.q0[0], Q)
    assert g.accept(0, 1, list(Q), QD) == REPEAT  # the same motion again
    assert (g.step, g.iteration) == (0, -1)
    assert g.accept(1, 0, [0.1, 0.2, 0.3], QD) == NEXT and (g.step, g.iteration) == (1, 0)
    assert g.accept(1, 1, [0.1, 0.2, 0.3], QD) == ITERATE and (g.step, g.iteration) == (1, 1)
    assert g.accept(0, 2, [9.0, 9.0, 9.0], QD) == LATE  # a late attempt: its motion is not looked at
    assert g.accept(1, 2, Q, QD) == ITERATE
    assert g.accept(2, 0, Q, QD) == NEXT and (g.step, g.iteration) == (2, 0)


def _started(*more) -> MotionGate:
    g = MotionGate(0.2)
    g.accept(0, 0, Q, QD)
    for step, iteration in more:
        g.accept(step, iteration, Q, QD)
    return g


@pytest.mark.parametrize("before, motion, message", [
    ([], (2, 0), "motion carries step 2 where step 0 or 1 was expected"),
    ([(1, 0)], (3, 0), "motion carries step 3 where step 1 or 2 was expected"),
    ([(1, 0), (1, 1)], (1, 3), "motion for step 1 carries iteration 3 where 2 was expected"),
    ([(1, 0)], (2, 1), "motion carries step 2 where step 1 or 2 was expected"),
    ([], (1, 1), "motion carries step 1 where step 0 or 1 was expected"),
], ids=["skip-window", "skip-window-later", "skip-iteration", "next-window-not-at-0", "first-window-not-at-0"])
def test_motion_gate_refuses_a_step_or_iteration_out_of_sequence(before, motion, message):
    g = _started(*before)
    with pytest.raises(Fault) as err:
        g.accept(*motion, Q, QD)
    assert str(err.value) == message


def test_motion_gate_refuses_motion_before_the_handshake():
    with pytest.raises(Fault, match=r"^motion for step 1 before the start-up handshake$"):
        MotionGate(0.2).accept(1, 0, Q, QD)


def test_motion_gate_refuses_a_handshake_that_changes_the_motion():
    for q, qd in (([0.0, 0.02, 0.0], QD), (Q, [0.0, 0.0, 1e-300])):
        g = _started()
        with pytest.raises(Fault, match=r"^the start-up handshake changed the initial motion$"):
            g.accept(0, 1, q, qd)


def test_motion_gate_refuses_duplicates_and_non_finite_motion():
    g = _started((1, 0))
    with pytest.raises(Fault, match=r"^motion for step 1 iteration 0 received twice \(duplicate\)$"):
        g.accept(1, 0, Q, QD)
    with pytest.raises(Fault, match=r"^motion for step 0 iteration 0 received twice \(duplicate\)$"):
        g.accept(0, 0, Q, QD)  # a repeated handshake attempt is a duplicate too
    for q, qd in (([0.0, math.nan, 0.0], QD), (Q, [math.inf, 0.0, 0.0])):
        with pytest.raises(Fault, match=r"^non-finite motion from structure_node at step 1 iteration 1$"):
            _started((1, 0)).accept(1, 1, q, qd)
    with pytest.raises(Fault, match=r"^non-finite motion from structure_node at step 0 iteration 0$"):
        MotionGate(0.2).accept(0, 0, [math.nan, 0.0, 0.0], QD)


def test_motion_gate_checks_that_tau_ends_a_window():
    g = MotionGate(0.2)
    g.check_tau(0.2, 0.0)
    g.check_tau(3000.0, 2999.8)  # 1e-9 relative to tau
    with pytest.raises(Fault, match=r"^motion at tau 0.5 does not end a window of 0.2 from 0.2$"):
        g.check_tau(0.5, 0.2)
    with pytest.raises(Fault, match=r"^motion at tau 0.2 does not end a window of 0.2 from 0.2$"):
        g.check_tau(0.2, 0.2)


# -- the timeout loop --------------------------------------------------------------------------
def test_until_returns_when_the_condition_holds_and_spins_in_ticks():
    fake = FakeExecutor(due=[(0.5, "a")])
    fake.waiter().until(lambda: fake.inbox, 10.0, "nothing")
    assert fake.spins == [0.25, 0.25] and fake.inbox == ["a"]
    fake.waiter().until(lambda: True, 0.0, "nothing")
    assert fake.spins == [0.25, 0.25]  # true at once: no spin, even with no time left


def test_until_times_out_after_the_timeout():
    fake = FakeExecutor(due=[(2.0, "late")])
    with pytest.raises(PeerTimeout) as err:
        fake.waiter().until(lambda: fake.inbox, 0.625, "no loads from flow_node for step 3 iteration 0")
    assert str(err.value) == "no loads from flow_node for step 3 iteration 0 within 0.625 s"
    assert isinstance(err.value, Fault)
    assert fake.spins == [0.25, 0.25, 0.125] and fake.now == 0.625  # the last spin only what was left


def test_spin_for_spins_the_whole_time():
    fake = FakeExecutor()
    fake.waiter().spin_for(0.625)
    assert fake.spins == [0.25, 0.25, 0.125] and fake.now == 0.625


def test_retry_repeats_the_attempt_until_one_is_answered():
    fake = FakeExecutor(due=[(1.25, "answer")])
    w = fake.waiter()
    tried = []

    def attempt(k):
        tried.append(k)
        w.until(lambda: fake.inbox, 0.5, "no answer")
        return k

    assert w.retry(attempt, 10.0, "never answered") == 2
    assert tried == [0, 1, 2] and fake.now == 1.25


def test_retry_gives_up_after_the_timeout_with_its_own_message():
    fake = FakeExecutor()
    w = fake.waiter()
    tried = []

    def attempt(k):
        tried.append(k)
        w.until(lambda: False, 0.5, "no answer")

    with pytest.raises(Fault) as err:
        w.retry(attempt, 1.0, "flow_node did not answer the start-up handshake within 1 s")
    assert type(err.value) is Fault  # not a PeerTimeout of one attempt
    assert str(err.value) == "flow_node did not answer the start-up handshake within 1 s"
    assert tried == [0, 1, 2] and fake.now == 1.5  # at 1.0 the time is not yet past


def test_retry_lets_other_faults_through_at_once():
    def attempt(k):
        raise Fault("loads carry step 2 where step 0 was expected")

    with pytest.raises(Fault, match="^loads carry step 2"):
        FakeExecutor().waiter().retry(attempt, 1.0, "never")


def _serve(fake: FakeExecutor, limits=(1.0, 1.0), done=lambda handled: False):
    """serve() on the fake: handles what arrived; limit: limits[0] before the first message."""
    handled = []
    fake.waiter().serve(fake.inbox, lambda msg: handled.append((fake.now, msg)), lambda: done(handled),
                        lambda: limits[1] if handled else limits[0],
                        lambda s: f"no motion for {s:g} s (after {len(handled)} messages)")
    return handled


def test_serve_restarts_the_silence_limit_at_each_message():
    fake = FakeExecutor(due=[(0.75, "a"), (1.5, "b"), (1.5, "c")])
    with pytest.raises(Fault) as err:
        _serve(fake)
    assert type(err.value) is Fault and str(err.value) == "no motion for 1 s (after 3 messages)"
    # silent from 1.5: at 2.5 exactly 1 s (not yet more), the fault at the next look
    assert fake.now == 2.75 and fake.spins == [0.25] * 11


def test_serve_uses_the_limit_of_the_moment_and_ends_when_done():
    fake = FakeExecutor(due=[(1.75, "a")])
    with pytest.raises(Fault, match=r"^no motion for 0.5 s \(after 1 messages\)$"):
        _serve(fake, limits=(2.0, 0.5))  # the start-up limit until the first message
    assert fake.now == 2.5
    fake = FakeExecutor(due=[(0.5, "a"), (0.75, "b")])
    handled = _serve(fake, done=lambda handled: len(handled) == 2)
    assert handled == [(0.5, "a"), (0.75, "b")] and fake.now == 0.75
    fake = FakeExecutor()
    assert _serve(fake, limits=(0.0, 0.0), done=lambda handled: True) == [] and fake.spins == []
    fake = FakeExecutor(due=[(0.25, "a")])  # an infinite limit never ends the wait (silent test peers)
    assert _serve(fake, limits=(math.inf, math.inf), done=lambda handled: fake.now >= 100.0) == [(0.25, "a")]
    assert fake.now == 100.0


def test_a_guard_ends_any_wait_before_the_next_spin():
    """The owner watch (runfolder.RunSession.guard) ends a wait that would never end otherwise."""
    fake = FakeExecutor()

    def guard():
        if fake.now >= 1.0:
            raise Stopped("the launcher (pid 1) is gone")

    w = Waiter(fake.spin_once, fake.clock, tick=0.25, guard=guard)
    with pytest.raises(Stopped, match="is gone"):
        w.until(lambda: False, math.inf, "nothing")
    assert fake.now == 1.0 and fake.spins == [0.25] * 4
    with pytest.raises(Stopped):
        w.serve([], lambda m: None, lambda: False, lambda: math.inf, str)
    with pytest.raises(Stopped):
        w.spin_for(10.0)


def test_a_stopping_node_settles_without_its_guard_and_for_no_longer_than_asked():
    """Waiter.settle spins past a guard that would stop every wait (the launcher gone), until what
    it waits for arrives (here at t 0.6: three spins) or its time is up (2 s, whatever the guard)."""
    fake = FakeExecutor(due=[(0.6, "recorded")])

    def guard():
        raise Stopped("the launcher (pid 1) is gone")

    w = Waiter(fake.spin_once, fake.clock, tick=0.25, guard=guard)
    assert w.settle(lambda: "recorded" in fake.inbox, 2.0) is True
    assert fake.now == 0.75 and fake.spins == [0.25] * 3
    assert w.settle(lambda: False, 2.0) is False
    assert fake.now == 2.75
