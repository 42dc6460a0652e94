"""A coverage plan for a skid-steer robot: contour passes, parallel lanes, turns on the spot.

:func:`plan_coverage` turns a :class:`~ssmr_control.coverage.field.Field` and a swath width
``W`` [m] (a sensor of width ``W`` centred on the robot, across its heading) into an ordinary
way-point :class:`~ssmr_control.core.mission.Mission`:

1. **Where the robot may go.** Every way-point lies in the *way-point region*: the field
   eroded by ``W/2`` minus the keep-outs dilated by ``W/2`` (mitred offsets, which never come
   closer than ``W/2``). An empty region (a field narrower than the swath) or one in several
   parts (a keep-out that cuts the field in two) is a
   :class:`~ssmr_control.coverage.field.FieldError`.
2. **Contours (headlands).** One pass along each ring of that region: around the inside of
   the boundary and around every keep-out, at ``W/2``. They sweep the strip of width ``W``
   along every edge, where lanes would leave their ends and the turns ragged.
3. **Lanes.** What the contours leave is cut into bands across the lane direction, at most
   ``W (1 - lane_overlap)`` wide, so neighbouring lanes overlap a little; each connected
   piece of a band gets one lane from its first to its last point along the lane direction
   (plus ``extension`` into the contour's strip).
4. **Order.** A tour over the contours and lanes from the start: greedy nearest element, then
   2-opt and relocation moves, on a cost of ``d + c |dtheta|`` [m] (the time bound of
   :func:`~ssmr_control.evaluation.controllers.t_star` times ``v_max``) with transits
   weighted up (they sweep swept ground). A transit follows the shortest path in the region
   (a visibility graph over its vertices), or two right-angle turns where that is cheaper
   than one sharp one.
5. **Turns, for the controller that drives them.** The ``robust`` law regulates the ICR
   point ``P``, ``x_ICR`` ahead of the reference point (docs/method.md §1), and a skid-steer
   robot turns on the spot about ``P``. So the route is ``P``'s, and the way-points are the
   reference point's poses ``x_ICR`` behind it (``PlanSettings.x_icr`` must be the
   controller's ``x_icr``). A corner is two way-points: the end of the leg (placed a
   tolerance beyond the corner, so that Algorithm 1 switches with ``P`` at the corner rather
   than a tolerance short of it, which would offset the next lane) and the turn (the new
   heading, ``P`` a tolerance along the new leg: the law turns towards it at full rate and
   drives onto the leg along its axis). A long leg gets one more way-point
   :data:`~ssmr_control.coverage.settings.ALIGN` along it, where the law's short-range
   authority removes the heading error left by the turn (towards a goal metres away,
   Algorithm 2 scales the yaw rate down with the speed and the error becomes a lateral drift
   of a centimetre or two). Legs are driven forwards unless ``PlanSettings.reverse`` allows
   either way (then whichever needs less rotation, by dynamic programming over the legs).

The mission's ``tolerance`` applies at every pass-through way-point, ``goal_tolerance`` at
the last. Units: metres and radians, in the odometry frame. docs/coverage.md has the
measurements behind the constants (:mod:`ssmr_control.coverage.settings`).

This module puts the steps together; the steps live beside it: the field's geometry (steps
1-3, :mod:`ssmr_control.coverage.region`), the tour (step 4,
:mod:`ssmr_control.coverage.tour`) and the turns (step 5, :mod:`ssmr_control.coverage.turns`).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any

import shapely
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.base import BaseGeometry

from ssmr_control.core.mission import Mission
from ssmr_control.core.transforms import Pose, wrap_angle
from ssmr_control.coverage.field import Field, FieldError
from ssmr_control.coverage.region import (
    _auto_heading,
    _check_clearance,
    _connect_start,
    _lanes,
    _ring,
    polygons,
    waypoint_region,
)
from ssmr_control.coverage.settings import (
    DEFAULT_GOAL_TOLERANCE,
    DEFAULT_LANE_OVERLAP,
    DEFAULT_TOLERANCE,
    MIN_LEG,
    MIN_PLANNED_COVERAGE,
    PlanSettings,
)
from ssmr_control.coverage.tour import _lane_variants, _ring_variants, _Tour, _Transit, _Variant
from ssmr_control.coverage.turns import _split_sharp_corners, _waypoints

__all__ = [
    "CoveragePlan",
    "PlanSettings",
    "plan_coverage",
    "waypoint_region",
    "polygons",
    "DEFAULT_TOLERANCE",
    "DEFAULT_GOAL_TOLERANCE",
    "DEFAULT_LANE_OVERLAP",
    "MIN_PLANNED_COVERAGE",
]


@dataclass(frozen=True)
class CoveragePlan:
    """A planned sweep and the mission that drives it.

    Attributes:
        field: the field.
        swath: sensor width W [m].
        heading: the lanes' direction [rad].
        mission: the way-point mission.
        route: the route's corners ``(x, y)`` in order, start first [m].
        lanes: each lane's two ends ``((x0, y0), (x1, y1))`` [m].
        contours: each contour's closed ring of vertices [m].
        lane_length: total length of the lanes [m].
        contour_length: total length of the contours [m].
        transit_length: length of the route that is neither [m].
        rotation: total rotation over the way-points [rad].
        planned_coverage: fraction of the field that the route's ideal sweep covers [-].
        reversed_legs: legs driven backwards (of ``len(route) - 1``).
        ideal: the way-points without the overshoot at corners: the poses whose
            ``t_star`` (:mod:`ssmr_control.evaluation.controllers`, at the ICR point) is the
            route's physical limit, its length over ``v_max`` plus ``c |dtheta| / v_max``.
        settings: how it was planned.
    """

    field: Field
    swath: float
    heading: float
    mission: Mission
    route: tuple[tuple[float, float], ...]
    lanes: tuple[tuple[tuple[float, float], tuple[float, float]], ...]
    contours: tuple[tuple[tuple[float, float], ...], ...]
    lane_length: float
    contour_length: float
    transit_length: float
    rotation: float
    planned_coverage: float
    reversed_legs: int
    ideal: tuple[Pose, ...] = ()
    settings: PlanSettings = PlanSettings()

    @property
    def route_length(self) -> float:
        """Length of the whole route [m]."""
        return self.lane_length + self.contour_length + self.transit_length

    def geofence(self, margin: float | None = None) -> dict[str, Any]:
        """The controller's geofence parameters for this field: the boundary's bounding box
        [m] (``geofence_*``; ``margin`` [m] adds ``geofence_margin``).
        """
        x0, y0, x1, y1 = self.field.outer.bounds
        out: dict[str, Any] = {"geofence_enabled": True, "geofence_x_min": float(x0),
                               "geofence_x_max": float(x1), "geofence_y_min": float(y0),
                               "geofence_y_max": float(y1)}
        if margin is not None:
            out["geofence_margin"] = float(margin)
        return out

    def summary(self) -> dict[str, Any]:
        """The plan's numbers, for ``--json``."""
        return {
            "field": self.field.name, "swath": self.swath, "heading": self.heading,
            "area_m2": self.field.area, "waypoints": len(self.mission.waypoints),
            "lanes": len(self.lanes), "contours": len(self.contours),
            "lane_length_m": self.lane_length, "contour_length_m": self.contour_length,
            "transit_length_m": self.transit_length, "route_length_m": self.route_length,
            "rotation_rad": self.rotation, "reversed_legs": self.reversed_legs,
            "planned_coverage": self.planned_coverage,
            "tolerance": self.mission.tolerance, "goal_tolerance": self.mission.goal_tolerance,
        }


