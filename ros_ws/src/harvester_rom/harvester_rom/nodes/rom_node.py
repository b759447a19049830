"""rom_node: the reduced model running live beside the full model (the digital twin).

It subscribes to the committed full-model state (/aeroharvest/state), advances its reduced model
over the same windows (harvester_rom.twin), and publishes its own state on /aeroharvest/twin/state
(the CommittedState message of the full model) and the live comparison on
/aeroharvest/twin/metrics.  When it has advanced the last window it reports `done`, which
structure_node waits for before it ends the run, so the recording holds every twin window.
It works the same on a replay of a recording.  A resumed run (`resume_window` N; aeroharvest cosim
--resume) needs no checkpoint of the twin: it retraces windows 1..N from the full model's committed
states the recording holds (DIR/checkpoints/rom_node/retrace.npz, written by the launcher), the
same arithmetic as the run that was not interrupted, publishes the windows the recording lacks,
then goes on live.

    aeroharvest-rom [--domain-id N] [--ros-args --params-file FILE.yaml -p NAME:=VALUE ...]
"""
from __future__ import annotations

import sys
from dataclasses import asdict, dataclass
from typing import ClassVar

import numpy as np
from rclpy.executors import ExternalShutdownException

from aero_struct import CoupledSystem, InputError, SectionParams, Transducer, __version__
from aero_struct.checkpoint import read_npz
from aero_struct.checks import check_ustar
from aero_struct.nodes import protocol
from aero_struct.nodes.checkpoints import folder
from aero_struct.nodes.parameters import COUNT, FLOW_MODEL, NATURAL, REAL, STARTUP
from aero_struct.nodes.runfolder import RunSession
from aero_struct.nodes.runtime import EXIT_OK, CaseConfig, Fault, NodeRuntime, Stopped, git_commit, json_line, node_main
from euler_flow.registry import case_options, make_aero

from ..model import build_rom
from ..twin import MODES, Twin

NAME = "rom_node"
#: The recorded full-model states a resumed twin retraces (in checkpoints.folder(run_dir, NAME)).
RETRACE = "retrace.npz"


@dataclass(frozen=True)
class RomConfig(CaseConfig):
    NAME = NAME

    aero: str = "strip"
    mach: float | None = None  # euler: Mach number (default 0.10)
    mesh: str | None = None  # euler: mesh label NIxNJ (default 96x32)
    far_field: str | None = None  # euler: far-field reference state (default wake)
    basis: str = "auto"
    basis_at: float | None = None
    mode: str = "free"
    every: int = 10
    peer_timeout: float = 10.0
    startup_timeout: float = 60.0
    resume_window: int = 0

    PARAMETERS: ClassVar[dict] = {
        **CaseConfig.PARAMETERS,
        "aero": ("aerodynamic model of the reduced model's construction: strip or euler", None),
        **FLOW_MODEL,
        "basis": ("reduced basis: auto (paper, or forced on the wake far field), paper, +flap, +electrical, +lag, "
                  "+all, pairs:N, forced or forced:harmonic", None),
        "basis_at": ("U* of the basis's eigenvectors (default the run's)", REAL),
        "mode": ("twin mode: free or assimilate", None),
        "every": ("assimilate: windows between re-projections of the measured state", COUNT),
        "peer_timeout": ("seconds to wait for the full model's next window", REAL),
        **STARTUP,
        "resume_window": ("continue after this window, retracing windows 1..N from the recorded full-model states "
                          "(0: a fresh start; aeroharvest cosim --resume)", NATURAL),
    }

    def __post_init__(self) -> None:
        case_options(self.aero, mach=self.mach, mesh=self.mesh, far_field=self.far_field)  # name and options
        self.check_case()
        if self.basis_at is not None:
            check_ustar(self.basis_at)
        if self.mode not in MODES:
            raise InputError(f"unknown twin mode {self.mode!r}; choose one of {', '.join(MODES)}")
        if int(self.every) < 1:
            raise InputError(f"every must be >= 1, got {self.every}")
        self.check_windows()
        self.check_positive("peer_timeout", "startup_timeout")


