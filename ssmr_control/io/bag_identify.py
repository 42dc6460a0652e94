"""A calibration bag as the time series :func:`~ssmr_control.evaluation.identify.identify` needs.

:func:`load_bag_data` reads the wheel speeds (``joint_states``), the IMU yaw rate and, when
asked, the ground-truth poses in one pass, on one clock (the header stamps when every topic
has them, else the receive times); :func:`identify_bag` runs the identification on them and
names the bag in its errors. ``ssmr identify`` is these two calls.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ssmr_control.evaluation.identify import (
    DEFAULT_WHEEL_RADIUS,
    DEFAULT_WHEEL_SEPARATION,
    Identification,
    IdentifyError,
    IdentifyOptions,
    identify,
    wheel_speeds_from_joints,
)
from ssmr_control.io.bag import (
    IMU,
    JOINT_STATE,
    ODOMETRY,
    POSE_STAMPED,
    Bag,
    BagError,
    ImuSeries,
    JointStateSeries,
    OdomSeries,
    PoseSeries,
)

__all__ = ["BagData", "load_bag_data", "identify_bag"]


@dataclass
class BagData:
    """The time series ``identify`` needs, read from a bag (times [s] from a common origin).

    Attributes:
        t_wheels, v_left, v_right: wheel speeds [m/s] at their times [s].
        t_imu, yaw_rate: the IMU yaw rate [rad/s] at its times [s].
        poses: the ground truth ``(t [s], x [m], y [m], yaw [rad])``, or None.
        notes: what the loader chose or noticed, for the user.
    """

    t_wheels: np.ndarray = field(default_factory=lambda: np.zeros(0))
    v_left: np.ndarray = field(default_factory=lambda: np.zeros(0))
    v_right: np.ndarray = field(default_factory=lambda: np.zeros(0))
    t_imu: np.ndarray = field(default_factory=lambda: np.zeros(0))
    yaw_rate: np.ndarray = field(default_factory=lambda: np.zeros(0))
    poses: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
    notes: list[str] = field(default_factory=list)


def _velocity_from_positions(t: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """Joint velocities [rad/s] by central differences of the positions (``n x joints``)."""
    return np.gradient(pos, t, axis=0) if t.size >= 2 else np.full_like(pos, np.nan)


def _resolve_topics(
    bag: Bag, bag_path: Path, joint_states: str, imu: str, ground_truth: str | None,
) -> dict[str, str]:
    """The topic of ``joint_states``, ``imu`` and (when asked) ``ground_truth`` in ``bag``.

    Raises:
        IdentifyError: a topic is missing (all missing ones named at once) or has no messages.
    """
    missing: list[str] = []
    names: dict[str, str] = {}
    wanted: list[tuple[str, str, tuple[str, ...], str, str]] = [
        ("joint_states", joint_states, (JOINT_STATE,), "--joint-states", "wheel speeds"),
        ("imu", imu, (IMU,), "--imu", "the yaw rate"),
    ]
    if ground_truth:
        wanted.append(("ground_truth", ground_truth, (POSE_STAMPED, ODOMETRY),
                       "--ground-truth", "the ground-truth poses for x_icr"))
    for key, name, types, flag, why in wanted:
        try:
            names[key] = bag.resolve(name, types, what=f"{key} topic")
        except BagError as exc:
            text = str(exc).split(": ", 1)[1].split("; it has:")[0]
            missing.append(f"{text} ({' or '.join(types)}, for {why}; set {flag})")
    if missing:
        raise IdentifyError(
            f"{bag_path}: " + "; ".join(missing) + f"; the bag has: {bag.topics_text()}")
    for key, name in names.items():
        if bag.topics[name].count == 0:
            raise IdentifyError(f"{bag_path}: {key} topic {name} has no messages")
    return names


def _wheel_speeds(
    js: JointStateSeries, t: np.ndarray, wheel_radius: float, notes: list[str],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t, v_left, v_right)`` of the finite wheel speeds: the joint velocities, or the
    differentiated positions when the joints carry none (noted in ``notes``).
    """
    vel = js.velocity
    if vel.size == 0 or not np.isfinite(vel).any():
        vel = _velocity_from_positions(t, js.position)
        notes.append(
            "joint_states carries no velocities: wheel speeds from differentiated positions")
    vl, vr = wheel_speeds_from_joints(js.names, vel, wheel_radius)
    ok = np.isfinite(vl) & np.isfinite(vr)
    return t[ok], vl[ok], vr[ok]


def load_bag_data(
    bag_path: Path,
    *,
    joint_states: str = "/joint_states",
    imu: str = "/imu",
    ground_truth: str | None = None,
    wheel_radius: float = DEFAULT_WHEEL_RADIUS,
) -> BagData:
    """Read wheel speeds, the IMU yaw rate and the ground-truth poses from a bag.

    Raises:
        IdentifyError: a topic is missing (all missing ones named at once), has no messages,
            or its joints are not recognisable.
        BagError: the bag cannot be read.
    """
    out = BagData()
    with Bag(bag_path) as bag:
        bag.require_messages()
        names = _resolve_topics(bag, bag_path, joint_states, imu, ground_truth)
        raw = bag.read_raw(names.values())
        series = {key: bag.decode(name, *raw[name]) for key, name in names.items()}
        if not ground_truth:
            hint = [n for n, i in bag.topics.items()
                    if i.msgtype == POSE_STAMPED or "ground_truth" in n]
            if hint:
                out.notes.append(f"the bag has {', '.join(hint)}: pass --ground-truth {hint[0]} "
                                 "to identify x_icr")
    source = "header" if all(s.has_stamps for s in series.values()) else "receive"
    if source == "receive":
        out.notes.append("some topics carry no header stamps: receive times used for all")
    times = {k: s.times_ns(source) for k, s in series.items()}
    t0 = min(int(v[0]) for v in times.values() if v.size)
    sec = {k: (v - t0).astype(float) * 1e-9 for k, v in times.items()}
    js, imu_s, gt_s = series["joint_states"], series["imu"], series.get("ground_truth")
    assert isinstance(js, JointStateSeries) and isinstance(imu_s, ImuSeries)
    out.t_wheels, out.v_left, out.v_right = _wheel_speeds(js, sec["joint_states"], wheel_radius,
                                                          out.notes)
    out.t_imu, out.yaw_rate = sec["imu"], np.asarray(imu_s.wz, float)
    if gt_s is not None:
        assert isinstance(gt_s, (PoseSeries, OdomSeries))
        x, y, yaw = (np.asarray(a, float) for a in (gt_s.x, gt_s.y, gt_s.yaw))
        out.poses = (sec["ground_truth"], x, y, yaw)
    return out


def identify_bag(
    data: BagData,
    bag_path: Path,
    *,
    wheel_separation: float = DEFAULT_WHEEL_SEPARATION,
    options: IdentifyOptions | None = None,
) -> Identification:
    """:func:`~ssmr_control.evaluation.identify.identify` on the data :func:`load_bag_data`
    read from ``bag_path`` (named in the errors); the loader's notes are prepended to the
    result's.
    """
    try:
        result = identify(data.t_wheels, data.v_left, data.v_right, data.t_imu, data.yaw_rate,
                          data.poses, wheel_separation=wheel_separation, options=options)
    except IdentifyError as exc:
        raise IdentifyError(f"{bag_path}: {exc}") from None
    result.notes[:0] = data.notes
    return result
