"""Frames and coordinates: angle wrapping, the target frame (eq. 10) and signed polar (eq. 3-5).

All functions take an ``ops`` namespace (:data:`SCALAR` by default) so that the same code
serves floats and numpy arrays.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ssmr_control.core._ops import SCALAR, TWO_PI, Ops, Real

__all__ = [
    "Pose",
    "wrap_angle",
    "target_frame_error",
    "signed_polar",
    "sigma",
    "pose_distance",
    "yaw_from_quaternion",
]


class Pose(NamedTuple):
    """A planar pose of the COG: position [m] and heading from the world X axis [rad]."""

    x: float
    y: float
    theta: float


def yaw_from_quaternion(qx: Real, qy: Real, qz: Real, qw: Real, ops: Ops[Real] = SCALAR) -> Real:
    """Heading [rad] of an orientation quaternion ``(x, y, z, w)``: its rotation about z (the
    ZYX yaw), in (-pi, pi]. A message's pose (scalar) and a bag's series (``ARRAY``).
    """
    return ops.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))


def wrap_angle(a: Real, ops: Ops[Real] = SCALAR) -> Real:
    """Wrap an angle [rad] to the half-open interval (-pi, pi]."""
    return a - TWO_PI * ops.ceil((a - math.pi) / TWO_PI)


def target_frame_error(
    x: Real, y: Real, theta: Real, xd: Real | float, yd: Real | float, thetad: Real | float,
    ops: Ops[Real] = SCALAR,
) -> tuple[Real, Real, Real]:
    """Express the robot pose in the target frame, eq. 10.

    Returns ``(X~, Y~, theta~)`` with ``theta~ = theta - theta_d`` wrapped to (-pi, pi]
    (the paper does not say; Table 4 case 1 needs it: -3.14 -> 2.35).
    """
    dx = x - xd
    dy = y - yd
    if isinstance(thetad, float) and thetad == 0.0:
        # the target frame is parallel to the world frame (every Table 2 run): the rotation
        # is the identity, and c dx + s dy = 1.0 dx + 0.0 dy is dx for every finite dy
        return dx, dy, wrap_angle(theta - thetad, ops)
    c = ops.cos(thetad)
    s = ops.sin(thetad)
    return c * dx + s * dy, -s * dx + c * dy, wrap_angle(theta - thetad, ops)


def signed_polar(
    x: Real, y: Real, theta: Real, ops: Ops[Real] = SCALAR
) -> tuple[Real, Real, Real]:
    """Signed polar coordinates of eq. 3-4: ``(rho, phi, psi)``.

    - ``rho = sgn(X) * sqrt(X^2 + Y^2)`` [m], eq. 3;
    - ``phi = atan(Y / X)`` in [-pi/2, pi/2] [rad];
    - ``psi = phi - theta`` [rad], eq. 4 (``atan(sgn(X) Y / |X|) - theta`` is the same).

    Defined everywhere:
    - at ``X = 0`` we take ``sgn(0) = +1`` (the right half plane), so ``phi = +pi/2`` for
      ``Y > 0`` and ``-pi/2`` for ``Y < 0``, the limit from ``X > 0``;
    - at ``rho = 0`` (``X = Y = 0``) we take ``phi = 0``.
    """
    s = ops.where(x >= 0.0, 1.0, -1.0)
    rho = s * ops.hypot(x, y)
    phi = ops.atan2(s * y, ops.fabs(x))
    return rho, phi, phi - theta


def sigma(ex: Real, ey: Real, eth: Real, ops: Ops[Real] = SCALAR) -> Real:
    """Error norm of Section 5.2: ``Sigma = sqrt(X~^2 + Y~^2 + theta~^2)``."""
    return ops.sqrt(ex * ex + ey * ey + eth * eth)


def pose_distance(a: Pose, b: Pose) -> float:
    """Sigma between pose ``a`` and target ``b`` (target-frame error norm)."""
    ex, ey, eth = target_frame_error(a.x, a.y, a.theta, b.x, b.y, b.theta)
    return math.sqrt(ex * ex + ey * ey + eth * eth)
