"""Write a run given as arrays into a rosbag2 bag, without ROS: a simulation as a bag.

The paper compares a simulation with an experiment (Drift_max, tau_sim against tau_exp).
:func:`write_run_bag` stores a trajectory from :func:`ssmr_control.core.sim.simulate` (or
any arrays) with the topics a real robot bag has, so that ``ssmr eval EXPERIMENT
--reference SIMULATION`` compares like with like; ``ssmr bag simulate`` does it in one go.

Topics, as the fake robot and ``turtlebot3_node`` publish them (names settable):

- ``odom`` (nav_msgs/Odometry, ``odom`` -> ``base_footprint``), pose and body twist, with
  the lateral ``v_y = -x_ICR w`` of eq. 2;
- ``imu`` (sensor_msgs/Imu, ``imu_link``), heading and yaw rate;
- ``cmd_vel`` (Twist or TwistStamped), the command of each sample;
- optionally ``/controller/mission`` (the mission YAML) and ``/controller/status``
  (``running`` at the first sample, ``succeeded`` at the last when completed), so the bag
  evaluates on its own.

Messages are serialised with the ``rosbags`` Jazzy type store; the receive time of each is
its sample time (plus ``t0_ns``).
"""

from __future__ import annotations

from dataclasses import fields
import json
import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ssmr_control.core.params import ControlParams
from ssmr_control.core.sim import Trajectory
from ssmr_control.io.bag import BagError
from ssmr_control.io.mission import Mission, dump_mission

__all__ = ["write_run_bag", "write_simulation_bag"]


def _stamp(ts: Any, ns: int) -> Any:
    return ts.types["builtin_interfaces/msg/Time"](sec=int(ns // 1_000_000_000),
                                                   nanosec=int(ns % 1_000_000_000))


def _open_writer(path: str | Path, storage: str) -> tuple[Path, Any]:
    """A rosbags ``Writer`` for a new bag at ``path`` (zstd-compressed when ``mcap``)."""
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

    plugins = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}
    if storage not in plugins:
        raise BagError(f"unknown storage {storage!r}")
    p = Path(path)
    if p.exists():
        raise BagError(f"{p}: already exists; a bag is never overwritten")
    writer = Writer(p, version=Writer.VERSION_LATEST, storage_plugin=plugins[storage])
    if storage == "mcap":
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    return p, writer


def _odom_msg(ts: Any, stamp_ns: int, x: float, y: float, q: Any, lin: Any, ang: Any) -> Any:
    """``nav_msgs/Odometry`` (``odom`` -> ``base_footprint``) with the pose and body twist."""
    T = ts.types
    zeros36 = np.zeros(36)
    return T["nav_msgs/msg/Odometry"](
        header=T["std_msgs/msg/Header"](stamp=_stamp(ts, stamp_ns), frame_id="odom"),
        child_frame_id="base_footprint",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](
            pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                orientation=q),
            covariance=zeros36),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](linear=lin, angular=ang),
            covariance=zeros36),
    )


def _imu_msg(ts: Any, ns: int, q: Any, ang: Any) -> Any:
    """``sensor_msgs/Imu`` (``imu_link``) with the heading, the yaw rate and gravity."""
    T = ts.types
    zeros9 = np.zeros(9)
    return T["sensor_msgs/msg/Imu"](
        header=T["std_msgs/msg/Header"](stamp=_stamp(ts, ns), frame_id="imu_link"),
        orientation=q, orientation_covariance=zeros9,
        angular_velocity=ang, angular_velocity_covariance=zeros9,
        linear_acceleration=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=9.80665),
        linear_acceleration_covariance=zeros9,
    )


def _cmd_msg(ts: Any, ns: int, v: float, ang: Any, stamped: bool) -> Any:
    """The command as ``geometry_msgs/TwistStamped`` (``base_footprint``) or ``Twist``."""
    T = ts.types
    tw = T["geometry_msgs/msg/Twist"](
        linear=T["geometry_msgs/msg/Vector3"](x=v, y=0.0, z=0.0),
        angular=ang)
    if not stamped:
        return tw
    return T["geometry_msgs/msg/TwistStamped"](
        header=T["std_msgs/msg/Header"](stamp=_stamp(ts, ns),
                                        frame_id="base_footprint"), twist=tw)


def _string_events(
    ts: Any, t0_ns: int, c_mission: Any, mission_yaml: str | None, c_status: Any,
    status: Sequence[tuple[float, dict[str, Any]]] | None,
) -> list[tuple[int, int, Any, str]]:
    """The ``/controller/mission`` message (before the first sample) and the status JSONs."""
    T = ts.types
    events: list[tuple[int, int, Any, str]] = []
    if c_mission is not None and mission_yaml:
        events.append((t0_ns - 1000, -2, c_mission,
                       ts.serialize_cdr(T["std_msgs/msg/String"](data=mission_yaml),
                                        "std_msgs/msg/String")))
    for ts_s, d in status or ():
        ns = t0_ns + int(round(ts_s * 1e9))
        if isinstance(d.get("t"), (int, float)):   # a node's status time is on the stamps' clock
            d = {**d, "t": t0_ns * 1e-9 + float(d["t"])}
        events.append((ns, -1, c_status,
                       ts.serialize_cdr(T["std_msgs/msg/String"](data=json.dumps(d)),
                                        "std_msgs/msg/String")))
    return events