def plan_coverage(fld: Field, swath: float, settings: PlanSettings = PlanSettings()
                  ) -> CoveragePlan:
    """Plan a sweep of ``fld`` with a sensor ``swath`` [m] wide (see the module docstring).

    Raises:
        FieldError: the swath is not a positive number, the field is narrower than the
            swath, a keep-out splits it, the start cannot reach it, or the sweep would cover
            less than :data:`MIN_PLANNED_COVERAGE` of it. The message says which and why.
    """
    src = fld.source
    if not (isinstance(swath, (int, float)) and math.isfinite(swath) and swath > 0.0):
        raise FieldError(f"{src}: swath must be a finite number > 0 [m], got {swath!r}")
    wp = _one_region(fld, swath)
    start = _start_pose(fld)
    entry = _connect_start(start, wp, fld, swath)
    heading = (settings.heading if settings.heading is not None else
               fld.heading if fld.heading is not None else _auto_heading(fld.region))
    heading = math.remainder(heading, math.pi)
    rings, lanes = _contours_and_lanes(fld.region, wp, swath, heading, settings)

    transit = _Transit(wp)
    route, kinds = _tour_route(fld, swath, rings, lanes, start, entry, transit, settings)
    pts, legs = _merge_short_legs(route, kinds)
    # the route is the path of the ICR point P, which a turn on the spot leaves in place;
    # the way-points are the reference point's poses, x_ICR behind P
    x_icr = settings.x_icr
    p0 = (start.x + x_icr * math.cos(start.theta), start.y + x_icr * math.sin(start.theta))
    if len(pts) > 1 and math.dist(p0, pts[1]) > MIN_LEG:
        pts[0] = p0
    pts, legs = _split_sharp_corners(pts, legs, transit, start.theta)
    wps, ideal, n_back = _waypoints(pts, start, fld, swath, settings)
    if not wps:
        raise FieldError(f"{src}: nothing to sweep at swath {swath:g} m")
    _check_clearance(wps, fld, swath)

    length = {"transit": 0.0, "contour": 0.0, "lane": 0.0}
    for (a, b), kind in zip(zip(pts, pts[1:]), legs):
        length[kind] += math.hypot(b[0] - a[0], b[1] - a[1])
    planned = _planned_coverage(fld, swath, start, wps)
    rotation = 0.0
    prev = start.theta
    for w in ideal:
        rotation += abs(float(wrap_angle(w.theta - prev)))
        prev = w.theta
    mission = _mission(fld, swath, wps, start, settings, len(rings), len(lanes), heading)
    return CoveragePlan(
        field=fld, swath=float(swath), heading=heading, mission=mission, route=tuple(pts),
        lanes=tuple(lanes), contours=tuple(rings), lane_length=length["lane"],
        contour_length=length["contour"], transit_length=length["transit"], rotation=rotation,
        planned_coverage=planned, reversed_legs=n_back, ideal=tuple(ideal), settings=settings,
    )


