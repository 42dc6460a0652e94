"""The coverage planner's geometry of the field: where way-points may lie, the contours, the
lanes, the way in from the start, and the clearance of way-points from the edges.

Every way-point lies in the *way-point region* (:func:`waypoint_region`): the field eroded by
``W/2`` minus the keep-outs dilated by ``W/2``, for a swath ``W`` [m]. Units: metres and
radians, in the odometry frame.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import LineString, MultiPolygon, Point, Polygon, box
from shapely.geometry.base import BaseGeometry
from shapely.ops import nearest_points

from ssmr_control.core.transforms import Pose
from ssmr_control.coverage.field import Field, FieldError
from ssmr_control.coverage.settings import CLEARANCE_MARGIN, PlanSettings

__all__ = ["polygons", "waypoint_region"]


def polygons(geom: BaseGeometry) -> list[Polygon]:
    """The polygons of ``geom`` (a Polygon, MultiPolygon or collection), non-empty ones only."""
    if geom.is_empty:
        return []
    if isinstance(geom, Polygon):
        return [geom]
    return [g for part in getattr(geom, "geoms", ()) for g in polygons(part)]


def waypoint_region(fld: Field, swath: float) -> Polygon | MultiPolygon:
    """Where way-points may lie: at least ``swath / 2`` inside the boundary and outside every
    keep-out (plus :data:`CLEARANCE_MARGIN`) [m].
    """
    h = swath / 2.0 + CLEARANCE_MARGIN
    inner = fld.outer.buffer(-h, join_style="mitre")
    if fld.keep_out:
        inner = inner.difference(fld.obstacles.buffer(h, join_style="mitre"))
    return shapely.make_valid(inner) if not inner.is_valid else inner


def _auto_heading(region: BaseGeometry) -> float:
    """Along the longer side of the region's minimum rotated rectangle [rad]: the fewest lanes."""
    rect = region.minimum_rotated_rectangle
    pts = list(rect.exterior.coords) if isinstance(rect, Polygon) else [(0, 0), (1, 0)]
    best, heading = -1.0, 0.0
    for a, b in zip(pts, pts[1:]):
        d = math.hypot(b[0] - a[0], b[1] - a[1])
        if d > best + 1e-9:
            best, heading = d, math.atan2(b[1] - a[1], b[0] - a[0])
    return math.remainder(heading, math.pi)


def _lanes(rest: BaseGeometry, wp_region: BaseGeometry, swath: float, heading: float,
           settings: PlanSettings) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """Lanes that sweep ``rest`` (what the contours leave), along ``heading``, inside the
    way-point region.
    """
    parts = polygons(rest)
    if not parts:
        return []
    rot = affinity.rotate(shapely.union_all(parts), -heading, origin=(0.0, 0.0),
                          use_radians=True)
    wp_rot = affinity.rotate(wp_region, -heading, origin=(0.0, 0.0), use_radians=True)
    x0, y0, x1, y1 = rot.bounds
    # the outer lanes' sensor bands end at the extent's edges (their centres W/2 inside),
    # the others spread evenly between, at most W (1 - lane_overlap) apart
    span = max(y1 - y0 - swath, 0.0)
    n = 1 + max(0, math.ceil(span / (swath * (1.0 - settings.lane_overlap)) - 1e-9))
    step = span / (n - 1) if n > 1 else 0.0
    centres = [y0 + 0.5 * swath + k * step for k in range(n)] if span > 0 else [0.5 * (y0 + y1)]
    ext = settings.extension * swath
    out = []
    cos_h, sin_h = math.cos(heading), math.sin(heading)
    for k, yc in enumerate(centres):
        # each lane sweeps the band half-way to its neighbours (the outer ones to the edge)
        lo = y0 - 1.0 if k == 0 else yc - 0.5 * step
        hi = y1 + 1.0 if k == len(centres) - 1 else yc + 0.5 * step
        band = rot.intersection(box(x0 - 1.0, lo, x1 + 1.0, hi))
        for piece in sorted(polygons(band), key=lambda g: g.bounds[0]):
            a, _, b, _ = piece.bounds
            line = LineString([(a - ext, yc), (b + ext, yc)]).intersection(wp_rot)
            for seg in _lines(line):
                (ua, _), (ub, _) = seg.coords[0], seg.coords[-1]
                # keep only what overlaps the piece (the extension may reach a far part)
                if min(ua, ub) > b + ext or max(ua, ub) < a - ext:
                    continue
                p0 = (ua * cos_h - yc * sin_h, ua * sin_h + yc * cos_h)
                p1 = (ub * cos_h - yc * sin_h, ub * sin_h + yc * cos_h)
                out.append((p0, p1))
    return _dedupe_lanes(out)


