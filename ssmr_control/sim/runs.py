"""Simulation runs as plain records: what ``ssmr sim`` prints and the reproduction report uses.

This layer sits between the pure core (:mod:`ssmr_control.core`) and the command line:
it runs the core's simulators on the paper's cases and turns the results into
JSON-ready dictionaries (non-finite numbers become ``None``). No argparse, no plotting.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ssmr_control.core import (
    ControlParams,
    Law,
    MissionSummary,
    Pose,
    PostureSummary,
    Trajectory,
    make_law,
)
from ssmr_control.core import simulate, simulate_posture, wrap_angle
from ssmr_control.core._ops import ARRAY as _ARRAY
from ssmr_control.core.batch import BatchResult, n_samples, simulate_batch
from ssmr_control.core.mission import Mission

__all__ = [
    "TABLE2_STARTS",
    "ORIGIN",
    "finite_or_none",
    "pose_record",
    "posture_record",
    "mission_record",
    "run_posture",
    "run_mission",
    "mission_start",
    "Region",
    "region_headings",
    "run_region",
    "region_record",
    "region_total_steps",
    "laws_from",
    "table",
]

#: Paper Table 2: the five point-stabilisation start poses (X [m], Y [m], theta [rad]).
TABLE2_STARTS: tuple[Pose, ...] = (
    Pose(3.0, 2.0, 1.0),
    Pose(-2.5, 1.5, -1.0),
    Pose(1.0, 0.0, math.pi / 2),
    Pose(2.0, 1.0, 0.0),
    Pose(-1.0, -2.0, math.pi),
)
ORIGIN = Pose(0.0, 0.0, 0.0)


def finite_or_none(x: Any) -> float | None:
    """A float for JSON: ``None`` for None, nan or inf."""
    if x is None:
        return None
    f = float(x)
    return f if math.isfinite(f) else None


def pose_record(p: Sequence[float]) -> dict[str, float | None]:
    """``{"x", "y", "theta"}`` of a pose."""
    return {"x": finite_or_none(p[0]), "y": finite_or_none(p[1]), "theta": finite_or_none(p[2])}


def posture_record(law: str, start: Pose, goal: Pose, s: PostureSummary) -> dict[str, Any]:
    """The JSON object of ``ssmr sim posture`` (Tables 2-3 for one run)."""
    return {
        "law": law,
        "start": pose_record(start),
        "goal": pose_record(goal),
        "sigma_i": finite_or_none(s.sigma_i),
        "sigma_ss": finite_or_none(s.sigma_ss),
        "tau": finite_or_none(s.tau),
        "t_end": finite_or_none(s.t_end),
        "converged": bool(s.converged),
        "final": pose_record(s.final),
        "max_wheel_speed": finite_or_none(s.max_wheel_speed),
        "path_length": finite_or_none(s.path_length),
    }


def mission_record(law: str, mission: str, s: MissionSummary) -> dict[str, Any]:
    """The JSON object of ``ssmr sim mission`` (Table 5 for one run, both gamma readings)."""
    return {
        "law": law,
        "mission": mission,
        "reached": int(s.reached),
        "total": int(s.total),
        "completed": bool(s.completed),
        "gamma_pos": [finite_or_none(g) for g in s.gamma_pos],
        "gamma_pose": [finite_or_none(g) for g in s.gamma_pose],
        "gamma_pos_max": finite_or_none(s.gamma_pos_max),
        "t_end": finite_or_none(s.t_end),
        "path_length": finite_or_none(s.path_length),
        "max_wheel_speed": finite_or_none(s.max_wheel_speed),
    }


def run_posture(
    law: Law, start: Pose, goal: Pose = ORIGIN, *, tol: float = 1e-3, **kw: Any
) -> tuple[Trajectory, dict[str, Any]]:
    """Point stabilisation (Section 5.2), returning the trajectory and its record."""
    traj = simulate_posture(law, start, goal, tol=tol, **kw)
    return traj, posture_record(law.name, start, goal, PostureSummary.of(traj))


def mission_start(mission: Mission, start: Pose | None = None) -> Pose:
    """The start pose of a mission run (:meth:`Mission.start_pose`)."""
    return mission.start_pose(start)


def run_mission(
    law: Law, mission: Mission, *, start: Pose | None = None, t_max: float = 300.0, **kw: Any
) -> tuple[Trajectory, dict[str, Any]]:
    """Algorithm 1 over a mission, returning the trajectory and its record."""
    traj = simulate(
        law, mission_start(mission, start), mission.waypoints, tolerance=mission.tolerance,
        goal_tolerance=mission.goal_tolerance, t_max=t_max, **kw,
    )
    return traj, mission_record(law.name, mission.name, MissionSummary.of(traj))


def region_headings(m: int) -> np.ndarray:
    """``m`` start headings evenly spaced over the circle, wrapped to (-pi, pi], sorted.

    They always include 0, and pi when ``m`` is even.
    """
    return np.sort(wrap_angle(2.0 * np.pi * np.arange(m) / m, _ARRAY))


@dataclass(frozen=True)
class Region:
    """A stability map: start poses on a grid, and the batch result for each.

    Arrays of the result are in grid order ``(heading, y, x)``, flattened.
    """

    law: str
    params: ControlParams
    xs: np.ndarray
    ys: np.ndarray
    thetas: np.ndarray
    goal: Pose
    result: BatchResult

    @property
    def shape(self) -> tuple[int, int, int]:
        return (self.thetas.size, self.ys.size, self.xs.size)

    def grid(self, field: str) -> np.ndarray:
        """A result field reshaped to ``(heading, y, x)``."""
        return np.asarray(getattr(self.result, field)).reshape(self.shape)


def run_region(
    law: Law,
    *,
    grid: int = 41,
    thetas: int = 8,
    extent: float = 4.0,
    goal: Pose = ORIGIN,
    tol: float = 1e-3,
    dt: float = 1e-2,
    control_dt: float | None = None,
    t_max: float = 60.0,
    integrator: str = "rk4",
    workers: int = 1,
    progress: Callable[[int], None] | None = None,
) -> Region:
    """Stability map: point stabilisation to ``goal`` from every grid start pose.

    Start positions are ``grid x grid`` points over ``[-extent, extent]^2`` around the goal
    (world frame), each with ``thetas`` headings (:func:`region_headings`).
    """
    xs = np.linspace(-extent, extent, grid) + goal.x
    ys = np.linspace(-extent, extent, grid) + goal.y
    ths = region_headings(thetas)
    T, Y, X = np.meshgrid(ths, ys, xs, indexing="ij")
    starts = np.column_stack([X.ravel(), Y.ravel(), T.ravel()])
    res = simulate_batch(
        law, starts, goal, tol=tol, dt=dt, control_dt=control_dt, t_max=t_max,
        integrator=integrator, workers=workers, progress=progress,
    )
    return Region(law.name, law.params, xs, ys, ths, goal, res)


def region_total_steps(n: int, t_max: float, dt: float, control_dt: float | None = None) -> int:
    """Robot-control-steps a region run reports to its progress callback."""
    return n * n_samples(t_max, dt, control_dt)[0]


def _stats(a: np.ndarray) -> dict[str, float | None]:
    a = a[np.isfinite(a)]
    if a.size == 0:
        return {"min": None, "median": None, "mean": None, "p95": None, "max": None}
    return {
        "min": float(a.min()), "median": float(np.median(a)), "mean": float(a.mean()),
        "p95": float(np.percentile(a, 95)), "max": float(a.max()),
    }


def region_record(region: Region) -> dict[str, Any]:
    """The JSON object of ``ssmr sim region``.

    - ``converged_fraction``: Sigma < tol before t_max;
    - ``reached_3pct_fraction``: Sigma fell to 3 % of Sigma_i (tau exists), converged or not;
    - ``heading_flipped_fraction``: the final heading error exceeds pi/2 (ended backwards);
    - ``tau``: statistics of tau [s] over the converged starts;
    - ``half_plane``: converged fraction for starts with X0 > goal X and X0 < goal X (the
      sign of eq. 3's rho).
    """
    r = region.result
    conv = r.converged
    eth = np.abs(wrap_angle(r.theta - region.goal.theta, _ARRAY))
    x0 = r.start[:, 0] - region.goal.x
    per = []
    cg = region.grid("converged")
    tg = region.grid("tau")
    for j, th in enumerate(region.thetas):
        tj = tg[j][cg[j]]
        per.append({
            "theta": float(th),
            "converged_fraction": float(cg[j].mean()),
            "tau_median": finite_or_none(np.median(tj)) if tj.size else None,
        })
    return {
        "law": region.law,
        "grid": int(region.xs.size),
        "thetas": [float(t) for t in region.thetas],
        "extent": float((region.xs[-1] - region.xs[0]) / 2.0),
        "goal": pose_record(region.goal),
        "n": r.n,
        "dt": r.dt,
        "control_dt": r.control_dt,
        "t_max": r.t_max,
        "tol": r.tol,
        "x_icr": region.params.x_icr,
        "converged_fraction": r.converged_fraction,
        "reached_3pct_fraction": float(np.mean(np.isfinite(r.tau))),
        "heading_flipped_fraction": float(np.mean(eth > math.pi / 2)),
        "tau": _stats(r.tau[conv]),
        "t_end": _stats(r.t_end[conv]),
        "half_plane": {
            "x_pos": float(conv[x0 > 0].mean()) if np.any(x0 > 0) else None,
            "x_neg": float(conv[x0 < 0].mean()) if np.any(x0 < 0) else None,
        },
        "per_heading": per,
    }


def laws_from(names: Sequence[str], params: ControlParams) -> dict[str, Law]:
    """``{name: Law}`` for the given law names with shared parameters."""
    return {n: make_law(n, params) for n in names}


def table(records: Mapping[str, Sequence[Mapping[str, Any]]], key: str) -> dict[str, list[Any]]:
    """``{law: [record[key] per case]}``."""
    return {law: [r.get(key) for r in recs] for law, recs in records.items()}
