"""Read rosbag2 bags (MCAP or sqlite3) into numpy arrays, with clear errors.

No rclpy here: a bag from a real TurtleBot3 evaluates on a laptop without ROS.

:class:`Bag` opens a bag directory (with ``metadata.yaml``), or a single ``.mcap`` /
``.db3`` file, lists its topics, and reads the message types a run needs, decoded straight
into arrays (:mod:`.bag_cdr`; ``rosbags`` deserialisation is the fallback):

====================================  ===========================================
``nav_msgs/msg/Odometry``             :class:`OdomSeries`: pose, yaw, body twist
``sensor_msgs/msg/Imu``               :class:`ImuSeries`: orientation, yaw, yaw rate
``geometry_msgs/msg/Twist[Stamped]``  :class:`TwistSeries`: the command ``(v, w)``
``std_msgs/msg/String``               :class:`TextSeries`: status JSON, mission YAML
``sensor_msgs/msg/JointState``        :class:`JointStateSeries`: joint names, positions,
                                      velocities
``geometry_msgs/msg/PoseStamped``     :class:`PoseSeries`: position, yaw (motion capture)
====================================  ===========================================

Every series has two clocks: ``t_ns``, the time the recorder received each message (the
bag's log time), and ``stamp_ns``, the ``header.stamp`` the publisher wrote (``None`` for
types without a header). Both are int64 nanoseconds.

Every failure is a :class:`BagError` whose message names the bag and says what is wrong:
a missing path, a directory that is not a bag, an empty, truncated or corrupt file, a topic
that is not there (listing the topics that are), a message that does not decode.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from ssmr_control.core._ops import ARRAY
from ssmr_control.core.transforms import yaw_from_quaternion
from ssmr_control.io import bag_cdr

__all__ = [
    "BagError",
    "TopicInfo",
    "OdomSeries",
    "ImuSeries",
    "TwistSeries",
    "TextSeries",
    "JointStateSeries",
    "PoseSeries",
    "Bag",
    "ODOMETRY",
    "IMU",
    "TWIST",
    "TWIST_STAMPED",
    "STRING",
    "JOINT_STATE",
    "POSE_STAMPED",
    "check_monotonic",
]

ODOMETRY = "nav_msgs/msg/Odometry"
IMU = "sensor_msgs/msg/Imu"
TWIST = "geometry_msgs/msg/Twist"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
STRING = "std_msgs/msg/String"
JOINT_STATE = "sensor_msgs/msg/JointState"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
COMMAND_TYPES = (TWIST, TWIST_STAMPED)


class BagError(Exception):
    """A bag cannot be used: the message says which bag, which topic and why."""


@dataclass(frozen=True)
class TopicInfo:
    """A topic of a bag: its name, message type and number of messages."""

    name: str
    msgtype: str
    count: int


def check_monotonic(t_ns: np.ndarray, what: str) -> None:
    """Raise :class:`BagError` if ``t_ns`` ever decreases (equal times are allowed)."""
    t_ns = np.asarray(t_ns)
    if t_ns.size < 2:
        return
    back = np.flatnonzero(np.diff(t_ns) < 0)
    if back.size:
        k = int(back[0]) + 1
        raise BagError(
            f"{what}: timestamps out of order: message {k} at {t_ns[k] * 1e-9:.9f} s is earlier "
            f"than message {k - 1} at {t_ns[k - 1] * 1e-9:.9f} s ({back.size} backward step(s)); "
            "the bag holds more than one run or the clock was reset"
        )


@dataclass
class _Series:
    t_ns: np.ndarray
    stamp_ns: np.ndarray | None
    topic: str
    msgtype: str
    frame_id: str

    def __len__(self) -> int:
        return int(self.t_ns.size)

    def times_ns(self, source: str = "header") -> np.ndarray:
        """``header`` stamps (when the type has a header and they are set) or ``receive`` times."""
        if source == "header" and self.has_stamps:
            assert self.stamp_ns is not None
            return self.stamp_ns
        if source not in ("header", "receive"):
            raise BagError(f"unknown time source {source!r}; use header or receive")
        return self.t_ns

    @property
    def has_stamps(self) -> bool:
        """True when the messages carry header stamps that are not all zero."""
        return self.stamp_ns is not None and bool(np.any(self.stamp_ns != 0))


class _Oriented:
    """The heading of a series with an orientation quaternion (a mixin: no fields)."""

    qx: np.ndarray
    qy: np.ndarray
    qz: np.ndarray
    qw: np.ndarray

    @property
    def yaw(self) -> np.ndarray:
        """Heading from the orientation quaternion [rad]."""
        return yaw_from_quaternion(self.qx, self.qy, self.qz, self.qw, ARRAY)


@dataclass
class OdomSeries(_Series, _Oriented):
    """``nav_msgs/Odometry`` samples: pose in ``frame_id``, twist in ``child_frame_id``."""

    child_frame_id: str
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    qx: np.ndarray
    qy: np.ndarray
    qz: np.ndarray
    qw: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    wz: np.ndarray


@dataclass
class ImuSeries(_Series, _Oriented):
    """``sensor_msgs/Imu`` samples: orientation, yaw rate, planar acceleration."""

    qx: np.ndarray
    qy: np.ndarray
    qz: np.ndarray
    qw: np.ndarray
    wz: np.ndarray
    ax: np.ndarray
    ay: np.ndarray


@dataclass
class TwistSeries(_Series):
    """Body commands from ``Twist`` or ``TwistStamped``: ``v = linear.x``, ``w = angular.z``."""

    vx: np.ndarray
    vy: np.ndarray
    wz: np.ndarray

    @property
    def stamped(self) -> bool:
        return self.msgtype == TWIST_STAMPED


@dataclass
class TextSeries(_Series):
    """``std_msgs/String`` messages (status JSON, mission YAML)."""

    texts: list[str]


@dataclass
class JointStateSeries(_Series):
    """``sensor_msgs/JointState`` samples: one column per joint, in the order of ``names``.

    ``position`` and ``velocity`` are ``n x len(names)`` arrays [rad, rad/s]; a message that
    leaves an array empty (or short) has NaN there. Messages that name other joints, or the
    same in another order, are mapped by name; a joint missing from a message is NaN there.
    """

    names: list[str]
    position: np.ndarray
    velocity: np.ndarray


@dataclass
class PoseSeries(_Series, _Oriented):
    """``geometry_msgs/PoseStamped`` samples (a motion-capture or simulator ground truth)."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    qx: np.ndarray
    qy: np.ndarray
    qz: np.ndarray
    qw: np.ndarray


