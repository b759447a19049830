"""flow_node: the aerodynamic partition; hosts any model of euler_flow.registry.

It announces itself with FlowInfo (the terms its model folds into the structure), then answers
every Motion(step, iteration) with the Loads of the same step and iteration: it advances its
aerodynamic state over the window for that motion from its committed levels (so a repeated
iteration rolls back), and commits its last trial when the next window starts.  A wrong step
or iteration, a duplicate, a NaN or a silent structure beyond the timeout stops the run.

    aeroharvest-flow --params FILE.yaml [--domain-id N]

`inject_fault: {kind: wrong-step|wrong-iteration|duplicate|nan|silent, step: N}` corrupts the
answer at window N (iteration 0), to test the protocol's fault handling.
"""
from __future__ import annotations

import sys
import time
from dataclasses import asdict, dataclass, field

import numpy as np
from rclpy.executors import ExternalShutdownException

from aero_struct import InputError, SectionParams, __version__
from aero_struct.cosim import FlowPartition
from aero_struct.integrate import MarchError
from aero_struct.nodes import protocol
from aero_struct.nodes.runtime import EXIT_OK, Fault, NodeConfig, NodeRuntime, Stopped, git_commit, json_line, node_main

from ..registry import AERO_MODELS, make_aero

NAME = "flow_node"
FAULTS = ("wrong-step", "wrong-iteration", "duplicate", "nan", "silent")


@dataclass(frozen=True)
class FlowConfig(NodeConfig):
    NAME = NAME

    aero: str = "strip"
    section: dict = field(default_factory=dict)
    dt: float = 0.2
    mach: float | None = None  # euler: Mach number (default 0.10)
    mesh: str | None = None  # euler: mesh label NIxNJ (default 96x32)
    peer_timeout: float = 10.0
    startup_timeout: float = 60.0
    inject_fault: dict | None = None

    def __post_init__(self) -> None:
        if self.aero not in AERO_MODELS:
            raise InputError(f"unknown aerodynamic model {self.aero!r}; choose one of {', '.join(AERO_MODELS)}")
        SectionParams().with_values(**self.section)
        self.check_positive("dt", "peer_timeout", "startup_timeout")
        if self.inject_fault is not None:
            if self.inject_fault.get("kind") not in FAULTS or int(self.inject_fault.get("step", 0)) < 1:
                raise InputError(f"inject_fault needs kind in {', '.join(FAULTS)} and step >= 1")


