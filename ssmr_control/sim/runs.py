"""Simulation runs as typed records: what ``ssmr sim`` prints and the reproduction uses.

This layer sits between the pure core (:mod:`ssmr_control.core`) and the command line:
it runs the core's simulators on the paper's cases and returns small dataclasses;
:func:`to_json` (non-finite numbers become ``None``) is the JSON edge. No argparse, no
plotting.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, is_dataclass
import math
from typing import Any

import numpy as np

from ssmr_control.core import (
    Law,
    MissionSummary,
    Pose,
    PostureSummary,
    Trajectory,
    simulate,
    simulate_posture,
)
from ssmr_control.core.metrics import finite_or_none
from ssmr_control.core.mission import Mission

__all__ = [
    "TABLE2_STARTS", "ORIGIN", "to_json", "PostureRun", "MissionRun", "run_posture",
    "run_mission",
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


def to_json(obj: Any) -> Any:
    """A JSON-ready copy: ``as_dict()`` where defined, dataclasses and named tuples (poses) as
    objects in field order, tuples as lists, numpy scalars as numbers, nan/inf as None (inside
    what ``as_dict()`` gives too).
    """
    if hasattr(obj, "as_dict"):
        return to_json(obj.as_dict())
    if is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_json(getattr(obj, f.name)) for f in fields(obj)}
    if hasattr(obj, "_asdict"):
        return {k: to_json(v) for k, v in obj._asdict().items()}
    if isinstance(obj, dict):
        return {str(k): to_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_json(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return finite_or_none(obj)
    return obj


@dataclass(frozen=True)
class PostureRun:
    """One point stabilisation run, the object of ``ssmr sim posture`` (Tables 2-3)."""

    law: str
    start: Pose
    goal: Pose
    summary: PostureSummary

    def as_dict(self) -> dict[str, Any]:
        return {"law": self.law, "start": to_json(self.start), "goal": to_json(self.goal),
                **to_json(self.summary)}


@dataclass(frozen=True)
class MissionRun:
    """One mission run, the object of ``ssmr sim mission`` (Table 5, both gamma readings)."""

    law: str
    mission: str
    summary: MissionSummary

    def as_dict(self) -> dict[str, Any]:
        return {"law": self.law, "mission": self.mission, **to_json(self.summary)}


def run_posture(
    law: Law, start: Pose, goal: Pose = ORIGIN, *, tol: float = 1e-3, **kw: Any
) -> tuple[Trajectory, PostureRun]:
    """Point stabilisation (Section 5.2), returning the trajectory and its record."""
    traj = simulate_posture(law, start, goal, tol=tol, **kw)
    return traj, PostureRun(law.name, start, goal, PostureSummary.of(traj))


def run_mission(
    law: Law, mission: Mission, *, start: Pose | None = None, t_max: float = 300.0, **kw: Any
) -> tuple[Trajectory, MissionRun]:
    """Algorithm 1 over a mission from :meth:`Mission.start_pose`, with its record."""
    traj = simulate(
        law, mission.start_pose(start), mission.waypoints, tolerance=mission.tolerance,
        goal_tolerance=mission.goal_tolerance, t_max=t_max, **kw,
    )
    return traj, MissionRun(law.name, mission.name, MissionSummary.of(traj))
