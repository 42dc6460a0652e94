"""A field to sweep, as data: the boundary, the keep-out areas, a start pose, a lane heading.

A field file (read by :func:`ssmr_control.io.field.load_field`)::

    name: sample_field
    boundary: [[0, 0], [6, 0], [6, 4], [0, 4]]     # [x, y] in the odometry frame [m]
    keep_out:                                      # optional: obstacles, marked mines
      - [[2.4, 1.5], [3.2, 1.5], [3.2, 2.3], [2.4, 2.3]]
    start: {x: 0.15, y: 0.15, theta: 0.0}          # optional: where the robot starts
    heading: 0.0                                   # optional: lane direction [rad]

Polygons are lists of at least three ``[x, y]`` vertices, in either orientation, without or
with the closing vertex. Validation is all or nothing, as for missions: a field is valid as a
whole, or :class:`FieldError` names the source, the field and why (a self-intersecting
boundary says where it crosses itself).

The geometry is shapely's; the layer below (``core``) stays numpy/math only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence, TypeVar

import shapely
from shapely.geometry import MultiPolygon, Point, Polygon
from shapely.validation import explain_validity

from ssmr_control.core.mission import MAX_COORD, MissionError, parse_number, parse_pose
from ssmr_control.core.transforms import Pose

__all__ = ["Field", "FieldError", "parse_field", "FIELD_KEYS", "MAX_VERTICES"]

#: The keys a field file may have.
FIELD_KEYS = ("name", "description", "boundary", "keep_out", "start", "heading")
#: At most this many vertices in one polygon (a hand-made or surveyed field, not a raster).
MAX_VERTICES = 10000


class FieldError(ValueError):
    """A field cannot be used, or cannot be covered. The message names the source, the field
    (``boundary``, ``keep_out 1``, ``start``, ...) and why.
    """


@dataclass(frozen=True)
class Field:
    """A validated field, in the odometry frame.

    Attributes:
        name: a name for the plan and its mission.
        boundary: the outer polygon's vertices ``(x, y)`` [m].
        keep_out: polygons the robot must not enter [m].
        start: where the robot starts (the mission's ``start``), or None: the first
            way-point of the plan.
        heading: the lanes' direction [rad], or None: along the field's longest extent.
        description: free text.
        source: where the field came from, for messages.
    """

    name: str
    boundary: tuple[tuple[float, float], ...]
    keep_out: tuple[tuple[tuple[float, float], ...], ...] = ()
    start: Pose | None = None
    heading: float | None = None
    description: str = ""
    source: str = field(default="<memory>", compare=False)

    @property
    def outer(self) -> Polygon:
        """The boundary as a shapely polygon."""
        return Polygon(self.boundary)

    @property
    def obstacles(self) -> Polygon | MultiPolygon:
        """The union of the keep-out polygons (empty without any)."""
        return shapely.union_all([Polygon(k) for k in self.keep_out])

    @property
    def region(self) -> Polygon | MultiPolygon:
        """What is to be swept: the boundary minus the keep-outs [m²]."""
        return self.outer.difference(self.obstacles) if self.keep_out else self.outer

    @property
    def area(self) -> float:
        """Area to sweep, the field minus the keep-outs [m²]."""
        return float(self.region.area)

    def to_dict(self) -> dict[str, Any]:
        """The field as the mapping a field file holds."""
        d: dict[str, Any] = {"name": self.name}
        if self.description:
            d["description"] = self.description
        d["boundary"] = [list(p) for p in self.boundary]
        if self.keep_out:
            d["keep_out"] = [[list(p) for p in k] for k in self.keep_out]
        if self.start is not None:
            d["start"] = dict(zip(("x", "y", "theta"), map(float, self.start)))
        if self.heading is not None:
            d["heading"] = self.heading
        return d


_T = TypeVar("_T")


def _as_field_error(parse: Callable[[Any, str], _T], value: Any, where: str) -> _T:
    """``parse(value, where)`` (a mission field's check), its error raised as a FieldError."""
    try:
        return parse(value, where)
    except MissionError as exc:
        raise FieldError(str(exc)) from None


def _vertices(obj: Any, where: str) -> tuple[tuple[float, float], ...]:
    """A list of ``[x, y]`` pairs, finite and within :data:`MAX_COORD`, closing vertex dropped."""
    if not isinstance(obj, (list, tuple)):
        raise FieldError(f"{where}: expected a list of [x, y] vertices, got "
                         f"{type(obj).__name__}")
    pts: list[tuple[float, float]] = []
    for i, p in enumerate(obj):
        if not isinstance(p, (list, tuple)) or len(p) != 2:
            raise FieldError(f"{where}: vertex {i} must be a pair [x, y], got {p!r}")
        xy = (_as_field_error(parse_number, p[0], f"{where}: vertex {i} x"),
              _as_field_error(parse_number, p[1], f"{where}: vertex {i} y"))
        if max(abs(xy[0]), abs(xy[1])) > MAX_COORD:
            raise FieldError(f"{where}: vertex {i} {list(xy)} is beyond {MAX_COORD:g} m "
                             f"(a unit error?)")
        pts.append(xy)
    if len(pts) > 1 and pts[0] == pts[-1]:
        pts.pop()
    if len(pts) > MAX_VERTICES:
        raise FieldError(f"{where}: {len(pts)} vertices; at most {MAX_VERTICES} are allowed")
    if len(set(pts)) < 3:
        raise FieldError(f"{where}: a polygon needs at least 3 distinct vertices, got "
                         f"{len(set(pts))}")
    return tuple(pts)


def _simple_polygon(pts: Sequence[tuple[float, float]], where: str) -> Polygon:
    """The polygon of ``pts``, or a FieldError saying why it is not a simple polygon."""
    poly = Polygon(pts)
    if not poly.is_valid:
        reason = explain_validity(poly)
        head, _, at = reason.partition("[")
        coords = at.rstrip("]").split()
        where_txt = (f" at ({float(coords[0]):.6g}, {float(coords[1]):.6g})"
                     if len(coords) == 2 else "")
        raise FieldError(f"{where}: not a simple polygon: {head.strip().lower()}{where_txt} "
                         f"(the edges must not cross or touch)")
    if not poly.area > 0.0:
        raise FieldError(f"{where}: the polygon has no area (its vertices are collinear)")
    return poly


def parse_field(data: Any, source: str = "<memory>") -> Field:
    """Validate a field already parsed from YAML (a mapping) and return it."""
    if not isinstance(data, Mapping):
        raise FieldError(f"{source}: a field must be a mapping, got {type(data).__name__}")
    unknown = sorted(set(map(str, data)) - set(FIELD_KEYS))
    if unknown:
        raise FieldError(f"{source}: unknown key(s) {', '.join(unknown)} "
                         f"(allowed: {', '.join(FIELD_KEYS)})")
    name = data.get("name", Path(source).stem if source != "<memory>" else "field")
    if not isinstance(name, str) or not name.strip():
        raise FieldError(f"{source}: field 'name' must be a non-empty string")
    desc = data.get("description", "")
    if not isinstance(desc, str):
        raise FieldError(f"{source}: field 'description' must be a string")
    if data.get("boundary") is None:
        raise FieldError(f"{source}: missing field 'boundary' (a list of [x, y] vertices)")
    boundary = _vertices(data["boundary"], f"{source}: field 'boundary'")
    outer = _simple_polygon(boundary, f"{source}: field 'boundary'")
    raw_keep = data.get("keep_out") or []
    if not isinstance(raw_keep, list):
        raise FieldError(f"{source}: field 'keep_out' must be a list of polygons, got "
                         f"{type(raw_keep).__name__}")
    keep: list[tuple[tuple[float, float], ...]] = []
    for i, k in enumerate(raw_keep):
        where = f"{source}: keep_out {i}"
        pts = _vertices(k, where)
        poly = _simple_polygon(pts, where)
        if not poly.intersects(outer) or poly.intersection(outer).area <= 0.0:
            raise FieldError(f"{where}: lies outside the boundary (a keep-out must overlap the "
                             f"field; is it in the odometry frame?)")
        keep.append(pts)
    if keep:
        rest = outer.difference(shapely.union_all([Polygon(k) for k in keep]))
        if rest.area <= 1e-9 * outer.area:
            raise FieldError(f"{source}: field 'keep_out' covers the whole boundary; nothing "
                             f"is left to sweep")
    start = None
    if data.get("start") is not None:
        start = _as_field_error(parse_pose, data["start"], f"{source}: field 'start'")
        p = Point(start.x, start.y)
        if not outer.covers(p):
            raise FieldError(f"{source}: field 'start' ({start.x:g}, {start.y:g}) lies outside "
                             f"the boundary")
        for i, k in enumerate(keep):
            if Polygon(k).covers(p):
                raise FieldError(f"{source}: field 'start' ({start.x:g}, {start.y:g}) lies in "
                                 f"keep_out {i}")
    heading = None
    if data.get("heading") is not None:
        heading = _as_field_error(parse_number, data["heading"], f"{source}: field 'heading'")
        if abs(heading) > 100.0:
            raise FieldError(f"{source}: field 'heading' = {heading} rad is not a plausible "
                             f"direction")
        heading = math.remainder(heading, math.pi)   # a lane and its reverse are one direction
    return Field(name.strip(), boundary, tuple(keep), start, heading, desc, source)
