"""Record live topics into a rosbag2 bag (MCAP or sqlite3) with ``rosbags``.

:class:`BagRecorder` subscribes on a node you own and spin, with ``raw=True``: the
callbacks receive the serialized CDR bytes exactly as they travelled over DDS and write
them unchanged (no deserialisation, no re-serialisation). The bag is a plain rosbag2
directory::

    DIR/
      metadata.yaml     what `ros2 bag info` reads (rosbag2 metadata version 9, Jazzy)
      DIR.mcap          or DIR.db3 with storage="sqlite3"

Quality of service, per topic (a subscription that does not match its publisher records
nothing, silently, so this matters):

- odometry and IMU (by type or by the names ``odom``/``imu``): sensor-data QoS, best
  effort, which matches both best-effort and reliable publishers;
- the latched controller topics (``/controller/status``, ``/controller/mission``) and any
  topic whose publishers all offer transient-local durability: reliable, transient local,
  so that a message published *before* the recorder started (the mission) is delivered;
- everything else: reliable and keep-all if every publisher is reliable (a burst is held by
  flow control, never overwritten after it was acknowledged), best effort otherwise.

Types come from the caller (``(name, type)`` pairs) or from the ROS graph. Topics not yet
on the graph after a bounded wait are picked up later by a timer on the node, as
``ros2 bag record`` does, so the recorder can start before the nodes it records.

Writes happen under a lock (safe with a multi-threaded executor). :meth:`BagRecorder.close`
writes everything received, the index and ``metadata.yaml``; call it on shutdown (the
``ssmr record`` command does, on SIGINT and SIGTERM).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
import importlib
from pathlib import Path
import threading
import time
from typing import Any, Callable, Iterable, Sequence, Union

from rclpy.callback_groups import CallbackGroup, MutuallyExclusiveCallbackGroup
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer, WriterError
from rosbags.typesys import Stores, get_typestore

from ssmr_control.io.bag import BagError

__all__ = [
    "DEFAULT_TOPICS",
    "LATCHED_TOPICS",
    "STORAGES",
    "TopicSpec",
    "BagRecorder",
    "parse_topic_specs",
    "message_class",
]

#: What a run needs to evaluate on its own: pose, heading, commands, status, mission.
DEFAULT_TOPICS: tuple[str, ...] = (
    "/odom",
    "/imu",
    "/cmd_vel",
    "/controller/status",
    "/controller/mission",
)
#: Topics published latched (transient local) by the controller.
LATCHED_TOPICS: tuple[str, ...] = ("/controller/status", "/controller/mission")
#: Storage plugin names, as ``ros2 bag record -s`` spells them.
STORAGES = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
#: Message types recorded with sensor-data QoS.
SENSOR_TYPES = frozenset({"nav_msgs/msg/Odometry", "sensor_msgs/msg/Imu",
                          "sensor_msgs/msg/JointState"})
#: Queue depth of the recording subscriptions: a burst this long is not dropped [messages].
DEPTH = 200
#: Period of the timer that subscribes to topics that appear late [s].
DISCOVERY_PERIOD = 0.25

TopicArg = Union[str, Sequence[str]]


@dataclass
class TopicSpec:
    """One topic to record: its resolved name, its type once known, and what was written."""

    name: str
    msgtype: str | None = None
    count: int = 0
    qos: str = ""
    error: str = ""
    subscribed: bool = False
    connection: Any = field(default=None, repr=False)
    subscription: Any = field(default=None, repr=False)


def parse_topic_specs(topics: Iterable[TopicArg]) -> list[tuple[str, str | None]]:
    """Normalise ``["/odom", ("/cmd_vel", "geometry_msgs/msg/Twist"),
    "/imu:sensor_msgs/msg/Imu"]``.

    A string may carry its type after a colon. Returns ``(name, type or None)`` pairs in
    order, without duplicates. Raises :class:`BagError` on a malformed entry.
    """
    out: list[tuple[str, str | None]] = []
    seen: set[str] = set()
    for item in topics:
        if isinstance(item, str):
            name, _, msgtype = item.partition(":")
            pair = (name.strip(), msgtype.strip() or None)
        elif (isinstance(item, Sequence) and len(item) == 2
              and all(isinstance(s, str) for s in item)):
            pair = (item[0].strip(), item[1].strip() or None)
        else:
            raise BagError(f"topic {item!r}: expected a name or a (name, type) pair")
        if not pair[0]:
            raise BagError(f"topic {item!r}: empty name")
        if pair[1] is not None and pair[1].count("/") != 2:
            raise BagError(f"topic {pair[0]}: type {pair[1]!r} is not of the form pkg/msg/Name")
        if pair[0] not in seen:
            seen.add(pair[0])
            out.append(pair)
    return out


@lru_cache(maxsize=None)
def _typestore() -> Any:
    return get_typestore(Stores.ROS2_JAZZY)


def message_class(msgtype: str) -> type:
    """The rclpy message class of ``pkg/msg/Name``; :class:`BagError` if it cannot be imported."""
    pkg, kind, name = (msgtype.split("/") + ["", "", ""])[:3]
    try:
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ImportError, AttributeError, ValueError) as exc:
        raise BagError(f"message type {msgtype!r} is not available in this Python environment: "
                       f"{exc}") from None


def _qos_time(d: Duration) -> QosTime:
    ns = int(d.nanoseconds)
    return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)


def _enum(cls: Any, value: Any) -> Any:
    try:
        return cls(int(value))
    except (ValueError, TypeError):
        return cls.UNKNOWN


def rosbags_qos(p: QoSProfile) -> Qos:
    """An rclpy QoS profile as rosbags' :class:`Qos` (the enum values are rmw's in both)."""
    return Qos(
        _enum(QosHistory, p.history),
        int(p.depth),
        _enum(QosReliability, p.reliability),
        _enum(QosDurability, p.durability),
        _qos_time(p.deadline),
        _qos_time(p.lifespan),
        _enum(QosLiveliness, p.liveliness),
        _qos_time(p.liveliness_lease_duration),
        bool(p.avoid_ros_namespace_conventions),
    )


def _latched_qos() -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=DEPTH,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


def _is_sensor(name: str, msgtype: str) -> bool:
    return msgtype in SENSOR_TYPES or name.rsplit("/", 1)[-1] in ("odom", "imu")


class BagRecorder:
    """Record topics of a live system into a new rosbag2 bag.

    Args:
        node: an rclpy node that the caller spins (the recorder adds subscriptions and a
            discovery timer to it, nothing else).
        path: the bag directory to create; it must not exist (an empty directory is
            accepted and replaced).
        topics: names or ``(name, type)`` pairs; default :data:`DEFAULT_TOPICS`. Relative
            names are resolved in the node's namespace.
        storage: ``"mcap"`` (default, as on Jazzy) or ``"sqlite3"``.
        compression: ``"zstd"`` or ``"none"``; default zstd for MCAP (chunk compression, part
            of the MCAP format: ``ros2 bag``, Foxglove and rosbags read it, and odometry shrinks
            about 7x) and none for sqlite3 (``"zstd"`` there compresses each message).
        wait: how long the constructor waits for the types of topics given without one to
            appear on the graph [s]. Those still missing are subscribed as they appear.
        on_event: optional callback for log lines (default: the node's logger).
        callback_group: the group of the recording subscriptions; default one mutually
            exclusive group per topic: a multi-threaded executor may record different topics
            in parallel (writes are serialised by the recorder's lock), while the messages
            of one topic are written in the order they arrived.

    Raises:
        BagError: the path exists, the storage is unknown, or a topic is malformed.
    """

    def __init__(
        self,
        node: Node,
        path: str | Path,
        topics: Iterable[TopicArg] | None = None,
        storage: str = "mcap",
        *,
        compression: str | None = None,
        wait: float = 2.0,
        on_event: Callable[[str], None] | None = None,
        callback_group: CallbackGroup | None = None,
    ) -> None:
        if storage not in STORAGES:
            raise BagError(f"unknown storage {storage!r}; use one of: {', '.join(STORAGES)}")
        self.node = node
        self.path = Path(path)
        self.storage = storage
        self._log = on_event or (lambda s: node.get_logger().info(s))
        self._lock = threading.RLock()
        self._group = callback_group
        self._closed = False
        self.dropped_after_close = 0
        specs = parse_topic_specs(DEFAULT_TOPICS if topics is None else topics)
        self.topics: dict[str, TopicSpec] = {}
        for name, msgtype in specs:
            resolved = self._resolve(name)
            self.topics.setdefault(resolved, TopicSpec(resolved, msgtype))
        if self.path.exists():
            if self.path.is_dir() and not any(self.path.iterdir()):
                self.path.rmdir()
            else:
                raise BagError(f"{self.path}: already exists; a bag is never overwritten (choose "
                               f"a new directory)")
        if compression is None:
            compression = "zstd" if storage == "mcap" else "none"
        if compression not in ("zstd", "none"):
            raise BagError(f"unknown compression {compression!r}; use zstd or none")
        self.compression = compression
        self._writer = Writer(self.path, version=Writer.VERSION_LATEST,
                              storage_plugin=STORAGES[storage])
        if compression == "zstd":
            mode = CompressionMode.STORAGE if storage == "mcap" else CompressionMode.MESSAGE
            self._writer.set_compression(mode, CompressionFormat.ZSTD)
        try:
            self._writer.open()
        except (WriterError, OSError) as exc:
            raise BagError(f"{self.path}: cannot create the bag: {exc}") from None
        self._writer.set_custom_data("ssmr_control.recorder", "BagRecorder")
        self._clock = node.get_clock()
        deadline = time.monotonic() + max(0.0, wait)
        while True:
            self.discover()
            if not self.pending or time.monotonic() >= deadline:
                break
            time.sleep(0.05)
        self._timer = node.create_timer(DISCOVERY_PERIOD, self.discover) if self.pending else None

    # -- discovery and subscriptions ---------------------------------------------------------

    def _resolve(self, name: str) -> str:
        try:
            return self.node.resolve_topic_name(name)
        except Exception as exc:  # rclpy raises its own InvalidTopicNameException types
            raise BagError(f"topic {name!r}: invalid name: {exc}") from None

    @property
    def pending(self) -> list[str]:
        """Topics not subscribed yet (their type has not appeared on the graph)."""
        return [s.name for s in self.topics.values() if not s.subscribed and not s.error]

    def discover(self) -> None:
        """Subscribe to every wanted topic whose type is known (given, or now on the graph)."""
        with self._lock:
            if self._closed:
                return
            todo = [s for s in self.topics.values() if not s.subscribed and not s.error]
            if not todo:
                if getattr(self, "_timer", None) is not None:
                    self._timer.cancel()
                return
            graph = dict(self.node.get_topic_names_and_types())
            for spec in todo:
                msgtype = spec.msgtype
                if msgtype is None:
                    types = graph.get(spec.name, [])
                    if not types:
                        continue
                    if len(types) > 1:
                        spec.error = f"several types on the graph: {', '.join(types)}"
                        self._log(f"record: skipping {spec.name}: {spec.error}")
                        continue
                    msgtype = types[0]
                self._subscribe(spec, msgtype)

    def _qos_for(self, spec: TopicSpec, msgtype: str) -> tuple[QoSProfile, list[Qos], str]:
        pubs = self.node.get_publishers_info_by_topic(spec.name)
        offered = [rosbags_qos(p.qos_profile) for p in pubs]
        if _is_sensor(spec.name, msgtype):
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST,
                depth=DEPTH,
                reliability=qos_profile_sensor_data.reliability,
                durability=DurabilityPolicy.VOLATILE,
            )
            return qos, offered, "sensor data (best effort)"
        all_tl = bool(pubs) and all(
            p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in pubs
        )
        if all_tl or (not pubs and spec.name in LATCHED_TOPICS):
            return _latched_qos(), offered, "reliable, transient local"
        any_be = any(p.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for p in pubs)
        if any_be:
            return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DEPTH,
                              reliability=ReliabilityPolicy.BEST_EFFORT), offered, "best effort"
        # Reliable and keep-all: a burst larger than any depth is held (flow control), not
        # overwritten in the reader's queue after DDS acknowledged it.
        qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=DEPTH,
                         reliability=ReliabilityPolicy.RELIABLE)
        return qos, offered, "reliable"

    def _subscribe(self, spec: TopicSpec, msgtype: str) -> None:
        try:
            cls = message_class(msgtype)
            ts = _typestore()
            if msgtype not in ts.fielddefs:
                raise BagError(f"type {msgtype} is not in the rosbags Jazzy type store")
        except BagError as exc:
            spec.error = str(exc)
            self._log(f"record: skipping {spec.name}: {spec.error}")
            return
        qos, offered, qos_name = self._qos_for(spec, msgtype)
        try:
            spec.connection = self._writer.add_connection(
                spec.name, msgtype, typestore=ts, offered_qos_profiles=offered
            )
        except WriterError as exc:
            spec.error = f"cannot add to the bag: {exc}"
            self._log(f"record: skipping {spec.name}: {spec.error}")
            return
        spec.msgtype = msgtype
        spec.qos = qos_name
        spec.subscribed = True
        spec.subscription = self.node.create_subscription(
            cls, spec.name, self._callback(spec), qos, raw=True,
            callback_group=self._group or MutuallyExclusiveCallbackGroup(),
        )
        self._log(f"record: {spec.name} [{msgtype}] ({qos_name})")

    def _callback(self, spec: TopicSpec) -> Callable[[bytes], None]:
        def on_message(data: bytes) -> None:
            stamp_ns = self._clock.now().nanoseconds
            with self._lock:
                if self._closed:
                    self.dropped_after_close += 1
                    return
                self._writer.write(spec.connection, stamp_ns, data)
                spec.count += 1

        return on_message

    # -- results and shutdown ---------------------------------------------------------------

    @property
    def counts(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        return {name: s.count for name, s in self.topics.items()}

    @property
    def closed(self) -> bool:
        return self._closed

    def summary(self) -> str:
        """One line per topic: name, type, QoS, count (or why it was not recorded)."""
        lines = []
        for s in self.topics.values():
            if s.error:
                lines.append(f"  {s.name}: not recorded ({s.error})")
            elif not s.subscribed:
                lines.append(f"  {s.name}: not recorded (never appeared on the graph)")
            else:
                lines.append(f"  {s.name} [{s.msgtype}] {s.count} messages ({s.qos})")
        return "\n".join(lines)

    def close(self) -> None:
        """Stop recording, write the index and ``metadata.yaml``. Safe to call twice."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            if self._timer is not None:
                self._timer.cancel()
                self.node.destroy_timer(self._timer)
                self._timer = None
            for s in self.topics.values():
                if s.subscription is not None:
                    self.node.destroy_subscription(s.subscription)
                    s.subscription = None
            try:
                self._writer.close()
            except (WriterError, OSError) as exc:
                raise BagError(f"{self.path}: could not finish the bag: {exc}") from None

    def __enter__(self) -> "BagRecorder":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
