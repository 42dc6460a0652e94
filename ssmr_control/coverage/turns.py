"""The coverage planner's turns: from the route of the ICR point to the mission's way-points.

The ``robust`` law regulates the ICR point ``P``, ``x_ICR`` ahead of the reference point
(docs/method.md §1), and a skid-steer robot turns on the spot about ``P``. So the route is
``P``'s, and the way-points are the reference point's poses ``x_ICR`` behind it
(:func:`_waypoints`: a corner is two way-points, the leg's end and the turn). Legs are driven
forwards unless ``PlanSettings.reverse`` allows either way (:func:`_headings`: whichever needs
less rotation), and corners sharper than :data:`~ssmr_control.coverage.settings.MAX_TURN` are
split (:func:`_split_sharp_corners`). Units: metres and radians.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from ssmr_control.core.transforms import Pose, wrap_angle
from ssmr_control.coverage.field import Field
from ssmr_control.coverage.region import _clear, _first_clear
from ssmr_control.coverage.settings import (
    ALIGN,
    ALIGN_MIN_LEG,
    HOP,
    MAX_TURN,
    MIN_TURN,
    TURN_BIAS,
    TURN_STEP,
    PlanSettings,
)
from ssmr_control.coverage.tour import _direction, _Transit

__all__: list[str] = []   # the planner's own: coverage/plan.py is the interface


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
