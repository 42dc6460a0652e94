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
   :data:`ALIGN` along it, where the law's short-range authority removes the heading error
   left by the turn (towards a goal metres away, Algorithm 2 scales the yaw rate down with
   the speed and the error becomes a lateral drift of a centimetre or two). Legs are driven
   forwards unless ``PlanSettings.reverse`` allows either way (then whichever needs less
   rotation, by dynamic programming over the legs).

The mission's ``tolerance`` applies at every pass-through way-point, ``goal_tolerance`` at
the last. Units: metres and radians, in the odometry frame. docs/coverage.md has the
measurements behind the constants below.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Sequence

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import LineString, MultiPolygon, Point, Polygon, box
from shapely.geometry.base import BaseGeometry
from shapely.ops import nearest_points

from ssmr_control.core.mission import Mission
from ssmr_control.core.model import HALF_TRACK
from ssmr_control.core.params import NODE_X_ICR
from ssmr_control.core.transforms import Pose, wrap_angle
from ssmr_control.coverage.field import Field, FieldError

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

#: Pass-through tolerance (epsilon on Sigma, eq. 10) of a coverage mission [-]. Smaller than a
#: paper mission's 0.1: the heading error left at a switch drifts a lane sideways (0.03:
#: 0.991 of the sample field covered on the kinematic plant, 0.02: 0.996).
DEFAULT_TOLERANCE = 0.02
#: Goal tolerance at the last way-point [-], as in the paper missions.
DEFAULT_GOAL_TOLERANCE = 1e-3
#: Neighbouring lanes overlap by at least this fraction of the swath [-].
DEFAULT_LANE_OVERLAP = 0.05
#: Lanes reach this fraction of the swath into the contour's strip at both ends [-].
DEFAULT_EXTENSION = 0.0
#: A plan whose ideal sweep covers less than this of the field is refused [-].
MIN_PLANNED_COVERAGE = 0.9
#: Way-points keep this much more than W/2 from the edges [m] (rounding in the offsets).
CLEARANCE_MARGIN = 1e-4
#: The turn way-point puts P this many tolerances along the new leg [-].
TURN_STEP = 1.0
#: At a corner P stops this many tolerances short of it (or past it) [-]; see _waypoints.
TURN_BIAS = 0.2
#: After a turn, a leg longer than :data:`ALIGN_MIN_LEG` gets a way-point this far along [m].
ALIGN = 0.4
ALIGN_MIN_LEG = 1.0
#: Corners that turn by more than this are split in two [rad] (just over a right angle: a
#: right angle's goal stays ahead of the robot by :data:`TURN_BIAS`).
MAX_TURN = math.radians(91.0)
#: Sharp corners are split with a hop this long [m].
HOP = 0.2
#: A metre of transit costs this much more than a metre of sweeping in the tour [-]: it
#: sweeps ground swept already (overlap).
TRANSIT_WEIGHT = 1.0
#: Tour cost of leaving the start on an element's entry in another direction than the robot
#: faces [m] (see _Tour.link_path).
START_TURN_PENALTY = 10.0
#: Legs shorter than this are merged into the next one [m].
MIN_LEG = 1e-3
#: A turn smaller than this is left to the law on the way [rad].
MIN_TURN = 1e-3


