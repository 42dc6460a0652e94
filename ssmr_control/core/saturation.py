"""Adaptive proportional saturation, Algorithm 2."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ssmr_control.core._ops import SCALAR, Ops, Real
from ssmr_control.core.params import ControlParams

__all__ = ["saturate", "saturate_chi", "chi_at", "turn_rate", "lift_deadband", "output_stage",
           "in_rhombus", "SHRINK", "DEADBAND_MARGIN"]

#: Algorithm 2 scales by ``zeta = v_max / v_req``. We scale by ``zeta * SHRINK`` so that
#: floating-point rounding can never put the result a few ulps outside the rhombus.
SHRINK = 1.0 - 1e-12


def saturate(
    v: Real, w: Real, c: Real | float, v_max: float, ops: Ops[Real] = SCALAR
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


def chi_at(p: ControlParams, w: Real) -> Real:
    """The effective-track multiplier for the yaw rate ``w`` [rad/s]: ``p.chi``, or with a
    ``p.chi_curve`` the curve at ``|w|``, linear between its points and held beyond its ends
    (``numpy.interp``, for a float as for an array).
    """
    if not p.chi_curve:
        return p.chi  # type: ignore[return-value]  # a float broadcasts against an array
    xs, ys = zip(*p.chi_curve)
    out: Any = np.interp(np.abs(w), xs, ys)
    return out if isinstance(w, np.ndarray) else float(out)


def saturate_chi(
    v: Real, w: Real, p: ControlParams, ops: Ops[Real] = SCALAR
) -> tuple[Real, Real, Real, Real]:
    """Algorithm 2 on the robot's real wheel speeds and the slip compensation chi.

    The bridge turns a command ``(v, w_cmd)`` into wheel speeds with the geometric track, and
    the robot turns at ``w_cmd / chi``; so the law's ``(v, w)`` is saturated into the rhombus
    ``|v| + chi c |w| <= v_max`` and sent as ``w_cmd = chi w``. With a ``chi_curve``, chi is
    the curve's at the yaw rate the robot will turn at: at the law's ``w`` first, then at the
    saturated one (once more from the law's command, so the rhombus holds for the chi sent).

    Returns ``(v, w_cmd, zeta, chi)``: the saturated speed [m/s], the yaw rate to send
    [rad/s], the Algorithm 2 factor and the chi applied.
    """
    if not p.chi_curve:
        v1, w1, zeta = saturate(v, w, p.c * p.chi, p.v_max, ops)
        return v1, w1 * p.chi, zeta, p.chi  # type: ignore[return-value]
    chi = chi_at(p, w)
    _, w1, _ = saturate(v, w, p.c * chi, p.v_max, ops)
    chi = chi_at(p, w1)
    v1, w1, zeta = saturate(v, w, p.c * chi, p.v_max, ops)
    return v1, w1 * chi, zeta, chi


def turn_rate(p: ControlParams, w_cmd: Real) -> Real:
    """The yaw rate [rad/s] of a robot whose chi is the controller's, for the command
    ``w_cmd`` [rad/s]: ``w_cmd / chi``; with a curve the ``w`` with ``w chi(|w|) = w_cmd``,
    solved on the curve's segment (chi linear in ``|w|`` there: a quadratic). The simulators'
    plant.
    """
    if not p.chi_curve:
        return w_cmd / p.chi
    xs = np.array([x for x, _ in p.chi_curve])
    ys = np.array([y for _, y in p.chi_curve])
    target = np.abs(np.asarray(w_cmd, float))
    g = xs * ys                                   # |w| chi(|w|) at the points: increasing
    k = np.clip(np.searchsorted(g, target) - 1, 0, max(0, xs.size - 2))
    if xs.size == 1:
        s = target / ys[0]
    else:
        slope = (ys[k + 1] - ys[k]) / (xs[k + 1] - xs[k])
        a = ys[k] - slope * xs[k]
        disc = np.sqrt(np.maximum(a * a + 4.0 * slope * target, 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            quad = np.where(slope != 0.0, (disc - a) / np.where(slope != 0.0, 2.0 * slope, 1.0),
                            target / a)
        s = np.where(target <= g[0], target / ys[0],
                     np.where(target >= g[-1], target / ys[-1], quad))
    out: Any = np.copysign(s, w_cmd)
    return out if isinstance(w_cmd, np.ndarray) else float(out)


def in_rhombus(v: float, w: float, c: float, v_max: float) -> bool:
    """True when the command is inside the actuator rhombus ``|v| + c |w| <= v_max``."""
    return abs(v) + c * abs(w) <= v_max


#: Lifted commands land this fraction past the dead band edge, so truncation keeps them.
DEADBAND_MARGIN = 1e-4


def lift_deadband(
    v: Real, w: Real, deadband_v: float, deadband_w: float, ops: Ops[Real] = SCALAR
) -> tuple[Real, Real]:
    """Scale a non-zero command that would vanish in the bridge's dead band just past it.

    The TurtleBot3 bridge sends ``int32(v * 100)`` and ``int32(w * 100)`` to the board, so
    commands under 0.01 m/s and 0.01 rad/s become zero and the robot stops short of the goal
    (Sigma_ss about 0.01, the paper's experimental value). When both components are inside
    their dead bands, the command is multiplied by the smallest factor that puts the larger
    relative component just past its band: the direction (path curvature) is kept. A zero
    band means the bridge passes that component as it is: a non-zero component there keeps
    the robot moving, so the command is not lifted (a lift decided by the other band alone
    would scale it without bound: ``v`` 0.002 m/s with ``w`` 1e-5 rad/s and a yaw-rate band
    of 0.01 would become 2 m/s). Both bands zero disable the lift. Not part of the paper.

    The lifted command stays far inside the rhombus: each component ends at most at its band
    (times ``1 + DEADBAND_MARGIN``).
    """
    m: Real | float = 0.0
    for x, band in ((v, deadband_v), (w, deadband_w)):
        # the component's share of its band; without a band, any motion passes (inf)
        share = (ops.fabs(x) / (band * (1.0 + DEADBAND_MARGIN)) if band > 0.0
                 else ops.where(ops.fabs(x) > 0.0, math.inf, 0.0))
        m = ops.maximum(m, share)
    up = (m > 0.0) & (m < 1.0)
    safe = ops.where(up, m, 1.0)
    return ops.where(up, v / safe, v), ops.where(up, w / safe, w)


def output_stage(
    v: Real, w: Real, p: ControlParams, ops: Ops[Real] = SCALAR
) -> tuple[Real, Real, Real]:
    """The follower's last stage, from the law's ``(v, w)`` to the command for the bridge.

    Algorithm 2 in the rhombus ``|v| + chi c |w| <= v_max`` and the yaw rate scaled by chi
    (:func:`saturate_chi`), then, when a dead band is set, :func:`lift_deadband`. The same
    code for a float (the follower, :func:`~ssmr_control.core.follower.posture_command`) and
    for an array of robots (the batch simulator, ``ops=ARRAY``).

    Returns ``(v, w_cmd, zeta)``: the speed [m/s], the yaw rate to send [rad/s] and the
    Algorithm 2 factor.
    """
    v, w, zeta, _ = saturate_chi(v, w, p, ops)
    if p.deadband_v > 0.0 or p.deadband_w > 0.0:
        v, w = lift_deadband(v, w, p.deadband_v, p.deadband_w, ops)
    return v, w, zeta
