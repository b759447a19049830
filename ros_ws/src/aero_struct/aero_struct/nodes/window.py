"""The window protocol's checks and the wait-under-a-time-limit loop, without ROS (no rclpy here).

The nodes hand these classes plain values taken from their messages (step, iteration, tau,
arrays); a check that fails raises Fault with the one-line cause the launcher and the tests match
on.  Waiter runs any `spin_once(timeout)` on any clock, so a fake clock tests it without sleeping.
"""
from __future__ import annotations

import time

import numpy as np

#: What MotionGate.accept says a motion is.
START, REPEAT, LATE, NEXT, ITERATE = "start", "repeat", "late", "next", "iterate"


class Fault(RuntimeError):
    """A protocol or numerical fault that stops the run (message: the one-line cause)."""

    reported = False


class Stopped(RuntimeError):
    """Another node ended the run (its fault or end event), the launcher is gone, or a signal arrived."""


class PeerTimeout(Fault):
    """Nothing arrived within the time allowed."""


class _Gate:
    """What both sides check of every message: one per (step, iteration), finite arrays."""

    WHAT = PEER = ""  # the messages ('loads', 'motion') and the node that sends them

    def __init__(self) -> None:
        self.seen: set[tuple[int, int]] = set()

    def _once(self, step: int, iteration: int) -> None:
        if (step, iteration) in self.seen:
            raise Fault(f"{self.WHAT} for step {step} iteration {iteration} received twice (duplicate)")
        self.seen.add((step, iteration))

    def _finite(self, step: int, iteration: int, *arrays) -> None:
        if not all(np.all(np.isfinite(np.asarray(a, dtype=float))) for a in arrays):
            raise Fault(f"non-finite {self.WHAT} from {self.PEER} at step {step} iteration {iteration}")


class LoadsGate(_Gate):
    """structure_node's check of the Loads that answer its Motion(step, iteration); the handshake is
    at step `origin` (0, or the window a resumed run continues from)."""

    WHAT, PEER = "loads", "flow_node"

    def __init__(self, origin: int = 0) -> None:
        super().__init__()
        self.origin = origin

    def accept(self, step: int, iteration: int, got_step: int, got_iteration: int, f) -> bool:
        """Whether Loads(got_step, got_iteration, f) answers Motion(step, iteration); False for a late
        answer to an earlier handshake attempt (harmless), Fault for anything else unexpected."""
        if got_step == self.origin and step != self.origin:
            return False
        self._once(got_step, got_iteration)
        if got_step != step:
            raise Fault(f"loads carry step {got_step} where step {step} was expected")
        if step != self.origin and got_iteration != iteration:  # any handshake attempt may be the one answered
            raise Fault(f"loads for step {step} carry iteration {got_iteration} where {iteration} was expected")
        self._finite(got_step, got_iteration, f)  # the handshake's loads start the first window
        return True


class MotionGate(_Gate):
    """flow_node's check of each Motion and of its place in the windows: step `origin` (0, or the
    window a resumed run continues from) is the handshake (its attempts carry the same motion), then
    each window's iterations 0, 1, ... in order."""

    WHAT, PEER = "motion", "structure_node"

    def __init__(self, dt: float, origin: int = 0) -> None:
        super().__init__()
        self.dt, self.origin = dt, origin
        self.q0 = None  # (q, qd) of the handshake
        self.step, self.iteration = origin, -1  # the window being iterated and its last iteration

    @property
    def started(self) -> bool:
        return self.q0 is not None

    def accept(self, step: int, iteration: int, q, qd) -> str:
        """START (the first handshake), REPEAT (a later attempt), LATE (an attempt after the run
        started: ignore it), NEXT (iteration 0 of the next window) or ITERATE; Fault otherwise."""
        self._once(step, iteration)
        self._finite(step, iteration, q, qd)
        if step == self.origin:
            if self.step != self.origin:
                return LATE
            if self.q0 is None:
                self.q0 = (np.array(q, dtype=float), np.array(qd, dtype=float))
                return START
            if not (np.array_equal(q, self.q0[0]) and np.array_equal(qd, self.q0[1])):
                raise Fault("the start-up handshake changed the initial motion")
            return REPEAT
        if self.q0 is None:
            raise Fault(f"motion for step {step} before the start-up handshake")
        if step == self.step + 1 and iteration == 0:
            self.step, self.iteration = step, 0
            return NEXT
        if step != self.step:
            raise Fault(f"motion carries step {step} where step {self.step} or {self.step + 1} was expected")
        if iteration != self.iteration + 1:
            raise Fault(f"motion for step {step} carries iteration {iteration} where {self.iteration + 1} was expected")
        self.iteration = iteration
        return ITERATE

    def check_tau(self, tau: float, t0: float) -> None:
        """tau must end a window of dt from t0, the time of the flow's committed levels."""
        if abs(tau - t0 - self.dt) > 1e-9 * max(1.0, tau):
            raise Fault(f"motion at tau {tau:.9g} does not end a window of {self.dt:g} from {t0:.9g}")


class Waiter:
    """Spin until something happens, under a time limit.

    spin_once(timeout): wait up to timeout seconds for work and do it (an executor's spin_once);
    clock(): seconds; tick: the longest single wait, so the conditions are looked at that often;
    guard(): called before every wait, it raises (Stopped) to end any wait at once, e.g. when the
    node's owner is gone.
    """

    def __init__(self, spin_once, clock=time.monotonic, tick: float = 0.05, guard=None):
        self.clock, self.tick = clock, tick
        self._unguarded = spin_once
        if guard is None:
            self.spin_once = spin_once
        else:
            def guarded(timeout):
                guard()
                spin_once(timeout)

            self.spin_once = guarded

    def _spin_until(self, predicate, seconds: float, spin_once) -> bool:
        deadline = self.clock() + seconds
        while not predicate():
            remaining = deadline - self.clock()
            if remaining <= 0.0:
                return False
            spin_once(min(remaining, self.tick))
        return True

    def until(self, predicate, timeout: float, what: str) -> None:
        """Spin until predicate() is true; PeerTimeout('{what} within {timeout} s') after timeout seconds."""
        if not self._spin_until(predicate, timeout, self.spin_once):
            raise PeerTimeout(f"{what} within {timeout:g} s")

    def settle(self, predicate, seconds: float) -> bool:
        """Spin without the guard until predicate() is true or seconds have passed, whether it came
        true: a node that is stopping keeps its last messages alive until their reader has them."""
        return self._spin_until(predicate, seconds, self._unguarded)

    def spin_for(self, seconds: float) -> None:
        deadline = self.clock() + seconds
        while self.clock() < deadline:
            self.spin_once(min(self.tick, max(deadline - self.clock(), 0.0)))

    def retry(self, attempt, timeout: float, what: str):
        """attempt(k) for k = 0, 1, ... until one returns without PeerTimeout (its result is returned);
        Fault(what) when an attempt times out after timeout seconds."""
        deadline = self.clock() + timeout
        k = 0
        while True:
            try:
                return attempt(k)
            except PeerTimeout:
                if self.clock() > deadline:
                    raise Fault(what) from None
            k += 1

    def serve(self, inbox: list, handle, done, limit, silence) -> None:
        """Until done(): handle(message) for each message taken from the front of inbox (the list a
        subscription appends to), spinning while it is empty; Fault(silence(limit())) once nothing
        came for limit() seconds."""
        last = self.clock()
        while not done():
            if inbox:
                handle(inbox.pop(0))
                last = self.clock()
                continue
            seconds = limit()
            if self.clock() - last > seconds:
                raise Fault(silence(seconds))
            self.spin_once(self.tick)