def _one_region(fld: Field, swath: float) -> Polygon:
    """The way-point region (step 1), which must be one piece (slivers dropped)."""
    src = fld.source
    parts = [g for g in polygons(waypoint_region(fld, swath)) if g.area > (0.05 * swath) ** 2]
    if not parts:
        x0, y0, x1, y1 = fld.outer.bounds
        raise FieldError(
            f"{src}: field 'boundary' is smaller than the swath: no point of the field "
            f"({x1 - x0:g} m x {y1 - y0:g} m, keep-outs excluded) is {swath / 2:g} m (half "
            f"the swath {swath:g} m) from its edges; use a narrower swath")
    if len(parts) > 1:
        sizes = ", ".join(f"{g.area:.3g} m²" for g in sorted(parts, key=lambda g: -g.area))
        raise FieldError(
            f"{src}: the field falls apart into {len(parts)} regions ({sizes}) that the robot "
            f"cannot drive between at {swath / 2:g} m from the edges and keep-outs (a keep-out "
            f"closer than the swath {swath:g} m to the boundary or to another keep-out); "
            f"move or merge the keep-outs, or use a narrower swath")
    return parts[0]


def _start_pose(fld: Field) -> Pose:
    """The field's start, else the odometry origin, which must then lie in the field."""
    start = fld.start if fld.start is not None else Pose(0.0, 0.0, 0.0)
    if fld.start is None:
        p = Point(start.x, start.y)
        if not fld.outer.covers(p) or (fld.keep_out and fld.obstacles.covers(p)):
            raise FieldError(f"{fld.source}: field 'start' is not given, so the robot starts at "
                             f"the odometry origin (0, 0), which lies outside the field or in a "
                             f"keep-out; give a start pose in the field")
    return start


def _contours_and_lanes(region: BaseGeometry, wp: Polygon, swath: float, heading: float,
                        settings: PlanSettings
                        ) -> tuple[list[tuple[tuple[float, float], ...]],
                                   list[tuple[tuple[float, float], tuple[float, float]]]]:
    """The contours (step 2: the rings of the way-point region ``wp``, unless
    ``settings.contours`` is off) and the lanes over what they leave of ``region`` (step 3).
    """
    rings = [_ring(r.coords) for r in (wp.exterior, *wp.interiors)] if settings.contours else []
    rings = [r for r in rings if len(r) >= 2]
    swept = shapely.union_all([LineString([*r, r[0]]).buffer(swath / 2.0) for r in rings])
    # what a sensor centred in the way-point region can reach at all (not a field's sharp
    # corners), less what the contours sweep
    reach = region.intersection(wp.buffer(swath / 2.0))
    rest = reach.difference(swept) if rings else reach
    # slivers thinner than 1 % of the swath (rounding at the contour's edge) are not lanes
    d = 0.005 * swath
    rest = rest.buffer(-d, join_style="mitre").buffer(d, join_style="mitre")
    return rings, _lanes(rest, wp, swath, heading, settings)


