"""What every aeroharvest node shares: its own rclpy context and node on an EventsExecutor
(the fastest lockstep round trip measured here), a one-line fault path, events, the
configuration's base classes (declared as ROS parameters by parameters.py), the command line,
the shutdown order that exits cleanly (docs/cosim_protocol.md), message classes by type name and
the git commit the run records.  The protocol's checks and the timeout loop are ROS-free, in
window.py."""
from __future__ import annotations

import argparse
import importlib
import json
import math
import signal
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions

from ..checks import InputError, check_finite, check_ustar
from ..section import SectionParams, Transducer
from . import protocol
from .parameters import REAL, declare_config
from .runfolder import RunSession
from .window import Fault, Stopped, Waiter

#: Exit codes of the nodes.
EXIT_OK, EXIT_INPUT, EXIT_FAULT, EXIT_SIGNAL = 0, 2, 3, 130


def _git(*args: str) -> str | None:
    """git's stripped output in the checkout holding this source; None where git fails."""
    try:
        out = subprocess.run(["git", "-C", str(Path(__file__).resolve().parent), *args], capture_output=True,
                             text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def git_commit() -> str:
    """The commit of the checkout holding this source, or 'unknown'."""
    return _git("rev-parse", "HEAD") or "unknown"


def git_revision() -> tuple[str, str]:
    """(commit, dirty): dirty is 'true' where tracked files differ from the commit, else 'false';
    both 'unknown' outside git."""
    commit = git_commit()
    status = None if commit == "unknown" else _git("status", "--porcelain", "--untracked-files=no")
    return (commit, "unknown" if status is None else ("true" if status else "false"))


def message_class(msgtype: str):
    """The message class of a type name pkg/msg/Type (ImportError, AttributeError or ValueError)."""
    package, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


class ArgumentParser(argparse.ArgumentParser):
    """argparse whose errors are one line, 'PROG: error: MESSAGE', with exit code 2."""

    def error(self, message: str):
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(EXIT_INPUT)

    def parse_node_args(self, argv: list[str]):
        """The namespace of argv's own arguments, those outside --ros-args ... [--] (rclpy takes the
        rest: rclpy.init(args=[prog, *argv])); a ROS argument rcl refuses (a missing or malformed
        params file, a bad -p) is one line too."""
        from rclpy.utilities import remove_ros_args

        try:
            own = remove_ros_args([self.prog, *argv])[1:]
        except RuntimeError as err:  # rclpy's RCLInvalidROSArgsError
            self.error(str(err).split(", at ")[0])
        return self.parse_args(own)


def check_keys(params: dict, known: set[str], where: str) -> None:
    unknown = sorted(set(params) - known)
    if unknown:
        raise InputError(f"{where}: unknown parameter {unknown[0]!r}; known: {', '.join(sorted(known))}")


class NodeConfig:
    """Base of the nodes' frozen parameter dataclasses: from_dict (unknown keys refused), the
    checks they share, and the number of windows.  PARAMETERS: field -> (description, bound) of
    the ROS parameter that carries it (parameters.py)."""

    NAME = "node"
    PARAMETERS: ClassVar[dict] = {}

    @classmethod
    def from_dict(cls, d: dict):
        check_keys(d, set(cls.__dataclass_fields__), cls.NAME)
        return cls(**d)

    def check_positive(self, *names: str) -> None:
        for name in names:
            if check_finite(name, getattr(self, name)) <= 0.0:
                raise InputError(f"{name} must be > 0, got {getattr(self, name)}")

    def check_case(self) -> None:
        """U*, the transducer and the section, as the command line checks them."""
        check_ustar(self.ustar)
        Transducer(self.mount, self.chi, self.r)
        SectionParams().with_values(**self.section)

    def check_windows(self) -> None:
        """dt and t_end > 0, t_end a whole number of windows."""
        self.check_positive("dt", "t_end")
        n = round(self.t_end / self.dt)
        if n < 1 or not math.isclose(n * self.dt, self.t_end, rel_tol=1e-9):
            raise InputError(f"t_end {self.t_end:g} is not a whole number of steps of dt {self.dt:g}")

    @property
    def n_windows(self) -> int:
        return int(round(self.t_end / self.dt))


@dataclass(frozen=True)
class CaseConfig(NodeConfig):
    """The case a node simulates (the paper's construction point by default) and its windows."""

    ustar: float = 7.0
    mount: str = "plunge"
    chi: float = 0.2
    r: float = 1.0
    section: dict = field(default_factory=dict)  # overrides of SectionParams
    dt: float = 0.2
    t_end: float = 3000.0
    alpha0: float = 0.01

    PARAMETERS: ClassVar[dict] = {
        "ustar": ("reduced velocity U* = U / (b omega_alpha)", REAL),
        "mount": ("the freedom carrying the transducer: none, plunge, pitch or flap", None),
        "chi": ("electromechanical coupling chi", REAL),
        "r": ("load resistance r = R C_p omega_alpha", REAL),
        "dt": ("the window, one BDF2 step, in tau", REAL),
        "t_end": ("the run's end in tau, a whole number of windows", REAL),
        "alpha0": ("initial pitch disturbance, rad", None),
    }


class NodeRuntime:
    """An rclpy node in its own context, spun from the calling thread by an EventsExecutor
    (executor='single': a SingleThreadedExecutor); `wait` spins it under time limits.

    signals: rclpy's SIGINT/SIGTERM handlers end the spin (ExternalShutdownException or
    KeyboardInterrupt) instead of Python's defaults; peers: keep the other nodes' events in
    peer_events (the recorder, which records them raw, does without); session: every wait ends
    with Stopped once the session's owner (the launcher) is gone."""

    def __init__(self, name: str, domain_id: int | None = None, executor: str = "events", signals: bool = False,
                 peers: bool = True, session: RunSession | None = None, args: list[str] | None = None):
        from aeroharvest_msgs.msg import Event

        self.name = name
        self.context = rclpy.Context()
        kwargs = {} if domain_id is None else {"domain_id": int(domain_id)}
        if signals:
            kwargs["signal_handler_options"] = SignalHandlerOptions.ALL
        rclpy.init(context=self.context, args=args, **kwargs)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = (EventsExecutor if executor == "events" else SingleThreadedExecutor)(context=self.context)
        self.executor.add_node(self.node)
        self.wait = Waiter(self._spin_once, guard=None if session is None else session.guard)
        self._Event = Event
        self.events_pub = self.publisher(Event, protocol.EVENTS, protocol.LATCHED_QOS)
        self.peer_events: list = []
        self.closed = False
        if peers:
            self.subscription(Event, protocol.EVENTS, self._on_event, protocol.LATCHED_QOS)

    def publisher(self, msg_type, topic: str, qos):
        """A publisher on topic taken relative to the node's namespace (protocol.relative), without
        rclpy's default QoS-event handlers (incompatible QoS or type warnings): destroying their
        handlers at shutdown crashed a recorder with a segmentation fault in rclpy's event_handler
        (ros2/rclpy#1644, EventsExecutor), and the protocol's QoS match by construction (every end
        reliable; protocol.py)."""
        from rclpy.event_handler import PublisherEventCallbacks

        return self.node.create_publisher(msg_type, protocol.relative(topic), qos,
                                          event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))

    def subscription(self, msg_type, topic: str, callback, qos, raw: bool = False):
        """A subscription on topic relative to the node's namespace, without rclpy's default
        QoS-event handlers (see publisher)."""
        from rclpy.event_handler import SubscriptionEventCallbacks

        return self.node.create_subscription(msg_type, protocol.relative(topic), callback, qos, raw=raw,
                                             event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False))

    def _spin_once(self, timeout: float) -> None:
        """One spin, with SIGINT and SIGTERM held back while rclpy runs (see _Signals): a signal
        that arrived during it ends the wait here, as KeyboardInterrupt, after the spin."""
        SIGNALS.check()
        SIGNALS.spinning = True
        try:
            self.executor.spin_once(timeout_sec=timeout)
        finally:
            SIGNALS.spinning = False
        SIGNALS.check()

    def _on_event(self, msg) -> None:
        if msg.node != self.name:
            self.peer_events.append(msg)

    def event(self, kind: str, step: int = 0, detail: str = "", tau: float = 0.0) -> None:
        msg = self._Event(node=self.name, kind=kind, step=int(step), detail=detail)
        msg.header.stamp = protocol.stamp(tau)
        self.events_pub.publish(msg)

    def fault(self, detail: str, step: int = 0) -> Fault:
        """Report a fault at once (stderr line first, so a signal during the announcement cannot
        hide it), announce it to the peers, and return the Fault to raise."""
        print(f"{self.name}: fault: {detail}", file=sys.stderr, flush=True)
        err = Fault(detail)
        err.reported = True
        if self.context.ok():
            self.event("fault", step, detail)
            self.wait.spin_for(0.3)
        return err

    def close(self) -> None:
        """rclpy.shutdown first, then the executor and the node (the order that exits cleanly); once."""
        if self.closed:
            return
        self.closed = True
        try:
            if self.context.ok():
                rclpy.shutdown(context=self.context)
        finally:
            self.executor.shutdown()
            self.node.destroy_node()