def write_run_bag(
    path: str | Path,
    t: Sequence[float] | np.ndarray,
    x: Sequence[float] | np.ndarray,
    y: Sequence[float] | np.ndarray,
    theta: Sequence[float] | np.ndarray,
    *,
    v: Sequence[float] | np.ndarray | None = None,
    w: Sequence[float] | np.ndarray | None = None,
    x_icr: float = 0.045,
    mission_yaml: str | None = None,
    status: Sequence[tuple[float, dict[str, Any]]] | None = None,
    storage: str = "mcap",
    odom_topic: str = "/odom",
    imu_topic: str | None = "/imu",
    cmd_topic: str | None = "/cmd_vel",
    stamped: bool = True,
    t0_ns: int = 1_700_000_000_000_000_000,
    stamp_offsets_ns: Sequence[int] | None = None,
) -> Path:
    """Write the samples ``(t [s], x [m], y [m], theta [rad])`` and commands ``(v, w)`` as a bag.

    Args:
        status: ``(t [s], dict)`` pairs published as JSON on ``/controller/status``.
        stamp_offsets_ns: added to each odometry ``header.stamp`` only (to build bags whose
            header stamps disagree with their receive times, e.g. out of order).
    """
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    t = np.asarray(t, float)
    n = t.size
    v = np.zeros(n) if v is None else np.asarray(v, float)
    w = np.zeros(n) if w is None else np.asarray(w, float)
    p, writer = _open_writer(path, storage)
    events: list[tuple[int, int, Any, str]] = []
    with writer:
        c_odom = writer.add_connection(odom_topic, "nav_msgs/msg/Odometry", typestore=ts)
        c_imu = writer.add_connection(imu_topic, "sensor_msgs/msg/Imu",
                                      typestore=ts) if imu_topic else None
        cmd_type = "geometry_msgs/msg/TwistStamped" if stamped else "geometry_msgs/msg/Twist"
        c_cmd = writer.add_connection(cmd_topic, cmd_type, typestore=ts) if cmd_topic else None
        c_mission = writer.add_connection("/controller/mission", "std_msgs/msg/String",
                                          typestore=ts) if mission_yaml else None
        c_status = writer.add_connection("/controller/status", "std_msgs/msg/String",
                                         typestore=ts) if status else None
        for k in range(n):
            ns = t0_ns + int(round(t[k] * 1e9))
            stamp_ns = ns + (int(stamp_offsets_ns[k]) if stamp_offsets_ns is not None else 0)
            half = 0.5 * float(theta[k])
            q = T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(half), w=math.cos(half))
            lin = T["geometry_msgs/msg/Vector3"](x=float(v[k]), y=-x_icr * float(w[k]), z=0.0)
            ang = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=float(w[k]))
            odom = _odom_msg(ts, stamp_ns, float(x[k]), float(y[k]), q, lin, ang)
            events.append((ns, 0, c_odom, ts.serialize_cdr(odom, "nav_msgs/msg/Odometry")))
            if c_imu is not None:
                imu = _imu_msg(ts, ns, q, ang)
                events.append((ns + 1000, 1, c_imu, ts.serialize_cdr(imu, "sensor_msgs/msg/Imu")))
            if c_cmd is not None:
                cmd = _cmd_msg(ts, ns + 2000, float(v[k]), ang, stamped)
                events.append((ns + 2000, 2, c_cmd, ts.serialize_cdr(cmd, cmd_type)))
        events += _string_events(ts, t0_ns, c_mission, mission_yaml, c_status, status)
        events.sort(key=lambda e: (e[0], e[1]))
        for ns, _, conn, data in events:
            writer.write(conn, ns, data)
    return p


def write_simulation_bag(
    path: str | Path, traj: Trajectory, mission: Mission, *, law: str, params: ControlParams,
    tolerance: float, goal_tolerance: float, storage: str = "mcap", stamped: bool = True,
) -> Path:
    """``ssmr bag simulate``: a simulation of ``mission`` as a robot bag that evaluates on its
    own, with the mission and the controller status a node would have published (``running``
    with the settings at the start, ``succeeded`` at the end when it completed).
    """
    settings: dict[str, Any] = {f.name: getattr(params, f.name) for f in fields(ControlParams)}
    settings.update(tolerance=tolerance, goal_tolerance=goal_tolerance, use_imu_yaw=False)
    base = {"law": law, "mission": mission.name, "total": len(mission.waypoints),
            "params": settings}
    status = [(0.0, {**base, "state": "running", "index": 0, "reached": 0, "t": 0.0})]
    if traj.completed:
        status.append((float(traj.t[-1]) + 1e-4, {**base, "state": "succeeded",
                                                  "index": len(mission.waypoints) - 1,
                                                  "reached": traj.reached,
                                                  "t": float(traj.t[-1])}))
    return write_run_bag(path, traj.t, traj.x, traj.y, traj.theta, v=traj.v, w=traj.w,
                         x_icr=params.x_icr, mission_yaml=dump_mission(mission), status=status,
                         storage=storage, stamped=stamped)