def _tour_route(fld: Field, swath: float, rings: list[tuple[tuple[float, float], ...]],
                lanes: list[tuple[tuple[float, float], tuple[float, float]]], start: Pose,
                entry: tuple[float, float] | None, transit: _Transit, settings: PlanSettings
                ) -> tuple[list[tuple[float, float]], list[str]]:
    """The route's corners in the tour's order (step 4) and the kind of each leg: start,
    [entry], then each element with its transit before it.
    """
    elements: list[list[_Variant]] = [_ring_variants(r) for r in rings]
    elements += [_lane_variants(a, b, settings.x_icr, transit) for a, b in lanes]
    if not elements:
        raise FieldError(f"{fld.source}: nothing to sweep at swath {swath:g} m")
    tour_start = start if entry is None else Pose(entry[0], entry[1], start.theta)
    tour = _Tour(elements, tour_start, transit, settings.c, settings.reverse, settings.x_icr)
    first = [0] if rings else []
    seq = tour.improve(tour.greedy(first), fixed=len(first))

    route: list[tuple[float, float]] = [(start.x, start.y)]
    kinds: list[str] = []      # of each leg: 'transit', 'contour', 'lane'
    if entry is not None:
        route.append(entry)
        kinds.append("transit")
    n_rings = len(rings)
    prev_item: tuple[int, int] | None = None
    for e, v in seq:
        var = elements[e][v]
        path = tour.link_path(prev_item, (e, v))[1]
        prev_item = (e, v)
        for q in path[1:]:
            route.append(q)
            kinds.append("transit")
        for q in var.points[1:]:
            route.append(q)
            kinds.append("contour" if e < n_rings else "lane")
    return route, kinds


def _merge_short_legs(route: list[tuple[float, float]], kinds: list[str]
                      ) -> tuple[list[tuple[float, float]], list[str]]:
    """Legs shorter than :data:`~ssmr_control.coverage.settings.MIN_LEG` merged into the next
    (their corner moves by that much); the last corner is kept.
    """
    pts: list[tuple[float, float]] = [route[0]]
    legs: list[str] = []
    for i, (q, kind) in enumerate(zip(route[1:], kinds)):
        if math.hypot(q[0] - pts[-1][0], q[1] - pts[-1][1]) > MIN_LEG or i == len(kinds) - 1:
            pts.append(q)
            legs.append(kind)
    return pts, legs


def _planned_coverage(fld: Field, swath: float, start: Pose, wps: list[Pose]) -> float:
    """The fraction of the field the way-points' ideal sweep covers; below
    :data:`MIN_PLANNED_COVERAGE` the plan is refused.
    """
    region = fld.region
    reach_line = LineString([(w.x, w.y) for w in (start, *wps)])
    planned = float(reach_line.buffer(swath / 2.0).intersection(region).area / region.area)
    if planned < MIN_PLANNED_COVERAGE:
        raise FieldError(
            f"{fld.source}: cannot be covered at swath {swath:g} m: the planned sweep reaches "
            f"{100 * planned:.1f} % of the field (parts narrower than the swath, or too close "
            f"to the keep-outs); use a narrower swath")
    return planned


def _mission(fld: Field, swath: float, wps: list[Pose], start: Pose, settings: PlanSettings,
             n_rings: int, n_lanes: int, heading: float) -> Mission:
    """The way-point mission that drives the plan."""
    return Mission(
        name=f"{fld.name}_coverage",
        waypoints=tuple(wps),
        tolerance=settings.tolerance,
        goal_tolerance=settings.goal_tolerance,
        start=start,
        description=(f"coverage of {fld.name} at swath {swath:g} m: {n_rings} contour(s), "
                     f"{n_lanes} lane(s) at heading {heading:.4g} rad "
                     f"(ssmr mission coverage)"),
        source=f"{fld.source} (planned)",
    )