def run_node(name: str, body, session: RunSession | None = None, last=lambda: None) -> int:
    """Run body(), turning every outcome into an exit code and, on failure, one line on stderr;
    the end (outcome, cause, exit code, last()'s window) goes to the session's run folder."""
    outcome, cause, code, printed = "error", "", 1, False
    try:
        code = body()
        outcome = "ok"
    except InputError as err:
        outcome, cause, code = "error", f"error: {err}", EXIT_INPUT
    except Fault as err:  # NodeRuntime.fault has printed the line already
        outcome, cause, code, printed = "fault", f"fault: {err}", EXIT_FAULT, err.reported
    except Stopped as err:
        outcome, cause, code = "stopped", f"stopped: {err}", EXIT_FAULT
    except (KeyboardInterrupt, ExternalShutdownException):
        outcome, cause, code = "signal", "stopped by a signal", EXIT_SIGNAL
    except BaseException as err:  # a defect: the traceback follows
        cause, printed = f"error: {type(err).__name__}: {err}", True
        raise
    finally:
        if cause and not printed:
            print(f"{name}: {cause}", file=sys.stderr, flush=True)
        if session is not None:
            try:
                session.end(outcome, cause, code, last())
            except OSError as err:  # the run folder gone or full: the exit code still says it
                print(f"{name}: error: cannot write its end to the run folder: {err}", file=sys.stderr, flush=True)
    return code


