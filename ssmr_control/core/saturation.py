"""Adaptive proportional saturation, Algorithm 2."""

from __future__ import annotations

from typing import Any

from ._ops import SCALAR

__all__ = ["saturate", "in_rhombus", "SHRINK"]

#: Algorithm 2 scales by ``zeta = v_max / v_req``. We scale by ``zeta * SHRINK`` so that
#: floating-point rounding can never put the result a few ulps outside the rhombus.
SHRINK = 1.0 - 1e-12


def saturate(v: Any, w: Any, c: float, v_max: float, ops: Any = SCALAR) -> tuple[Any, Any, Any]:
    """Algorithm 2: scale ``(v, w)`` so that both track speeds of eq. 20 are within ``v_max``.

    1. ``v_req = max(|v_L|, |v_R|) = |v| + c |w|`` [m/s];
    2. ``zeta = v_max / v_req``;
    3. if ``zeta < 1``, scale ``k1`` and ``k2`` by ``zeta`` and recompute. Every law here is
       applied after the fact, so we scale ``(v, w)`` by ``zeta``, which for eq. 16-17
       (linear in ``k1, k2``) is exactly the same.

    The result lies in the rhombus ``|v| + c |w| <= v_max`` (paper Figure 4) and has the
    same direction as the request: the path's curvature ``w / v`` is kept.

    Returns ``(v, w, zeta)`` where ``zeta`` is the factor applied (1 when unsaturated).
    """
    v_req = ops.fabs(v) + c * ops.fabs(w)
    over = v_req > v_max
    zeta = ops.where(over, v_max / ops.where(over, v_req, 1.0) * SHRINK, 1.0)
    return v * zeta, w * zeta, zeta


def in_rhombus(v: float, w: float, c: float, v_max: float) -> bool:
    """True when the command is inside the actuator rhombus ``|v| + c |w| <= v_max``."""
    return abs(v) + c * abs(w) <= v_max
