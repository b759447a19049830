"""aeroharvest-recorder: record the co-simulation topics to a rosbag2-format directory (MCAP storage).

  aeroharvest-recorder --bag DIR [--topics TOPIC|TOPIC=pkg/msg/Type ...] [--metadata-json FILE_OR_JSON]
                       [--domain-id N] [--linger S] [--chunk-messages N] [--chunk-sim-time T]
                       [--executor {events,single}]

Subscribes raw (serialized bytes, never deserialised except the events it acts on) to every topic
of ``protocol.TOPIC_TYPES`` (or ``--topics``) with the protocol's QoS (DATA_QOS: reliable,
transient local, depth 5000; /clock: CLOCK_QOS) and writes each message as it arrives through
:class:`analysis.recording.BagWriter`: log time = receive time, publish time = the message's sim-time
stamp.  The run's parameters (``--metadata-json``), ``analysis.__version__`` and the git commit go
into the MCAP metadata record ``aeroharvest`` and metadata.yaml custom_data.

When all subscriptions exist it publishes Event(node='recorder', kind='ready') and RunInfo (latched)
and prints one ``recorder: ready ...`` line on stderr.  It closes the bag (summary, footer, final
metadata.yaml) and exits 0 ``--linger`` seconds after an Event of kind 'end' or 'fault' from
structure_node, or at once on SIGINT/SIGTERM.  If it is SIGKILLed, the file stays readable up to
its last complete chunk: a chunk is flushed every ``--chunk-messages`` messages (default 2500) or
``--chunk-sim-time`` tau (default 50), whichever comes first (see analysis.recording).
Bad arguments (including an existing --bag) exit 2 with one line; a failure while recording exits 1.
"""
from __future__ import annotations

import argparse
import importlib
import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

from .. import __version__
from ..recording.conventions import CHUNK_MESSAGES, CHUNK_SIM_TIME

PROG = "aeroharvest-recorder"
#: nodes whose Event(kind in END_KINDS) ends the recording
STOP_NODES = ("structure_node",)
END_KINDS = ("end", "fault")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        sys.stderr.write(f"{PROG}: error: {message}\n")
        raise SystemExit(2)