@lru_cache(maxsize=None)
def _typestore() -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def _describe(exc: BaseException) -> str:
    text = " ".join(str(a) for a in exc.args) if exc.args else ""
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _hint(text: str) -> str:
    low = text.lower()
    if any(s in low for s in ("magic", "footer", "malformed", "not a database", "truncat")):
        return " (truncated or corrupt: was the recorder killed before it closed the bag?)"
    return ""


class Bag:
    """An open rosbag2 bag. Use as a context manager, or call :meth:`close`.

    Args:
        path: a bag directory (with ``metadata.yaml``), or one ``.mcap`` / ``.db3`` file. A
            directory that lost its ``metadata.yaml`` but holds exactly one storage file is
            read through that file.

    Raises:
        BagError: the path is missing, not a bag, empty, truncated or corrupt.
    """

    def __init__(self, path: str | Path) -> None:
        from rosbags.rosbag2 import Reader

        self.path = Path(path)
        p = self.path
        if not p.exists():
            raise BagError(f"{p}: no such bag (file or directory)")
        target = p
        if p.is_dir():
            if not (p / "metadata.yaml").is_file():
                files = sorted(p.glob("*.mcap")) + sorted(p.glob("*.db3"))
                if len(files) != 1:
                    found = (f" and {len(files)} storage files" if files
                             else " and no .mcap or .db3 file")
                    raise BagError(f"{p}: not a rosbag2 bag: no metadata.yaml{found}")
                target = files[0]
        elif p.suffix not in (".mcap", ".db3"):
            raise BagError(f"{p}: not a rosbag2 bag: expected a directory, a .mcap or a .db3 file")
        if target.is_file() and target.stat().st_size == 0:
            raise BagError(f"{p}: the bag is empty (a zero-byte file)")
        self.storage = "sqlite3" if target.suffix == ".db3" else "mcap"
        if p.is_dir() and target is p:
            self.storage = self._storage_from_metadata(p)
        try:
            # The plain rosbag2 reader: it does not build a type store from the bag's message
            # definitions nor check their hashes (this package decodes by type name), so a
            # bag written by another tool or ROS release opens as long as its types are known.
            self._reader = Reader(target)
            self._reader.open()
        except Exception as exc:  # rosbags, sqlite3, yaml and OS errors alike: one clear message
            msg = _describe(exc)
            raise BagError(f"{p}: cannot open the bag: {msg}{_hint(msg)}") from None
        self._conns: dict[str, list[Any]] = {}
        for c in self._reader.connections:
            self._conns.setdefault(c.topic, []).append(c)

    @staticmethod
    def _storage_from_metadata(p: Path) -> str:
        try:
            import yaml

            from ssmr_control.io.mission import SAFE_LOADER

            meta = yaml.load((p / "metadata.yaml").read_text(encoding="utf-8"), Loader=SAFE_LOADER)  # noqa: S506
            return str(meta["rosbag2_bagfile_information"]["storage_identifier"])
        except Exception:
            return "unknown"

    # -- metadata ---------------------------------------------------------------------------

    @property
    def topics(self) -> dict[str, TopicInfo]:
        """Topics by name, sorted."""
        out = {}
        for name in sorted(self._conns):
            conns = self._conns[name]
            out[name] = TopicInfo(name, conns[0].msgtype, int(sum(c.msgcount for c in conns)))
        return out

    @property
    def message_count(self) -> int:
        return int(self._reader.message_count)

    @property
    def start_ns(self) -> int:
        return int(self._reader.start_time) if self.message_count else 0

    @property
    def end_ns(self) -> int:
        return int(self._reader.end_time) if self.message_count else 0

    @property
    def duration(self) -> float:
        """From the first to the last message [s]."""
        return max(0, self.end_ns - self.start_ns - 1) * 1e-9 if self.message_count else 0.0

    def topics_text(self) -> str:
        """The topics as ``name [type] N msgs``, comma separated (for error messages)."""
        t = self.topics
        if not t:
            return "(none)"
        return ", ".join(f"{i.name} [{i.msgtype}] {i.count} msgs" for i in t.values())

    def require_messages(self) -> None:
        """Raise :class:`BagError` if the bag holds no message at all."""
        if self.message_count == 0:
            raise BagError(f"{self.path}: the bag is empty: no messages (topics: "
                           f"{self.topics_text()})")

    def resolve(self, name: str, types: Sequence[str] | None = None, *,
                what: str = "topic") -> str:
        """The bag's name for topic ``name`` (``odom`` matches ``/odom``), checked against
        ``types``.

        Raises :class:`BagError` listing the bag's topics when it is not there, or has
        another type.
        """
        cands = [name] if name.startswith("/") else [name, "/" + name]
        for c in cands:
            if c in self._conns:
                msgtype = self._conns[c][0].msgtype
                if types and msgtype not in types:
                    raise BagError(
                        f"{self.path}: {what} {c} has type {msgtype}, expected "
                        f"{' or '.join(types)}"
                    )
                return c
        raise BagError(f"{self.path}: no {what} {name!r} in the bag; it has: {self.topics_text()}")

    def find(self, types: Sequence[str]) -> list[str]:
        """Topics whose type is one of ``types``."""
        return [n for n, i in self.topics.items() if i.msgtype in types]

    # -- messages ---------------------------------------------------------------------------

    def read_raw(self, topics: Iterable[str]) -> dict[str, tuple[np.ndarray, list[bytes]]]:
        """One pass over the bag: receive times [ns] and serialized messages, per topic.

        Receive times come out sorted, as the storage indexes them.
        """
        names = list(dict.fromkeys(topics))
        for n in names:
            if n not in self._conns:
                raise BagError(f"{self.path}: no topic {n!r} in the bag; it has: "
                               f"{self.topics_text()}")
        conns = [c for n in names for c in self._conns[n]]
        stamps: dict[str, list[int]] = {n: [] for n in names}
        datas: dict[str, list[bytes]] = {n: [] for n in names}
        try:
            for conn, t, data in self._reader.messages(connections=conns):
                stamps[conn.topic].append(t)
                datas[conn.topic].append(data)
        except Exception as exc:
            msg = _describe(exc)
            if "order" in msg.lower():
                raise BagError(f"{self.path}: timestamps out of order: {msg}") from None
            raise BagError(f"{self.path}: cannot read messages: {msg}{_hint(msg)}") from None
        for n in names:
            # A damaged record (a length or an opcode) can end a chunk early without an error:
            # the messages after it would be lost silently. The bag's own count tells.
            listed = sum(int(c.msgcount) for c in self._conns[n])
            if len(stamps[n]) < listed:
                raise BagError(f"{self.path}: cannot read messages: topic {n}: the bag lists "
                               f"{listed}, {len(stamps[n])} could be read (a damaged record)")
        return {n: (np.asarray(stamps[n], dtype=np.int64), datas[n]) for n in names}

    def connection(self, topic: str) -> Any:
        """The rosbags connection of ``topic`` (its type, offered QoS profiles)."""
        if topic not in self._conns:
            raise BagError(f"{self.path}: no topic {topic!r} in the bag; it has: "
                           f"{self.topics_text()}")
        return self._conns[topic][0]

    def msgtype(self, topic: str) -> str:
        return str(self._conns[topic][0].msgtype)

    def decode(self, topic: str, t_ns: np.ndarray, datas: Sequence[bytes]) -> _Series:
        """Decode the messages of ``topic`` (read by :meth:`read_raw`) into a series."""
        msgtype = self.msgtype(topic)
        try:
            return _decode(topic, msgtype, t_ns, datas)
        except bag_cdr.CdrError as exc:
            raise BagError(
                f"{self.path}: topic {topic} [{msgtype}]: corrupt message: {exc}"
            ) from None
        except BagError as exc:
            raise BagError(f"{self.path}: {exc}") from None

    def series(self, topic: str) -> _Series:
        """Read and decode one topic."""
        t_ns, datas = self.read_raw([topic])[topic]
        return self.decode(topic, t_ns, datas)

    def close(self) -> None:
        try:
            self._reader.close()
        except Exception:
            pass

    def __enter__(self) -> "Bag":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# -- decoding ---------------------------------------------------------------------------------