def _lines(geom: BaseGeometry) -> list[LineString]:
    if geom.is_empty:
        return []
    if isinstance(geom, LineString):
        return [geom]
    return [g for part in getattr(geom, "geoms", ()) for g in _lines(part)]


def _dedupe_lanes(lanes: list[tuple[tuple[float, float], tuple[float, float]]]
                  ) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    seen = set()
    out = []
    for a, b in lanes:
        key = (round(a[0], 9), round(a[1], 9), round(b[0], 9), round(b[1], 9))
        if key not in seen:
            seen.add(key)
            out.append((a, b))
    return out


def _ring(coords: Sequence[Sequence[float]]) -> tuple[tuple[float, float], ...]:
    """A ring's vertices without the closing one, collinear vertices dropped."""
    line = shapely.simplify(LineString(coords), 1e-9)
    pts = [(float(x), float(y)) for x, y in line.coords]
    if len(pts) > 1 and pts[0] == pts[-1]:
        pts.pop()
    return tuple(pts)


def _connect_start(start: Pose, region: Polygon, fld: Field, swath: float
                   ) -> tuple[float, float] | None:
    """Where a start outside the way-point region joins it: the nearest point of the region,
    reached in a straight line that stays inside the field and out of the keep-outs. None if
    the start is in the region already.
    """
    p = Point(start.x, start.y)
    if region.buffer(2.0 * CLEARANCE_MARGIN).covers(p):
        return None
    q = nearest_points(region, p)[0]
    seg = LineString([(start.x, start.y), (q.x, q.y)])
    if not fld.outer.covers(seg) or (fld.keep_out and seg.intersects(fld.obstacles)):
        raise FieldError(f"{fld.source}: field 'start' ({start.x:g}, {start.y:g}): no straight "
                         f"way into the field's inner region (at least {swath / 2:g} m from "
                         f"the edges) that avoids the keep-outs; move the start")
    return (float(q.x), float(q.y))


def _first_clear(cands: Sequence[Pose], fld: Field, swath: float) -> Pose | None:
    """The first of ``cands`` at least ``swath / 2`` from every edge, or None."""
    ok = _clear([(c.x, c.y) for c in cands], fld, swath)
    for c, good in zip(cands, ok):
        if good:
            return c
    return None


def _clear(xy: Sequence[tuple[float, float]], fld: Field, swath: float) -> np.ndarray:
    """Which points are at least ``swath / 2`` inside the boundary and outside the keep-outs."""
    if len(xy) == 0:
        return np.zeros(0, bool)
    pts = shapely.points(np.asarray(xy, float).reshape(-1, 2))
    ok = np.asarray(shapely.covers(fld.outer, pts), bool)
    ok &= np.asarray(shapely.distance(fld.outer.exterior, pts), float) >= swath / 2.0
    if fld.keep_out:
        ok &= np.asarray(shapely.distance(fld.obstacles, pts), float) >= swath / 2.0
    return ok


def _check_clearance(wps: Sequence[Pose], fld: Field, swath: float) -> None:
    """Every way-point at least ``swath / 2`` inside the boundary and outside the keep-outs."""
    bad = ~_clear([(w.x, w.y) for w in wps], fld, swath)
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        raise AssertionError(f"planner bug: way-point {i} ({wps[i].x:g}, {wps[i].y:g}) is closer "
                             f"than {swath / 2:g} m to an edge")
