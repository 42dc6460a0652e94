"""Republish a bag on DDS with its original timing, as ``ros2 bag play`` does.

The serialized messages are published as they are (rclpy publishes ``bytes`` without
re-serialising). Message ``k`` goes out at ``t_wall0 + (t_k - t_0) / rate``, where ``t_k``
is its receive time in the bag. ``header.stamp`` fields are left as recorded; give
``clock_hz`` to also publish ``/clock`` with the bag's time, for nodes with
``use_sim_time`` (``ros2 bag play --clock``).

QoS per topic, so that live nodes connect as they did to the recorded publishers:

- ``nav_msgs/Odometry``, ``sensor_msgs/Imu``, ``sensor_msgs/JointState``: sensor data (best
  effort, keep last);
- latched topics (recorded as transient local, or the controller's status and mission):
  reliable, transient local, depth 1, so a node started later still gets the last value;
- everything else: reliable, keep last 10.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
import threading
import time
from typing import Any, Callable, Iterable

from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

from ssmr_control.io.bag import Bag, BagError
from ssmr_control.ros.recorder import LATCHED_TOPICS, SENSOR_TYPES, message_class

__all__ = ["PlayResult", "play_qos", "play_bag"]


@dataclass
class PlayResult:
    """What was published: counts per topic, loops done, wall time [s]."""

    counts: dict[str, int] = field(default_factory=dict)
    loops: int = 0
    wall_s: float = 0.0
    interrupted: bool = False


def play_qos(name: str, msgtype: str, offered: Iterable[Any] = ()) -> tuple[QoSProfile, str]:
    """The publisher QoS for a recorded topic (see the module docstring), and its name."""
    if msgtype in SENSOR_TYPES:
        return qos_profile_sensor_data, "sensor data"
    latched = name in LATCHED_TOPICS or any(getattr(q.durability, "name",
                                                    "") == "TRANSIENT_LOCAL" for q in offered)
    if latched:
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL), "reliable, transient local"
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE), "reliable"


def _read_bag(path: str | Path, topics: Iterable[str] | None) -> tuple[list[str], Any, Any]:
    """The topics to play (default all), their serialized messages and their connections."""
    with Bag(path) as bag:
        bag.require_messages()
        names = list(bag.topics) if topics is None else [bag.resolve(t) for t in topics]
        raw = bag.read_raw(names)
        conns = {n: bag.connection(n) for n in names}
    return names, raw, conns


def _create_publishers(
    node: Node, names: list[str], raw: Any, conns: Any, say: Callable[[str], None],
) -> dict[str, Any]:
    """A publisher per topic with its :func:`play_qos`; a topic of an unknown type is skipped."""
    pubs: dict[str, Any] = {}
    for name in names:
        msgtype = bag_type = conns[name].msgtype
        try:
            cls = message_class(bag_type)
        except BagError as exc:
            say(f"play: skipping {name}: {exc}")
            continue
        qos, qos_name = play_qos(name, msgtype, getattr(conns[name].ext, "offered_qos_profiles",
                                                        ()))
        pubs[name] = node.create_publisher(cls, name, qos)
        say(f"play: {name} [{msgtype}] {raw[name][0].size} messages ({qos_name})")
    return pubs


def _wait_for_subscribers(
    pubs: dict[str, Any], wait_matched: float, stop: threading.Event,
    say: Callable[[str], None],
) -> bool:
    """Wait (at most ``wait_matched`` [s]) until every publisher has a subscriber; False if
    stopped meanwhile.
    """
    deadline = time.monotonic() + wait_matched
    while not all(p.get_subscription_count() > 0 for p in pubs.values()):
        if time.monotonic() >= deadline:
            lonely = [n for n, p in pubs.items() if p.get_subscription_count() == 0]
            say(f"play: no subscriber after {wait_matched:g} s on {', '.join(lonely)}; "
                f"playing anyway")
            break
        if stop.wait(0.02):
            return False
    return True


def _play_once(
    events: list[tuple[int, str, Any]], pubs: dict[str, Any], counts: dict[str, int],
    clock_pub: Any, clock_hz: float, rate: float, stop: threading.Event,
) -> None:
    """One pass over ``events`` at their times scaled by ``rate``, with ``/clock`` between them
    when ``clock_pub`` is given; returns early when ``stop`` is set.
    """
    t_first = events[0][0]
    start = time.monotonic()
    next_clock = t_first
    clock_step = int(1e9 / clock_hz) if clock_pub is not None else 0
    for t_ns, name, data in events:
        if clock_pub is not None:
            while next_clock <= t_ns:
                if not _wait_until(start + (next_clock - t_first) * 1e-9 / rate, stop):
                    break
                _publish_clock(clock_pub, next_clock)
                next_clock += clock_step
        if not _wait_until(start + (t_ns - t_first) * 1e-9 / rate, stop):
            break
        pubs[name].publish(bytes(data))
        counts[name] += 1


def play_bag(
    node: Node,
    path: str | Path,
    *,
    rate: float = 1.0,
    loop: bool = False,
    topics: Iterable[str] | None = None,
    clock_hz: float = 0.0,
    delay: float = 0.5,
    wait_matched: float = 0.0,
    stop: threading.Event | None = None,
    max_loops: int | None = None,
    on_event: Callable[[str], None] | None = None,
) -> PlayResult:
    """Publish the bag's messages on ``node`` with their timing scaled by ``rate``.

    Args:
        node: the node that owns the publishers (nothing needs to spin it).
        path: the bag.
        rate: playback speed, 2.0 is twice as fast [-].
        loop: start over at the end, until ``stop`` is set (or ``max_loops``).
        topics: the topics to play; default all.
        clock_hz: publish ``/clock`` at this rate [Hz] of bag time; 0 = off.
        delay: wait before the first message, so that subscribers can match [s].
        wait_matched: if > 0, also wait (at most this long [s]) until every publisher has
            matched at least one subscriber. DDS discovery of a new process can take a few
            seconds; without this, messages sent before a subscriber matched are not seen by it.
        stop: set it to stop playing (a signal handler does).
        max_loops: with ``loop``, stop after this many passes.
    """
    if not rate > 0.0:
        raise BagError(f"--rate must be > 0, got {rate}")
    say = on_event or (lambda s: node.get_logger().info(s))
    stop = stop or threading.Event()
    names, raw, conns = _read_bag(path, topics)
    pubs = _create_publishers(node, names, raw, conns, say)
    # (receive time, topic, bytes) in time order; ties keep the bag's topic order.
    events = sorted(
        ((int(t), name, d) for name in pubs for t, d in zip(raw[name][0], raw[name][1])),
        key=lambda e: e[0],
    )
    result = PlayResult(counts={n: 0 for n in pubs})
    if not events:
        return result
    clock_pub = None
    if clock_hz > 0.0:
        from rosgraph_msgs.msg import Clock

        clock_pub = node.create_publisher(Clock, "/clock", 10)
    wall0 = time.monotonic()
    if stop.wait(max(0.0, delay)):
        result.interrupted = True
        return result
    if wait_matched > 0.0 and not _wait_for_subscribers(pubs, wait_matched, stop, say):
        result.interrupted = True
        return result
    while not stop.is_set():
        _play_once(events, pubs, result.counts, clock_pub, clock_hz, rate, stop)
        if stop.is_set():
            result.interrupted = True
            break
        result.loops += 1
        if not loop or (max_loops is not None and result.loops >= max_loops):
            break
    result.wall_s = time.monotonic() - wall0
    return result


def _wait_until(deadline: float, stop: threading.Event) -> bool:
    """Sleep until ``deadline`` (monotonic) unless ``stop`` is set first; False if stopped."""
    while True:
        remaining = deadline - time.monotonic()
        if remaining <= 0.0:
            return not stop.is_set()
        if stop.wait(min(remaining, 0.05)):
            return False


def _publish_clock(pub: Any, t_ns: int) -> None:
    from rosgraph_msgs.msg import Clock

    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = divmod(int(t_ns), 1_000_000_000)
    pub.publish(msg)