_FAST = {
    ODOMETRY: bag_cdr.decode_odometry,
    IMU: bag_cdr.decode_imu,
    TWIST: bag_cdr.decode_twist,
    TWIST_STAMPED: bag_cdr.decode_twist_stamped,
    POSE_STAMPED: bag_cdr.decode_pose_stamped,
}


def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _slow(msgtype: str, datas: Sequence[bytes]) -> dict[str, Any]:
    """Generic deserialisation with ``rosbags`` (big-endian or XCDR2 encodings)."""
    ts = _typestore()
    try:
        msgs = [ts.deserialize_cdr(bytes(d), msgtype) for d in datas]
    except Exception as exc:
        raise bag_cdr.CdrError(_describe(exc)) from None
    f = lambda get: np.array([get(m) for m in msgs], dtype=float)  # noqa: E731
    first = msgs[0] if msgs else None
    if msgtype == ODOMETRY:
        return {
            "stamp_ns": np.array([_stamp_ns(m.header.stamp) for m in msgs], dtype=np.int64),
            "frame_id": first.header.frame_id if first else "",
            "child_frame_id": first.child_frame_id if first else "",
            "x": f(lambda m: m.pose.pose.position.x), "y": f(lambda m: m.pose.pose.position.y),
            "z": f(lambda m: m.pose.pose.position.z),
            "qx": f(lambda m: m.pose.pose.orientation.x),
            "qy": f(lambda m: m.pose.pose.orientation.y),
            "qz": f(lambda m: m.pose.pose.orientation.z),
            "qw": f(lambda m: m.pose.pose.orientation.w),
            "vx": f(lambda m: m.twist.twist.linear.x), "vy": f(lambda m: m.twist.twist.linear.y),
            "wz": f(lambda m: m.twist.twist.angular.z),
        }
    if msgtype == IMU:
        return {
            "stamp_ns": np.array([_stamp_ns(m.header.stamp) for m in msgs], dtype=np.int64),
            "frame_id": first.header.frame_id if first else "",
            "qx": f(lambda m: m.orientation.x), "qy": f(lambda m: m.orientation.y),
            "qz": f(lambda m: m.orientation.z), "qw": f(lambda m: m.orientation.w),
            "wz": f(lambda m: m.angular_velocity.z),
            "ax": f(lambda m: m.linear_acceleration.x), "ay": f(lambda m: m.linear_acceleration.y),
        }
    if msgtype in COMMAND_TYPES:
        stamped = msgtype == TWIST_STAMPED
        tw = (lambda m: m.twist) if stamped else (lambda m: m)
        return {
            "stamp_ns": np.array([_stamp_ns(m.header.stamp) for m in msgs],
                                 dtype=np.int64) if stamped else None,
            "frame_id": first.header.frame_id if (first and stamped) else "",
            "vx": f(lambda m: tw(m).linear.x), "vy": f(lambda m: tw(m).linear.y),
            "wz": f(lambda m: tw(m).angular.z),
        }
    if msgtype == STRING:
        return {"texts": [m.data for m in msgs]}
    if msgtype == POSE_STAMPED:
        return {
            "stamp_ns": np.array([_stamp_ns(m.header.stamp) for m in msgs], dtype=np.int64),
            "frame_id": first.header.frame_id if first else "",
            "x": f(lambda m: m.pose.position.x), "y": f(lambda m: m.pose.position.y),
            "z": f(lambda m: m.pose.position.z),
            "qx": f(lambda m: m.pose.orientation.x), "qy": f(lambda m: m.pose.orientation.y),
            "qz": f(lambda m: m.pose.orientation.z), "qw": f(lambda m: m.pose.orientation.w),
        }
    if msgtype == JOINT_STATE:
        return _joint_states(msgs)
    raise BagError(f"message type {msgtype} is not one this package reads")


