"""Evaluation of a recorded run with the paper's metrics (Section 5). Pure numpy, no ROS.

The input is a :class:`RunData`: the odometry pose over time, the commands over time, and
the run window; :mod:`ssmr_control.io.bag_run` builds one from a bag. The metrics use the
definitions of :mod:`ssmr_control.core.metrics`, so a bag, a simulation and a live run are
measured alike:

- ``Sigma(t)`` (Section 5.2) against the *active* way-point, found by replaying the
  switching rule of Algorithm 1 on the samples (advance when ``Sigma < tolerance``);
- ``sigma_i`` = Sigma at the start of the window (to way-point 1), ``sigma_ss`` = Sigma to
  the last way-point at the end of the window, :data:`SETTLE` after the controller reported
  the end (the pose the robot came to rest at);
- ``tau``: the first time with ``Sigma <= 0.03 Sigma_i``
  (:data:`~ssmr_control.core.metrics.TAU_FRACTION`). For a posture run (one way-point) that is
  the paper's tau. For a mission it is the time to arrive at the last way-point, the same 3 %
  rule applied to its leg (``Sigma_i`` taken when it became active);
- ``reached``: way-points passed by Algorithm 1, plus the last once ``Sigma < goal_tolerance``;
- ``gamma`` per way-point, both readings (:class:`~ssmr_control.core.metrics.Gamma`):
  ``gamma_pos`` the XY distance [m] and ``gamma_pose`` the full pose error, to the nearest path
  sample;
- against a reference run: ``Drift_max`` [m], the largest normal distance between the two
  XY paths, and ``delay`` = ``tau - tau_ref`` [s], how far this run lags the reference
  (the paper's tau_exp - tau_sim);
- commands: the largest wheel speed ``max |v +- c w|`` (eq. 20) [m/s], the fraction of
  command samples on the rhombus edge ``|v| + c|w| = v_max`` (Algorithm 2; commands come at
  a fixed rate, so this is the fraction of time), and the command rate [Hz];
- against a field (:class:`~ssmr_control.coverage.sweep.SweepSpec`): ``coverage``,
  ``overlap``, ``missed_area_m2`` and ``keep_out_path_m`` of the path in the window, a sensor
  of the swath's width centred on the robot (:mod:`ssmr_control.coverage.sweep` defines them).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from ssmr_control.core.metrics import (
    TAU_FRACTION,
    drift_max,
    finite_or_none,
    gamma,
    max_wheel_speed,
    path_length,
    saturated_fraction,
    sigma_series,
    tau,
)
from ssmr_control.core.params import ControlParams
from ssmr_control.core.transforms import Pose
from ssmr_control.coverage import SWEEP_KEYS

if TYPE_CHECKING:  # types only: shapely is imported when a sweep is measured
    from ssmr_control.coverage.sweep import Sweep, SweepSpec

__all__ = [
    "EvaluationError",
    "RunData",
    "Evaluation",
    "JSON_KEYS",
    "REFERENCE_KEYS",
    "COVERAGE_KEYS",
    "MISSION_KEYS",
    "finite_or_none",
    "active_indices",
    "sigma_active",
    "reached_count",
    "arrival_tau",
    "hold",
    "evaluate",
]

#: ``ssmr eval --json`` keys, in order; :data:`REFERENCE_KEYS` are added with a reference.
JSON_KEYS = (
    "topics", "duration", "sigma_i", "sigma_ss", "tau", "reached", "total", "gamma_pos",
    "gamma_pose", "gamma_pos_max", "max_wheel_speed", "saturated_fraction", "cmd_rate",
)
REFERENCE_KEYS = ("drift_max", "delay")
#: Added to the ``--json`` object with a field to sweep (``ssmr eval --coverage``).
COVERAGE_KEYS = SWEEP_KEYS
#: ``ssmr sim mission --json`` and ``ssmr bringup --json`` keys, in order (one run of Table 5).
MISSION_KEYS = ("law", "mission", "reached", "total", "completed", "gamma_pos", "gamma_pose",
                "gamma_pos_max", "t_end", "path_length", "max_wheel_speed")
#: After the controller reports the end, the robot comes to rest on the zero command; the
#: window keeps this long [s] so that Sigma_ss is the pose it stops at (steady state).
SETTLE = 0.5


class EvaluationError(ValueError):
    """A run cannot be evaluated (no samples in its window, mismatched arrays)."""


def hold(t_samples: np.ndarray, t_values: np.ndarray, values: np.ndarray,
         before: float = 0.0) -> np.ndarray:
    """Zero-order hold of ``values`` given at ``t_values`` onto ``t_samples``.

    ``before`` is the value before the first of ``t_values``.
    """
    t_samples = np.asarray(t_samples, float)
    if len(t_values) == 0:
        return np.full(t_samples.shape, before)
    i = np.searchsorted(np.asarray(t_values, float), t_samples, side="right") - 1
    return np.where(i >= 0, np.asarray(values, float)[np.clip(i, 0, None)], before)


@dataclass(frozen=True)
class RunData:
    """One recorded run. Times [s] are on one clock (any origin).

    Attributes:
        t, x, y, theta: the pose samples (odometry; heading possibly from the IMU) [s, m, m, rad].
        t_cmd, v_cmd, w_cmd: the commands sent [s, m/s, rad/s] (may be empty).
        t_start: when the run starts (the controller's ``running`` status, or the first
            command); None: the first pose sample.
        t_stop: when it ends (the controller's ``succeeded``/``failed``); None: the last sample.
        v_odom, w_odom: the measured body twist at the pose samples, if known.
        topics: which topic each role came from (``odom``, ``imu``, ``cmd``, ...), for reports.
        t_origin_ns: the absolute time of ``t = 0`` [ns], for exports.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    t_cmd: np.ndarray = field(default_factory=lambda: np.zeros(0))
    v_cmd: np.ndarray = field(default_factory=lambda: np.zeros(0))
    w_cmd: np.ndarray = field(default_factory=lambda: np.zeros(0))
    t_start: float | None = None
    t_stop: float | None = None
    v_odom: np.ndarray | None = None
    w_odom: np.ndarray | None = None
    topics: dict[str, str | None] = field(default_factory=dict)
    t_origin_ns: int = 0
    source: str = ""
    reported_reached: int | None = None
    reported_completed: bool | None = None

    @classmethod
    def from_record(cls, rec: Any, total: int) -> "RunData":
        """What a monitor received over DDS (:class:`~ssmr_control.evaluation.report.RunRecord`):
        odometry and commands by stamp, the window from the controller's ``running`` to its
        ``succeeded``/``failed`` status, and its last count of way-points reached.
        """
        od = np.asarray(rec.odom, float).reshape(-1, 4)
        cm = np.asarray(rec.cmd, float).reshape(-1, 3)
        last = rec.last_status or {}
        return cls(t=od[:, 0], x=od[:, 1], y=od[:, 2], theta=od[:, 3], t_cmd=cm[:, 0],
                   v_cmd=cm[:, 1], w_cmd=cm[:, 2], t_start=rec.t_running(),
                   t_stop=rec.t_terminal(), reported_reached=int(last.get("reached", 0)),
                   reported_completed=last.get("state") == "succeeded" and int(
                       last.get("total", total)) == total, source="dds")

    def __post_init__(self) -> None:
        n = len(self.t)
        for name in ("x", "y", "theta"):
            if len(getattr(self, name)) != n:
                raise EvaluationError(f"{name} has {len(getattr(self, name))} samples, t has {n}")
        if not (len(self.t_cmd) == len(self.v_cmd) == len(self.w_cmd)):
            raise EvaluationError("t_cmd, v_cmd and w_cmd differ in length")

    def window(self, settle: float = 0.0) -> "RunData":
        """The samples inside ``[t_start, t_stop + settle]``, with times relative to ``t_start``.

        The last pose sample at or before ``t_start`` is kept, timed at 0: it is the pose the
        run starts from (nothing commanded the robot before the start, so it stood there).
        ``settle`` [s] keeps the samples just after a recorded end, while the robot comes to
        rest on the zero command (it applies only when ``t_stop`` is set).
        """
        t = np.asarray(self.t, float)
        if t.size == 0:
            raise EvaluationError(f"{self.source or 'run'}: no pose samples")
        t0 = float(t[0]) if self.t_start is None else float(self.t_start)
        t1 = float(t[-1]) if self.t_stop is None else float(self.t_stop) + max(0.0, settle)
        i0 = max(int(np.searchsorted(t, t0, side="right")) - 1, 0)
        i1 = int(np.searchsorted(t, t1, side="right"))
        if i1 <= i0 or t[-1] < t0:
            raise EvaluationError(
                f"{self.source or 'run'}: no pose samples in the run window [{t0:.3f}, {t1:.3f}] "
                f"s "
                f"(samples span [{t[0]:.3f}, {t[-1]:.3f}] s)"
            )
        sl = slice(i0, i1)
        tc = np.asarray(self.t_cmd, float)
        keep = (tc >= t0) & (tc <= t1)
        return replace(
            self,
            t=np.maximum(t[sl] - t0, 0.0), x=np.asarray(self.x, float)[sl],
            y=np.asarray(self.y, float)[sl],
            theta=np.asarray(self.theta, float)[sl],
            t_cmd=tc[keep] - t0, v_cmd=np.asarray(self.v_cmd, float)[keep],
            w_cmd=np.asarray(self.w_cmd, float)[keep],
            v_odom=None if self.v_odom is None else np.asarray(self.v_odom, float)[sl],
            w_odom=None if self.w_odom is None else np.asarray(self.w_odom, float)[sl],
            t_start=0.0, t_stop=t1 - t0,
            t_origin_ns=self.t_origin_ns + int(round(t0 * 1e9)),
        )


def active_indices(x: np.ndarray, y: np.ndarray, theta: np.ndarray, waypoints: Sequence[Pose],
                   tolerance: float) -> np.ndarray:
    """The active way-point at each sample, replaying Algorithm 1's switching on the samples.

    At each sample the follower advances while ``Sigma < tolerance`` to the active way-point
    and it is not the last (several in one sample if they are close), as
    :meth:`~ssmr_control.core.follower.WaypointFollower.step` does.
    """
    n = len(x)
    idx = np.full(n, len(waypoints) - 1, dtype=int)
    start = 0
    for k in range(len(waypoints) - 1):
        s = sigma_series(x[start:], y[start:], theta[start:], Pose(*waypoints[k]))
        hit = np.flatnonzero(s < tolerance)
        if hit.size == 0:
            idx[start:] = k
            return idx
        idx[start : start + int(hit[0])] = k
        start += int(hit[0])
    return idx


def sigma_active(x: np.ndarray, y: np.ndarray, theta: np.ndarray, waypoints: Sequence[Pose],
                 index: np.ndarray) -> np.ndarray:
    """Sigma(t) to the way-point active at each sample (Section 5.2, eq. 10)."""
    out = np.empty(len(x))
    for k in np.unique(index):
        m = index == k
        out[m] = sigma_series(x[m], y[m], theta[m], Pose(*waypoints[int(k)]))
    return out


def reached_count(sigma: np.ndarray, index: np.ndarray, total: int, goal_tolerance: float) -> int:
    """Way-points reached: those passed, plus the last once Sigma < ``goal_tolerance`` there."""
    if index.size == 0:
        return 0
    last = total - 1
    on_last = index == last
    done = bool(np.any(sigma[on_last] < goal_tolerance)) if np.any(on_last) else False
    return total if done else int(index.max())


def arrival_tau(t: np.ndarray, sigma: np.ndarray, index: np.ndarray, total: int,
                fraction: float = TAU_FRACTION) -> float | None:
    """Tau of the last leg, from the window start [s]: :func:`~ssmr_control.core.metrics.tau`
    on the samples where the last way-point is active, timed from ``t[0]``. None if never
    reached.

    For one way-point this is exactly the paper's tau.
    """
    on_last = np.flatnonzero(index == total - 1)
    if on_last.size == 0:
        return None
    k0 = int(on_last[0])
    leg = tau(t[k0:], sigma[k0:], fraction)
    return None if leg is None else float(t[k0] - t[0] + leg)


_clean = finite_or_none


@dataclass(frozen=True)
class Evaluation:
    """The metrics of one run (see the module docstring), plus the series behind them."""

    topics: dict[str, str | None]
    duration: float
    sigma_i: float | None = None
    sigma_ss: float | None = None
    tau: float | None = None
    reached: int | None = None
    total: int | None = None
    gamma_pos: tuple[float, ...] | None = None
    gamma_pose: tuple[float, ...] | None = None
    gamma_pos_max: float | None = None
    max_wheel_speed: float | None = None
    saturated_fraction: float | None = None
    cmd_rate: float | None = None
    drift_max: float | None = None
    delay: float | None = None
    path_length: float | None = None
    completed: bool | None = None
    coverage: float | None = None
    overlap: float | None = None
    missed_area_m2: float | None = None
    keep_out_path_m: float | None = None
    sweep: Sweep | None = field(default=None, repr=False, compare=False)
    run: RunData | None = field(default=None, repr=False, compare=False)
    sigma: np.ndarray | None = field(default=None, repr=False, compare=False)
    index: np.ndarray | None = field(default=None, repr=False, compare=False)
    reference: "Evaluation | None" = field(default=None, repr=False, compare=False)

    def as_dict(self, with_reference: bool | None = None) -> dict[str, Any]:
        """The ``--json`` object: :data:`JSON_KEYS` (+ :data:`REFERENCE_KEYS` with a reference,
        + :data:`COVERAGE_KEYS` with a field).
        """
        if with_reference is None:
            with_reference = self.reference is not None
        keys = (JSON_KEYS + (REFERENCE_KEYS if with_reference else ())
                + (COVERAGE_KEYS if self.sweep is not None else ()))
        out: dict[str, Any] = {}
        for k in keys:
            v = getattr(self, k)
            if isinstance(v, tuple):
                v = [_clean(a) for a in v]
            elif isinstance(v, float):
                v = _clean(v)
            out[k] = v
        return out

    def mission_dict(self, law: str, mission: str) -> dict[str, Any]:
        """The ``ssmr sim mission`` / ``ssmr bringup`` object: :data:`MISSION_KEYS`."""
        return {
            "law": law, "mission": mission, "reached": int(self.reached or 0),
            "total": int(self.total or 0), "completed": bool(self.completed),
            "gamma_pos": [_clean(a) for a in self.gamma_pos or ()],
            "gamma_pose": [_clean(a) for a in self.gamma_pose or ()],
            "gamma_pos_max": _clean(self.gamma_pos_max), "t_end": float(self.duration),
            "path_length": float(self.path_length or 0.0),
            "max_wheel_speed": float(self.max_wheel_speed or 0.0),
        }


def evaluate(
    run: RunData,
    waypoints: Sequence[Pose] | None = None,
    *,
    tolerance: float = 0.1,
    goal_tolerance: float = 1e-3,
    params: ControlParams = ControlParams(),
    reference: RunData | None = None,
    settle: float = SETTLE,
    sweep: SweepSpec | None = None,
) -> Evaluation:
    """Evaluate ``run`` (its window) against a mission and, optionally, a reference run and a
    field to sweep.

    Without ``waypoints`` the mission metrics are None; the command statistics and, with a
    reference, Drift_max are still computed. ``settle``: see :meth:`RunData.window`. With
    ``sweep`` the path in the window is measured against its field (coverage, overlap,
    missed area, path in keep-outs).
    """
    w = run.window(settle)
    t, x, y, th = w.t, w.x, w.y, w.theta
    duration = float(t[-1] - t[0]) if t.size else 0.0
    fields_: dict[str, Any] = {"topics": dict(run.topics), "duration": duration, "run": w,
                               "path_length": path_length(x, y)}
    if waypoints:
        wps = [Pose(*p) for p in waypoints]
        idx = active_indices(x, y, th, wps, tolerance)
        sig = sigma_active(x, y, th, wps, idx)
        g = gamma(x, y, th, wps)
        sigma_goal_end = float(sigma_series(x[-1:], y[-1:], th[-1:], wps[-1])[0])
        reached = (reached_count(sig, idx, len(wps), goal_tolerance)
                   if run.reported_reached is None else run.reported_reached)
        completed = (reached == len(wps) if run.reported_completed is None
                     else run.reported_completed)
        fields_.update(
            sigma_i=float(sig[0]), sigma_ss=sigma_goal_end,
            tau=arrival_tau(t, sig, idx, len(wps)), completed=completed,
            reached=reached, total=len(wps),
            gamma_pos=g.pos, gamma_pose=g.pose, gamma_pos_max=g.pos_max, sigma=sig, index=idx,
        )
    if len(w.t_cmd):
        fields_["max_wheel_speed"] = max_wheel_speed(w.v_cmd, w.w_cmd, params.c)
        fields_["saturated_fraction"] = saturated_fraction(
            w.v_cmd, w.w_cmd, params.c, params.v_max
        )
        span = float(w.t_cmd[-1] - w.t_cmd[0])
        fields_["cmd_rate"] = (len(w.t_cmd) - 1) / span if span > 0 else None
    if sweep is not None:
        from ssmr_control.coverage.sweep import sweep_metrics

        sw = sweep_metrics(x, y, th, sweep.field, sweep.swath, resolution=sweep.resolution)
        fields_.update(sw.as_dict(), sweep=sw)
    ev = Evaluation(**fields_)
    if reference is None:
        return ev
    ref = evaluate(reference, waypoints, tolerance=tolerance, goal_tolerance=goal_tolerance,
                   params=params,
                   settle=settle)
    assert ref.run is not None
    drift = drift_max(np.column_stack([x, y]), np.column_stack([ref.run.x, ref.run.y]))
    delay = None if (ev.tau is None or ref.tau is None) else float(ev.tau - ref.tau)
    return replace(ev, drift_max=_clean(drift), delay=delay, reference=ref)
