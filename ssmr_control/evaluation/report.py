"""What ``ssmr bringup`` makes of the samples received over DDS: the ``ssmr sim mission`` metrics.

No ROS here: :class:`RunRecord` holds plain tuples that :class:`~.monitor.Monitor` fills.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from ssmr_control.core.metrics import gamma, max_wheel_speed, path_length, sigma_series
from ssmr_control.core.transforms import Pose

__all__ = ["RunRecord", "RunSeries", "run_series", "run_metrics", "METRIC_KEYS", "TERMINAL"]

#: The keys of ``ssmr sim mission --json``, in order.
METRIC_KEYS = ("law", "mission", "reached", "total", "completed", "gamma_pos", "gamma_pose",
               "gamma_pos_max", "t_end", "path_length", "max_wheel_speed")
TERMINAL = ("succeeded", "failed")


@dataclass
class RunRecord:
    """Samples received, each with its time [s] (header stamp, or the status's own ``t``)."""

    odom: list[tuple[float, float, float, float]] = field(default_factory=list)   # t, x, y, theta
    cmd: list[tuple[float, float, float]] = field(default_factory=list)           # t, v, w
    status: list[dict[str, Any]] = field(default_factory=list)

    @property
    def last_status(self) -> dict[str, Any] | None:
        return self.status[-1] if self.status else None

    def t_running(self) -> float | None:
        """Controller time when the mission started running."""
        for s in self.status:
            if s.get("state") == "running":
                return float(s["t"])
        return None

    def t_terminal(self) -> float | None:
        for s in self.status:
            if s.get("state") in TERMINAL:
                return float(s["t"])
        return None


def _window(rows: Sequence[tuple[float, ...]], t0: float | None, t1: float | None) -> np.ndarray:
    a = np.asarray(rows, float).reshape(-1, len(rows[0]) if rows else 1)
    if a.size == 0:
        return a
    keep = np.ones(len(a), bool)
    if t0 is not None:
        keep &= a[:, 0] >= t0
    if t1 is not None:
        keep &= a[:, 0] <= t1
    return a[keep]


def hold(t_samples: np.ndarray, t_values: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Zero-order hold of ``values`` (given at ``t_values``) onto ``t_samples``; 0 before the first."""
    if len(t_values) == 0:
        return np.zeros(len(t_samples))
    i = np.searchsorted(t_values, t_samples, side="right") - 1
    out = np.where(i >= 0, values[np.clip(i, 0, None)], 0.0)
    return out


@dataclass(frozen=True)
class RunSeries:
    """Aligned series of one run, on the odometry samples: for plots."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    v: np.ndarray
    w: np.ndarray
    sigma: np.ndarray


def run_series(rec: RunRecord, waypoints: Sequence[Pose]) -> RunSeries:
    """Odometry between start and end, with the command and Sigma (to the active way-point)."""
    t0, t1 = rec.t_running(), rec.t_terminal()
    od = _window(rec.odom, t0, t1)
    cm = _window(rec.cmd, t0, t1)
    if od.size == 0:
        e = np.zeros(0)
        return RunSeries(e, e, e, e, e, e, e)
    t = od[:, 0]
    v = hold(t, cm[:, 0], cm[:, 1]) if cm.size else np.zeros(len(t))
    w = hold(t, cm[:, 0], cm[:, 2]) if cm.size else np.zeros(len(t))
    st = [(float(s["t"]), int(s.get("index", 0))) for s in rec.status if "t" in s]
    st.sort()
    idx = hold(t, np.array([a for a, _ in st]), np.array([b for _, b in st], float)).astype(int)
    sigma = np.empty(len(t))
    for k in np.unique(idx):
        m = idx == k
        wp = waypoints[min(max(int(k), 0), len(waypoints) - 1)]
        sigma[m] = sigma_series(od[m, 1], od[m, 2], od[m, 3], Pose(*wp))
    return RunSeries(t - (t0 if t0 is not None else t[0]), od[:, 1], od[:, 2], od[:, 3], v, w, sigma)


def run_metrics(rec: RunRecord, *, law: str, mission: str, waypoints: Sequence[Pose], c: float) -> dict[str, Any]:
    """The ``ssmr sim mission`` metrics from what was received over DDS.

    - ``reached``, ``total``, ``completed``: from the controller's last status;
    - ``gamma_*``, ``path_length``: from odometry between start and end (metrics of Section 5.3);
    - ``t_end``: controller time from ``running`` to ``succeeded``/``failed`` [s] (or to the
      last odometry if the run timed out);
    - ``max_wheel_speed``: ``max |v +- c w|`` over the cmd_vel received (eq. 20) [m/s].
    """
    last = rec.last_status or {}
    t0, t1 = rec.t_running(), rec.t_terminal()
    od = _window(rec.odom, t0, t1)
    cm = _window(rec.cmd, t0, t1)
    if od.size:
        g = gamma(od[:, 1], od[:, 2], od[:, 3], waypoints)
        plen = path_length(od[:, 1], od[:, 2])
    else:
        g = gamma(np.zeros(0), np.zeros(0), np.zeros(0), waypoints)
        plen = 0.0
    if t0 is None:
        t_end = 0.0
    elif t1 is not None:
        t_end = t1 - t0
    else:
        t_end = float(od[-1, 0] - t0) if od.size else 0.0
    mws = max_wheel_speed(cm[:, 1], cm[:, 2], c) if cm.size else 0.0

    def clean(x: float) -> float | None:
        return float(x) if math.isfinite(x) else None

    return {
        "law": law, "mission": mission,
        "reached": int(last.get("reached", 0)), "total": int(last.get("total", len(waypoints))),
        "completed": last.get("state") == "succeeded",
        "gamma_pos": [clean(v) for v in g.pos], "gamma_pose": [clean(v) for v in g.pose],
        "gamma_pos_max": clean(g.pos_max), "t_end": float(t_end), "path_length": float(plen),
        "max_wheel_speed": float(mws),
    }
