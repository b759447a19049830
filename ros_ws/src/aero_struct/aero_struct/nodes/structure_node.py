"""structure_node: the structure and transducer partition; owns the clock.

Per window (one BDF2 step) it sends Motion(step, iteration) to flow_node and waits for the
Loads of the same step and iteration, iterating (implicit coupling) until the interface
residual is below `tol` (interface Newton: the loads' predicted change, with the flow's interface
Jacobian asked for in every Motion and the accepted shift sent with the next window's first),
then commits, publishes CommittedState and /clock (sim time tau).
Anything unexpected (a silent peer, the recorder included, a wrong step or iteration, a
duplicate, a NaN) stops the run: a fault event, one line on stderr, exit code 3.  With the
launcher's --run-dir it writes DIR/progress.json once a second, its end to DIR/status/ and a
checkpoint every checkpoint_every windows and at the last (checkpoints.py); resume_window N continues
from its checkpoint of window N (aeroharvest cosim --resume).

    aeroharvest-structure [--domain-id N] [--ros-args --params-file FILE.yaml -p NAME:=VALUE ...]
"""
from __future__ import annotations

import math
import sys
import time
from collections import deque
from dataclasses import asdict, dataclass
from typing import ClassVar

import numpy as np
from rclpy.executors import ExternalShutdownException

from .. import __version__
from ..checks import InputError
from ..cosim import (
    ACCELERATIONS,
    COUPLINGS,
    CouplingError,
    InterfaceNewton,
    StructurePartition,
    coupled_window,
    default_tol,
    make_accelerator,
)
from ..integrate import MarchError
from ..section import SectionParams, Transducer
from . import protocol
from .checkpoints import Checkpoints
from .parameters import COUNT, REAL, RESUME, STARTUP
from .runfolder import RunSession
from .runtime import EXIT_OK, CaseConfig, Fault, NodeRuntime, Stopped, git_commit, json_line, node_main
from .window import LoadsGate

NAME = "structure_node"
#: How far (windows) the recorder may fall behind before the next window waits for it: a fifth of
#: the publishers' history (keep last 5000), so at up to 5 exchanges a window nothing unread is dropped.
RECORDER_LAG = 1000
#: Stopped because its launcher is gone (the nodes then end on their own), structure_node stays up
#: to this long for the recorder to report its last published window written: a process that ends
#: right after a publish can take the message with it, and the recording would miss that window.
ORPHAN_SETTLE_S = 2.0


@dataclass(frozen=True)
class StructureConfig(CaseConfig):
    NAME = NAME

    coupling: str = "implicit"
    accel: str = "newton"
    tol: float | None = None  # default_tol(accel)
    max_iterations: int = 50
    peer_timeout: float = 10.0
    startup_timeout: float = 60.0
    wait_ready: tuple = ()  # nodes whose 'ready' event the first window waits for (e.g. recorder, rom_node)
    wait_done: tuple = ()  # nodes whose 'done' event the end of the run waits for (the twin)
    progress_every: int = 500
    checkpoint_every: int = 100
    resume_window: int = 0

    PARAMETERS: ClassVar[dict] = {
        **CaseConfig.PARAMETERS,
        "coupling": ("explicit or implicit", None),
        "accel": ("the implicit coupling's acceleration: newton (interface Newton), none, aitken or iqn-ils", None),
        "tol": ("interface residual |f_out - f_in| / |f_out| that ends a window's iterations (newton: the loads' "
                "predicted change); default 1e-10, newton 1e-5", REAL),
        "max_iterations": ("coupling iterations of a window at most", COUNT),
        "peer_timeout": ("seconds to wait for flow_node's answer", REAL),
        **STARTUP,
        "wait_ready": ("nodes whose ready event the first window waits for, e.g. [recorder, rom_node]", None),
        "wait_done": ("nodes whose done event the end of the run waits for, e.g. [rom_node]", None),
        "progress_every": ("windows between progress lines", COUNT),
        **RESUME,
    }

    def __post_init__(self) -> None:
        object.__setattr__(self, "wait_ready", tuple(self.wait_ready))
        object.__setattr__(self, "wait_done", tuple(self.wait_done))
        if self.tol is None:
            object.__setattr__(self, "tol", default_tol(self.accel))
        self.check_case()
        self.check_windows()
        self.check_positive("tol", "peer_timeout", "startup_timeout")
        if self.coupling not in COUPLINGS:
            raise InputError(f"unknown coupling {self.coupling!r}; choose one of {', '.join(COUPLINGS)}")
        if self.accel not in ACCELERATIONS:
            raise InputError(f"unknown acceleration {self.accel!r}; choose one of {', '.join(ACCELERATIONS)}")
        if int(self.max_iterations) < 1:
            raise InputError(f"max_iterations must be >= 1, got {self.max_iterations}")
        if not 0 <= int(self.resume_window) < self.n_windows:
            raise InputError(f"resume_window {self.resume_window} is not before the run's last window "
                             f"{self.n_windows} (t_end {self.t_end:g}): give a later t_end")