def _joint_states(msgs: Sequence[Any]) -> dict[str, Any]:
    """Deserialised JointState messages as columns by joint name (first-seen order)."""
    names: list[str] = []
    col: dict[str, int] = {}
    for m in msgs:
        for name in m.name:
            if name not in col:
                col[name] = len(names)
                names.append(name)
    n = len(msgs)
    pos = np.full((n, len(names)), np.nan)
    vel = np.full((n, len(names)), np.nan)
    for i, m in enumerate(msgs):
        for j, name in enumerate(m.name):
            k = col[name]
            if j < len(m.position):
                pos[i, k] = m.position[j]
            if j < len(m.velocity):
                vel[i, k] = m.velocity[j]
    return {
        "stamp_ns": np.array([_stamp_ns(m.header.stamp) for m in msgs], dtype=np.int64),
        "frame_id": msgs[0].header.frame_id if n else "",
        "names": names, "position": pos, "velocity": vel,
    }


def _decode(topic: str, msgtype: str, t_ns: np.ndarray, datas: Sequence[bytes]) -> _Series:
    if msgtype == JOINT_STATE:
        d = _slow(msgtype, datas)        # variable-length arrays: the generic deserialiser
        return JointStateSeries(t_ns=t_ns, stamp_ns=d.pop("stamp_ns"), topic=topic,
                                msgtype=msgtype,
                                frame_id=d.pop("frame_id"), **d)
    if msgtype == STRING:
        texts = bag_cdr.decode_strings(datas)
        if texts is None:
            texts = _slow(msgtype, datas)["texts"]
        return TextSeries(t_ns, None, topic, msgtype, "", texts)
    fast = _FAST.get(msgtype)
    if fast is None:
        raise BagError(f"topic {topic}: message type {msgtype} is not one this package reads")
    d = fast(datas)
    if d is None:
        d = _slow(msgtype, datas)
    common = dict(t_ns=t_ns, stamp_ns=d.pop("stamp_ns"), topic=topic, msgtype=msgtype,
                  frame_id=d.pop("frame_id"))
    if msgtype == ODOMETRY:
        return OdomSeries(**common, **d)
    if msgtype == IMU:
        return ImuSeries(**common, **d)
    if msgtype == POSE_STAMPED:
        return PoseSeries(**common, **d)
    return TwistSeries(**common, **d)

