"""Offline replay: feed a bag's odometry (and IMU yaw) through the controller core again.

This is a regression check: *does the controller still compute what it sent?* For every
command recorded in the run window, the follower (Algorithm 1 with the law and Algorithm 2,
:class:`~ssmr_control.core.follower.WaypointFollower`) is stepped with the pose the
controller had at that moment, and the recomputed ``(v, w)`` is compared with the recorded
one.

Which pose did the controller have? The controller ticks on a timer and uses the latest
odometry (and IMU yaw, when fresh) it has received. The bag holds the same messages, but
timed by the recorder, a different process: a message the controller had just received may
reach the recorder a little after the command it produced. And a controller whose
CPU is busy uses an older sample than the latest. So for each command the candidates are the
last odometry sample received before the command, the five before it and the one after
(:data:`NEIGHBOURS`), each with the IMU samples around it; the follower state advances with
the candidate that reproduces the command best. A candidate set this small cannot
fake a match at the tolerance used (:data:`DEFAULT_TOLERANCE`): a wrong law, gain or
mission misses by orders of magnitude more.

A recorded zero before the first odometry sample, or while the controller's status said
it was waiting for odometry, stale, paused or idle, is expected and counted apart.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
import math
from typing import Any, Sequence

import numpy as np

from ssmr_control.core.follower import WaypointFollower
from ssmr_control.core.heading import (
    DEFAULT_IMU_YAW_TIME_CONSTANT,
    DEFAULT_IMU_YAW_TOLERANCE,
    aligned_headings,
)
from ssmr_control.core.laws import make_law
from ssmr_control.core.params import ControlParams
from ssmr_control.core.transforms import Pose, wrap_angle
from ssmr_control.io.bag_run import LoadedRun

__all__ = ["DEFAULT_TOLERANCE", "ReplayResult", "replay_offline"]

#: Largest |recomputed - recorded| accepted on v [m/s] and w [rad/s]. The commands are
#: float64 from the same arithmetic, so a correct replay differs by rounding only (~1e-16).
DEFAULT_TOLERANCE = 1e-6
#: Odometry candidates around the last one received before each command, most likely first:
#: the controller may have used an older sample (it lags when its CPU is busy; seen here
#: up to 3 periods under load) or one the recorder received just after the command.
NEIGHBOURS = (0, -1, 1, -2, -3, -4, -5)
#: IMU candidates around the last one received before the pose's time.
IMU_NEIGHBOURS = (0, -1, 1, -2, -3, -4, -5)
#: A status published this soon after a command [s] belongs to the same control tick.
STATUS_SLACK = 0.25


@dataclass
class ReplayResult:
    """The comparison of recomputed and recorded commands."""

    law: str
    use_imu_yaw: bool
    tolerance: float
    t: np.ndarray
    v_rec: np.ndarray
    w_rec: np.ndarray
    v_new: np.ndarray
    w_new: np.ndarray
    expected_zero: np.ndarray
    params: ControlParams = field(default_factory=ControlParams)
    mission: str = ""

    @property
    def n(self) -> int:
        return int(self.t.size)

    @property
    def dv(self) -> np.ndarray:
        """|recomputed - recorded| on v [m/s]; inf where nothing could be recomputed."""
        d = np.abs(self.v_new - self.v_rec)
        return np.where(np.isfinite(d), d, np.inf)

    @property
    def dw(self) -> np.ndarray:
        """|recomputed - recorded| on w [rad/s]; inf where nothing could be recomputed."""
        d = np.abs(self.w_new - self.w_rec)
        return np.where(np.isfinite(d), d, np.inf)

    @property
    def compared(self) -> np.ndarray:
        """Commands that count: those not explained as a held zero."""
        return ~self.expected_zero

    @property
    def max_dv(self) -> float:
        m = self.compared
        return float(self.dv[m].max()) if np.any(m) else 0.0

    @property
    def max_dw(self) -> float:
        m = self.compared
        return float(self.dw[m].max()) if np.any(m) else 0.0

    @property
    def max_diff(self) -> float:
        return max(self.max_dv, self.max_dw)

    @property
    def mismatches(self) -> int:
        m = self.compared
        return int(np.count_nonzero((np.maximum(self.dv, self.dw) > self.tolerance) & m))

    @property
    def passed(self) -> bool:
        return self.n > 0 and self.mismatches == 0

    def first_mismatch(self) -> dict[str, float] | None:
        bad = np.flatnonzero((np.maximum(self.dv, self.dw) > self.tolerance) & self.compared)
        if bad.size == 0:
            return None
        k = int(bad[0])
        return {"index": k, "t": float(self.t[k]), "v_recorded": float(self.v_rec[k]),
                "w_recorded": float(self.w_rec[k]), "v_replayed": float(self.v_new[k]),
                "w_replayed": float(self.w_new[k])}

    def as_dict(self) -> dict[str, Any]:
        return {
            "law": self.law, "mission": self.mission, "use_imu_yaw": self.use_imu_yaw,
            "commands": self.n, "compared": int(np.count_nonzero(self.compared)),
            "held_zero": int(np.count_nonzero(self.expected_zero)),
            "max_dv": self.max_dv, "max_dw": self.max_dw, "max_diff": self.max_diff,
            "tolerance": self.tolerance, "mismatches": self.mismatches, "passed": self.passed,
            "first_mismatch": self.first_mismatch(),
        }


def _holding(d: dict[str, Any]) -> bool:
    """True when this status says the controller was holding zero rather than following."""
    reason = str(d.get("reason", ""))
    return (bool(d.get("stale")) or d.get("state") in ("paused", "idle", "failed")
            or reason.startswith("waiting"))


def _expected_zero(t_cmd: np.ndarray,
                   status: Sequence[tuple[float, dict[str, Any]]]) -> np.ndarray:
    """Commands sent while the status in effect (the last one before, or one published up to
    :data:`STATUS_SLACK` after, in the same control tick) says the controller held zero.
    """
    out = np.zeros(t_cmd.size, dtype=bool)
    if not status:
        return out
    t_st = np.array([t for t, _ in status])
    hold = np.array([_holding(d) for _, d in status])
    before = np.searchsorted(t_st, t_cmd, side="right") - 1
    out |= (before >= 0) & hold[np.clip(before, 0, None)]
    after = before + 1
    ok = after < t_st.size
    nxt = np.clip(after, 0, t_st.size - 1)
    out |= ok & (t_st[nxt] - t_cmd <= STATUS_SLACK) & hold[nxt]
    return out


@dataclass
class _Candidates:
    """The poses the controller may have had: the odometry samples (receive times ``t_od``,
    relative to the run's origin), each with the IMU yaws around it and the controller's
    IMU-to-odometry heading offset after it.
    """

    t_od: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    offsets: np.ndarray
    t_imu: np.ndarray
    yaw_imu: np.ndarray
    odom_timeout: float

    def imu_yaws(self, t_ref: float) -> list[float | None]:
        """The fresh IMU yaws around ``t_ref``; None stands for the odometry heading."""
        t_imu, yaw_imu, odom_timeout = self.t_imu, self.yaw_imu, self.odom_timeout
        if t_imu.size == 0:
            return [None]
        m = int(np.searchsorted(t_imu, t_ref, side="right")) - 1
        out: list[float | None] = []
        for d in IMU_NEIGHBOURS:
            i = m + d
            fresh = (0 <= i < t_imu.size and math.isfinite(yaw_imu[i])
                     and abs(t_ref - t_imu[i]) <= odom_timeout)
            if fresh:
                out.append(float(yaw_imu[i]))
        # The controller falls back to the odometry heading while it has no fresh IMU sample:
        # at the start (the first IMU sample may reach it just after this command) or when stale.
        if m < 1 or t_ref - t_imu[max(m, 0)] > odom_timeout:
            out.append(None)
        return out or [None]

    def best_step(
        self, follower: WaypointFollower, tc: float, v_rec: float, w_rec: float,
    ) -> tuple[float, Any, float, float] | None:
        """Step a copy of ``follower`` with each candidate pose for the command recorded at
        ``tc``: ``(error, stepped follower, v, w)`` of the closest, None without a candidate.
        """
        j = int(np.searchsorted(self.t_od, tc, side="right")) - 1
        ox, oy, oyaw, offsets = self.x, self.y, self.yaw, self.offsets
        best: tuple[float, Any, float, float] | None = None
        for d in NEIGHBOURS:
            i = j + d
            if not 0 <= i < self.t_od.size or not (math.isfinite(ox[i]) and math.isfinite(oy[i])):
                continue
            for yaw in self.imu_yaws(max(tc, float(self.t_od[i]))):
                aligned = yaw is not None and math.isfinite(offsets[i])
                th = wrap_angle(yaw + float(offsets[i])) if aligned else float(oyaw[i])
                trial = copy.copy(follower)
                out = trial.step(Pose(float(ox[i]), float(oy[i]), th))
                err = max(abs(out.command.v - v_rec), abs(out.command.w - w_rec))
                if best is None or err < best[0]:
                    best = (err, trial, out.command.v, out.command.w)
                if err == 0.0:
                    break
            if best is not None and best[0] == 0.0:
                break
        return best


def _candidates(
    loaded: LoadedRun, use_imu_yaw: bool, odom_timeout: float, imu_yaw_tolerance: float,
    imu_yaw_time_constant: float,
) -> _Candidates:
    """The odometry and (with ``use_imu_yaw``) IMU samples of ``loaded`` as candidates."""
    odom = loaded.odom
    t0_ns = loaded.run.t_origin_ns
    t_od = (odom.t_ns - t0_ns) * 1e-9
    imu = loaded.imu
    if use_imu_yaw and imu is not None and len(imu):
        t_imu = (imu.t_ns - t0_ns) * 1e-9
        yaw_imu = imu.yaw
    else:
        t_imu = np.zeros(0)
        yaw_imu = np.zeros(0)
    # The controller's IMU-to-odometry offset after each odometry sample (NaN before the first):
    # paired by header stamps, with the IMU's yaw rate, as the controller pairs them.
    stamps = (imu is not None and t_imu.size > 0 and odom.has_stamps and imu.has_stamps)
    offsets = aligned_headings(
        t_od, odom.yaw, t_imu, yaw_imu, tolerance=imu_yaw_tolerance,
        time_constant=imu_yaw_time_constant,
        stamp_odom=(odom.stamp_ns - t0_ns) * 1e-9 if stamps else None,
        stamp_imu=(imu.stamp_ns - t0_ns) * 1e-9 if stamps and imu is not None else None,
        rate_imu=imu.wz if imu is not None and t_imu.size else None)
    return _Candidates(t_od=t_od, x=odom.x, y=odom.y, yaw=odom.yaw, offsets=offsets,
                       t_imu=t_imu, yaw_imu=yaw_imu, odom_timeout=odom_timeout)


def replay_offline(
    loaded: LoadedRun,
    waypoints: Sequence[Pose],
    *,
    law: str,
    params: ControlParams,
    tolerance: float = 0.1,
    goal_tolerance: float = 1e-3,
    use_imu_yaw: bool = False,
    odom_timeout: float = 0.5,
    max_diff: float = DEFAULT_TOLERANCE,
    mission_name: str = "",
    imu_yaw_tolerance: float = DEFAULT_IMU_YAW_TOLERANCE,
    imu_yaw_time_constant: float = DEFAULT_IMU_YAW_TIME_CONSTANT,
) -> ReplayResult:
    """Recompute every command of the run window and compare (see the module docstring).

    Times are the recorder's receive times (``loaded`` must come from
    :func:`~.bag_run.load_run` with ``time_source="receive"``). With ``use_imu_yaw`` the IMU
    heading is aligned to the odometry's as the controller aligns it
    (:func:`~ssmr_control.core.heading.aligned_headings`, with the recorded
    ``imu_yaw_tolerance`` and ``imu_yaw_time_constant``).
    """
    run = loaded.run
    cands = _candidates(loaded, use_imu_yaw, odom_timeout, imu_yaw_tolerance,
                        imu_yaw_time_constant)
    t_od = cands.t_od
    t_start = run.t_start if run.t_start is not None else float(t_od[0])
    keep = run.t_cmd >= t_start - 1e-9
    t_cmd, v_rec, w_rec = run.t_cmd[keep], run.v_cmd[keep], run.w_cmd[keep]

    follower = WaypointFollower(waypoints, make_law(law, params), tolerance, goal_tolerance)
    v_new = np.zeros(t_cmd.size)
    w_new = np.zeros(t_cmd.size)
    for k in range(t_cmd.size):
        best = cands.best_step(follower, float(t_cmd[k]), v_rec[k], w_rec[k])
        if best is None:
            v_new[k], w_new[k] = math.nan, math.nan
            continue
        _, follower, v_new[k], w_new[k] = best

    # Zero while waiting for the first odometry, or while the status says the controller held zero.
    held = _expected_zero(t_cmd, loaded.status) | (t_cmd < float(t_od[0]))
    expected = held & (v_rec == 0.0) & (w_rec == 0.0)
    return ReplayResult(
        law=law, use_imu_yaw=use_imu_yaw, tolerance=max_diff, t=t_cmd, v_rec=v_rec, w_rec=w_rec,
        v_new=v_new, w_new=w_new, expected_zero=expected, params=params, mission=mission_name,
    )