class StructureNode:
    def __init__(self, cfg: StructureConfig, domain_id: int | None = None, session: RunSession | None = None,
                 rt: NodeRuntime | None = None):
        """rt: the node's runtime where node_main has made it (to read the parameters), else one is made."""
        from rosgraph_msgs.msg import Clock

        from aeroharvest_msgs.msg import CommittedState, Event, FlowInfo, Loads, Motion, RunInfo

        self.cfg = cfg
        self.section = SectionParams().with_values(**cfg.section)
        self.transducer = Transducer(cfg.mount, cfg.chi, cfg.r)
        self.session = session or RunSession(NAME)
        self.rt = rt or NodeRuntime(NAME, domain_id, session=session)
        self.last_window = None  # the last window committed and published
        self._Motion, self._State, self._Clock = Motion, CommittedState, Clock
        self.motion_pub = self.rt.publisher(Motion, protocol.MOTION, protocol.DATA_QOS)
        self.state_pub = self.rt.publisher(CommittedState, protocol.STATE, protocol.DATA_QOS)
        self.clock_pub = self.rt.publisher(Clock, protocol.CLOCK, protocol.CLOCK_QOS)
        self.info_pub = self.rt.publisher(RunInfo, protocol.RUN_INFO, protocol.LATCHED_QOS)
        self.inbox: list = []
        self.flow_info = None
        self.rt.subscription(Loads, protocol.LOADS, self.inbox.append, protocol.DATA_QOS)
        self.rt.subscription(FlowInfo, protocol.FLOW_INFO, self._on_flow_info, protocol.LATCHED_QOS)
        self.gate = LoadsGate(cfg.resume_window)
        self.checkpoints = Checkpoints(self.session.run_dir, NAME, cfg, cfg.checkpoint_every)
        self.recorded = 0  # the last window the recorder has reported written
        self.unrecorded: deque = deque()  # (window, when it was published) of the windows not yet reported
        self.rt.subscription(Event, protocol.RECORDER_PROGRESS, self._on_recorded, protocol.PROGRESS_QOS)
        self.round_trips: list[float] = []
        info = RunInfo(node=NAME, role="structure", parameters_json=json_line(asdict(cfg)), version=__version__,
                       git_commit=git_commit())
        self.info_pub.publish(info)

    def _on_flow_info(self, msg) -> None:
        self.flow_info = msg

    # -- peers -------------------------------------------------------------------------------
    def _check_peers(self) -> None:
        for ev in self.rt.peer_events:
            if ev.kind == "fault":
                raise Stopped(f"{ev.node} reported a fault: {ev.detail}")

    def _reported(self, kind: str, names) -> bool:
        seen = {ev.node for ev in self.rt.peer_events if ev.kind == kind}
        return all(name in seen for name in names)

    def _publish_motion(self, step: int, iteration: int, tau: float, q, qd, jacobian: bool = False,
                        shift=None) -> None:
        msg = self._Motion(step=int(step), iteration=int(iteration), tau=float(tau),
                           q=np.asarray(q, dtype=float), qd=np.asarray(qd, dtype=float), jacobian=bool(jacobian),
                           shift=np.zeros(6) if shift is None else np.asarray(shift, dtype=float))
        msg.header.stamp = protocol.stamp(tau)
        self.motion_pub.publish(msg)

    def _take_loads(self, step: int, iteration: int):
        """The Loads answering (step, iteration), validated; None while none has arrived."""
        self._check_peers()
        while self.inbox:
            msg = self.inbox.pop(0)
            if self.gate.accept(step, iteration, msg.step, msg.iteration, msg.f):
                return msg
        return None

    def _wait_loads(self, step: int, iteration: int, timeout: float):
        got = []

        def arrived():
            m = self._take_loads(step, iteration)
            if m is not None:
                got.append(m)
            return bool(got)

        self.rt.wait.until(arrived, timeout, f"no loads from flow_node for step {step} iteration {iteration}")
        return got[0]

    # -- the run -----------------------------------------------------------------------------
    def handshake(self, part: StructurePartition):
        """Step 0, repeated with increasing iteration until flow_node answers one: the receiving side
        confirms the link before the first window (a publisher's match alone is no proof)."""
        cfg = self.cfg
        if cfg.wait_ready:
            self.rt.wait.until(lambda: self._check_peers() or self._reported("ready", cfg.wait_ready),
                               cfg.startup_timeout, f"{', '.join(cfg.wait_ready)} did not report ready")
        if "recorder" in cfg.wait_ready:
            # /clock is volatile (a late joiner must not receive old clocks): a recorder whose
            # subscription is matched after the first windows would miss their clocks for good
            # (seen once in about ten runs: the first 15 of 3001), so the first window waits for the match
            self.rt.wait.until(lambda: self._check_peers() or self.clock_pub.get_subscription_count() >= 1,
                               cfg.startup_timeout, "the recorder's /clock subscription did not match")

        def attempt(k: int):
            self._publish_motion(part.step, k, part.tau, part.s[0:3], part.s[3:6])
            return self._wait_loads(part.step, k, 0.5)

        return self.rt.wait.retry(attempt, cfg.startup_timeout,
                                  f"flow_node did not answer the start-up handshake within {cfg.startup_timeout:g} s")

    def run(self) -> int:
        cfg = self.cfg
        part = None
        try:
            self.rt.wait.until(lambda: self._check_peers() or self.flow_info is not None, cfg.startup_timeout,
                               "flow_node did not announce itself")
            fi = self.flow_info
            folded = tuple(np.asarray(m, dtype=float).reshape(3, 3) for m in (fi.mass, fi.damping, fi.stiffness))
            part = StructurePartition(self.section, self.transducer, cfg.ustar, folded, cfg.dt, cfg.alpha0)
            acc = make_accelerator(cfg.accel)
            newton = isinstance(acc, InterfaceNewton) and cfg.coupling == "implicit"
            shift = np.zeros(6)  # interface Newton: the last window's accepted motion less its last one sent
            its_sum = its_max = 0  # coupling iterations of the run: their sum and the largest
            origin = cfg.resume_window
            if origin:
                cp = self.checkpoints.read(origin)
                part.restore(cp)
                acc.restore(cp)
                shift, (its_sum, its_max) = np.array(cp["shift"]), map(int, cp["iterations"])
                self.recorded = origin  # the recording holds the run up to here
            reply = self.handshake(part)
            if not origin:
                part.start(np.asarray(reply.f, dtype=float))
            print(f"{NAME}: coupled to flow_node ({fi.model}, {fi.n_states} states); {cfg.n_windows} windows"
                  f"{f' from window {origin}' if origin else ''}, {cfg.coupling} coupling, acceleration {cfg.accel}, "
                  f"tol {cfg.tol:g}", file=sys.stderr, flush=True)
            if not origin:
                self._publish_state(part, part.f_n, 0, 0.0)
            self.last_window = origin
            wall0 = time.perf_counter()
            committed = None  # the last window's (loads, iterations, residual), published once the next motion is out
            checkpoint = None  # the last window's checkpoint, written once the next motion is out

            def publish_committed():
                """CommittedState and /clock of the last window, its checkpoint, the recorder's watch and
                the progress: done while flow_node solves the next window's first motion, so that they
                cost no wall time."""
                self._publish_state(part, *committed)
                if checkpoint is not None:
                    self.checkpoints.write(part.step, **checkpoint)
                self.last_window = part.step  # the last window published (what a recording can hold)
                self._watch_recorder(part.step)
                line = f"window {part.step} tau {part.tau:.6g} iterations {committed[1]} residual {committed[2]:.3e}"
                if cfg.progress_every and part.step % cfg.progress_every == 0:
                    print(f"{NAME}: {line}", file=sys.stderr, flush=True)
                self.session.progress(window=part.step, windows=cfg.n_windows, tau=part.tau,
                                      wall_s=time.perf_counter() - wall0, since=origin)

            for n in range(origin + 1, cfg.n_windows + 1):
                tau = part.tau + cfg.dt

                def exchange(k, q, qd, n=n, tau=tau):
                    t0 = time.perf_counter()
                    self._publish_motion(n, k, tau, q, qd, newton, shift if k == 0 else None)
                    if k == 0 and committed is not None:
                        publish_committed()
                    msg = self._wait_loads(n, k, cfg.peer_timeout)
                    self.round_trips.append(time.perf_counter() - t0)
                    if not newton:
                        return msg.f
                    if len(msg.jacobian) != 18:
                        raise Fault(f"loads for step {n} iteration {k} carry {len(msg.jacobian)} Jacobian values "
                                    "where interface Newton needs 18")
                    return msg.f, np.reshape(msg.jacobian, (3, 6))

                res = coupled_window(part, exchange, cfg.coupling, acc, cfg.tol, cfg.max_iterations)
                if newton:
                    shift = res.shift
                part.commit(res.s, res.f_flow)
                its_sum, its_max = its_sum + res.iterations, max(its_max, res.iterations)
                committed = (res.f, res.iterations, res.residual)
                checkpoint = (None if not (self.checkpoints.due(n) or n == cfg.n_windows) else
                              {**part.checkpoint(), **acc.state(), "shift": shift,
                               "iterations": np.array([its_sum, its_max])})
            publish_committed()  # the last window's
            wall = time.perf_counter() - wall0
            if cfg.wait_done:
                self.rt.wait.until(lambda: self._check_peers() or self._reported("done", cfg.wait_done),
                                   cfg.peer_timeout, f"{', '.join(cfg.wait_done)} did not report done")
            if "recorder" in cfg.wait_ready:  # every window recorded before the end
                self.rt.wait.until(lambda: self._recorder_keeping_up() and self.recorded >= cfg.n_windows, math.inf,
                                   "the recorder")
            rt = np.array(self.round_trips)
            ran = cfg.n_windows - origin  # the windows of this process (a resumed run's since its resume)
            summary = {"windows": cfg.n_windows, "wall_s": wall, "wall_per_window_s": wall / ran,
                       "iterations_mean": its_sum / cfg.n_windows, "iterations_max": its_max,
                       "round_trip_median_s": float(np.median(rt)), "round_trip_p99_s": float(np.percentile(rt, 99)),
                       **({"resumed_from": origin} if origin else {})}
            self.session.progress(window=cfg.n_windows, windows=cfg.n_windows, tau=part.tau, wall_s=wall,
                                  since=origin, final=True)
            self.rt.event("end", cfg.n_windows, json_line(summary), part.tau)
            print(f"{NAME}: end: {json_line(summary)}", file=sys.stderr, flush=True)
            self.rt.wait.spin_for(0.5)  # let the recorder and the flow take the end event
            return EXIT_OK
        except (Fault, CouplingError, MarchError) as err:
            raise self.rt.fault(str(err), part.step if part is not None else 0) from None
        except Stopped:
            if self.session.owner_gone() and "recorder" in self.cfg.wait_ready and self.last_window is not None:
                # every node ends on its own: the last window published reaches the recording first
                self.rt.wait.settle(lambda: self.recorded >= self.last_window, ORPHAN_SETTLE_S)
            raise
        except (KeyboardInterrupt, ExternalShutdownException):
            raise
        except Exception as err:  # a defect: stop the peers, keep the traceback
            self.rt.fault(f"{type(err).__name__}: {err}", part.step if part is not None else 0)
            raise

    def _on_recorded(self, msg) -> None:
        self.recorded = max(self.recorded, int(msg.step))

    def _recorder_keeping_up(self) -> bool:
        """True; a fault when the oldest window the recorder has not reported written was published
        more than the peer timeout ago (a stopped recorder, or one gone without a word)."""
        while self.unrecorded and self.unrecorded[0][0] <= self.recorded:
            self.unrecorded.popleft()
        if self.unrecorded and time.monotonic() - self.unrecorded[0][1] > self.cfg.peer_timeout:
            raise Fault(f"the recorder has not recorded window {self.unrecorded[0][0]} within "
                        f"{self.cfg.peer_timeout:g} s (it is at window {self.recorded})")
        return True

    def _watch_recorder(self, n: int) -> None:
        """The recorder is a peer too (its progress ten times a second): a fault when it falls silent,
        and a wait while it is more than RECORDER_LAG windows behind (the publishers' history, keep
        last 5000, must still hold what it has not read: beyond it the recording would have a gap)."""
        if "recorder" not in self.cfg.wait_ready:
            return
        self.unrecorded.append((n, time.monotonic()))
        self._recorder_keeping_up()
        if n - self.recorded > RECORDER_LAG:
            self.rt.wait.until(lambda: self._recorder_keeping_up() and n - self.recorded <= RECORDER_LAG // 2,
                               math.inf, "the recorder")

    def _publish_state(self, part: StructurePartition, f, iterations: int, residual: float) -> None:
        s = part.s
        msg = self._State(step=part.step, tau=float(part.tau), q=s[0:3].copy(), qd=s[3:6].copy(), v=float(s[6]),
                          power=float(part.dyn.power(s[6])), f=np.asarray(f, dtype=float),
                          coupling_iterations=int(iterations), interface_residual=float(residual))
        msg.header.stamp = protocol.stamp(part.tau)
        self.state_pub.publish(msg)
        clock = self._Clock()
        clock.clock = protocol.stamp(part.tau)
        self.clock_pub.publish(clock)


def main(argv: list[str] | None = None) -> int:
    return node_main("aeroharvest-structure", NAME, __doc__, StructureConfig, StructureNode, argv)


if __name__ == "__main__":
    sys.exit(main())
