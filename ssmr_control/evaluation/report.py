"""What ``ssmr bringup`` makes of the samples received over DDS: the ``ssmr sim mission`` metrics.

No ROS here: :class:`RunRecord` holds plain tuples that
:class:`~ssmr_control.ros.monitor.Monitor` fills.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from ssmr_control.core.metrics import sigma_series
from ssmr_control.core.params import ControlParams
from ssmr_control.core.transforms import Pose
from ssmr_control.evaluation.run import (
    MISSION_KEYS,
    EvaluationError,
    RunData,
    evaluate,
    hold,
)

__all__ = ["RunRecord", "RunSeries", "run_series", "run_metrics", "METRIC_KEYS", "TERMINAL"]

#: The keys of ``ssmr sim mission --json``, in order.
METRIC_KEYS = MISSION_KEYS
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
    t_rel = t - (t0 if t0 is not None else t[0])
    return RunSeries(t_rel, od[:, 1], od[:, 2], od[:, 3], v, w, sigma)


def run_metrics(rec: RunRecord, *, law: str, mission: str, waypoints: Sequence[Pose],
                c: float) -> dict[str, Any]:
    """The ``ssmr sim mission`` metrics of a run received over DDS, through the one
    evaluation path (:meth:`RunData.from_record` -> :func:`evaluate`).

    - ``reached``, ``total``, ``completed``: from the controller's last status;
    - ``gamma_*``, ``path_length``: from odometry between start and end (Section 5.3);
    - ``t_end``: from ``running`` to ``succeeded``/``failed`` [s] (or the last odometry);
    - ``max_wheel_speed``: ``max |v +- c w|`` over the cmd_vel received (eq. 20) [m/s].
    """
    empty = {"law": law, "mission": mission, "reached": 0, "total": len(waypoints),
             "completed": False, "gamma_pos": [None] * len(waypoints),
             "gamma_pose": [None] * len(waypoints), "gamma_pos_max": None, "t_end": 0.0,
             "path_length": 0.0, "max_wheel_speed": 0.0}
    try:
        ev = evaluate(RunData.from_record(rec, len(waypoints)), waypoints,
                      params=ControlParams(c=c), settle=0.0)
    except EvaluationError:
        return empty
    return ev.mission_dict(law, mission)
