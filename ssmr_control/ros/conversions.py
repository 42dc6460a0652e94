"""Messages <-> core types. Small pure functions; the only place the nodes touch fields.

Planar convention: a quaternion carries the heading as a rotation about z,
``q = (0, 0, sin(theta/2), cos(theta/2))``; roll and pitch are ignored.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple, Sequence

from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import Pose as PoseMsg
from geometry_msgs.msg import PoseStamped, Quaternion, Twist, TwistStamped
from nav_msgs.msg import Odometry, Path

from ssmr_control.core.mission import MAX_WAYPOINTS
from ssmr_control.core.transforms import Pose, yaw_from_quaternion
from ssmr_control.io.mission import Mission, MissionError, parse_mission

__all__ = [
    "QUAT_NORM_TOL",
    "MAX_WAYPOINTS",
    "yaw_from_quaternion",
    "quaternion_from_yaw",
    "quaternion_norm",
    "stamp_to_sec",
    "sec_to_stamp",
    "set_stamp",
    "wheel_rates",
    "OdomSample",
    "odom_sample",
    "imu_yaw",
    "twist_values",
    "fill_twist",
    "pose_msg",
    "path_msg",
    "mission_from_path",
]

#: A quaternion whose norm is further than this from 1 is refused as corrupt [-].
QUAT_NORM_TOL = 1e-3
#: A ``~/waypoints`` Path with more poses than this is refused (a planner's dense path belongs


def quaternion_from_yaw(theta: float) -> Quaternion:
    """Quaternion of a pure rotation by ``theta`` [rad] about z."""
    q = Quaternion()
    q.z = math.sin(0.5 * theta)
    q.w = math.cos(0.5 * theta)
    return q


def quaternion_norm(q: Any) -> float:
    """Euclidean norm of a quaternion message (nan if a component is not finite)."""
    return math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)


def _quat_ok(q: Any) -> bool:
    n = quaternion_norm(q)
    return math.isfinite(n) and abs(n - 1.0) <= QUAT_NORM_TOL


def stamp_to_sec(stamp: Any) -> float:
    """builtin_interfaces/Time -> seconds [s]."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def set_stamp(stamp: Any, t: float) -> None:
    """Write ``t`` [s] into a builtin_interfaces/Time in place (non-negative, to the ns): a
    reused message's stamp.
    """
    ns = max(0, int(round(t * 1e9)))
    stamp.sec, stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000


def sec_to_stamp(t: float) -> TimeMsg:
    """Seconds [s] -> a new builtin_interfaces/Time (non-negative)."""
    msg = TimeMsg()
    set_stamp(msg, t)
    return msg


class OdomSample(NamedTuple):
    """A checked odometry sample.

    ``problem`` is ``""`` when usable, else ``"nonfinite"`` or ``"quaternion"`` (a reason to
    drop it and count it).
    """

    stamp: float
    pose: Pose
    problem: str


def odom_sample(msg: Odometry) -> OdomSample:
    """Pose of the child frame (``base_footprint``, taken as the COG) from an Odometry."""
    p = msg.pose.pose.position
    q = msg.pose.pose.orientation
    stamp = stamp_to_sec(msg.header.stamp)
    values = (p.x, p.y, p.z, q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in values):
        return OdomSample(stamp, Pose(math.nan, math.nan, math.nan), "nonfinite")
    if not _quat_ok(q):
        return OdomSample(stamp, Pose(p.x, p.y, math.nan), "quaternion")
    return OdomSample(stamp, Pose(p.x, p.y, yaw_from_quaternion(q.x, q.y, q.z, q.w)), "")


def imu_yaw(msg: Any) -> tuple[float, str]:
    """Heading [rad] from a sensor_msgs/Imu orientation, and a problem string as above."""
    q = msg.orientation
    if not all(math.isfinite(v) for v in (q.x, q.y, q.z, q.w)):
        return math.nan, "nonfinite"
    if not _quat_ok(q):
        return math.nan, "quaternion"
    return yaw_from_quaternion(q.x, q.y, q.z, q.w), ""


