"""The vectorised CDR decoders against rclpy's serializer and rosbags' deserializer."""

from __future__ import annotations

from geometry_msgs.msg import Twist, TwistStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu
from std_msgs.msg import String

from ssmr_control.io import bag_cdr
from ssmr_control.io.bag import _slow

finite = st.floats(allow_nan=False, allow_infinity=False, width=64, min_value=-1e9, max_value=1e9)
frame = st.text(alphabet=st.characters(min_codepoint=32, max_codepoint=0x2FF), max_size=12)
stamp = st.tuples(st.integers(0, 2**31 - 1), st.integers(0, 999_999_999))


def _odom(fr: str, child: str, s: tuple[int, int], vals: list[float]) -> bytes:
    m = Odometry()
    m.header.frame_id, m.child_frame_id = fr, child
    m.header.stamp.sec, m.header.stamp.nanosec = s
    p = m.pose.pose
    p.position.x, p.position.y, p.position.z = vals[0:3]
    p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = vals[3:7]
    m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.angular.z = vals[7:10]
    m.pose.covariance[0] = vals[10]     # values in the covariances must not leak into the fields
    m.twist.covariance[35] = vals[10]
    return serialize_message(m)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(frame, frame, stamp, st.lists(finite, min_size=11, max_size=11)), min_size=1, max_size=6))
def test_odometry_matches_rclpy_fields(rows: list) -> None:
    datas = [_odom(*r) for r in rows]
    d = bag_cdr.decode_odometry(datas)
    assert d is not None
    for k, (fr, child, s, vals) in enumerate(rows):
        assert d["stamp_ns"][k] == s[0] * 1_000_000_000 + s[1]
        got = [d[f][k] for f in ("x", "y", "z", "qx", "qy", "qz", "qw", "vx", "vy", "wz")]
        assert got == vals[:10]
    assert d["frame_id"] == rows[0][0] and d["child_frame_id"] == rows[0][1]


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(frame, stamp, st.lists(finite, min_size=7, max_size=7)), min_size=1, max_size=5))
def test_imu_and_twist_stamped_match(rows: list) -> None:
    imus, cmds = [], []
    for fr, s, vals in rows:
        m = Imu()
        m.header.frame_id = fr
        m.header.stamp.sec, m.header.stamp.nanosec = s
        m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w = vals[0:4]
        m.angular_velocity.z, m.linear_acceleration.x, m.linear_acceleration.y = vals[4:7]
        m.orientation_covariance[8] = 7.0
        imus.append(serialize_message(m))
        c = TwistStamped()
        c.header.frame_id = fr
        c.header.stamp.sec, c.header.stamp.nanosec = s
        c.twist.linear.x, c.twist.linear.y, c.twist.angular.z = vals[0:3]
        cmds.append(serialize_message(c))
    di = bag_cdr.decode_imu(imus)
    dc = bag_cdr.decode_twist_stamped(cmds)
    for k, (fr, s, vals) in enumerate(rows):
        assert [di[f][k] for f in ("qx", "qy", "qz", "qw", "wz", "ax", "ay")] == vals
        assert [dc[f][k] for f in ("vx", "vy", "wz")] == vals[0:3]
        assert di["stamp_ns"][k] == dc["stamp_ns"][k] == s[0] * 1_000_000_000 + s[1]


def test_twist_and_string() -> None:
    t = Twist()
    t.linear.x, t.linear.y, t.angular.z = 0.12, -0.003, -1.25
    d = bag_cdr.decode_twist([serialize_message(t)] * 3)
    assert list(d["vx"]) == [0.12] * 3 and list(d["wz"]) == [-1.25] * 3 and d["stamp_ns"] is None
    texts = ["", "mission: é\nwaypoints: []", '{"state": "running"}']
    assert bag_cdr.decode_strings([serialize_message(String(data=s)) for s in texts]) == texts


def test_agrees_with_rosbags_deserialisation() -> None:
    """The fast path and the generic fallback read the same numbers."""
    rng = np.random.default_rng(1)
    datas = [_odom("odom" * (k % 3), "base_footprint", (k, 1000 * k), list(rng.normal(size=11))) for k in range(20)]
    fast = bag_cdr.decode_odometry(datas)
    slow = _slow("nav_msgs/msg/Odometry", datas)
    for key in ("stamp_ns", "x", "y", "z", "qx", "qy", "qz", "qw", "vx", "vy", "wz"):
        assert np.array_equal(fast[key], slow[key]), key


def test_truncated_message_raises_cdr_error_naming_it() -> None:
    good = _odom("odom", "base_footprint", (1, 2), [0.0] * 11)
    for cut in (10, 20, 40, len(good) - 1):
        with pytest.raises(bag_cdr.CdrError, match="message 1 is"):
            bag_cdr.decode_odometry([good, good[:cut]])


def test_huge_string_length_is_an_error_not_a_crash() -> None:
    good = bytearray(_odom("odom", "base_footprint", (1, 2), [0.0] * 11))
    good[12:16] = (2**31).to_bytes(4, "little")       # frame_id length
    with pytest.raises(bag_cdr.CdrError):
        bag_cdr.decode_odometry([bytes(good)])


def test_big_endian_falls_back() -> None:
    good = bytearray(_odom("odom", "base_footprint", (1, 2), [0.0] * 11))
    good[1] = 0x00                                     # CDR_BE encapsulation
    assert bag_cdr.decode_odometry([bytes(good)]) is None
    assert bag_cdr.decode_twist([b"\x00\x00\x00\x00" + b"\x00" * 48]) is None


def test_empty_batch() -> None:
    d = bag_cdr.decode_odometry([])
    assert d is not None and d["x"].size == 0
