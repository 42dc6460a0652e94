"""Fleets of robots: a YAML fleet file, or one mission repeated on a grid.

A fleet file::

    name: two_robots                     # optional
    robots:
      - namespace: tb3_0                 # required, unique
        mission: paper_case2.yaml        # a mission file (relative to this file, else
                                         # config/missions), or a mission mapping
        offset: {x: 0.0, y: 3.0}         # optional: translate the mission (and its start) [m]
        start: {x: 0.0, y: 3.0, theta: 0.5}   # optional: default the mission's start
      - namespace: tb3_1
        mission: {start: {x: 0, y: 0, theta: 0}, waypoints: [{x: 1, y: 0, theta: 0}]}

Each fake robot starts at its ``start`` and reports odometry in one shared frame, in
which its mission is given. Validation is all or nothing, like a mission file
(:mod:`ssmr_control.io.mission`): :class:`FleetError` names the file, the robot (index and
namespace) and the field. Two robots that start closer than :data:`FOOTPRINT_RADIUS`
twice (their footprints would overlap) are an error.

:func:`grid_fleet` lays ``N`` copies of one mission on a grid of cells as large as the
mission's bounding box (start and way-points) plus ``spacing`` [m], each copy translated
into its cell: robot ``k`` is ``/tb3_k`` in row ``k // columns``, column ``k % columns``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from pathlib import Path
import re
from typing import Any, Mapping, Sequence

from ssmr_control.core.mission import Mission, MissionError, parse_mission
from ssmr_control.core.transforms import Pose
from ssmr_control.io.mission import load_mission, read_text, yaml_data
from ssmr_control.io.resources import missions_dir

__all__ = [
    "FOOTPRINT_RADIUS",
    "MAX_ROBOTS",
    "DEFAULT_SPACING",
    "FleetError",
    "FleetRobot",
    "Fleet",
    "shift_mission",
    "check_starts",
    "grid_fleet",
    "parse_fleet",
    "load_fleet",
]

#: Radius of the circle around a TurtleBot3-SSMR's wheels and chassis [m] (wheel centres
#: at +-0.055 m, +-0.1435 m from base_footprint, wheel radius 0.033 m: 0.17 m, rounded up).
FOOTPRINT_RADIUS = 0.19
#: At most this many robots in one fleet.
MAX_ROBOTS = 200
#: Clearance between neighbouring missions' bounding boxes on a grid [m].
DEFAULT_SPACING = 1.0
_TOP_KEYS = {"name", "description", "robots"}
_ROBOT_KEYS = {"namespace", "mission", "offset", "start"}
_NS_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


class FleetError(ValueError):
    """A fleet is malformed. The message names the source, the robot and the field."""


@dataclass(frozen=True)
class FleetRobot:
    """One robot: its namespace (``/tb3_0``), start pose and mission, in the shared frame."""

    namespace: str
    start: Pose
    mission: Mission


@dataclass(frozen=True)
class Fleet:
    """A validated fleet."""

    name: str
    robots: tuple[FleetRobot, ...]
    source: str = "<memory>"


def shift_mission(mission: Mission, dx: float, dy: float) -> Mission:
    """``mission`` translated by ``(dx, dy)`` [m]: way-points and start; headings unchanged."""

    def move(p: Pose) -> Pose:
        return Pose(p.x + dx, p.y + dy, p.theta)

    return replace(
        mission,
        waypoints=tuple(move(w) for w in mission.waypoints),
        start=move(mission.start) if mission.start is not None else None,
    )


def check_starts(robots: Sequence[FleetRobot], source: str) -> None:
    """FleetError naming the first two robots whose footprints overlap at the start
    (centres closer than ``2 * FOOTPRINT_RADIUS``).
    """
    limit = 2.0 * FOOTPRINT_RADIUS
    pts = [(r.start.x, r.start.y) for r in robots]
    order = sorted(range(len(pts)), key=lambda k: pts[k])
    for a, i in enumerate(order):  # sweep along x: only neighbours within `limit`
        for j in order[a + 1 :]:
            if pts[j][0] - pts[i][0] >= limit:
                break
            d = math.hypot(pts[j][0] - pts[i][0], pts[j][1] - pts[i][1])
            if d < limit:
                i0, j0 = sorted((i, j))
                raise FleetError(
                    f"{source}: robot {j0} ({robots[j0].namespace}): field 'start' is "
                    f"{d:.3f} m from robot {i0} ({robots[i0].namespace}); robots closer than "
                    f"{limit:.2f} m (twice the footprint radius {FOOTPRINT_RADIUS:g} m) "
                    "would collide"
                )


def _extent(mission: Mission) -> tuple[float, float, float, float]:
    pts = [mission.start_pose(), *mission.waypoints]
    xs, ys = [p.x for p in pts], [p.y for p in pts]
    return min(xs), max(xs), min(ys), max(ys)


def grid_fleet(
    mission: Mission, n: int, spacing: float = DEFAULT_SPACING, prefix: str = "tb3"
) -> Fleet:
    """``n`` copies of ``mission`` on a grid (see the module docstring); ``/PREFIX_k``.

    ``spacing``: the clearance between neighbouring cells [m]; at least twice the
    footprint radius, so that robots on the edges of neighbouring cells do not touch.
    """
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_ROBOTS:
        raise FleetError(f"robots: expected an integer in 1..{MAX_ROBOTS}, got {n!r}")
    if not (math.isfinite(spacing) and spacing >= 2.0 * FOOTPRINT_RADIUS):
        raise FleetError(
            f"spacing: {spacing!r} m is less than twice the footprint radius "
            f"({2.0 * FOOTPRINT_RADIUS:.2f} m); robots in neighbouring cells would collide"
        )
    x0, x1, y0, y1 = _extent(mission)
    cols = math.ceil(math.sqrt(n))
    cell_x, cell_y = (x1 - x0) + spacing, (y1 - y0) + spacing
    robots = []
    for k in range(n):
        m = shift_mission(mission, (k % cols) * cell_x, (k // cols) * cell_y)
        robots.append(FleetRobot(f"/{prefix}_{k}", m.start_pose(), m))
    fleet = Fleet(f"{mission.name}_x{n}", tuple(robots), mission.source)
    check_starts(fleet.robots, fleet.source)
    return fleet


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise FleetError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def _fields(obj: Any, keys: Sequence[str], where: str) -> list[float]:
    if not isinstance(obj, Mapping):
        raise FleetError(f"{where}: expected a mapping with {', '.join(keys)}, got {obj!r}")
    unknown = sorted(set(map(str, obj)) - set(keys))
    if unknown:
        raise FleetError(
            f"{where}: unknown key(s) {', '.join(unknown)} (allowed: {', '.join(keys)})"
        )
    missing = [k for k in keys if k not in obj]
    if missing:
        raise FleetError(f"{where}: missing field '{missing[0]}'")
    return [_number(obj[k], f"{where}: field '{k}'") for k in keys]


def _namespace(value: Any, where: str) -> str:
    if not isinstance(value, str) or not value.strip().strip("/"):
        raise FleetError(
            f"{where}: field 'namespace' must be a non-empty string such as tb3_0, got {value!r}"
        )
    tokens = value.strip().strip("/").split("/")
    if (
        any(not _NS_TOKEN.match(t) for t in tokens)
        or value.strip().endswith("/")
        and len(value) > 1
    ):
        raise FleetError(
            f"{where}: field 'namespace' {value!r} is not a valid ROS name: tokens "
            "are letters, digits and _, not starting with a digit, separated by '/'"
        )
    return "/" + "/".join(tokens)


def _mission(value: Any, where: str, base: Path | None) -> Mission:
    try:
        if isinstance(value, str):
            p = Path(value)
            if not p.is_absolute():
                here = (base or Path.cwd()) / p
                p = (
                    here
                    if here.exists() or not (missions_dir() / p).exists()
                    else missions_dir() / p
                )
            return load_mission(p)
        if isinstance(value, Mapping):
            return parse_mission(value, f"{where}: field 'mission'")
    except MissionError as exc:
        raise FleetError(f"{where}: field 'mission': {exc}") from None
    raise FleetError(
        f"{where}: field 'mission' must be a mission file name or a mission mapping, got {value!r}"
    )


def parse_fleet(data: Any, source: str = "<memory>", base: Path | None = None) -> Fleet:
    """Validate a fleet already parsed from YAML; relative mission files are looked up in
    ``base`` (the fleet file's folder), else in the package's ``config/missions``.
    """
    if not isinstance(data, Mapping):
        raise FleetError(
            f"{source}: a fleet must be a mapping with 'robots', got {type(data).__name__}"
        )
    unknown = sorted(set(map(str, data)) - _TOP_KEYS)
    if unknown:
        raise FleetError(
            f"{source}: unknown key(s) {', '.join(unknown)} "
            f"(allowed: {', '.join(sorted(_TOP_KEYS))})"
        )
    name = data.get("name", Path(source).stem if source != "<memory>" else "fleet")
    if not isinstance(name, str) or not name.strip():
        raise FleetError(f"{source}: field 'name' must be a non-empty string")
    items = data.get("robots")
    if not isinstance(items, list) or not items:
        raise FleetError(f"{source}: field 'robots' must be a non-empty list of robots")
    if len(items) > MAX_ROBOTS:
        raise FleetError(
            f"{source}: field 'robots' has {len(items)} entries; at most {MAX_ROBOTS}"
        )
    robots: list[FleetRobot] = []
    seen: dict[str, int] = {}
    for i, item in enumerate(items):
        where = f"{source}: robot {i}"
        if not isinstance(item, Mapping):
            raise FleetError(
                f"{where}: expected a mapping with namespace and mission, got {item!r}"
            )
        if "namespace" not in item:
            raise FleetError(f"{where}: missing field 'namespace'")
        ns = _namespace(item["namespace"], where)
        where = f"{source}: robot {i} ({ns})"
        unknown = sorted(set(map(str, item)) - _ROBOT_KEYS)
        if unknown:
            raise FleetError(
                f"{where}: unknown key(s) {', '.join(unknown)} "
                f"(allowed: {', '.join(sorted(_ROBOT_KEYS))})"
            )
        if ns in seen:
            raise FleetError(f"{where}: field 'namespace' repeats robot {seen[ns]}'s")
        seen[ns] = i
        if "mission" not in item:
            raise FleetError(f"{where}: missing field 'mission'")
        mission = _mission(item["mission"], where, base)
        if item.get("offset") is not None:
            dx, dy = _fields(item["offset"], ("x", "y"), f"{where}: field 'offset'")
            mission = shift_mission(mission, dx, dy)
        start = (
            Pose(*_fields(item["start"], ("x", "y", "theta"), f"{where}: field 'start'"))
            if item.get("start") is not None
            else mission.start_pose()
        )
        robots.append(FleetRobot(ns, start, mission))
    check_starts(robots, source)
    return Fleet(name.strip(), tuple(robots), source)


def load_fleet(path: str | Path) -> Fleet:
    """Load and validate a fleet file."""
    p = Path(path)
    data = yaml_data(read_text(p, FleetError), str(p), FleetError)
    return parse_fleet(data, str(p), p.parent)
