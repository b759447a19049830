"""flow_node: the aerodynamic partition; hosts any model of euler_flow.registry.

It announces itself with FlowInfo (the terms its model folds into the structure), then answers
every Motion(step, iteration) with the Loads of the same step and iteration: it advances its
aerodynamic state over the window for that motion from its committed levels (so a repeated
iteration rolls back), and commits its last trial when the next window starts.  A Motion that
asks for the interface Jacobian (structure_node's interface Newton) is answered with dL/d(q, q')
as well (cosim.FlowPartition.interface_jacobian), and the trial is committed moved by the shift
the next window's first Motion carries (cosim.FlowPartition.commit_trial).  With a gust
(`gust`: an aero_struct.gust SPEC) its model is driven by it and the gust of every window is
published on protocol.GUST at the window's first iteration.  A wrong step
or iteration, a duplicate, a NaN or a silent structure beyond the timeout stops the run.  With the
launcher's --run-dir it writes a checkpoint of its partition every checkpoint_every windows and at
the end of the run (aero_struct.nodes.checkpoints); resume_window N continues from its checkpoint of
window N (aeroharvest cosim --resume).

    aeroharvest-flow [--domain-id N] [--ros-args --params-file FILE.yaml -p NAME:=VALUE ...]
"""
from __future__ import annotations

import sys
from dataclasses import asdict, dataclass, field
from typing import ClassVar

import numpy as np
from rclpy.executors import ExternalShutdownException

from aero_struct import SectionParams, __version__
from aero_struct.cosim import FlowPartition
from aero_struct.gust import parse_gust
from aero_struct.integrate import MarchError
from aero_struct.nodes import protocol
from aero_struct.nodes.checkpoints import Checkpoints
from aero_struct.nodes.parameters import FLOW_MODEL, REAL, RESUME, STARTUP
from aero_struct.nodes.runfolder import RunSession
from aero_struct.nodes.runtime import EXIT_OK, Fault, NodeConfig, NodeRuntime, Stopped, git_commit, json_line, node_main
from aero_struct.nodes.window import LATE, NEXT, REPEAT, START, MotionGate

from ..registry import case_options, make_aero

NAME = "flow_node"


@dataclass(frozen=True)
class FlowConfig(NodeConfig):
    NAME = NAME

    aero: str = "strip"
    section: dict = field(default_factory=dict)
    dt: float = 0.2
    mach: float | None = None  # euler: Mach number (default 0.10)
    mesh: str | None = None  # euler: mesh label NIxNJ (default 96x32)
    far_field: str | None = None  # euler: far-field reference state (default wake)
    gust: str | None = None  # the gust SPEC (aero_struct.gust) that drives the model, or None
    peer_timeout: float = 10.0
    startup_timeout: float = 60.0
    checkpoint_every: int = 100
    resume_window: int = 0

    PARAMETERS: ClassVar[dict] = {
        "aero": ("aerodynamic model: strip or euler", None),
        "dt": ("the window, one BDF2 step, in tau (structure_node's)", REAL),
        **FLOW_MODEL,
        "gust": ("the gust SPEC that drives the model (aero_struct.gust), e.g. 1-cos:amp=0.01,length=20", None),
        "peer_timeout": ("seconds to wait for structure_node's motion", REAL),
        **STARTUP,
        **RESUME,
    }

    def __post_init__(self) -> None:
        case_options(self.aero, mach=self.mach, mesh=self.mesh, far_field=self.far_field)  # name and options
        SectionParams().with_values(**self.section)
        parse_gust(self.gust)
        self.check_positive("dt", "peer_timeout", "startup_timeout")