class _Signals:
    """SIGINT and SIGTERM of a node.  Raised as KeyboardInterrupt at once, except while rclpy's
    executor runs: a KeyboardInterrupt raised there surfaces inside the C++ executor's call of a
    subscription callback, which fails as RuntimeError 'Unable to convert call argument 0 to
    Python object' and loses the message (measured: 1 to 4 runs in 20 when the launcher stopped a
    run on a loaded machine, each followed by a peer timeout), so there it is only noted and raised
    after the spin (at most one tick, 50 ms, later).  install(at_once=False) only notes a signal,
    wherever it arrives: the recorder, whose loop looks between two messages, so that a signal
    never cuts a message's write (or the record of its window) in two."""

    def __init__(self):
        self.spinning = False
        self.at_once = True
        self.pending: str | None = None

    def install(self, at_once: bool = True) -> None:
        self.at_once = at_once
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self.handler)

    def handler(self, signum, frame) -> None:
        if self.spinning or not self.at_once:
            self.pending = signal.Signals(signum).name
            return
        raise KeyboardInterrupt

    def check(self) -> None:
        if self.pending is not None:
            raise KeyboardInterrupt


SIGNALS = _Signals()


def node_main(prog: str, name: str, doc: str, config_cls, node_cls, argv: list[str] | None = None) -> int:
    """The console script of a node: its parameters the ROS 2 way, after --ros-args (--params-file
    FILE, -p NAME:=VALUE; parameters.py), and --domain-id N; --run-dir DIR and --owner PID as the
    launcher gives them (runfolder.RunSession).  SIGTERM ends the node as SIGINT does (its end
    written, its DDS participant closed; _Signals)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = ArgumentParser(prog=prog, description=doc.split("\n")[0],
                        epilog="parameters: --ros-args --params-file FILE.yaml -p NAME:=VALUE (docs/cosim_protocol.md)")
    ap.add_argument("--domain-id", default=None)
    ap.add_argument("--run-dir", default=None, help="the run folder: the node's end goes to DIR/status/")
    ap.add_argument("--owner", type=int, default=None, help="the launcher's PID: the node stops when it is gone")
    args = ap.parse_node_args(argv)
    session = RunSession(name, args.run_dir, args.owner)
    SIGNALS.install()
    rt, node = [], []

    def body():
        rt.append(NodeRuntime(name, domain_from_env(args.domain_id), session=session, args=[prog, *argv]))
        node.append(node_cls(declare_config(rt[0].node, config_cls), session=session, rt=rt[0]))
        return node[0].run()

    try:
        return run_node(name, body, session, lambda: node[0].last_window if node else None)
    finally:  # after the node's end is written: rclpy's teardown is the part that can crash or hang
        session.limit_teardown()
        if rt:
            rt[0].close()


def json_line(obj) -> str:
    return json.dumps(obj, separators=(",", ":"))


def domain_from_env(value) -> int | None:
    if value is None:
        return None
    try:
        d = int(value)
    except (TypeError, ValueError):
        raise InputError(f"domain id must be an integer, got {value!r}") from None
    if not 0 <= d <= 232:
        raise InputError(f"domain id must be in 0..232 (Fast DDS), got {d}")
    return d