@dataclass(frozen=True)
class PlanSettings:
    """How to plan. All optional.

    Attributes:
        tolerance: pass-through tolerance of the mission [-].
        goal_tolerance: goal tolerance at the last way-point [-].
        lane_overlap: least overlap of neighbouring lanes, a fraction of the swath [-].
        extension: how far lanes reach into the contours' strip, a fraction of the swath [-].
        heading: lane direction [rad]; None: the field's, else along its longest extent.
        c: half the track width, to weigh rotation against distance [m].
        x_icr: the controller's ``x_icr`` [m]: the ICR point P it regulates is this far ahead
            of the reference point, and a turn on the spot turns about P (the node's default,
            0, for wheel odometry that tracks P itself, docs/method.md).
        reverse: let legs be driven backwards where that needs less rotation. Off by
            default: with wheel odometry (which pivots about its own point) and the
            controller's default ``x_icr``, the point the law regulates lies *behind* the
            pivot of a robot driving backwards, and a near goal makes it spin (measured on the
            MuJoCo robot); on a plant that matches ``x_icr`` reversing works.
        contours: sweep the contours (headlands); without them only lanes are planned.
    """

    tolerance: float = DEFAULT_TOLERANCE
    goal_tolerance: float = DEFAULT_GOAL_TOLERANCE
    lane_overlap: float = DEFAULT_LANE_OVERLAP
    extension: float = DEFAULT_EXTENSION
    heading: float | None = None
    c: float = HALF_TRACK
    x_icr: float = NODE_X_ICR
    reverse: bool = False
    contours: bool = True

    def __post_init__(self) -> None:
        for name in ("tolerance", "goal_tolerance", "c"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise FieldError(f"{name} must be a finite number > 0, got {v!r}")
        if not 0.0 <= self.lane_overlap < 0.5:
            raise FieldError(f"lane_overlap must be in [0, 0.5), got {self.lane_overlap!r}")
        if not (math.isfinite(self.x_icr) and abs(self.x_icr) <= 1.0):
            raise FieldError(f"x_icr must be a finite number in [-1, 1] m, got {self.x_icr!r}")
        if not 0.0 <= self.extension <= 1.0:
            raise FieldError(f"extension must be in [0, 1], got {self.extension!r}")
        if self.heading is not None and not math.isfinite(self.heading):
            raise FieldError(f"heading must be finite, got {self.heading!r}")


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


# -- the transit graph --------------------------------------------------------------------

class _Transit:
    """Shortest paths inside the way-point region: straight where visible, else through the
    region's vertices (a visibility graph; Floyd-Warshall on a few dozen vertices).
    """

    def __init__(self, region: Polygon) -> None:
        self.region = region
        self._check = region.buffer(1e-7)
        shapely.prepare(self._check)
        self._loose = region.buffer(2.0 * CLEARANCE_MARGIN)
        shapely.prepare(self._loose)
        self._seen: dict[tuple[float, float, float, float, bool], bool] = {}
        verts: list[tuple[float, float]] = []
        for ring in (region.exterior, *region.interiors):
            verts += [tuple(map(float, p)) for p in list(ring.coords)[:-1]]  # type: ignore[misc]
        self.v = np.array(verts, float).reshape(-1, 2)
        n = len(self.v)
        d = np.full((n, n), np.inf)
        np.fill_diagonal(d, 0.0)
        for i in range(n):
            ok = self._visible_many(self.v[i], self.v)
            dist = np.hypot(*(self.v - self.v[i]).T)
            d[i, ok] = dist[ok]
        self.nxt = np.tile(np.arange(n), (n, 1))
        for k in range(n):
            via = d[:, k:k + 1] + d[k:k + 1, :]
            better = via < d
            d = np.where(better, via, d)
            self.nxt = np.where(better, self.nxt[:, k:k + 1], self.nxt)
        self.d = d
        self._cache: dict[tuple[float, float, float, float], list[tuple[float, float]]] = {}

    def _visible_many(self, p: np.ndarray, qs: np.ndarray) -> np.ndarray:
        if len(qs) == 0:
            return np.zeros(0, bool)
        lines = shapely.linestrings(np.stack([np.broadcast_to(p, qs.shape), qs], axis=1))
        same = np.hypot(*(qs - p).T) < 1e-12
        return np.asarray(shapely.covers(self._check, lines), bool) | same

    def visible(self, p: Sequence[float], q: Sequence[float], loose: bool = False) -> bool:
        """The straight segment ``p -> q`` lies in the region (``loose``: or within
        ``2 CLEARANCE_MARGIN`` of it).
        """
        key = (float(p[0]), float(p[1]), float(q[0]), float(q[1]), loose)
        hit = self._seen.get(key)
        if hit is None:
            seg = LineString([key[:2], key[2:4]])
            hit = self._seen[key] = bool((self._loose if loose else self._check).covers(seg))
        return hit

    def path(self, p: Sequence[float], q: Sequence[float]) -> list[tuple[float, float]]:
        """The shortest path ``p -> ... -> q`` in the region, its corners included [m]."""
        key = (float(p[0]), float(p[1]), float(q[0]), float(q[1]))
        if key in self._cache:
            return self._cache[key]
        a, b = (float(p[0]), float(p[1])), (float(q[0]), float(q[1]))
        if self.visible(a, b) or len(self.v) == 0:
            out = [a, b]
        else:
            pa = np.asarray(a)
            pb = np.asarray(b)
            va = self._visible_many(pa, self.v)
            vb = self._visible_many(pb, self.v)
            da = np.where(va, np.hypot(*(self.v - pa).T), np.inf)
            db = np.where(vb, np.hypot(*(self.v - pb).T), np.inf)
            tot = da[:, None] + self.d + db[None, :]
            i, j = np.unravel_index(int(np.argmin(tot)), tot.shape)
            if not math.isfinite(float(tot[i, j])):
                out = [a, b]   # not connected: the region check refused such a field already
            else:
                mid = [int(i)]
                while mid[-1] != j:
                    mid.append(int(self.nxt[mid[-1], j]))
                out = [a, *[(float(self.v[k, 0]), float(self.v[k, 1])) for k in mid], b]
        self._cache[key] = out
        return out


# -- the elements of the tour -----------------------------------------------------------------

@dataclass(frozen=True)
class _Variant:
    """One way to sweep an element: its corners in order (entry first, exit last)."""

    points: tuple[tuple[float, float], ...]

    @property
    def entry(self) -> tuple[float, float]:
        return self.points[0]

    @property
    def exit(self) -> tuple[float, float]:
        return self.points[-1]

    @property
    def entry_dir(self) -> float:
        return _direction(self.points[0], self.points[1]) if len(self.points) > 1 else math.nan

    @property
    def exit_dir(self) -> float:
        return _direction(self.points[-2], self.points[-1]) if len(self.points) > 1 else math.nan


def _direction(a: Sequence[float], b: Sequence[float]) -> float:
    """Direction of ``a -> b`` [rad] (nan for a zero-length leg)."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    return math.atan2(dy, dx) if dx * dx + dy * dy > 1e-18 else math.nan


def _turn(a: float, b: float, reverse: bool) -> float:
    """Rotation between two directions of motion [rad], 0 if either is undefined. With
    ``reverse`` a leg may be driven backwards (at most ``pi/2``); without, a turn sharper than
    :data:`MAX_TURN` costs ``pi`` more (it is split, see :func:`_split_sharp_corners`).
    """
    if not (math.isfinite(a) and math.isfinite(b)):
        return 0.0
    d = abs(float(wrap_angle(b - a)))
    if reverse:
        return min(d, math.pi - d)
    return d + (math.pi if d > MAX_TURN else 0.0)


def _polyline_cost(points: Sequence[tuple[float, float]], c: float, reverse: bool) -> float:
    """``length + c * rotation`` of a polyline [m] (:func:`_turn` at its corners)."""
    cost = 0.0
    prev = math.nan
    for a, b in zip(points, points[1:]):
        d = math.hypot(b[0] - a[0], b[1] - a[1])
        if d <= 1e-12:
            continue
        h = math.atan2(b[1] - a[1], b[0] - a[0])
        cost += d + c * _turn(prev, h, reverse)
        prev = h
    return cost


def _lane_variants(a: tuple[float, float], b: tuple[float, float], x_icr: float,
                   transit: _Transit) -> list[_Variant]:
    """A lane swept either way. The route is the ICR point's, which runs ``x_icr`` [m] ahead
    of the sensor: the lane is moved that far forwards, so that the sensor, not P, sweeps it
    from end to end (unless that leaves the way-point region).
    """
    out = []
    for p, q in ((a, b), (b, a)):
        d = math.dist(p, q)
        if d > 1e-12:
            ux, uy = (q[0] - p[0]) / d, (q[1] - p[1]) / d
            p2 = (p[0] + x_icr * ux, p[1] + x_icr * uy)
            q2 = (q[0] + x_icr * ux, q[1] + x_icr * uy)
            if transit.visible(p2, q2):
                p, q = p2, q2
        out.append(_Variant((p, q)))
    return out


def _intersect(p: Sequence[float], hp: float, q: Sequence[float], hq: float
               ) -> tuple[float, float] | None:
    """Where the line through ``p`` along ``hp`` meets the line through ``q`` along ``hq`` (at
    least :data:`MIN_LEG` from both points), or None.
    """
    ux, uy = math.cos(hp), math.sin(hp)
    vx, vy = math.cos(hq), math.sin(hq)
    den = ux * vy - uy * vx
    if abs(den) < 1e-9:
        return None
    t = ((q[0] - p[0]) * vy - (q[1] - p[1]) * vx) / den
    via = (p[0] + t * ux, p[1] + t * uy)
    if abs(t) < MIN_LEG or math.hypot(via[0] - q[0], via[1] - q[1]) < MIN_LEG:
        return None
    return via


def _ring_variants(ring: Sequence[tuple[float, float]]) -> list[_Variant]:
    """A closed contour entered (and left) at each of its vertices, either way round."""
    n = len(ring)
    out = []
    for i in range(n):
        fwd = tuple(ring[(i + k) % n] for k in range(n + 1))
        out.append(_Variant(fwd))
        out.append(_Variant(fwd[::-1]))
    return out


class _Tour:
    """The order and direction of the elements: greedy, then 2-opt and relocation."""

    def __init__(self, elements: list[list[_Variant]], start: Pose,
                 transit: _Transit, c: float, reverse: bool, x_icr: float) -> None:
        self.el = elements
        self.start = start
        self.transit = transit
        self.c = c
        self.reverse = reverse
        self.x_icr = x_icr
        self._cost: dict[tuple[Any, ...], tuple[float, list[tuple[float, float]]]] = {}

    def link(self, a: tuple[int, int] | None, b: tuple[int, int]) -> float:
        """Cost of going from the exit of variant ``a`` (None: the start) to the entry of ``b``."""
        return self.link_path(a, b)[0]

    def link_path(self, a: tuple[int, int] | None, b: tuple[int, int]
                  ) -> tuple[float, list[tuple[float, float]]]:
        """The cheapest transit from the exit of ``a`` to the entry of ``b`` and its cost: the
        shortest path in the region, or a path with one corner where a line through the exit
        (along its direction or across it) meets one through the entry (likewise): right
        angles instead of one sharp turn.
        """
        key = (a, b)
        if key in self._cost:
            return self._cost[key]
        vb = self.el[b[0]][b[1]]
        if a is None:
            p, h = (self.start.x, self.start.y), self.start.theta
        else:
            va = self.el[a[0]][a[1]]
            p, h = va.exit, va.exit_dir
        q, hq = vb.entry, vb.entry_dir
        options = [self.transit.path(p, q)]
        if math.isfinite(h) and math.isfinite(hq):
            for hp_, hq_ in ((h, hq), (h, hq + 0.5 * math.pi), (h + 0.5 * math.pi, hq),
                             (h + 0.5 * math.pi, hq + 0.5 * math.pi)):
                via = _intersect(p, hp_, q, hq_)
                if via is not None and self.transit.visible(p, via) and self.transit.visible(
                        via, q):
                    options.append([p, via, q])
        # starting on an element's entry, the robot must leave along its own heading: P is
        # x_icr ahead of it, and turning there would slant the element's first leg
        at_start = a is None and math.dist(p, q) <= max(abs(self.x_icr), MIN_LEG) + 1e-9
        if at_start and _turn(h, hq, self.reverse) > MIN_TURN and abs(self.x_icr) > MIN_LEG:
            options = [[p, q]]
            start_penalty = START_TURN_PENALTY
        else:
            start_penalty = 0.0
        best: tuple[float, list[tuple[float, float]]] | None = None
        for path in options:
            dirs = [_direction(u, v) for u, v in zip(path, path[1:])
                    if math.hypot(v[0] - u[0], v[1] - u[1]) > 1e-12]
            first = dirs[0] if dirs else hq
            last = dirs[-1] if dirs else h
            cost = _polyline_cost(path, self.c, self.reverse) + self.c * (
                _turn(h, first, self.reverse) + _turn(last, hq, self.reverse))
            # a transit sweeps ground already swept: it costs overlap as well as time
            cost += TRANSIT_WEIGHT * sum(math.dist(u, v) for u, v in zip(path, path[1:]))
            cost += start_penalty
            if best is None or cost < best[0] - 1e-12:
                best = (cost, path)
        assert best is not None
        self._cost[key] = best
        return best

    def total(self, seq: list[tuple[int, int]]) -> float:
        cost = self.link(None, seq[0]) if seq else 0.0
        for a, b in zip(seq, seq[1:]):
            cost += self.link(a, b)
        return cost

    def _flip(self, item: tuple[int, int]) -> tuple[int, int]:
        """The same element swept the other way (a lane's other end, a ring the other way)."""
        e, v = item
        return (e, v ^ 1)

    def greedy(self, first: list[int]) -> list[tuple[int, int]]:
        """Nearest next element; ``first`` are swept first, in that order."""
        left = set(range(len(self.el)))
        seq: list[tuple[int, int]] = []
        prev: tuple[int, int] | None = None
        order = list(first)
        while left:
            cands = [order.pop(0)] if order else sorted(left)
            best = min(((self.link(prev, (e, v)), e, v) for e in cands
                        for v in range(len(self.el[e]))))
            item = (best[1], best[2])
            seq.append(item)
            left.discard(item[0])
            prev = item
        return seq

    def _pair(self, seq: list[tuple[int, int]], k: int) -> float:
        """Cost of the link into position ``k`` (from the start for ``k == 0``)."""
        return self.link(seq[k - 1] if k > 0 else None, seq[k])

    def improve(self, seq: list[tuple[int, int]], fixed: int, rounds: int = 50
                ) -> list[tuple[int, int]]:
        """2-opt (reverse a stretch, each element swept the other way) and relocation of one
        element (either way round, or for a ring at any vertex), until neither helps.
        ``fixed`` elements at the front stay where they are (their variant may change).
        Each move is priced by the links it changes: O(1) for a relocation, and for a 2-opt
        move through running sums of the links forwards and of the flipped stretch backwards.
        """
        seq = list(seq)
        for _ in range(rounds):
            improved = False
            n = len(seq)
            # running sums: fwd[k] = links into 1..k, rev[k] = flipped links k -> k-1, summed
            fwd = [0.0] * (n + 1)
            rev = [0.0] * (n + 1)
            for k in range(1, n):
                fwd[k] = fwd[k - 1] + self.link(seq[k - 1], seq[k])
                rev[k] = rev[k - 1] + self.link(self._flip(seq[k]), self._flip(seq[k - 1]))
            for i in range(fixed, n):
                before = seq[i - 1] if i > 0 else None
                for j in range(i + 1, n):
                    old = self._pair(seq, i) + (fwd[j] - fwd[i])
                    new = self.link(before, self._flip(seq[j])) + (rev[j] - rev[i])
                    if j + 1 < n:
                        old += self.link(seq[j], seq[j + 1])
                        new += self.link(self._flip(seq[i]), seq[j + 1])
                    if new < old - 1e-9:
                        flipped = [self._flip(x) for x in reversed(seq[i:j + 1])]
                        seq = seq[:i] + flipped + seq[j + 1:]
                        improved = True
                        break
                if improved:
                    break
            if improved:
                continue
            for i in range(n):
                e = seq[i][0]
                here = self._pair(seq, i) + (self._pair(seq, i + 1) if i + 1 < n else 0.0)
                for v in range(len(self.el[e])):
                    cand = seq[:i] + [(e, v)] + seq[i + 1:]
                    there = self._pair(cand, i) + (self._pair(cand, i + 1) if i + 1 < n else 0.0)
                    if there < here - 1e-9:
                        seq, here, improved = cand, there, True
            for i in range(fixed, n):
                e = seq[i][0]
                rest = seq[:i] + seq[i + 1:]
                removed = (self._pair(seq, i) + (self._pair(seq, i + 1) if i + 1 < n else 0.0)
                           - (self._pair(rest, i) if i < len(rest) else 0.0))
                done = False
                for j in range(fixed, len(rest) + 1):
                    if j == i:
                        continue
                    prev = rest[j - 1] if j > 0 else None
                    nxt = rest[j] if j < len(rest) else None
                    base = self.link(prev, nxt) if nxt is not None else 0.0
                    for v in range(len(self.el[e])):
                        add = self.link(prev, (e, v)) + (self.link((e, v), nxt)
                                                         if nxt is not None else 0.0)
                        if add - base < removed - 1e-9:
                            seq = rest[:j] + [(e, v)] + rest[j:]
                            improved = done = True
                            break
                    if done:
                        break
                if done:
                    break
            if not improved:
                break
        return seq


# -- headings -----------------------------------------------------------------------------------

def _headings(legs: Sequence[float], start_heading: float, c: float,
              reverse_ok: Sequence[bool] | None = None) -> tuple[list[float], int]:
    """Forward or backward on each leg, whichever needs the least rotation overall.

    ``legs`` are the directions of motion [rad]; the robot's heading on leg k is ``legs[k]``
    (forwards) or ``legs[k] + pi`` (backwards). Dynamic programming over the legs, starting
    from ``start_heading``, on ``c |dtheta|`` plus a small price per backward leg (forwards on a
    tie); ``reverse_ok[k]`` False forbids leg k backwards. Returns the headings and how many
    legs are driven backwards.
    """
    if not legs:
        return [], 0
    back_price = 1e-6
    cost = np.zeros(2)
    choice: list[tuple[int, int]] = []
    for k, d in enumerate(legs):
        opts = (d, d + math.pi)
        new = np.zeros(2)
        arg = [0, 0]
        for s, h in enumerate(opts):
            if k == 0:
                new[s] = c * abs(float(wrap_angle(h - start_heading)))
            else:
                prev = (legs[k - 1], legs[k - 1] + math.pi)
                tr = [cost[q] + c * abs(float(wrap_angle(h - prev[q]))) for q in (0, 1)]
                arg[s] = int(np.argmin(tr))
                new[s] = tr[arg[s]]
            new[s] += back_price * s
            if s == 1 and reverse_ok is not None and not reverse_ok[k]:
                new[s] = math.inf
        cost = new
        choice.append((arg[0], arg[1]))
    s = int(np.argmin(cost))
    states = [s]
    for k in range(len(legs) - 1, 0, -1):
        s = choice[k][s]
        states.append(s)
    states.reverse()
    heads = [float(wrap_angle(legs[k] + math.pi * st)) for k, st in enumerate(states)]
    return heads, int(sum(states))


# -- the plan -----------------------------------------------------------------------------------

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


def _split_sharp_corners(pts: Sequence[tuple[float, float]], kinds: Sequence[str],
                         transit: _Transit, start_heading: float
                         ) -> tuple[list[tuple[float, float]], list[str]]:
    """Corners that turn by more than :data:`MAX_TURN` get a hop of :data:`HOP` along
    the mean of the two directions, so that each turn's goal lies ahead of the robot: behind
    it, the law would drive there backwards (see ``PlanSettings.reverse``). The hop is made
    only before a transit leg (a lane or a contour keeps its line) and where both new legs
    stay in the way-point region.
    """
    out: list[tuple[float, float]] = []
    out_kinds: list[str] = []
    for k in range(0, len(pts) - 1):
        c, b = pts[k], pts[k + 1]
        d1 = start_heading if k == 0 else _direction(out[-1], c)
        d2 = _direction(c, b)
        turn = float(wrap_angle(d2 - d1)) if math.isfinite(d1) and math.isfinite(d2) else 0.0
        out.append((float(c[0]), float(c[1])))
        if k > 0:
            out_kinds.append(kinds[k - 1])
        if abs(turn) > MAX_TURN and kinds[k] == "transit":   # never into a lane or contour
            mid = d1 + 0.5 * turn
            for length in (HOP, 0.5 * HOP):
                hop = (c[0] + length * math.cos(mid), c[1] + length * math.sin(mid))
                # (the start may lie on the region's edge, at exactly half the swath)
                if transit.visible(c, hop, loose=k == 0) and transit.visible(hop, b):
                    out.append(hop)
                    out_kinds.append("transit")
                    break
    out.append((float(pts[-1][0]), float(pts[-1][1])))
    out_kinds.append(kinds[-1])
    return out, out_kinds


def _waypoints(pts: Sequence[tuple[float, float]], start: Pose, fld: Field, swath: float,
               settings: PlanSettings) -> tuple[list[Pose], list[Pose], int]:
    """The mission's way-points along the route ``pts`` of the ICR point P [m].

    On leg k (P from ``pts[k]`` to ``pts[k+1]``, direction ``m``) the heading is ``h`` with
    ``(cos h, sin h) = s m``, ``s = +1`` forwards, ``-1`` backwards; the reference point is
    ``P - x_ICR (cos h, sin h)``. A corner gets two way-points:

    - the leg's end, with P at the corner: placed ``tolerance`` beyond it along the leg, so
      that Algorithm 1 switches (``Sigma < tolerance``) with P at the corner and not short
      of it (where a lane begins, falling short would be a lateral offset of the lane).
      Less :data:`TURN_BIAS` tolerances when the next leg is driven the same way (P stops
      just short), more when not (just past): at a right angle the next goal would
      otherwise lie exactly abeam, where the ``robust`` law's choice between driving
      forwards and backwards is a toss-up, and the wrong one turns the robot 270 degrees;
    - the turn: the new heading, with P ``TURN_STEP`` tolerances along the new leg. The
      ``robust`` law then turns towards P's goal at full rate and drives onto the leg from
      behind, along its axis: fast. (With P's goal exactly where P is, its bearing is
      undefined and the law turns slowly, driven by the bearing to a point millimetres away.)
      A leg longer than :data:`ALIGN_MIN_LEG` gets one more way-point :data:`ALIGN` along it.

    A way-point that would come closer than ``swath / 2`` to an edge is moved back: the
    overshoot is dropped, and a forward turn at a convex contour corner puts the reference
    point on the corner (P then moves ``x_ICR`` along the new leg after turning). Legs whose
    backward way-points would not be clear are driven forwards.

    Returns the way-points, the same without the overshoots (the route's ideal poses), and
    the number of legs driven backwards.
    """
    x = settings.x_icr
    tol = settings.tolerance
    n = len(pts) - 1
    if n <= 0:
        return [], [], 0
    m = [(b[0] - a[0], b[1] - a[1]) for a, b in zip(pts, pts[1:])]
    legs_len = [math.hypot(dx, dy) for dx, dy in m]
    m = [(dx / math.hypot(dx, dy), dy / math.hypot(dx, dy)) for dx, dy in m]
    rev_pts = [(pts[k + 1][0] + x * m[k][0], pts[k + 1][1] + x * m[k][1]) for k in range(n)]
    rev_pts += [(pts[k][0] + x * m[k][0], pts[k][1] + x * m[k][1]) for k in range(n)]
    ok = _clear(rev_pts, fld, swath)
    reverse_ok = [settings.reverse and bool(ok[k] and ok[n + k]) for k in range(n)]
    dirs = [math.atan2(dy, dx) for dx, dy in m]
    heads, n_back = _headings(dirs, start.theta, settings.c, reverse_ok)

    def pose(q: tuple[float, float], k: int, along: float, h: float) -> Pose:
        sgn = math.cos(float(wrap_angle(heads[k] - dirs[k])))  # +1 forwards, -1 backwards
        off = along - x * sgn
        return Pose(q[0] + off * m[k][0], q[1] + off * m[k][1], float(wrap_angle(h)))

    wps: list[Pose] = []
    ideal: list[Pose] = []
    prev_h = start.theta
    for k in range(n):
        h = heads[k]
        dh = float(wrap_angle(h - prev_h))
        if abs(dh) > MIN_TURN:
            step = min(TURN_STEP * tol, 0.5 * legs_len[k])
            c0 = pts[k]
            if k == 0:
                # the start: no corner to stop short of, so the goal itself goes a little
                # ahead of the robot (see TURN_BIAS)
                b = TURN_BIAS * tol
                c0 = (c0[0] + b * math.cos(prev_h), c0[1] + b * math.sin(prev_h))
            cands = [pose(c0, k, step, h), pose(pts[k], k, step, h), pose(pts[k], k, 0.0, h),
                     Pose(pts[k][0], pts[k][1], float(wrap_angle(h)))]
            turn = _first_clear(cands, fld, swath)
            if turn is not None:   # (none is clear only at a start near the edge)
                wps.append(turn)
            ideal.append(pose(pts[k], k, 0.0, h))
            if legs_len[k] > ALIGN_MIN_LEG:
                align = pose(pts[k], k, ALIGN, h)
                if _clear([(align.x, align.y)], fld, swath)[0]:
                    wps.append(align)
        turn_next = k < n - 1 and abs(float(wrap_angle(heads[k + 1] - h))) > MIN_TURN
        cands = []
        if turn_next:
            # P stops a little short of the corner if this leg and the next are driven the
            # same way, a little past it if not: the next turn's goal then lies on the side
            # that makes the law choose the next leg's direction, even at a right angle
            same = math.cos(float(wrap_angle(h - dirs[k]))) * math.cos(
                float(wrap_angle(heads[k + 1] - dirs[k + 1])))
            cands.append(pose(pts[k + 1], k, tol - same * TURN_BIAS * tol, h))
        cands.append(pose(pts[k + 1], k, 0.0, h))
        end = Pose(pts[k + 1][0], pts[k + 1][1], float(wrap_angle(h)))
        wps.append(_first_clear(cands, fld, swath) or end)
        ideal.append(pose(pts[k + 1], k, 0.0, h))
        prev_h = h
    return wps, ideal, n_back


def _first_clear(cands: Sequence[Pose], fld: Field, swath: float) -> Pose | None:
    """The first of ``cands`` at least ``swath / 2`` from every edge, or None."""
    ok = _clear([(c.x, c.y) for c in cands], fld, swath)
    for c, good in zip(cands, ok):
        if good:
            return c
    return None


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
    region = fld.region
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
    wp = parts[0]
    start = fld.start if fld.start is not None else Pose(0.0, 0.0, 0.0)
    if fld.start is None:
        p = Point(start.x, start.y)
        if not fld.outer.covers(p) or (fld.keep_out and fld.obstacles.covers(p)):
            raise FieldError(f"{src}: field 'start' is not given, so the robot starts at the "
                             f"odometry origin (0, 0), which lies outside the field or in a "
                             f"keep-out; give a start pose in the field")
    entry = _connect_start(start, wp, fld, swath)
    heading = (settings.heading if settings.heading is not None else
               fld.heading if fld.heading is not None else _auto_heading(region))
    heading = math.remainder(heading, math.pi)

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
    lanes = _lanes(rest, wp, swath, heading, settings)

    transit = _Transit(wp)
    elements: list[list[_Variant]] = [_ring_variants(r) for r in rings]
    elements += [_lane_variants(a, b, settings.x_icr, transit) for a, b in lanes]
    if not elements:
        raise FieldError(f"{src}: nothing to sweep at swath {swath:g} m")
    tour_start = start if entry is None else Pose(entry[0], entry[1], start.theta)
    tour = _Tour(elements, tour_start, transit, settings.c, settings.reverse, settings.x_icr)
    first = [0] if rings else []
    seq = tour.improve(tour.greedy(first), fixed=len(first))

    # the route: start, [entry], then each element with its transit before it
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
    # legs shorter than MIN_LEG are merged into the next (their corner moves by that much)
    pts: list[tuple[float, float]] = [route[0]]
    legs: list[str] = []
    for i, (q, kind) in enumerate(zip(route[1:], kinds)):
        if math.hypot(q[0] - pts[-1][0], q[1] - pts[-1][1]) > MIN_LEG or i == len(kinds) - 1:
            pts.append(q)
            legs.append(kind)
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
    reach_line = LineString([(w.x, w.y) for w in (start, *wps)])
    planned = float(reach_line.buffer(swath / 2.0).intersection(region).area / region.area)
    if planned < MIN_PLANNED_COVERAGE:
        raise FieldError(
            f"{src}: cannot be covered at swath {swath:g} m: the planned sweep reaches "
            f"{100 * planned:.1f} % of the field (parts narrower than the swath, or too close "
            f"to the keep-outs); use a narrower swath")
    rotation = 0.0
    prev = start.theta
    for w in ideal:
        rotation += abs(float(wrap_angle(w.theta - prev)))
        prev = w.theta
    mission = Mission(
        name=f"{fld.name}_coverage",
        waypoints=tuple(wps),
        tolerance=settings.tolerance,
        goal_tolerance=settings.goal_tolerance,
        start=start,
        description=(f"coverage of {fld.name} at swath {swath:g} m: {len(rings)} contour(s), "
                     f"{len(lanes)} lane(s) at heading {heading:.4g} rad "
                     f"(ssmr mission coverage)"),
        source=f"{src} (planned)",
    )
    return CoveragePlan(
        field=fld, swath=float(swath), heading=heading, mission=mission, route=tuple(pts),
        lanes=tuple(lanes), contours=tuple(rings), lane_length=length["lane"],
        contour_length=length["contour"], transit_length=length["transit"], rotation=rotation,
        planned_coverage=planned, reversed_legs=n_back, ideal=tuple(ideal), settings=settings,
    )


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
