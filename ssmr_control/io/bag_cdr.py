"""Vectorised CDR decoding of the few message types a run needs, straight into numpy.

A rosbag2 bag stores each message as its CDR serialization (XCDR1, a 4-byte encapsulation
header, then the fields with natural alignment counted from the end of that header).
Deserialising 10^5 odometry messages one object at a time is slow and reads 85 doubles per
message to keep 8. Here the messages of one topic are joined into one buffer and the
needed fields are gathered at computed offsets, for all messages at once:

- ``std_msgs/Header`` has a variable-length ``frame_id``, so every offset after it is
  computed per message (a vector of offsets, not a loop);
- only little-endian plain CDR (encapsulation ``00 01``) is decoded here; anything else
  (big endian, XCDR2) returns ``None`` and the caller falls back to the generic
  deserialiser of ``rosbags``;
- a message too short for its own string lengths raises :class:`CdrError` naming its index.

The results are checked against ``rosbags`` deserialisation in the tests.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

__all__ = [
    "CdrError",
    "Joined",
    "join",
    "decode_odometry",
    "decode_imu",
    "decode_twist",
    "decode_twist_stamped",
    "decode_pose_stamped",
    "decode_strings",
]

_CDR_LE = (0x00, 0x01)


class CdrError(ValueError):
    """A message is not valid CDR for its type (too short for its fields)."""


class Joined:
    """Messages of one topic joined into one byte buffer, with their start offsets."""

    def __init__(self, datas: Sequence[bytes | memoryview]) -> None:
        self.n = len(datas)
        lengths = np.fromiter((len(d) for d in datas), dtype=np.int64, count=self.n)
        self.length = lengths
        self.start = np.zeros(self.n, dtype=np.int64)
        if self.n:
            np.cumsum(lengths[:-1], out=self.start[1:])
        self.buf = np.frombuffer(b"".join(datas), dtype=np.uint8)
        self.end = self.start + lengths
        # All messages the same length (constant frame ids): a 2-D view, no index arrays.
        same = self.n > 0 and int(lengths.min()) == int(lengths.max())
        self.mat = self.buf.reshape(self.n, int(lengths[0])) if same else None

    def little_endian_cdr(self) -> bool:
        """True when every message has the plain little-endian CDR encapsulation."""
        if self.n == 0:
            return True
        if np.any(self.length < 4):
            return False
        first_ok = np.all(self.buf[self.start] == _CDR_LE[0])
        return bool(first_ok and np.all(self.buf[self.start + 1] == _CDR_LE[1]))

    def check(self, pos: np.ndarray, what: str) -> None:
        """Raise :class:`CdrError` if any message ends before absolute offset ``pos``."""
        bad = np.flatnonzero(pos > self.end)
        if bad.size:
            k = int(bad[0])
            raise CdrError(
                f"message {k} is {int(self.length[k])} bytes, too short for {what} (needs "
                f"{int(pos[k] - self.start[k])})"
            )

    def gather(self, pos: np.ndarray, dtype: str, count: int) -> np.ndarray:
        """``count`` values of ``dtype`` at absolute offsets ``pos``, one row per message."""
        size = np.dtype(dtype).itemsize * count
        offset = int(pos[0] - self.start[0]) if self.n else 0
        self.check(pos + size, f"{count} x {dtype} at offset {offset}")
        if self.n == 0:
            return np.empty((0, count), dtype=dtype)
        rel = pos - self.start
        if self.mat is not None and int(rel.min()) == int(rel.max()):
            off = int(rel[0])
            block = self.mat[:, off : off + size]
            return np.ascontiguousarray(block).view(dtype).reshape(self.n, count)
        idx = pos[:, None] + np.arange(size)
        return np.ascontiguousarray(self.buf[idx]).view(dtype).reshape(self.n, count)

    def rel(self, pos: np.ndarray) -> np.ndarray:
        """Offsets relative to the CDR payload (after the encapsulation header)."""
        return pos - self.start - 4

    def align(self, pos: np.ndarray, n: int) -> np.ndarray:
        """Round absolute offsets up to a multiple of ``n`` from the payload start."""
        r = self.rel(pos)
        return pos + (-r) % n

    def string_end(self, pos: np.ndarray, what: str) -> np.ndarray:
        """Offsets after a CDR string (uint32 length, then the bytes) starting at ``pos``."""
        pos = self.align(pos, 4)
        length = self.gather(pos, "<u4", 1)[:, 0].astype(np.int64)
        end = pos + 4 + length
        self.check(end, what)
        return end

    def first_string(self, pos: np.ndarray) -> str:
        """The string at ``pos`` of the first message (a frame id), for labels."""
        if self.n == 0:
            return ""
        p = int(self.align(pos[:1], 4)[0])
        length = int(self.buf[p : p + 4].view("<u4")[0])
        raw = bytes(self.buf[p + 4 : p + 4 + length])
        return raw.rstrip(b"\x00").decode("utf-8", "replace")


def join(datas: Sequence[bytes | memoryview]) -> Joined:
    return Joined(datas)


def _header(j: Joined) -> tuple[np.ndarray, np.ndarray, str]:
    """``std_msgs/Header``: stamp [ns] per message, the offset after it, the first frame id."""
    base = j.start + 4
    stamp = j.gather(base, "<i4", 2)
    sec = stamp[:, 0].astype(np.int64)
    nsec = stamp[:, 1].view(np.uint32).astype(np.int64)
    frame = j.first_string(base + 8)
    end = j.string_end(base + 8, "header.frame_id")
    return sec * 1_000_000_000 + nsec, end, frame


def decode_odometry(datas: Sequence[bytes | memoryview]) -> dict[str, object] | None:
    """``nav_msgs/Odometry``: stamp, frames, position, orientation, body twist.

    Returns ``None`` when the encapsulation is not little-endian plain CDR.
    """
    j = join(datas)
    if not j.little_endian_cdr():
        return None
    stamp, pos, frame = _header(j)
    child = j.first_string(pos)
    pos = j.string_end(pos, "child_frame_id")
    pos = j.align(pos, 8)
    pose = j.gather(pos, "<f8", 7)                       # position xyz, orientation xyzw
    twist = j.gather(pos + 8 * (7 + 36), "<f8", 6)       # after the 6x6 pose covariance
    j.check(pos + 8 * (7 + 36 + 6 + 36), "the twist covariance")
    return {
        "stamp_ns": stamp, "frame_id": frame, "child_frame_id": child,
        "x": pose[:, 0], "y": pose[:, 1], "z": pose[:, 2],
        "qx": pose[:, 3], "qy": pose[:, 4], "qz": pose[:, 5], "qw": pose[:, 6],
        "vx": twist[:, 0], "vy": twist[:, 1], "wz": twist[:, 5],
    }


def decode_imu(datas: Sequence[bytes | memoryview]) -> dict[str, object] | None:
    """``sensor_msgs/Imu``: stamp, frame, orientation, yaw rate, planar acceleration."""
    j = join(datas)
    if not j.little_endian_cdr():
        return None
    stamp, pos, frame = _header(j)
    pos = j.align(pos, 8)
    q = j.gather(pos, "<f8", 4)
    gyro = j.gather(pos + 8 * (4 + 9), "<f8", 3)
    acc = j.gather(pos + 8 * (4 + 9 + 3 + 9), "<f8", 3)
    j.check(pos + 8 * (4 + 9 + 3 + 9 + 3 + 9), "the acceleration covariance")
    return {
        "stamp_ns": stamp, "frame_id": frame,
        "qx": q[:, 0], "qy": q[:, 1], "qz": q[:, 2], "qw": q[:, 3],
        "wz": gyro[:, 2], "ax": acc[:, 0], "ay": acc[:, 1],
    }


def decode_twist(datas: Sequence[bytes | memoryview]) -> dict[str, object] | None:
    """``geometry_msgs/Twist``: body command (no stamp)."""
    j = join(datas)
    if not j.little_endian_cdr():
        return None
    t = j.gather(j.start + 4, "<f8", 6)
    return {"stamp_ns": None, "frame_id": "", "vx": t[:, 0], "vy": t[:, 1], "wz": t[:, 5]}


def decode_twist_stamped(datas: Sequence[bytes | memoryview]) -> dict[str, object] | None:
    """``geometry_msgs/TwistStamped``: stamp, frame, body command."""
    j = join(datas)
    if not j.little_endian_cdr():
        return None
    stamp, pos, frame = _header(j)
    pos = j.align(pos, 8)
    t = j.gather(pos, "<f8", 6)
    return {"stamp_ns": stamp, "frame_id": frame, "vx": t[:, 0], "vy": t[:, 1], "wz": t[:, 5]}


def decode_pose_stamped(datas: Sequence[bytes | memoryview]) -> dict[str, object] | None:
    """``geometry_msgs/PoseStamped``: stamp, frame, position, orientation."""
    j = join(datas)
    if not j.little_endian_cdr():
        return None
    stamp, pos, frame = _header(j)
    pos = j.align(pos, 8)
    pose = j.gather(pos, "<f8", 7)
    return {
        "stamp_ns": stamp, "frame_id": frame,
        "x": pose[:, 0], "y": pose[:, 1], "z": pose[:, 2],
        "qx": pose[:, 3], "qy": pose[:, 4], "qz": pose[:, 5], "qw": pose[:, 6],
    }


def decode_strings(datas: Sequence[bytes | memoryview]) -> list[str] | None:
    """``std_msgs/String``: the texts (UTF-8; invalid bytes raise :class:`CdrError`)."""
    out = []
    for k, d in enumerate(datas):
        b = bytes(d)
        if len(b) < 8 or b[0:2] != bytes(_CDR_LE):
            return None
        n = int.from_bytes(b[4:8], "little")
        if 8 + n > len(b):
            raise CdrError(f"message {k} is {len(b)} bytes, too short for a string of {n}")
        try:
            out.append(b[8 : 8 + n].rstrip(b"\x00").decode("utf-8"))
        except UnicodeDecodeError as exc:
            raise CdrError(f"message {k}: not UTF-8 text: {exc}") from None
    return out