def wheel_rates(msg: Any) -> tuple[float, float] | None:
    """Each side's mean wheel joint rate [rad/s] from a ``sensor_msgs/JointState``: the joints
    whose name contains ``left`` (``right``), as ``wheel_left_joint`` (turtlebot3_node) or
    four wheels; ``None`` when a side, its velocities or their finiteness is missing.
    """
    names, vel = list(msg.name), list(msg.velocity)
    if len(vel) != len(names):
        return None
    sides = []
    for side in ("left", "right"):
        rates = [float(v) for n, v in zip(names, vel) if side in n.lower()]
        if not rates or not all(math.isfinite(r) for r in rates):
            return None
        sides.append(sum(rates) / len(rates))
    return sides[0], sides[1]


def twist_values(msg: Twist | TwistStamped) -> tuple[float, float]:
    """``(v [m/s], w [rad/s])`` from a Twist or a TwistStamped."""
    t = msg.twist if isinstance(msg, TwistStamped) else msg
    return float(t.linear.x), float(t.angular.z)


def fill_twist(msg: Twist | TwistStamped, v: float, w: float) -> None:
    """Write ``(v, w)`` into a Twist or TwistStamped (other components zero)."""
    t = msg.twist if isinstance(msg, TwistStamped) else msg
    t.linear.x = float(v)
    t.angular.z = float(w)


def pose_msg(pose: Pose) -> PoseMsg:
    """A core pose as geometry_msgs/Pose (z = 0)."""
    m = PoseMsg()
    m.position.x = float(pose.x)
    m.position.y = float(pose.y)
    m.orientation = quaternion_from_yaw(pose.theta)
    return m


def path_msg(poses: Sequence[Pose], frame_id: str, stamp: TimeMsg) -> Path:
    """A list of poses as nav_msgs/Path in ``frame_id``."""
    path = Path()
    path.header.frame_id = frame_id
    path.header.stamp = stamp
    for p in poses:
        ps = PoseStamped()
        ps.header = path.header
        ps.pose = pose_msg(p)
        path.poses.append(ps)
    return path


def mission_from_path(
    msg: Path, *, frame_id: str, tolerance: float, goal_tolerance: float,
    name: str = "waypoints_topic"
) -> Mission:
    """Validate a nav_msgs/Path as a mission: all or nothing, as the mission loader.

    Each pose's heading comes from its quaternion, which must be finite and normalised.
    The path's frame must be empty or ``frame_id`` (no TF lookup here).

    Raises:
        MissionError: naming the pose index and field.
    """
    source = "~/waypoints"
    if len(msg.poses) > MAX_WAYPOINTS:
        raise MissionError(f"{source}: {len(msg.poses)} poses; at most {MAX_WAYPOINTS} way-points "
                           f"are accepted")
    if msg.header.frame_id and msg.header.frame_id != frame_id:
        raise MissionError(
            f"{source}: header.frame_id is {msg.header.frame_id!r}, expected {frame_id!r} (or "
            f"empty)"
        )
    waypoints = []
    for i, ps in enumerate(msg.poses):
        where = f"{source}: waypoint {i}"
        if ps.header.frame_id and ps.header.frame_id != frame_id:
            raise MissionError(f"{where}: frame_id is {ps.header.frame_id!r}, expected "
                               f"{frame_id!r}")
        if not math.isfinite(ps.pose.position.z):      # unused (planar), but a sign of corruption
            raise MissionError(f"{where}: field 'z' is not finite")
        q = ps.pose.orientation
        n = quaternion_norm(q)
        if not math.isfinite(n):
            raise MissionError(f"{where}: field 'orientation' is not finite")
        if abs(n - 1.0) > QUAT_NORM_TOL:
            raise MissionError(f"{where}: field 'orientation' has norm {n:.6g}, expected 1")
        waypoints.append(
            {"x": ps.pose.position.x, "y": ps.pose.position.y,
             "theta": yaw_from_quaternion(q.x, q.y, q.z, q.w)}
        )
    data = {"name": name, "tolerance": tolerance, "goal_tolerance": goal_tolerance,
            "waypoints": waypoints}
    return parse_mission(data, source)
