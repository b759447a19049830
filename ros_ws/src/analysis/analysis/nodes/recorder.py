"""aeroharvest-recorder: record the co-simulation topics to a rosbag2-format directory (MCAP storage).

  aeroharvest-recorder --bag DIR [--topics TOPIC|TOPIC=pkg/msg/Type ...] [--metadata-json FILE_OR_JSON]
                       [--domain-id N] [--linger S] [--chunk-messages N] [--chunk-sim-time T]
                       [--executor {events,single}] [--startup-timeout S] [--idle-timeout S]
                       [--run-dir DIR] [--owner PID] [--continue-after N --continue-stamp NS]

Subscribes raw (serialized bytes, never deserialised except the events it acts on) to every topic
of ``protocol.TOPIC_TYPES`` (or ``--topics``) with the protocol's QoS (DATA_QOS: reliable,
transient local, depth 5000; /clock: CLOCK_QOS) and writes each message as it arrives through
:class:`analysis.recording.BagWriter`: log time = receive time, publish time = the message's sim-time
stamp.  The run's parameters (``--metadata-json``), ``analysis.__version__`` and the git commit go
into the MCAP metadata record ``aeroharvest`` and metadata.yaml custom_data.

When all subscriptions exist it publishes Event(node='recorder', kind='ready') and RunInfo (latched)
and prints one ``recorder: ready ...`` line on stderr.  It closes the bag (summary, footer, final
metadata.yaml) and exits 0 ``--linger`` seconds after an Event of kind 'end' or 'fault' from
structure_node, or at once on SIGINT/SIGTERM (exit code 130); on its own when no committed window came within
``--startup-timeout`` seconds of its start (a run that never started) or no message for
``--idle-timeout`` seconds after one (a run gone silent), and when its ``--owner`` (the launcher)
is gone (once nothing has arrived for the linger, at least 0.5 s, so that what the nodes sent
before they stopped is recorded): each ends the recording with its cause in the metadata and
exit code 3.  With
``--run-dir`` it writes its end (the last committed window recorded) to DIR/status/recorder.json
(aero_struct.nodes.runfolder).  If it is SIGKILLed, the file stays readable up to
its last complete chunk: a chunk is flushed every ``--chunk-messages`` messages (default 2500) or
``--chunk-sim-time`` tau (default 50), whichever comes first (see analysis.recording).
With ``--continue-after N`` it continues the closed recording DIR, which holds a run up to its
committed window N (aeroharvest cosim --resume cuts it there), in a further MCAP file of the same
bag (BagWriter(append=True): DIR_1.mcap, ...; metadata.yaml lists them all).  It leaves out the
resumed run's start-up handshake (Motion and Loads stamped with window N's sim time,
``--continue-stamp``, whenever they arrive), so that the recording holds each window's exchanges once.
Bad arguments (an existing --bag, or with --continue-after a missing one) exit 2 with one line; a
failure while recording exits 1.
"""
from __future__ import annotations

import json
import math
import os
import socket
import sys
import time
from functools import partial
from pathlib import Path

from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from aero_struct.nodes import protocol as P
from aero_struct.nodes.runfolder import RunSession
from aero_struct.nodes.runtime import (
    EXIT_FAULT,
    EXIT_SIGNAL,
    SIGNALS,
    ArgumentParser,
    NodeRuntime,
    git_revision,
    message_class,
)
from aero_struct.nodes.window import Stopped
from aeroharvest_msgs.msg import CommittedState, Event, RunInfo

from .. import __version__
from ..recording import BagWriter, qos_dict, sim_stamp_ns
from ..recording.conventions import CHUNK_MESSAGES, CHUNK_SIM_TIME

PROG = "aeroharvest-recorder"
#: nodes whose Event(kind in END_KINDS) ends the recording
STOP_NODES = ("structure_node",)
#: How often (wall seconds) the recorder reports the last committed window it has written.
PROGRESS_S = 0.1
END_KINDS = ("end", "fault")


def load_json_arg(text: str):
    """--metadata-json: a file name (read) or a JSON text."""
    if os.path.isfile(text):
        try:
            return json.loads(Path(text).read_text())
        except (OSError, ValueError) as exc:
            raise ValueError(f"{text}: not a JSON file ({exc})") from None
    try:
        return json.loads(text)
    except ValueError as exc:
        raise ValueError(f"neither a file nor a JSON text: {text[:60]!r} ({exc})") from None


