"""The co-simulation protocol shared by every node: topic names, message types, QoS, sim-time stamps.

One time window is one BDF2 step.  structure_node owns the clock (tau, published on /clock) and
sends Motion(step, iteration) to flow_node, which answers Loads with the same step and iteration.
Step 0 is the start-up handshake (repeated with increasing iteration until one is answered).
Every stamp is sim time: header.stamp carries tau in its seconds field.

The names below are the topics of a co-simulation in the root namespace, as its recording holds
them; a node takes each relative to its own namespace (relative()), so `--ros-args -r __ns:=/case_a`
(`aeroharvest cosim --namespace case_a`) moves every topic, /clock included, under /case_a.
"""
from __future__ import annotations

import math

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

NAMESPACE = "/aeroharvest"
MOTION = f"{NAMESPACE}/motion"
LOADS = f"{NAMESPACE}/loads"
STATE = f"{NAMESPACE}/state"
FLOW_INFO = f"{NAMESPACE}/flow_info"
RUN_INFO = f"{NAMESPACE}/run_info"
EVENTS = f"{NAMESPACE}/events"
CLOCK = "/clock"
TWIN_STATE = f"{NAMESPACE}/twin/state"
TWIN_METRICS = f"{NAMESPACE}/twin/metrics"
#: The gust of each window (flow_node, only in a run with a gust)
GUST = f"{NAMESPACE}/gust"
#: The recorder's progress (Event kind 'recorded', step: the last committed window written, 0
#: before the first), ten times a second; structure_node watches it.  Not recorded.
RECORDER_PROGRESS = f"{NAMESPACE}/recorder/progress"

#: topic -> message type name; what the recorder records and replay republishes.
TOPIC_TYPES = {
    MOTION: "aeroharvest_msgs/msg/Motion",
    LOADS: "aeroharvest_msgs/msg/Loads",
    STATE: "aeroharvest_msgs/msg/CommittedState",
    FLOW_INFO: "aeroharvest_msgs/msg/FlowInfo",
    RUN_INFO: "aeroharvest_msgs/msg/RunInfo",
    EVENTS: "aeroharvest_msgs/msg/Event",
    CLOCK: "rosgraph_msgs/msg/Clock",
    TWIN_STATE: "aeroharvest_msgs/msg/CommittedState",
    TWIN_METRICS: "aeroharvest_msgs/msg/TwinMetrics",
    GUST: "aeroharvest_msgs/msg/Gust",
}

#: The topics whose every message belongs to one window and carries its sim time as its stamp (a
#: recording cut after a window keeps them by that stamp: analysis.recording.truncate).
WINDOW_TOPICS = (MOTION, LOADS, STATE, CLOCK, TWIN_STATE, TWIN_METRICS, GUST)

#: Data topics: reliable, keep the last 5000 for a late-joining recorder (transient local).
DATA_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Run information, flow information and events: latched for late joiners.
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: The recorder's progress: only the latest report matters.
PROGRESS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
#: /clock: reliable publisher (compatible with rclpy's best-effort TimeSource subscription), as deep
#: as the data topics: a reliable keep-last writer drops its oldest samples once its history is full,
#: acknowledged or not, so a recorder that falls 100 windows behind (seen on a machine at load 5-6:
#: 17 and 171 of 15001 /clock messages missing, every other topic complete) loses clock samples.
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)


def keep_all(qos: QoSProfile) -> QoSProfile:
    """qos with KEEP_ALL history: the subscription of a consumer that must lose nothing.

    DDS acknowledges a sample when it enters the reader's cache, not when the application takes
    it, so a KEEP_LAST reader that falls its depth behind overwrites unread samples however the
    writer paces itself; a KEEP_ALL reader refuses (and does not acknowledge) what it cannot hold,
    and the writer sends it again.  Measured on a replay of 15001 states to a listener slowed to
    1 ms a message: KEEP_LAST 5000 lost 7753, KEEP_ALL none.
    """
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=qos.depth, reliability=qos.reliability,
                      durability=qos.durability)


def relative(topic: str) -> str:
    """The protocol's topic name relative to a node's namespace ("/aeroharvest/state" ->
    "aeroharvest/state", resolved by rclpy to /NS/aeroharvest/state)."""
    return topic.lstrip("/")


def publisher_qos(topic: str) -> QoSProfile:
    """The QoS of the protocol's publishers on topic (DATA_QOS for a topic outside the protocol):
    what the nodes offer, the recording stores and replay offers again."""
    if topic == CLOCK:
        return CLOCK_QOS
    if topic in (RUN_INFO, FLOW_INFO, EVENTS):
        return LATCHED_QOS
    return DATA_QOS


def stamp(tau: float):
    """builtin_interfaces/Time carrying sim time tau."""
    from builtin_interfaces.msg import Time

    sec = math.floor(tau)
    nsec = int(round((tau - sec) * 1e9))
    if nsec >= 1_000_000_000:
        sec, nsec = sec + 1, nsec - 1_000_000_000
    return Time(sec=int(sec), nanosec=nsec)


def tau_of(t) -> float:
    """Sim time of a builtin_interfaces/Time (or a decoded dict/object with sec and nanosec)."""
    sec = t["sec"] if isinstance(t, dict) else t.sec
    nsec = t["nanosec"] if isinstance(t, dict) else t.nanosec
    return sec + 1e-9 * nsec