class RomNode:
    def __init__(self, cfg: RomConfig, domain_id: int | None = None, session: RunSession | None = None,
                 rt: NodeRuntime | None = None):
        """rt: the node's runtime where node_main has made it (to read the parameters), else one is made."""
        from aeroharvest_msgs.msg import CommittedState, RunInfo, TwinMetrics

        self.cfg = cfg
        section = SectionParams().with_values(**cfg.section)
        transducer = Transducer(cfg.mount, cfg.chi, cfg.r)
        aero = make_aero(cfg.aero, section, mach=cfg.mach, mesh=cfg.mesh, far_field=cfg.far_field)
        self.rom = build_rom(lambda u: CoupledSystem(section, transducer, aero, u), cfg.ustar, cfg.basis,
                             cfg.basis_at)
        self.twin = Twin(self.rom, cfg.dt, cfg.alpha0, cfg.mode, cfg.every)
        self.rt = rt or NodeRuntime(NAME, domain_id, session=session)
        self._State, self._Metrics = CommittedState, TwinMetrics
        self.state_pub = self.rt.publisher(CommittedState, protocol.TWIN_STATE, protocol.DATA_QOS)
        self.metrics_pub = self.rt.publisher(TwinMetrics, protocol.TWIN_METRICS, protocol.DATA_QOS)
        self.inbox: list = []
        # keep-all: a replay that runs ahead of the twin must not overwrite windows it has not taken
        self.rt.subscription(CommittedState, protocol.STATE, self.inbox.append, protocol.keep_all(protocol.DATA_QOS))
        self.rt.publisher(RunInfo, protocol.RUN_INFO, protocol.LATCHED_QOS).publish(
            RunInfo(node=NAME, role="twin", parameters_json=json_line(asdict(cfg)), version=__version__,
                    git_commit=git_commit()))
        self.max_lag = 0
        self.started = False
        self.session = session

    def retrace(self) -> None:
        """A resumed run's windows 0..resume_window from the recorded full-model states (RETRACE in the
        run folder: step, tau, s = (q, q', v); published: the twin's last window the recording holds),
        publishing those after `published`."""
        n = self.cfg.resume_window
        path = None if self.session is None or self.session.run_dir is None else (
            folder(self.session.run_dir, NAME) / RETRACE)
        if path is None or not path.is_file():
            raise InputError(f"resume_window {n}: no recorded full-model states to retrace ({path or 'no --run-dir'})")
        rec = read_npz(path)
        if not np.array_equal(rec["step"], np.arange(n + 1)):
            raise InputError(f"{path}: the full-model states are not those of windows 0..{n}")
        published = int(rec["published"])
        ts = self.twin.start(float(rec["tau"][0]), rec["s"][0])
        for k in range(1, n + 1):
            ts = self.twin.advance(k, float(rec["tau"][k]), rec["s"][k])
            if k > published:
                self._publish(ts, 0)
        self.started = True

    @property
    def last_window(self) -> int:
        """The last window the twin advanced."""
        return self.twin.step

    def _publish(self, ts, lag: int) -> None:
        s = ts.s
        msg = self._State(step=int(ts.step), tau=float(ts.tau), q=s[0:3].copy(), qd=s[3:6].copy(), v=float(s[6]),
                          power=float(self.twin.power(s[6])), f=np.zeros(3), coupling_iterations=0,
                          interface_residual=0.0)
        msg.header.stamp = protocol.stamp(ts.tau)
        self.state_pub.publish(msg)
        c = ts.cycle or {}
        m = self._Metrics(step=int(ts.step), tau=float(ts.tau), mode=self.cfg.mode, error_q=ts.error_q,
                          error_v=ts.error_v, error_power=ts.error_power, lag_windows=int(lag),
                          cycles=int(self.twin.cycles),
                          **{k: float(c.get(k, float("nan"))) for k in (
                              "fom_alpha", "rom_alpha", "fom_xi", "rom_xi", "fom_ratio_xi_alpha",
                              "rom_ratio_xi_alpha", "fom_phase_xi_alpha_deg", "rom_phase_xi_alpha_deg",
                              "fom_period", "rom_period")})
        m.header.stamp = protocol.stamp(ts.tau)
        self.metrics_pub.publish(m)

    def handle(self, msg, lag: int) -> None:
        s_fom = np.r_[msg.q, msg.qd, msg.v]
        if not self.started:
            if msg.step != 0:
                raise Fault(f"the first full-model window received is {msg.step}, not 0: the twin started late")
            ts = self.twin.start(msg.tau, s_fom)
            self.started = True
        else:
            try:
                ts = self.twin.advance(int(msg.step), msg.tau, s_fom)
            except ValueError as err:
                raise Fault(str(err)) from None
        self.max_lag = max(self.max_lag, lag)
        self._publish(ts, lag)

    def _done(self) -> bool:
        """The last window advanced; Stopped when a peer reported a fault."""
        if self.twin.step == self.cfg.n_windows:
            return True
        for ev in self.rt.peer_events:
            if ev.kind == "fault":
                raise Stopped(f"{ev.node} reported a fault: {ev.detail}")
        return False

    def run(self) -> int:
        cfg = self.cfg
        print(f"{NAME}: {cfg.mode} twin, basis {self.rom.build['basis']} ({self.rom.m} coordinates), waiting for the "
              f"full model", file=sys.stderr, flush=True)
        if cfg.resume_window:
            self.retrace()
        self.rt.event("ready")
        try:
            self.rt.wait.serve(self.inbox, lambda msg: self.handle(msg, len(self.inbox)), self._done,
                               lambda: cfg.peer_timeout if self.started else cfg.startup_timeout,
                               lambda s: f"no full-model state for {s:g} s (after window {self.twin.step})")
            summary = {"windows": self.twin.step, "max_lag_windows": self.max_lag, "cycles": self.twin.cycles}
            self.rt.event("done", self.twin.step, json_line(summary), self.twin.stepper.t)
            print(f"{NAME}: done: {json_line(summary)}", file=sys.stderr, flush=True)
            self.rt.wait.spin_for(0.3)
            return EXIT_OK
        except Fault as err:
            raise self.rt.fault(str(err), self.twin.step) from None
        except (Stopped, KeyboardInterrupt, ExternalShutdownException):
            raise


def main(argv: list[str] | None = None) -> int:
    return node_main("aeroharvest-rom", NAME, __doc__, RomConfig, RomNode, argv)


if __name__ == "__main__":
    sys.exit(main())
