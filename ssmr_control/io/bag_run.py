"""A recorded run from a bag: which topic is which, one read, one clock, the run window.

:func:`load_run` finds the odometry, IMU, command, status and mission topics (by name, or
by type when the default name is absent: a namespaced ``/tb3_0/odom`` or a TurtleBot3 bag
work unchanged), reads them in one pass, checks them, and returns a :class:`LoadedRun`
whose :class:`~ssmr_control.evaluation.run.RunData` feeds
:func:`~ssmr_control.evaluation.run.evaluate`.

Clocks. ``time_source="receive"`` (default) times every message by when the recorder
received it: one clock for all topics, even when the robot's clock is not synchronised
with the PC's (a TurtleBot3 over Wi-Fi). ``"header"`` uses the odometry's ``header.stamp``
(and the command's, for TwistStamped, and the status's own ``t``), which has no transport
jitter when all publishers share a clock.

The run window. The run starts at the controller's first ``running`` status and ends at
its first ``succeeded``/``failed`` after that; without a status (a bag from another
controller) it starts at the first command and ends at the last odometry sample.

Checks (each a :class:`~.bag.BagError`): an empty bag, a missing or empty odometry topic,
odometry header stamps that go backwards (the bag holds more than one run, or the clock
was reset), a mission in the bag that does not validate.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ssmr_control.core.heading import aligned_headings
from ssmr_control.core.params import ControlParams, ParamError
from ssmr_control.evaluation.run import RunData, hold
from ssmr_control.io.bag import (
    COMMAND_TYPES,
    IMU,
    ODOMETRY,
    POSE_STAMPED,
    STRING,
    Bag,
    BagError,
    ImuSeries,
    OdomSeries,
    PoseSeries,
    TextSeries,
    TwistSeries,
    check_monotonic,
)
from ssmr_control.io.mission import Mission, MissionError, mission_from_text

__all__ = [
    "DEFAULT_NAMES",
    "LoadedRun",
    "load_run",
    "select_topics",
    "params_from_status",
]

#: Default topic per role: what the controller and fake robot (or turtlebot3_node) use.
DEFAULT_NAMES = {
    "odom": "/odom",
    "imu": "/imu",
    "cmd": "/cmd_vel",
    "status": "/controller/status",
    "mission": "/controller/mission",
}
_ROLE_TYPES = {
    "odom": (ODOMETRY,),
    "imu": (IMU,),
    "cmd": COMMAND_TYPES,
    "status": (STRING,),
    "mission": (STRING,),
}
TERMINAL = ("succeeded", "failed")


@dataclass
class LoadedRun:
    """What a bag holds about one run."""

    path: Path
    run: RunData
    odom: OdomSeries | PoseSeries
    imu: ImuSeries | None
    cmd: TwistSeries | None
    mission: Mission | None
    status: list[tuple[float, dict[str, Any]]] = field(default_factory=list)
    storage: str = "mcap"
    bag_topics: dict[str, Any] = field(default_factory=dict)
    dropped_nonfinite: int = 0
    notes: list[str] = field(default_factory=list)

    @property
    def last_status(self) -> dict[str, Any] | None:
        return self.status[-1][1] if self.status else None


def select_topics(bag: Bag, given: dict[str, str | None],
                  use_imu_yaw: bool = False) -> dict[str, str | None]:
    """The topic for each role: the given name (must exist, with the right type), else the
    default name, else the only topic of the role's type, else None (odometry is required).

    A named odometry topic may be a ``geometry_msgs/PoseStamped`` ground truth (motion
    capture, the fake robot's ``ground_truth/pose``): the run is then that path, without the
    odometry's velocities. Unnamed, the pose source is always ``nav_msgs/Odometry``.
    """
    out: dict[str, str | None] = {}
    for role, types in _ROLE_TYPES.items():
        name = given.get(role)
        if name:
            # a named pose source may also be a ground truth (motion capture, a simulator)
            named = (*types, POSE_STAMPED) if role == "odom" else types
            out[role] = bag.resolve(name, named, what=f"{role} topic")
            continue
        default = DEFAULT_NAMES[role]
        if default in bag.topics and bag.topics[default].msgtype in types:
            out[role] = default
            continue
        cands = bag.find(types) if role in ("odom", "imu", "cmd") else []
        out[role] = cands[0] if len(cands) == 1 else None
        if role == "odom" and out[role] is None:
            why = "several odometry topics" if cands else "no nav_msgs/msg/Odometry topic"
            raise BagError(f"{bag.path}: {why}; name one with --odom-topic; the bag has: "
                           f"{bag.topics_text()}")
    if use_imu_yaw and out["imu"] is None:
        raise BagError(f"{bag.path}: --use-imu-yaw needs an IMU topic; name one with --imu-topic; "
                       f"the bag has: {bag.topics_text()}")
    return out


def params_from_status(status: dict[str, Any] | None) -> dict[str, Any]:
    """Controller settings found in a status JSON: ``law``, gains, tolerances (lenient).

    Reads ``status["params"]`` (a mapping) and falls back to top-level keys; only the names
    of :class:`~ssmr_control.core.params.ControlParams` fields plus ``law``, ``tolerance``,
    ``goal_tolerance``, ``use_imu_yaw``, ``control_rate`` and the IMU alignment's
    ``imu_yaw_tolerance`` and ``imu_yaw_time_constant`` are kept.
    """
    if not isinstance(status, dict):
        return {}
    names = {f.name for f in fields(ControlParams)} | {
        "law", "tolerance", "goal_tolerance", "use_imu_yaw", "control_rate",
        "imu_yaw_tolerance", "imu_yaw_time_constant"}
    src: dict[str, Any] = {}
    src.update({k: v for k, v in status.items() if k in names})
    inner = status.get("params")
    if isinstance(inner, dict):
        src.update({k: v for k, v in inner.items() if k in names})
    return src


def control_params(overrides: dict[str, Any], source: str = "") -> ControlParams:
    """:class:`ControlParams` from Table 1 defaults updated with ``overrides`` (numbers only)."""
    names = {f.name for f in fields(ControlParams)}
    kw: dict[str, Any] = {
        k: float(v)
        for k, v in overrides.items()
        if k in names and isinstance(v, (int, float)) and not isinstance(v, bool)
    }
    curve = overrides.get("chi_curve")
    if isinstance(curve, (list, tuple)) and curve:   # the status JSON's [[w, chi], ...]
        kw["chi_curve"] = tuple(tuple(point) for point in curve)
    try:
        return ControlParams(**kw)
    except ParamError as exc:
        raise BagError(f"{source}: controller parameters: {exc}") from None


def _parse_status(series: TextSeries, t: np.ndarray) -> list[tuple[float, dict[str, Any]]]:
    out = []
    for tk, text in zip(t, series.texts):
        try:
            d = json.loads(text)
        except ValueError:
            continue
        if isinstance(d, dict):
            out.append((float(tk), d))
    return out


def _window_from_status(
    status: list[tuple[float, dict[str, Any]]],
) -> tuple[float | None, float | None]:
    t_start = next((t for t, d in status if d.get("state") == "running"), None)
    if t_start is None:
        return None, None
    t_stop = next((t for t, d in status if t >= t_start and d.get("state") in TERMINAL), None)
    return t_start, t_stop


def _read_bag(
    path: str | Path, given: dict[str, str | None], use_imu_yaw: bool,
) -> tuple[dict[str, str | None], dict[str, Any], str, dict[str, Any]]:
    """The topic of each role, its decoded series (one read), the storage and the topics."""
    with Bag(path) as bag:
        bag.require_messages()
        roles = select_topics(bag, given, use_imu_yaw)
        wanted = [n for n in roles.values() if n]
        raw = bag.read_raw(wanted)
        series = {role: bag.decode(name, *raw[name]) for role, name in roles.items() if name}
        return roles, series, bag.storage, bag.topics


def _relative(ns: np.ndarray, origin: int) -> np.ndarray:
    """Nanosecond times as seconds since ``origin`` (the first odometry sample)."""
    return (np.asarray(ns, np.int64) - origin).astype(float) * 1e-9


def _check_odometry(p: Path, name: str | None, odom: OdomSeries | PoseSeries) -> None:
    """Odometry must hold messages whose receive times and header stamps do not go back."""
    if len(odom) == 0:
        raise BagError(f"{p}: odometry topic {name} has no messages")
    check_monotonic(odom.t_ns, f"{p}: {name} receive times")
    if odom.has_stamps:
        check_monotonic(odom.stamp_ns, f"{p}: {name} header stamps")


def _imu_heading(
    p: Path, name: str | None, imu: Any, odom: OdomSeries | PoseSeries, t: np.ndarray,
    header: bool, origin: int,
) -> np.ndarray:
    """``--use-imu-yaw``: the IMU heading held at the odometry times, aligned to the odometry
    heading as the controller aligns it (core.heading); the odometry's where it has none.
    """
    assert isinstance(imu, ImuSeries)
    if len(imu) == 0:
        raise BagError(f"{p}: --use-imu-yaw: IMU topic {name} has no messages")
    imu_ns = imu.stamp_ns if (header and imu.has_stamps) else imu.t_ns
    assert imu_ns is not None
    if header and imu.has_stamps:
        check_monotonic(imu_ns, f"{p}: {name} header stamps")
    yaw_imu = imu.yaw
    ok = np.isfinite(yaw_imu)
    t_imu = _relative(imu_ns, origin)
    held = hold(t, t_imu[ok], yaw_imu[ok], before=math.nan)
    offsets = aligned_headings(t, odom.yaw, t_imu[ok], yaw_imu[ok], rate_imu=imu.wz[ok])
    theta = np.arctan2(np.sin(held + offsets), np.cos(held + offsets))
    return np.where(np.isfinite(theta), theta, odom.yaw)


def _commands(cmd: Any, header: bool, origin: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The commands ``(t_cmd, v_cmd, w_cmd)`` in time order (empty without a command topic)."""
    if not (isinstance(cmd, TwistSeries) and len(cmd)):
        return np.zeros(0), np.zeros(0), np.zeros(0)
    cmd_ns = cmd.stamp_ns if (header and cmd.has_stamps) else cmd.t_ns
    assert cmd_ns is not None
    t_cmd = _relative(cmd_ns, origin)
    order = np.argsort(t_cmd, kind="stable")
    return t_cmd[order], cmd.vx[order], cmd.wz[order]


def _status_series(st: Any, header: bool, origin: int) -> list[tuple[float, dict[str, Any]]]:
    """The status JSONs with their times (by ``header``: the status's own ``t``)."""
    if not (isinstance(st, TextSeries) and len(st)):
        return []
    status = _parse_status(st, _relative(st.t_ns, origin))
    if header:  # the controller's own clock, as the odometry stamps (same machine)
        status = [
            (float(d["t"]) - origin * 1e-9, d) if isinstance(d.get("t"), (int, float))
            else (tk, d)
            for tk, d in status
        ]
    return status


def _recorded_mission(
    p: Path, name: str | None, ms: Any, t_start: float | None, origin: int, notes: list[str],
) -> Mission | None:
    """The mission last published before the run starts (the first one without a start)."""
    if not (isinstance(ms, TextSeries) and len(ms)):
        return None
    tm = _relative(ms.t_ns, origin)
    k = 0
    if t_start is not None:
        before = np.flatnonzero(tm <= t_start)
        k = int(before[-1]) if before.size else 0
    try:
        mission = mission_from_text(ms.texts[k], f"{p}:{name}")
    except MissionError as exc:
        raise BagError(f"the mission recorded in the bag is invalid: {exc}") from None
    if len(set(ms.texts)) > 1:
        notes.append(f"{name} holds {len(set(ms.texts))} different missions; "
                     f"using message {k}")
    return mission


def load_run(
    path: str | Path,
    *,
    odom_topic: str | None = None,
    imu_topic: str | None = None,
    cmd_topic: str | None = None,
    status_topic: str | None = None,
    mission_topic: str | None = None,
    use_imu_yaw: bool = False,
    time_source: str = "receive",
) -> LoadedRun:
    """Open the bag at ``path`` and return its run (see the module docstring)."""
    if time_source not in ("receive", "header"):
        raise BagError(f"unknown time source {time_source!r}; use receive or header")
    roles, series, storage, topics = _read_bag(
        path,
        {"odom": odom_topic, "imu": imu_topic, "cmd": cmd_topic, "status": status_topic,
         "mission": mission_topic},
        use_imu_yaw,
    )
    p = Path(path)
    odom = series["odom"]
    assert isinstance(odom, (OdomSeries, PoseSeries))
    _check_odometry(p, roles["odom"], odom)
    imu = series.get("imu")
    cmd = series.get("cmd")
    notes: list[str] = []

    # One clock, relative to the first odometry sample.
    header = time_source == "header" and odom.has_stamps
    if time_source == "header" and not odom.has_stamps:
        notes.append(f"{roles['odom']} has no header stamps: using receive times")
    odom_ns = odom.stamp_ns if header else odom.t_ns
    assert odom_ns is not None
    origin = int(odom_ns[0])

    t = _relative(odom_ns, origin)
    theta = odom.yaw
    if use_imu_yaw:
        theta = _imu_heading(p, roles["imu"], imu, odom, t, header, origin)
    finite = np.isfinite(odom.x) & np.isfinite(odom.y) & np.isfinite(theta)
    dropped = int(np.size(finite) - np.count_nonzero(finite))
    if not np.any(finite):
        raise BagError(f"{p}: every odometry sample on {roles['odom']} is non-finite")
    if dropped:
        notes.append(f"{dropped} non-finite odometry sample(s) ignored")

    t_cmd, v_cmd, w_cmd = _commands(cmd, header, origin)
    status = _status_series(series.get("status"), header, origin)
    t_start, t_stop = _window_from_status(status)
    if t_start is None and t_cmd.size:
        t_start = float(t_cmd[0])
    mission = _recorded_mission(p, roles["mission"], series.get("mission"), t_start, origin, notes)

    run = RunData(
        t=t[finite], x=odom.x[finite], y=odom.y[finite], theta=theta[finite],
        t_cmd=t_cmd, v_cmd=v_cmd, w_cmd=w_cmd, t_start=t_start, t_stop=t_stop,
        v_odom=odom.vx[finite] if isinstance(odom, OdomSeries) else None,
        w_odom=odom.wz[finite] if isinstance(odom, OdomSeries) else None, topics=dict(roles),
        t_origin_ns=origin, source=str(p),
    )
    return LoadedRun(
        path=p, run=run, odom=odom, imu=imu if isinstance(imu, ImuSeries) else None,
        cmd=cmd if isinstance(cmd, TwistSeries) else None, mission=mission, status=status,
        storage=storage, bag_topics=topics, dropped_nonfinite=dropped, notes=notes,
    )
