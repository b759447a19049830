"""Republish a recording over ROS 2 with /clock in sim time.

Messages go out as recorded (serialized bytes, same topics, types and QoS), in recorded order.
Sim time comes from each message's own stamp (the MCAP publish time the recorder stores); /clock
is republished as recorded, or made from those stamps when /clock is not among the topics.
`rate` is sim time (tau) per wall second; without it the replay goes as fast as its subscribers
acknowledge: a reliable keep-last writer drops its oldest unacknowledged sample when its history
is full, so each publisher waits for acknowledgement once half its history depth is in flight
(2500 messages of the data topics and /clock, 50 of the latched ones).  A subscriber with KEEP_ALL
history (protocol.keep_all; the recorder and the twin have it) then loses nothing however slowly
it takes; one with KEEP_LAST N loses what arrives while it is N messages behind, because DDS
acknowledges on arrival in the reader's cache, not on take.  Waiting more often costs the writer's
heartbeat period (3 s with Fast DDS's defaults, measured) per wait: every 50 messages, 3000
windows took 180 s.
Replay reads MCAP directly, which makes it deterministic: the same bytes in the same order every
time.
"""
from __future__ import annotations

import contextlib
import time
from pathlib import Path

from aero_struct import InputError
from aero_struct.nodes import protocol
from aero_struct.nodes.runtime import NodeRuntime, domain_from_env, message_class
from aero_struct.nodes.window import PeerTimeout

from . import recording

ACK_TIMEOUT_S = 30.0


def replay(bag_dir: str | Path, rate: float | None = None, topics: list[str] | None = None,
           domain_id: int | None = None, wait_subscribers_s: float = 3.0, namespace: str | None = None) -> int:
    """Republish the recording at bag_dir, in the ROS namespace /namespace where given (the
    topics under it, as `cosim --namespace` runs them); returns the number of messages published."""
    from rosgraph_msgs.msg import Clock

    recorded = recording.info(bag_dir)["types"]
    wanted = list(topics) if topics else list(recorded)
    rt = NodeRuntime("replay", domain_from_env(domain_id),
                     args=["replay", "--ros-args", "-r", f"__ns:=/{namespace}"] if namespace else None)
    try:
        pubs = {}
        for topic in wanted:
            ty = recorded.get(topic)
            if ty is None:
                raise InputError(f"the recording has no topic {topic}; it has {', '.join(sorted(recorded))}")
            pubs[topic] = rt.publisher(message_class(ty), topic, protocol.publisher_qos(topic))
        clock_pub = pubs.get(protocol.CLOCK) or rt.publisher(Clock, protocol.CLOCK, protocol.CLOCK_QOS)
        synth_clock = protocol.CLOCK not in pubs
        with contextlib.suppress(PeerTimeout):  # publish to whoever is there by then
            rt.wait.until(lambda: all(p.get_subscription_count() > 0 for p in pubs.values()), wait_subscribers_s,
                          "subscribers")
        paced = {p: _Paced(p) for p in {*pubs.values(), clock_pub}}
        count, last_ns = 0, None
        wall0 = tau0 = None
        for m in recording.read_raw(bag_dir, list(pubs)):
            tau = m.publish_time_ns * 1e-9
            if rate:
                if wall0 is None:
                    wall0, tau0 = time.monotonic(), tau
                delay = wall0 + (tau - tau0) / rate - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            if synth_clock and (last_ns is None or m.publish_time_ns > last_ns):  # sim time only moves forward
                clock = Clock()
                clock.clock = protocol.stamp(tau)
                paced[clock_pub].publish(clock)
                last_ns = m.publish_time_ns
            paced[pubs[m.topic]].publish(m.data)
            count += 1
        for p in paced.values():
            p.wait()
        return count
    finally:
        rt.close()


class _Paced:
    """A publisher that waits for the acknowledgement of what it has in flight once that is half
    its history depth (module docstring)."""

    def __init__(self, pub):
        from rclpy.duration import Duration

        self.pub, self.limit, self.in_flight = pub, max(1, pub.qos_profile.depth // 2), 0
        self.timeout = Duration(seconds=ACK_TIMEOUT_S)

    def wait(self) -> None:
        self.pub.wait_for_all_acked(self.timeout)
        self.in_flight = 0

    def publish(self, msg) -> None:
        if self.in_flight >= self.limit:
            self.wait()
        self.pub.publish(msg)
        self.in_flight += 1
