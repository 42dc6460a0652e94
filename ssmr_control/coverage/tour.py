"""The coverage planner's tour: the order and direction in which the route sweeps the contours
and lanes, and the transits between them.

An *element* (a contour or a lane) can be swept in several *variants* (:class:`_Variant`: a
lane from either end, a contour from any vertex either way round). :class:`_Tour` orders them
from the start: greedy nearest element, then 2-opt and relocation moves, on a cost of
``d + c |dtheta|`` [m] with transits weighted up (they sweep swept ground). A transit follows
the shortest path in the way-point region (:class:`_Transit`, a visibility graph over its
vertices), or two right-angle turns where that is cheaper than one sharp one. Units: metres
and radians.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Sequence

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon

from ssmr_control.core.transforms import Pose, wrap_angle
from ssmr_control.coverage.settings import (
    CLEARANCE_MARGIN,
    MAX_TURN,
    MIN_LEG,
    MIN_TURN,
    START_TURN_PENALTY,
    TRANSIT_WEIGHT,
)

__all__: list[str] = []   # the planner's own: coverage/plan.py is the interface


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
    :data:`MAX_TURN` costs ``pi`` more (it is split, see
    :func:`~ssmr_control.coverage.turns._split_sharp_corners`).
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
            moved = self._two_opt(seq, fixed)
            if moved is not None:
                seq = moved
                continue
            seq, improved = self._best_variants(seq)
            moved = self._relocate(seq, fixed)
            if moved is not None:
                seq, improved = moved, True
            if not improved:
                break
        return seq

    def _two_opt(self, seq: list[tuple[int, int]], fixed: int) -> list[tuple[int, int]] | None:
        """The first 2-opt move that helps: a stretch reversed, each of its elements swept
        the other way; None if none does.
        """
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
                    return seq[:i] + flipped + seq[j + 1:]
        return None

    def _best_variants(self, seq: list[tuple[int, int]]
                       ) -> tuple[list[tuple[int, int]], bool]:
        """Each element in its place swept the cheapest way (a lane's other end, a ring at
        another vertex or the other way round); and whether any changed.
        """
        n = len(seq)
        improved = False
        for i in range(n):
            e = seq[i][0]
            here = self._pair(seq, i) + (self._pair(seq, i + 1) if i + 1 < n else 0.0)
            for v in range(len(self.el[e])):
                cand = seq[:i] + [(e, v)] + seq[i + 1:]
                there = self._pair(cand, i) + (self._pair(cand, i + 1) if i + 1 < n else 0.0)
                if there < here - 1e-9:
                    seq, here, improved = cand, there, True
        return seq, improved

    def _relocate(self, seq: list[tuple[int, int]], fixed: int
                  ) -> list[tuple[int, int]] | None:
        """The first relocation that helps: one element taken out and put in elsewhere, in
        any of its variants; None if none does.
        """
        n = len(seq)
        for i in range(fixed, n):
            e = seq[i][0]
            rest = seq[:i] + seq[i + 1:]
            removed = (self._pair(seq, i) + (self._pair(seq, i + 1) if i + 1 < n else 0.0)
                       - (self._pair(rest, i) if i < len(rest) else 0.0))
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
                        return rest[:j] + [(e, v)] + rest[j:]
        return None
