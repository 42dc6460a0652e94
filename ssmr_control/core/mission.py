"""Way-point missions as data: the validated :class:`Mission` and its validation.

A mission is what Algorithm 1 follows: way-points ``q_d = [X_d, Y_d, theta_d]`` in the
odometry frame [m, m, rad], the switching tolerance epsilon and the goal tolerance on
Sigma (Section 5), and an optional start pose for simulation. Validation is all or nothing:
a mission is valid as a whole, or :class:`MissionError` names the source, the way-point
index and the field. Reading and writing files is :mod:`ssmr_control.io.mission`.

**A mission without a start pose** begins at the odometry origin ``(0, 0, 0)``: where a
robot whose odometry has just started believes it is. Every runner uses
:meth:`Mission.start_pose` for this (simulation, bring-up, soak, launch, the fake robot).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Any, Mapping

from ssmr_control.core.transforms import Pose

__all__ = [
    "Mission", "MissionError", "parse_mission", "parse_pose", "parse_number", "MAX_COORD",
    "MAX_WAYPOINTS", "ORIGIN",
]

#: The start of a mission that gives none: the odometry origin.
ORIGIN = Pose(0.0, 0.0, 0.0)
#: At most this many way-points in one mission (files and ``~/waypoints`` alike).
MAX_WAYPOINTS = 10000
_TOP_KEYS = {"name", "tolerance", "goal_tolerance", "start", "waypoints", "description"}
_POSE_KEYS = ("x", "y", "theta")
#: Way-points further than this from the origin are refused as a likely unit error [m].
MAX_COORD = 1e4


class MissionError(ValueError):
    """A mission is malformed. The message names the source, the way-point and the field."""


@dataclass(frozen=True)
class Mission:
    """A validated way-point mission."""

    name: str
    waypoints: tuple[Pose, ...]
    tolerance: float = 0.1
    goal_tolerance: float = 1e-3
    start: Pose | None = None
    description: str = ""
    source: str = field(default="<memory>", compare=False)

    def start_pose(self, override: Pose | None = None) -> Pose:
        """Where a run of this mission starts: ``override``, else ``start``, else the origin."""
        if override is not None:
            return override
        return self.start if self.start is not None else ORIGIN

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"name": self.name}
        if self.description:
            d["description"] = self.description
        d["tolerance"] = self.tolerance
        d["goal_tolerance"] = self.goal_tolerance
        if self.start is not None:
            d["start"] = dict(zip(_POSE_KEYS, map(float, self.start)))
        d["waypoints"] = [dict(zip(_POSE_KEYS, map(float, w))) for w in self.waypoints]
        return d


def parse_number(value: Any, where: str) -> float:
    """``value`` as a finite float; a :class:`MissionError` names ``where`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MissionError(f"{where}: expected a number, got {value!r}")
    f = float(value)
    if not math.isfinite(f):
        raise MissionError(f"{where}: must be finite, got {value!r}")
    return f


def parse_pose(obj: Any, where: str) -> Pose:
    """A pose mapping ``{x, y, theta}`` [m, m, rad], checked as a way-point is (finite, within
    :data:`MAX_COORD`, a plausible heading); a :class:`MissionError` names ``where`` otherwise.
    """
    if not isinstance(obj, Mapping):
        raise MissionError(f"{where}: expected a mapping with x, y, theta, got {obj!r}")
    unknown = sorted(set(map(str, obj)) - set(_POSE_KEYS))
    if unknown:
        raise MissionError(f"{where}: unknown key(s) {', '.join(unknown)} (allowed: x, y, theta)")
    vals = []
    for k in _POSE_KEYS:
        if k not in obj:
            raise MissionError(f"{where}: missing field '{k}'")
        v = parse_number(obj[k], f"{where}: field '{k}'")
        if k != "theta" and abs(v) > MAX_COORD:
            raise MissionError(f"{where}: field '{k}' = {v} is beyond {MAX_COORD:g} m")
        if k == "theta" and abs(v) > 100.0:
            raise MissionError(f"{where}: field 'theta' = {v} rad is not a plausible heading")
        vals.append(v)
    return Pose(*vals)


def parse_mission(data: Any, source: str = "<memory>") -> Mission:
    """Validate a mission already parsed from YAML (a mapping) and return it."""
    if not isinstance(data, Mapping):
        raise MissionError(f"{source}: a mission must be a mapping, got {type(data).__name__}")
    unknown = sorted(set(map(str, data)) - _TOP_KEYS)
    if unknown:
        allowed = ", ".join(sorted(_TOP_KEYS))
        raise MissionError(f"{source}: unknown key(s) {', '.join(unknown)} (allowed: {allowed})")
    name = data.get("name", Path(source).stem if source != "<memory>" else "mission")
    if not isinstance(name, str) or not name.strip():
        raise MissionError(f"{source}: field 'name' must be a non-empty string")
    tol = parse_number(data.get("tolerance", 0.1), f"{source}: field 'tolerance'")
    gtol = parse_number(data.get("goal_tolerance", 1e-3), f"{source}: field 'goal_tolerance'")
    for key, v in (("tolerance", tol), ("goal_tolerance", gtol)):
        if v <= 0.0:
            raise MissionError(f"{source}: field '{key}' must be > 0, got {v}")
    start = (parse_pose(data["start"], f"{source}: start") if data.get("start") is not None
             else None)
    wps = data.get("waypoints")
    if wps is None:
        raise MissionError(f"{source}: missing field 'waypoints'")
    if not isinstance(wps, list):
        raise MissionError(f"{source}: field 'waypoints' must be a list, got {type(wps).__name__}")
    if not wps:
        raise MissionError(f"{source}: field 'waypoints' is empty; a mission needs at least one")
    if len(wps) > MAX_WAYPOINTS:
        raise MissionError(f"{source}: field 'waypoints' has {len(wps)} entries; "
                           f"at most {MAX_WAYPOINTS} are allowed")
    waypoints = tuple(parse_pose(w, f"{source}: waypoint {i}") for i, w in enumerate(wps))
    desc = data.get("description", "")
    if not isinstance(desc, str):
        raise MissionError(f"{source}: field 'description' must be a string")
    return Mission(name.strip(), waypoints, tol, gtol, start, desc, source)


