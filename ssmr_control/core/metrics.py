"""The paper's metrics (Section 5): Sigma, tau, gamma, Drift_max, and a few more.

All inputs are numpy arrays sampled along a run; nothing here knows how they were made
(simulation, DDS, or a bag).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import numbers
from typing import Sequence, SupportsFloat

import numpy as np

from ssmr_control.core._ops import ARRAY
from ssmr_control.core.model import wheel_speeds
from ssmr_control.core.transforms import Pose, target_frame_error

__all__ = [
    "fmt",
    "TAU_FRACTION",
    "sigma_series",
    "tau",
    "Gamma",
    "gamma",
    "drift_max",
    "delay",
    "path_length",
    "max_wheel_speed",
    "saturated_fraction",
    "finite_or_none",
]

#: tau is the first time Sigma falls to this fraction of Sigma_i (Section 5.2).
TAU_FRACTION = 0.03


def sigma_series(x: np.ndarray, y: np.ndarray, theta: np.ndarray, goal: Pose) -> np.ndarray:
    """Sigma(t) of a run against one target: ``sqrt(X~^2 + Y~^2 + theta~^2)``, eq. 10."""
    ex, ey, eth = target_frame_error(
        np.asarray(x, float), np.asarray(y, float), np.asarray(theta, float),
        goal.x, goal.y, goal.theta, ARRAY,
    )
    return np.sqrt(ex * ex + ey * ey + eth * eth)


def tau(t: np.ndarray, sigma: np.ndarray, fraction: float = TAU_FRACTION) -> float | None:
    """First time [s] after ``t[0]`` with ``Sigma <= fraction * Sigma_i``; None if never."""
    sigma = np.asarray(sigma, float)
    if sigma.size == 0:
        return None
    hit = np.flatnonzero(sigma <= fraction * sigma[0])
    if hit.size == 0:
        return None
    return float(t[hit[0]] - t[0])


@dataclass(frozen=True)
class Gamma:
    """Deviation between way-points and the achieved path (Section 5.3).

    The paper's ``gamma = |Sigma_waypoint - Sigma_path-nearest|`` is ambiguous; we report both
    readings:

    Attributes:
        pos: per way-point, the XY distance to the nearest path sample [m].
        pose: per way-point, the smallest full pose error Sigma over path samples [-].
    """

    pos: tuple[float, ...]
    pose: tuple[float, ...]

    @property
    def pos_max(self) -> float:
        """gamma_max in the position reading [m]."""
        return max(self.pos) if self.pos else math.nan


def gamma(x: np.ndarray, y: np.ndarray, theta: np.ndarray, waypoints: Sequence[Pose]) -> Gamma:
    """Per-way-point deviation of a path, in both readings (see :class:`Gamma`)."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    theta = np.asarray(theta, float)
    if x.size == 0:
        n = len(waypoints)
        return Gamma((math.nan,) * n, (math.nan,) * n)
    pos = []
    pose = []
    for w in waypoints:
        pos.append(float(np.min(np.hypot(x - w.x, y - w.y))))
        pose.append(float(np.min(sigma_series(x, y, theta, Pose(*w)))))
    return Gamma(tuple(pos), tuple(pose))


def _resample(xy: np.ndarray, max_points: int) -> np.ndarray:
    """Polyline ``xy`` (N, 2) thinned to at most ``max_points`` vertices evenly in arc length."""
    if len(xy) <= max_points:
        return xy
    seg = np.hypot(*np.diff(xy, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] == 0.0:
        return xy[:1]
    q = np.linspace(0.0, s[-1], max_points)
    return np.column_stack([np.interp(q, s, xy[:, 0]), np.interp(q, s, xy[:, 1])])


def _point_to_polyline(points: np.ndarray, line: np.ndarray, chunk: int = 512) -> np.ndarray:
    """Distance from each point (M, 2) to the polyline (N, 2)."""
    if len(line) == 1:
        return np.hypot(*(points - line[0]).T)
    a = line[:-1]
    d = line[1:] - a
    dd = np.maximum(np.einsum("ij,ij->i", d, d), 1e-300)
    out = np.empty(len(points))
    for i in range(0, len(points), chunk):
        p = points[i : i + chunk, None, :]
        u = np.clip(np.einsum("mnj,nj->mn", p - a, d) / dd, 0.0, 1.0)
        q = a + u[..., None] * d
        out[i : i + chunk] = np.min(np.hypot(*(p - q).transpose(2, 0, 1)), axis=1)
    return out


def drift_max(a_xy: np.ndarray, b_xy: np.ndarray, max_points: int = 2000) -> float:
    """Drift_max: the largest normal distance between two XY paths [m] (Section 5.2).

    Symmetric: the larger of the two directed maxima (a Hausdorff distance between the
    polylines). Each path is thinned to ``max_points`` vertices evenly spaced in arc length,
    which for paths of a few metres is millimetre spacing.
    """
    a = _resample(np.asarray(a_xy, float).reshape(-1, 2), max_points)
    b = _resample(np.asarray(b_xy, float).reshape(-1, 2), max_points)
    if len(a) == 0 or len(b) == 0:
        return math.nan
    return float(max(_point_to_polyline(a, b).max(), _point_to_polyline(b, a).max()))


def delay(
    t_a: np.ndarray, sigma_a: np.ndarray, t_b: np.ndarray, sigma_b: np.ndarray
) -> float | None:
    """Lag of run b behind run a [s], as the paper measures it: ``tau_b - tau_a``."""
    ta = tau(t_a, sigma_a)
    tb = tau(t_b, sigma_b)
    if ta is None or tb is None:
        return None
    return tb - ta


def path_length(x: np.ndarray, y: np.ndarray) -> float:
    """Length of the XY path [m]."""
    x = np.asarray(x, float)
    if x.size < 2:
        return 0.0
    return float(np.sum(np.hypot(np.diff(x), np.diff(np.asarray(y, float)))))


def max_wheel_speed(v: np.ndarray, w: np.ndarray, c: float) -> float:
    """Largest track speed over a run, ``max |v +- c w|`` (eq. 20) [m/s]."""
    v = np.asarray(v, float)
    if v.size == 0:
        return 0.0
    vl, vr = wheel_speeds(v, np.asarray(w, float), c)
    return float(max(np.max(np.abs(vl)), np.max(np.abs(vr))))


def saturated_fraction(
    v: np.ndarray, w: np.ndarray, c: float, v_max: float, rel: float = 1e-6
) -> float:
    """Fraction of command samples on the rhombus edge, ``|v| + c|w| >= v_max (1 - rel)``."""
    v = np.asarray(v, float)
    if v.size == 0:
        return 0.0
    return float(np.mean(np.abs(v) + c * np.abs(np.asarray(w, float)) >= v_max * (1.0 - rel)))


def finite_or_none(x: SupportsFloat | None) -> float | None:
    """A float for JSON: ``None`` for None, nan or inf."""
    if x is None:
        return None
    f = float(x)
    return f if math.isfinite(f) else None


def fmt(x: object, spec: str = ".4g", *, unit: str = "", missing: str = "-") -> str:
    """A metric as text for a table or a summary line: ``missing`` when it is None or not
    finite (never converged, no sample), a number in the format ``spec`` followed by ``unit``,
    anything else as ``str`` with ``unit``.
    """
    if isinstance(x, numbers.Real) and not isinstance(x, bool):
        return format(x, spec) + unit if math.isfinite(x) else missing
    return missing if x is None else f"{x}{unit}"