class FlowNode:
    def __init__(self, cfg: FlowConfig, domain_id: int | None = None):
        from aeroharvest_msgs.msg import FlowInfo, Loads, Motion, RunInfo

        self.cfg = cfg
        self.aero = make_aero(cfg.aero, SectionParams().with_values(**cfg.section), mach=cfg.mach, mesh=cfg.mesh)
        # the model's own Newton: on the flow model its tuned LU of the flow block, the march's tolerance
        # (at the default 1e-10 and 8 iterations Newton fails at tau 0.4 on 96x32) and its factor library
        self.part = FlowPartition(self.aero, cfg.dt)
        self.rt = NodeRuntime(NAME, domain_id)
        node = self.rt.node
        self._Loads = Loads
        self.loads_pub = node.create_publisher(Loads, protocol.LOADS, protocol.DATA_QOS)
        info_pub = node.create_publisher(FlowInfo, protocol.FLOW_INFO, protocol.LATCHED_QOS)
        run_pub = node.create_publisher(RunInfo, protocol.RUN_INFO, protocol.LATCHED_QOS)
        self.inbox: list = []
        node.create_subscription(Motion, protocol.MOTION, self.inbox.append, protocol.DATA_QOS)
        M_a, C_a, K_a = self.aero.structural_terms()
        info_pub.publish(FlowInfo(model=cfg.aero, n_states=int(self.aero.n), mass=np.ravel(M_a).astype(float),
                                  damping=np.ravel(C_a).astype(float), stiffness=np.ravel(K_a).astype(float),
                                  parameters_json=json_line(asdict(cfg))))
        run_pub.publish(RunInfo(node=NAME, role="flow", parameters_json=json_line(asdict(cfg)), version=__version__,
                                git_commit=git_commit()))
        self.step = 0  # the window being iterated
        self.iteration = -1
        self.q0 = None
        self.f0 = None
        self.pending = None  # (w_new, q, qd) of the last trial of the current window
        self.seen: set[tuple[int, int]] = set()
        self.silent = False

    # -- one motion --------------------------------------------------------------------------
    def handle(self, msg) -> None:
        key = (msg.step, msg.iteration)
        q, qd = np.asarray(msg.q, dtype=float), np.asarray(msg.qd, dtype=float)
        if key in self.seen:
            raise Fault(f"motion for step {msg.step} iteration {msg.iteration} received twice (duplicate)")
        self.seen.add(key)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            raise Fault(f"non-finite motion from structure_node at step {msg.step} iteration {msg.iteration}")
        if msg.step == 0:  # start-up handshake (repeated attempts are answered alike)
            if self.step != 0:
                return  # a late attempt after the run started
            if self.q0 is None:
                self.q0 = (q, qd)
                self.f0 = self.part.start(q, qd)
            elif not (np.array_equal(q, self.q0[0]) and np.array_equal(qd, self.q0[1])):
                raise Fault("the start-up handshake changed the initial motion")
            self.reply(msg, self.f0, 0, 0.0)
            return
        if self.q0 is None:
            raise Fault(f"motion for step {msg.step} before the start-up handshake")
        if msg.step == self.step + 1 and msg.iteration == 0:
            if self.pending is not None:
                self.part.commit(*self.pending)  # the previous window is committed
            self.step, self.iteration, self.pending = msg.step, 0, None
        elif msg.step != self.step:
            raise Fault(f"motion carries step {msg.step} where step {self.step} or {self.step + 1} was expected")
        elif msg.iteration != self.iteration + 1:
            raise Fault(f"motion for step {msg.step} carries iteration {msg.iteration} where "
                        f"{self.iteration + 1} was expected")
        else:
            self.iteration = msg.iteration
        if abs(msg.tau - self.part.stepper.t - self.cfg.dt) > 1e-9 * max(1.0, msg.tau):
            raise Fault(f"motion at tau {msg.tau:.9g} does not end a window of {self.cfg.dt:g} from "
                        f"{self.part.stepper.t:.9g}")
        w_new, f, its, res = self.part.trial(q, qd)
        self.pending = (w_new, q, qd)
        self.reply(msg, f, its, res)

    def reply(self, motion, f, iterations: int, residual: float) -> None:
        step, iteration = motion.step, motion.iteration
        fault = self.cfg.inject_fault
        f = np.asarray(f, dtype=float).copy()
        copies = 1
        if fault is not None and step == int(fault["step"]) and iteration == 0:
            kind = fault["kind"]
            if kind == "wrong-step":
                step += 1
            elif kind == "wrong-iteration":
                iteration += 1
            elif kind == "duplicate":
                copies = 2
            elif kind == "nan":
                f[0] = np.nan
            elif kind == "silent":
                self.silent = True
        if self.silent:
            return
        msg = self._Loads(step=int(step), iteration=int(iteration), tau=float(motion.tau), f=f,
                          flow_iterations=int(iterations), flow_residual=float(residual))
        msg.header.stamp = motion.header.stamp
        for _ in range(copies):
            self.loads_pub.publish(msg)

    # -- the run -----------------------------------------------------------------------------
    def _peer_end(self) -> str | None:
        for ev in self.rt.peer_events:
            if ev.kind == "fault":
                raise Stopped(f"{ev.node} reported a fault: {ev.detail}")
            if ev.kind == "end" and ev.node == "structure_node":
                return ev.detail
        return None

    def run(self) -> int:
        cfg = self.cfg
        print(f"{NAME}: {cfg.aero} model with {self.aero.n} states, waiting for structure_node", file=sys.stderr,
              flush=True)
        try:
            last = time.monotonic()
            while True:
                if self._peer_end() is not None and not self.inbox:
                    print(f"{NAME}: end after {self.step} windows", file=sys.stderr, flush=True)
                    return EXIT_OK
                if self.inbox:
                    self.handle(self.inbox.pop(0))
                    last = time.monotonic()
                    continue
                limit = cfg.startup_timeout if self.q0 is None else cfg.peer_timeout
                if time.monotonic() - last > limit and not self.silent:
                    raise Fault(f"no motion from structure_node for {limit:g} s (after step {self.step})")
                self.rt.executor.spin_once(timeout_sec=0.05)
        except (Fault, MarchError) as err:
            raise self.rt.fault(str(err), self.step) from None
        except (Stopped, KeyboardInterrupt, ExternalShutdownException):
            raise
        finally:
            self.rt.close()


def main(argv: list[str] | None = None) -> int:
    return node_main("aeroharvest-flow", NAME, __doc__, FlowConfig, FlowNode, argv)


if __name__ == "__main__":
    sys.exit(main())