def git_commit(start: Path | None = None) -> tuple[str, str]:
    """(commit, dirty flag 'true'/'false'/'unknown') of the repository holding this source."""
    where = str(start or Path(__file__).resolve().parent)
    try:
        out = subprocess.run(["git", "-C", where, "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=10)
        if out.returncode != 0 or not out.stdout.strip():
            return "unknown", "unknown"
        commit = out.stdout.strip()
        st = subprocess.run(["git", "-C", where, "status", "--porcelain", "--untracked-files=no"],
                            capture_output=True, text=True, timeout=10)
        dirty = "unknown" if st.returncode != 0 else ("true" if st.stdout.strip() else "false")
        return commit, dirty
    except (OSError, subprocess.SubprocessError):
        return "unknown", "unknown"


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


def _parse(argv: list[str] | None) -> argparse.Namespace:
    p = _Parser(prog=PROG, description=__doc__.split("\n\n")[0])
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
    a = p.parse_args(argv)
    if os.path.lexists(a.bag):
        p.error(f"--bag {a.bag} already exists")
    if a.domain_id is not None and not 0 <= a.domain_id <= 232:
        p.error(f"--domain-id must be in 0..232, got {a.domain_id}")
    if not a.linger >= 0:
        p.error(f"--linger must be >= 0, got {a.linger}")
    if a.chunk_messages < 1 or not a.chunk_sim_time > 0:
        p.error(f"--chunk-messages must be >= 1 and --chunk-sim-time > 0, got {a.chunk_messages}, {a.chunk_sim_time}")
    try:
        a.parameters = load_json_arg(a.metadata_json)
    except ValueError as exc:
        p.error(f"--metadata-json: {exc}")
    return a


def _msg_class(msgtype: str):
    pkg, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def publisher_qos(topic: str):
    """The QoS the protocol's publishers use on ``topic`` (what the recording stores and replay uses)."""
    from aero_struct.nodes import protocol as P

    if topic == P.CLOCK:
        return P.CLOCK_QOS
    if topic in (P.RUN_INFO, P.FLOW_INFO, P.EVENTS):
        return P.LATCHED_QOS
    return P.DATA_QOS


def subscription_qos(topic: str):
    """The recorder's subscription QoS: DATA_QOS (CLOCK_QOS for /clock) with KEEP_ALL history.

    Reliability and durability are the protocol's (so it matches every protocol publisher and gets
    the transient-local history of a late start); KEEP_ALL instead of KEEP_LAST 5000 means a
    recorder that falls behind a burst holds the samples (and acknowledges only what it holds)
    instead of overwriting unread ones: measured, a consumer slowed to 0.5 ms/message lost 58% of
    30000 messages with KEEP_LAST 5000 and none with KEEP_ALL when the publisher waited for acks.
    """
    from rclpy.qos import HistoryPolicy, QoSProfile

    from aero_struct.nodes import protocol as P

    base = P.CLOCK_QOS if topic == P.CLOCK else P.DATA_QOS
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=base.depth, reliability=base.reliability,
                      durability=base.durability)


def qos_to_dict(qos) -> dict:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

    from ..recording import qos_dict

    return qos_dict(qos.depth, reliable=qos.reliability == ReliabilityPolicy.RELIABLE,
                    transient_local=qos.durability == DurabilityPolicy.TRANSIENT_LOCAL,
                    keep_all=qos.history == HistoryPolicy.KEEP_ALL)


def main(argv: list[str] | None = None) -> int:
    a = _parse(argv)
    from aero_struct.nodes import protocol as P

    # topics -> types (checked before anything starts)
    if a.topics:
        topics = {}
        for t in a.topics:
            name, sep, typ = t.partition("=")
            if sep:
                if typ.count("/") != 2:
                    sys.stderr.write(f"{PROG}: error: --topics {t}: type must be pkg/msg/Type\n")
                    return 2
                topics[name] = typ
            elif t in P.TOPIC_TYPES:
                topics[t] = P.TOPIC_TYPES[t]
            else:
                sys.stderr.write(f"{PROG}: error: --topics {t}: not a protocol topic "
                                 f"({', '.join(P.TOPIC_TYPES)}); give TOPIC=pkg/msg/Type\n")
                return 2
    else:
        topics = dict(P.TOPIC_TYPES)
    try:
        classes = {t: _msg_class(typ) for t, typ in topics.items()}
    except (ImportError, AttributeError, ValueError) as exc:
        sys.stderr.write(f"{PROG}: error: --topics: message type not importable: {exc}\n")
        return 2

    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.serialization import deserialize_message

    from aeroharvest_msgs.msg import Event, RunInfo

    from ..recording import BagWriter

    commit, dirty = git_commit()
    params_json = json.dumps(a.parameters, sort_keys=True)
    info = {"parameters": params_json, "version": __version__, "git_commit": commit, "git_dirty": dirty,
            "recorder": PROG, "started_unix_ns": str(time.time_ns()), "host": socket.gethostname(),
            "python": "%d.%d.%d" % sys.version_info[:3], "ros_distro": os.environ.get("ROS_DISTRO", "kilted")}
    sub_qos = {t: subscription_qos(t) for t in topics}
    try:
        writer = BagWriter(a.bag, topics, qos={t: [qos_to_dict(publisher_qos(t))] for t in topics},
                           info=info, chunk_messages=a.chunk_messages,
                           chunk_sim_time=a.chunk_sim_time, library=f"{PROG} {__version__}")
    except (OSError, ValueError) as exc:
        sys.stderr.write(f"{PROG}: error: cannot create {a.bag}: {exc}\n")
        return 2 if isinstance(exc, FileExistsError) else 1

    rclpy.init(domain_id=a.domain_id)
    node = rclpy.create_node("recorder")
    if a.executor == "events":
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor()
    else:
        executor = SingleThreadedExecutor()
    state = {"deadline": None, "end": None, "error": None}

    def on_message(topic: str, data: bytes) -> None:
        try:
            writer.write(topic, data, time.time_ns())
        except Exception as exc:  # disk full, closed writer ...
            state["error"] = f"writing {topic}: {exc}"
            return
        if topic == P.EVENTS and state["deadline"] is None:
            ev = deserialize_message(data, Event)
            if ev.node in STOP_NODES and ev.kind in END_KINDS:
                state["end"] = f"{ev.kind} from {ev.node} at step {ev.step}" + (f": {ev.detail}" if ev.detail else "")
                state["deadline"] = time.monotonic() + a.linger

    subs = [node.create_subscription(classes[t], t, (lambda data, t=t: on_message(t, data)), sub_qos[t], raw=True)
            for t in topics]
    ev_pub = node.create_publisher(Event, P.EVENTS, P.LATCHED_QOS)
    info_pub = node.create_publisher(RunInfo, P.RUN_INFO, P.LATCHED_QOS)
    executor.add_node(node)
    info_pub.publish(RunInfo(header=_header(P), node="recorder", role="recorder", parameters_json=params_json,
                             version=__version__, git_commit=commit))
    ev_pub.publish(Event(header=_header(P), node="recorder", kind="ready", step=0, detail=str(a.bag)))
    sys.stderr.write(f"recorder: ready: recording {len(subs)} topics to {a.bag} (pid {os.getpid()})\n")
    sys.stderr.flush()

    reason, rc = "unknown", 0
    try:
        while True:
            executor.spin_once(timeout_sec=0.05)
            if state["error"]:
                reason, rc = f"error: {state['error']}", 1
                break
            if state["deadline"] is not None and time.monotonic() >= state["deadline"]:
                reason = state["end"]
                break
    except (ExternalShutdownException, KeyboardInterrupt):
        reason = "signal"
    except Exception as exc:  # noqa: BLE001 - close the bag whatever happened
        reason, rc = f"error: {exc!r}", 1
    finally:
        try:
            writer.close(reason=reason, messages=str(writer.count), stopped_unix_ns=str(time.time_ns()))
        except Exception as exc:  # noqa: BLE001
            sys.stderr.write(f"{PROG}: error: closing {a.bag}: {exc}\n")
            rc = 1
        rclpy.try_shutdown()
        executor.shutdown()
        node.destroy_node()
    counts = ", ".join(f"{t} {w['count']}" for t, w in writer.topics.items() if w["count"])
    sys.stderr.write(f"recorder: closed {a.bag}: {writer.count} messages ({counts}); {reason}\n")
    if rc:
        sys.stderr.write(f"{PROG}: error: {reason}\n")
    return rc


def _header(P):
    from std_msgs.msg import Header

    return Header(stamp=P.stamp(0.0), frame_id="")


if __name__ == "__main__":
    sys.exit(main())