def _parse(argv: list[str] | None):
    """The checked command line; a.topics: topic -> type, a.classes: topic -> message class;
    a.ros_args: the ROS arguments (after --ros-args; `-r __ns:=/NS` records a namespaced run)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    p = ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    p.add_argument("--bag", required=True, help="recording directory to create (must not exist)")
    p.add_argument("--topics", nargs="+", metavar="TOPIC",
                   help="topics to record (default: all of protocol.TOPIC_TYPES); "
                        "TOPIC=pkg/msg/Type for a topic outside the protocol")
    p.add_argument("--metadata-json", default="{}", metavar="FILE_OR_JSON",
                   help="the run's parameters: a JSON file or JSON text")
    p.add_argument("--domain-id", type=int, default=None, help="ROS domain id (0..232); default ROS_DOMAIN_ID")
    p.add_argument("--linger", type=float, default=0.5,
                   help="seconds to keep recording after the end event (stragglers); default 0.5")
    p.add_argument("--chunk-messages", type=int, default=CHUNK_MESSAGES,
                   help=f"close and flush a chunk at N messages (SIGKILL loses the open one); default {CHUNK_MESSAGES}")
    p.add_argument("--chunk-sim-time", type=float, default=CHUNK_SIM_TIME, metavar="T",
                   help=f"... or when it spans T of sim time (tau), whichever first; default {CHUNK_SIM_TIME:g}")
    p.add_argument("--executor", choices=("events", "single"), default="events",
                   help="rclpy executor: experimental EventsExecutor (default; about 45 us of CPU per "
                        "message) or SingleThreadedExecutor (measured about 700 us per message)")
    p.add_argument("--startup-timeout", type=float, default=300.0, metavar="S",
                   help="stop when no committed window came within S s of the start; default 300")
    p.add_argument("--idle-timeout", type=float, default=60.0, metavar="S",
                   help="stop when no message came for S s once the run started; default 60")
    p.add_argument("--run-dir", default=None, help="the run folder: the recorder's end goes to DIR/status/")
    p.add_argument("--owner", type=int, default=None, help="the launcher's PID: the recording ends when it is gone")
    p.add_argument("--continue-after", type=int, default=None, metavar="N",
                   help="continue the closed recording --bag, which holds the run up to its committed window N")
    p.add_argument("--continue-stamp", type=int, default=None, metavar="NS",
                   help="with --continue-after: window N's sim-time stamp in ns (its Motion and Loads, the resumed "
                        "run's handshake, are left out)")
    a = p.parse_node_args(argv)
    a.ros_args = [PROG, *argv]
    if a.continue_after is None and os.path.lexists(a.bag):
        p.error(f"--bag {a.bag} already exists")
    if a.continue_after is not None and (a.continue_after < 1 or not os.path.isdir(a.bag)):
        p.error(f"--continue-after {a.continue_after}: needs a window >= 1 and the recording --bag {a.bag} to continue")
    if (a.continue_stamp is None) != (a.continue_after is None):
        p.error("--continue-after and --continue-stamp go together")
    if a.domain_id is not None and not 0 <= a.domain_id <= 232:
        p.error(f"--domain-id must be in 0..232, got {a.domain_id}")
    if not a.linger >= 0:
        p.error(f"--linger must be >= 0, got {a.linger}")
    if not (a.startup_timeout > 0 and a.idle_timeout > 0):
        p.error(f"--startup-timeout and --idle-timeout must be > 0, got {a.startup_timeout}, {a.idle_timeout}")
    if a.chunk_messages < 1 or not a.chunk_sim_time > 0:
        p.error(f"--chunk-messages must be >= 1 and --chunk-sim-time > 0, got {a.chunk_messages}, {a.chunk_sim_time}")
    try:
        a.parameters = load_json_arg(a.metadata_json)
    except ValueError as exc:
        p.error(f"--metadata-json: {exc}")
    topics = {}
    for t in a.topics or P.TOPIC_TYPES:
        name, sep, typ = t.partition("=")
        if sep and typ.count("/") != 2:
            p.error(f"--topics {t}: type must be pkg/msg/Type")
        if not sep and t not in P.TOPIC_TYPES:
            p.error(f"--topics {t}: not a protocol topic ({', '.join(P.TOPIC_TYPES)}); give TOPIC=pkg/msg/Type")
        topics[name] = typ if sep else P.TOPIC_TYPES[t]
    try:
        a.classes = {t: message_class(typ) for t, typ in topics.items()}
    except (ImportError, AttributeError, ValueError) as exc:
        p.error(f"--topics: message type not importable: {exc}")
    a.topics = topics
    return a


def subscription_qos(topic: str):
    """The recorder's subscription QoS: the protocol's (CLOCK_QOS for /clock, else DATA_QOS, so it
    matches every protocol publisher and gets the transient-local history of a late start) with
    KEEP_ALL history (protocol.keep_all): a recorder that falls behind a burst holds the samples
    instead of overwriting unread ones (measured: a consumer slowed to 0.5 ms/message lost 58% of
    30000 messages with KEEP_LAST 5000 and none with KEEP_ALL)."""
    return P.keep_all(P.CLOCK_QOS if topic == P.CLOCK else P.DATA_QOS)


def qos_to_dict(qos) -> dict:
    return qos_dict(qos.depth, reliable=qos.reliability == ReliabilityPolicy.RELIABLE,
                    transient_local=qos.durability == DurabilityPolicy.TRANSIENT_LOCAL,
                    keep_all=qos.history == HistoryPolicy.KEEP_ALL)


class Recorder:
    """One recording: the bag (created at once), then raw subscriptions on a NodeRuntime of its own
    that write each message as it arrives until structure_node's end or fault event (plus linger)."""

    def __init__(self, a):
        self.a = a
        self.commit, dirty = git_revision()
        self.params_json = json.dumps(a.parameters, sort_keys=True)
        info = {"parameters": self.params_json, "version": __version__, "git_commit": self.commit, "git_dirty": dirty,
                "recorder": PROG, "started_unix_ns": str(time.time_ns()), "host": socket.gethostname(),
                "python": "%d.%d.%d" % sys.version_info[:3], "ros_distro": os.environ.get("ROS_DISTRO", "kilted")}
        self.writer = BagWriter(a.bag, a.topics, qos={t: [qos_to_dict(P.publisher_qos(t))] for t in a.topics},
                                info=info, chunk_messages=a.chunk_messages, chunk_sim_time=a.chunk_sim_time,
                                library=f"{PROG} {__version__}", append=a.continue_after is not None)
        self.deadline = self.end = self.error = None
        self.origin = a.continue_after  # the last committed window the recording held at the start (or None)
        self.last_window = self.origin  # the last committed window recorded
        self.started = self.last_message = time.monotonic()
        self.session = RunSession("recorder", a.run_dir, a.owner)
        self.progress_pub = None
        self.reported = -math.inf

    def on_message(self, topic: str, data: bytes) -> None:
        if self.a.continue_stamp is not None and topic in (P.MOTION, P.LOADS) and \
                (sim_stamp_ns(data) or 0) <= self.a.continue_stamp:
            return  # the resumed run's handshake (window N's tau): the recording holds N's own exchanges
        try:
            self.writer.write(topic, data, time.time_ns())
        except Exception as exc:  # disk full, closed writer ...
            self.error = f"writing {topic}: {exc}"
            return
        self.last_message = time.monotonic()
        if topic == P.STATE:
            self.last_window = deserialize_message(data, CommittedState).step
        elif topic == P.EVENTS and self.deadline is None:
            ev = deserialize_message(data, Event)
            if ev.node in STOP_NODES and ev.kind in END_KINDS:
                self.end = f"{ev.kind} from {ev.node} at step {ev.step}" + (f": {ev.detail}" if ev.detail else "")
                self.deadline = time.monotonic() + self.a.linger

    def _finished(self) -> bool:
        """The end of the recording: an error, or the linger after the end event passed; Stopped
        for a run that did not start or went silent; KeyboardInterrupt (raised here, between two
        messages) after SIGINT or SIGTERM."""
        SIGNALS.check()
        now = time.monotonic()
        started = self.last_window != self.origin
        if not started and now - self.started > self.a.startup_timeout:
            raise Stopped(f"no committed window within {self.a.startup_timeout:g} s")
        if started and self.deadline is None and now - self.last_message > self.a.idle_timeout:
            raise Stopped(f"no message for {self.a.idle_timeout:g} s (after window {self.last_window})")
        if now - self.reported >= PROGRESS_S:
            self.reported = now
            self.progress_pub.publish(Event(node="recorder", kind="recorded", step=int(self.last_window or 0),
                                            detail="" if started else "nothing yet"))
        if now - self.last_message > max(self.a.linger, 0.5) and self.session.owner_gone():
            # the nodes stop too: what they sent before they stopped is recorded first
            raise Stopped(f"the launcher (pid {self.session.owner.pid}) is gone")
        return self.error is not None or (self.deadline is not None and now >= self.deadline)

    def run(self) -> int:
        a, writer = self.a, self.writer
        session = self.session
        rt = NodeRuntime("recorder", a.domain_id, executor=a.executor, peers=False, args=a.ros_args)
        subs = [rt.subscription(cls, t, partial(self.on_message, t), subscription_qos(t), raw=True)
                for t, cls in a.classes.items()]
        rt.publisher(RunInfo, P.RUN_INFO, P.LATCHED_QOS).publish(
            RunInfo(node="recorder", role="recorder", parameters_json=self.params_json, version=__version__,
                    git_commit=self.commit))
        self.progress_pub = rt.publisher(Event, P.RECORDER_PROGRESS, P.PROGRESS_QOS)
        rt.event("ready", 0, str(a.bag))
        sys.stderr.write(f"recorder: ready: recording {len(subs)} topics to {a.bag} (pid {os.getpid()})\n")
        sys.stderr.flush()
        reason, rc = "unknown", 0
        try:
            rt.wait.until(self._finished, math.inf, "the end of the run")
            reason, rc = (f"error: {self.error}", 1) if self.error is not None else (self.end, 0)
        except (ExternalShutdownException, KeyboardInterrupt):
            reason, rc = "signal", EXIT_SIGNAL
        except Stopped as exc:
            reason, rc = f"stopped: {exc}", EXIT_FAULT
        except Exception as exc:  # noqa: BLE001 - close the bag whatever happened
            reason, rc = f"error: {exc!r}", 1
        finally:
            try:
                writer.close(reason=reason, messages=str(writer.count), stopped_unix_ns=str(time.time_ns()))
            except Exception as exc:  # noqa: BLE001
                sys.stderr.write(f"{PROG}: error: closing {a.bag}: {exc}\n")
                rc = 1
            # the bag is closed: say so and write the end before rclpy's teardown, which can crash
            counts = ", ".join(f"{t} {w['count']}" for t, w in writer.topics.items() if w["count"])
            sys.stderr.write(f"recorder: closed {a.bag}: {writer.count} messages ({counts}); {reason}\n")
            if rc == EXIT_FAULT:
                sys.stderr.write(f"recorder: {reason}\n")
            elif rc == EXIT_SIGNAL:
                sys.stderr.write("recorder: stopped by a signal\n")
            elif rc:
                sys.stderr.write(f"{PROG}: error: {reason}\n")
            sys.stderr.flush()
            outcome = {0: "ok", EXIT_FAULT: "stopped", EXIT_SIGNAL: "signal"}.get(rc, "error")
            session.end(outcome, {"ok": "", "signal": "stopped by a signal"}.get(outcome, reason), rc, self.last_window)
            session.limit_teardown()
            rt.close()
        return rc


def main(argv: list[str] | None = None) -> int:
    SIGNALS.install(at_once=False)  # noted only: the loop looks between two messages
    a = _parse(argv)
    try:
        recorder = Recorder(a)
    except (OSError, ValueError) as exc:
        sys.stderr.write(f"{PROG}: error: cannot {'continue' if a.continue_after else 'create'} {a.bag}: {exc}\n")
        return 2 if isinstance(exc, FileExistsError) else 1
    return recorder.run()


if __name__ == "__main__":
    sys.exit(main())
