"""The lower bound on the time of a run, ``t*``: how close a run comes to the physical limit.

**The limit.** Under Algorithm 2's rhombus ``|v| + c |w| <= v_max`` the point a law
regulates moves at ``|v|`` if it is the ICR point P (eq. 2: ``P' = v (cos, sin)``), and the
heading turns at ``|w|``. Along any run of duration T the path length L of that point and
the total rotation R therefore obey ``L + c R <= v_max T``. Going from one pose to the next
needs ``L >= d`` (the straight-line distance) and ``R >= |dtheta|``, so no law can take less
than ``t* = (d + c |dtheta|) / v_max``. For a mission, ``t*`` is the sum over its legs
(start -> first way-point -> ... -> last), a bound that is exact for point stabilisation
and a close estimate for a mission (intermediate way-points only need ``Sigma < epsilon``).

**The regulated point.** The paper's law (eq. 16-17) works on the COG error of eq. 10, so
its ``d`` is measured between COG positions; every other law here regulates P, so theirs is
measured between ICR points (``P = COG + x_ICR (cos, sin)``). For the COG the bound is not
strict (the COG also moves sideways at ``x_ICR w``), which is why each law is measured at
its own point.

``ssmr mission coverage`` prints a plan's ``t*``; the lab's controller benchmark (``ssmr bench
controllers``) measures its runs against it. Plain numbers only.
"""

from __future__ import annotations

import math
from typing import Sequence

from ssmr_control.core.transforms import Pose, wrap_angle

__all__ = ["regulated_x_icr", "t_star"]


def regulated_x_icr(law: str, x_icr: float) -> float:
    """Offset of the point a law regulates from the COG [m]: 0 for ``paper`` (the COG), else
    ``x_icr`` (the ICR point P).
    """
    return 0.0 if law == "paper" else float(x_icr)


def _legs(start: Pose, waypoints: Sequence[Pose], offset: float) -> tuple[float, float]:
    """Sum of the legs' straight-line distances [m] (between regulated points) and of the
    wrapped heading changes [rad].
    """
    d = 0.0
    rot = 0.0
    prev = Pose(*start)
    for w in waypoints:
        w = Pose(*w)
        ax, ay = prev.x + offset * math.cos(prev.theta), prev.y + offset * math.sin(prev.theta)
        bx, by = w.x + offset * math.cos(w.theta), w.y + offset * math.sin(w.theta)
        d += math.hypot(bx - ax, by - ay)
        rot += abs(float(wrap_angle(w.theta - prev.theta)))
        prev = w
    return d, rot


def t_star(start: Pose, waypoints: Sequence[Pose], c: float, v_max: float, offset: float) -> float:
    """The lower bound on the time of a run, ``sum (d + c |dtheta|) / v_max`` over the legs [s].

    Args:
        start: start pose of the COG.
        waypoints: the targets, in order.
        c: half the track width of the rhombus [m] (times chi when the controller uses one).
        v_max: the rhombus' speed limit [m/s].
        offset: the regulated point's offset from the COG [m] (:func:`regulated_x_icr`).
    """
    if not (c > 0.0 and v_max > 0.0):
        raise ValueError("c and v_max must be > 0")
    d, rot = _legs(start, waypoints, offset)
    return (d + c * rot) / v_max
