"""Metrics of the controller benchmark: how close a run comes to the physical limit
(:func:`ssmr_control.evaluation.controllers.t_star`, at the point the law regulates), how
straight, smooth and steady it is near the goal, and whether it stayed in the rhombus.

Every function takes plain arrays (one sample per control step) and knows nothing of how
they were made. numpy only.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Sequence

import numpy as np

from ssmr_control.core.metrics import gamma, path_length, saturated_fraction
from ssmr_control.core.transforms import Pose, pose_distance
from ssmr_control.evaluation.controllers import _legs, regulated_x_icr, t_star

__all__ = [
    "HUNTING_RADIUS",
    "regulated_point",
    "straight_line_length",
    "hunting",
    "mean_abs_dw_dt",
    "rhombus_violations",
    "CellMetrics",
    "cell_metrics",
]

#: Hunting counts yaw-rate sign changes while the COG is within this distance of the goal [m].
HUNTING_RADIUS = 0.1
#: Yaw rates below this are "zero" for the sign-change count [rad/s].
W_EPS = 1e-9


def regulated_point(x: Any, y: Any, theta: Any, offset: float) -> tuple[np.ndarray, np.ndarray]:
    """The point ``offset`` [m] ahead of the COG on the body axis, ``COG + offset (cos, sin)``."""
    th = np.asarray(theta, float)
    return (np.asarray(x, float) + offset * np.cos(th), np.asarray(y, float) + offset * np.sin(th))


def straight_line_length(start: Pose, waypoints: Sequence[Pose], offset: float) -> float:
    """Sum of the legs' straight-line lengths between regulated points [m]."""
    return _legs(start, waypoints, offset)[0]


def hunting(x: Any, y: Any, w: Any, goal: Pose, radius: float = HUNTING_RADIUS) -> int:
    """Number of sign changes of the yaw rate ``w`` among the samples within ``radius`` [m]
    of the goal position (COG). Zero yaw rates (``|w| <= 1e-9``) are skipped, so a stop
    between two turns the same way is no change; samples outside the disc break the chain
    (a pass far away and a return are not compared).
    """
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    w = np.asarray(w, float)
    near = np.hypot(x - goal.x, y - goal.y) <= radius
    count = 0
    last = 0.0
    for inside, wk in zip(near, w):
        if not inside:
            last = 0.0
            continue
        if abs(wk) <= W_EPS:
            continue
        s = 1.0 if wk > 0.0 else -1.0
        if last != 0.0 and s != last:
            count += 1
        last = s
    return count


def mean_abs_dw_dt(t: Any, w: Any) -> float:
    """Mean of ``|dw/dt|`` between consecutive samples [rad/s^2]: 0 for a constant yaw rate."""
    t = np.asarray(t, float)
    w = np.asarray(w, float)
    if t.size < 2:
        return 0.0
    dt = np.diff(t)
    ok = dt > 0.0
    if not ok.any():
        return 0.0
    return float(np.mean(np.abs(np.diff(w))[ok] / dt[ok]))


def rhombus_violations(v: Any, w: Any, c: float, v_max: float, rel: float = 1e-9) -> int:
    """Samples with ``|v| + c |w| > v_max (1 + rel)``: commands outside Algorithm 2's rhombus."""
    v = np.asarray(v, float)
    w = np.asarray(w, float)
    return int(np.count_nonzero(np.abs(v) + c * np.abs(w) > v_max * (1.0 + rel)))


@dataclass(frozen=True)
class CellMetrics:
    """The numbers of one benchmark cell (a law on a scenario on a plant).

    Attributes:
        completed: the mission succeeded before the time limit.
        t_end: time of the last sample [s] (success, or the limit).
        t_star: the lower bound of :func:`t_star` [s].
        t_ratio: ``t_end / t_star`` [-].
        final_sigma: Sigma of the true final pose to the last way-point (eq. 10) [-].
        gamma_pos_max: largest distance of a way-point to the path, Section 5.3 [m].
        path_ratio: regulated point's path length over the straight-line length [-].
        hunting: yaw-rate sign changes within :data:`HUNTING_RADIUS` of the goal [-].
        saturated_fraction: share of commands on the rhombus edge [-].
        mean_abs_dw_dt: smoothness, mean ``|dw/dt|`` [rad/s^2].
        rhombus_violations: commands outside the rhombus [-].
        step_p50_us, step_p99_us: compute time of one control step [µs] (nan if not timed).
    """

    completed: bool
    t_end: float
    t_star: float
    t_ratio: float
    final_sigma: float
    gamma_pos_max: float
    path_ratio: float
    hunting: int
    saturated_fraction: float
    mean_abs_dw_dt: float
    rhombus_violations: int
    step_p50_us: float
    step_p99_us: float

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


def cell_metrics(
    *,
    law: str,
    t: Any,
    x: Any,
    y: Any,
    theta: Any,
    v: Any,
    w: Any,
    start: Pose,
    waypoints: Sequence[Pose],
    completed: bool,
    x_icr: float,
    c: float,
    v_max: float,
    step_us: Any = (),
) -> CellMetrics:
    """All the metrics of one run; each is computed whether or not the run completed.

    ``x, y, theta`` is the true COG path, ``v, w`` the commands sent (``w`` as the robot's
    yaw rate: for a controller with ``chi != 1`` pass ``c`` as the rhombus' effective half
    track), ``step_us`` the measured compute time of each control step [µs].
    """
    t = np.asarray(t, float)
    x, y, theta = (np.asarray(a, float) for a in (x, y, theta))
    v, w = np.asarray(v, float), np.asarray(w, float)
    off = regulated_x_icr(law, x_icr)
    ts = t_star(start, waypoints, c, v_max, off)
    t_end = float(t[-1] - t[0]) if t.size else 0.0
    goal = Pose(*waypoints[-1])
    final = (
        pose_distance(Pose(float(x[-1]), float(y[-1]), float(theta[-1])), goal)
        if x.size
        else math.nan
    )
    px, py = regulated_point(x, y, theta, off)
    line = straight_line_length(start, waypoints, off)
    plen = path_length(px, py)
    steps = np.asarray(step_us, float)
    return CellMetrics(
        completed=bool(completed),
        t_end=t_end,
        t_star=ts,
        t_ratio=t_end / ts if ts > 0.0 else math.nan,
        final_sigma=float(final),
        gamma_pos_max=gamma(x, y, theta, waypoints).pos_max,
        path_ratio=plen / line if line > 0.0 else math.nan,
        hunting=hunting(x, y, w, goal),
        saturated_fraction=saturated_fraction(v, w, c, v_max),
        mean_abs_dw_dt=mean_abs_dw_dt(t, w),
        rhombus_violations=rhombus_violations(v, w, c, v_max),
        step_p50_us=float(np.percentile(steps, 50)) if steps.size else math.nan,
        step_p99_us=float(np.percentile(steps, 99)) if steps.size else math.nan,
    )
