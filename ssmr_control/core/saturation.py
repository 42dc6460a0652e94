"""Adaptive proportional saturation, Algorithm 2."""

from __future__ import annotations

from ssmr_control.core._ops import SCALAR, Ops, Real

__all__ = ["saturate", "lift_deadband", "in_rhombus", "SHRINK", "DEADBAND_MARGIN"]

#: Algorithm 2 scales by ``zeta = v_max / v_req``. We scale by ``zeta * SHRINK`` so that
#: floating-point rounding can never put the result a few ulps outside the rhombus.
SHRINK = 1.0 - 1e-12


def saturate(
    v: Real, w: Real, c: float, v_max: float, ops: Ops[Real] = SCALAR
) -> tuple[Real, Real, Real]:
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


#: Lifted commands land this fraction past the dead band edge, so truncation keeps them.
DEADBAND_MARGIN = 1e-4


def lift_deadband(v: float, w: float, deadband_v: float, deadband_w: float) -> tuple[float, float]:
    """Scale a non-zero command that would vanish in the bridge's dead band just past it.

    The TurtleBot3 bridge sends ``int32(v * 100)`` and ``int32(w * 100)`` to the board, so
    commands under 0.01 m/s and 0.01 rad/s become zero and the robot stops short of the goal
    (Sigma_ss about 0.01, the paper's experimental value). When both components are inside
    their dead bands, the command is multiplied by the smallest factor that puts the larger
    relative component just past its band: the direction (path curvature) is kept, and the
    result is far inside the rhombus. A zero band disables the lift for that component; both
    zero disables it entirely. Not part of the paper.
    """
    m = 0.0
    if deadband_v > 0.0:
        m = abs(v) / (deadband_v * (1.0 + DEADBAND_MARGIN))
    if deadband_w > 0.0:
        m = max(m, abs(w) / (deadband_w * (1.0 + DEADBAND_MARGIN)))
    if 0.0 < m < 1.0:
        return v / m, w / m
    return v, w