class FlowNode:
    def __init__(self, cfg: FlowConfig, domain_id: int | None = None, session: RunSession | None = None,
                 rt: NodeRuntime | None = None):
        """rt: the node's runtime where node_main has made it (to read the parameters), else one is made."""
        from aeroharvest_msgs.msg import FlowInfo, Gust, Loads, Motion, RunInfo

        self.cfg = cfg
        self.gust = parse_gust(cfg.gust)
        self.aero = make_aero(cfg.aero, SectionParams().with_values(**cfg.section), mach=cfg.mach, mesh=cfg.mesh,
                              far_field=cfg.far_field, gust=self.gust)
        # the model's own Newton: on the flow model its tuned LU of the flow block, the march's tolerance
        # (at the default 1e-10 and 8 iterations Newton fails at tau 0.4 on 96x32) and its factor library
        self.part = FlowPartition(self.aero, cfg.dt)
        self.checkpoints = Checkpoints(None if session is None else session.run_dir, NAME, cfg, cfg.checkpoint_every)
        if cfg.resume_window:  # the partition after the window's trials (checkpoints.py)
            self.part.restore(self.checkpoints.read(cfg.resume_window))
        self.rt = rt or NodeRuntime(NAME, domain_id, session=session)
        self._Loads = Loads
        self.loads_pub = self.rt.publisher(Loads, protocol.LOADS, protocol.DATA_QOS)
        self._Gust = Gust
        self.gust_pub = None if self.gust is None else self.rt.publisher(Gust, protocol.GUST, protocol.DATA_QOS)
        info_pub = self.rt.publisher(FlowInfo, protocol.FLOW_INFO, protocol.LATCHED_QOS)
        run_pub = self.rt.publisher(RunInfo, protocol.RUN_INFO, protocol.LATCHED_QOS)
        self.inbox: list = []
        self.rt.subscription(Motion, protocol.MOTION, self.inbox.append, protocol.DATA_QOS)
        M_a, C_a, K_a = self.aero.structural_terms()
        info_pub.publish(FlowInfo(model=cfg.aero, n_states=int(self.aero.n), mass=np.ravel(M_a).astype(float),
                                  damping=np.ravel(C_a).astype(float), stiffness=np.ravel(K_a).astype(float),
                                  parameters_json=json_line(asdict(cfg))))
        run_pub.publish(RunInfo(node=NAME, role="flow", parameters_json=json_line(asdict(cfg)), version=__version__,
                                git_commit=git_commit()))
        self.gate = MotionGate(cfg.dt, cfg.resume_window)  # the window being iterated: gate.step
        self.f0 = None  # the loads answering the handshake

    @property
    def last_window(self) -> int:
        """The last window answered."""
        return self.gate.step

    # -- one motion --------------------------------------------------------------------------
    def handle(self, msg) -> None:
        q, qd = np.asarray(msg.q, dtype=float), np.asarray(msg.qd, dtype=float)
        kind = self.gate.accept(msg.step, msg.iteration, q, qd)
        if kind == LATE:
            return  # a handshake attempt that arrived after the run started
        if kind in (START, REPEAT):  # the start-up handshake: every attempt is answered alike
            if kind == START and self.cfg.resume_window:  # the window the checkpoint's trial ends
                self.gate.check_tau(msg.tau, self.part.stepper.t)
                self.f0 = self.part.trial_loads()
            elif kind == START:
                self.f0 = self.part.start(q, qd)
            self.reply(msg, self.f0, 0, 0.0)
            return
        checkpoint = None
        if kind == NEXT and self.part.has_trial:  # the previous window is committed
            if self.checkpoints.due(msg.step - 1):  # taken before, written after this answer
                checkpoint = self.part.checkpoint()
            self.part.commit_trial(np.asarray(msg.shift, dtype=float))
        self.gate.check_tau(msg.tau, self.part.stepper.t)
        if kind == NEXT and self.gust_pub is not None:
            self.publish_gust(msg)
        if msg.jacobian:
            _, f, its, update, J, _ = self.part.newton_trial(q, qd)
        else:
            (_, f, its, update), J = self.part.trial(q, qd), ()
        self.reply(msg, f, its, update, J)
        if checkpoint is not None:
            self.checkpoints.write(msg.step - 1, **checkpoint)

    def publish_gust(self, motion) -> None:
        """Gust(step, tau, w_G/U at tau) of the window motion opens."""
        msg = self._Gust(step=int(motion.step), tau=float(motion.tau), w_g=float(self.gust(motion.tau)))
        msg.header.stamp = motion.header.stamp
        self.gust_pub.publish(msg)

    def reply(self, motion, f, iterations: int, update: float, jacobian=()) -> None:
        """Loads(f) answering motion: the same step, iteration, tau and stamp (and dL/dm where asked)."""
        msg = self._Loads(step=int(motion.step), iteration=int(motion.iteration), tau=float(motion.tau),
                          f=np.asarray(f, dtype=float), flow_iterations=int(iterations), flow_update=float(update),
                          jacobian=np.ravel(jacobian).astype(float))
        msg.header.stamp = motion.header.stamp
        self.loads_pub.publish(msg)

    # -- the run -----------------------------------------------------------------------------
    def _structure_ended(self) -> bool:
        for ev in self.rt.peer_events:
            if ev.kind == "fault":
                raise Stopped(f"{ev.node} reported a fault: {ev.detail}")
            if ev.kind == "end" and ev.node == "structure_node":
                return True
        return False

    def silence_limit(self) -> float:
        """Seconds without motion that make the structure a silent peer (longer before the handshake)."""
        return self.cfg.peer_timeout if self.gate.started else self.cfg.startup_timeout

    def run(self) -> int:
        cfg = self.cfg
        print(f"{NAME}: {cfg.aero} model with {self.aero.n} states, waiting for structure_node", file=sys.stderr,
              flush=True)
        try:
            self.rt.wait.serve(self.inbox, self.handle, lambda: self._structure_ended() and not self.inbox,
                               self.silence_limit,
                               lambda s: f"no motion from structure_node for {s:g} s (after step {self.gate.step})")
            if self.part.has_trial:  # the last window's, so that the run can be extended
                self.checkpoints.write(self.gate.step, **self.part.checkpoint())
            print(f"{NAME}: end after {self.gate.step} windows", file=sys.stderr, flush=True)
            return EXIT_OK
        except (Fault, MarchError) as err:
            raise self.rt.fault(str(err), self.gate.step) from None
        except (Stopped, KeyboardInterrupt, ExternalShutdownException):
            raise


def main(argv: list[str] | None = None) -> int:
    return node_main("aeroharvest-flow", NAME, __doc__, FlowConfig, FlowNode, argv)


if __name__ == "__main__":
    sys.exit(main())
