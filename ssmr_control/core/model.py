"""SSMR kinematics (eq. 2), integrators and wheel speeds (eq. 20)."""

from __future__ import annotations

from typing import Any

from ._ops import SCALAR

__all__ = ["derivative", "rk4_step", "euler_step", "wheel_speeds", "icr_point", "INTEGRATORS"]


def derivative(
    x: Any, y: Any, theta: Any, v: Any, w: Any, x_icr: float, ops: Any = SCALAR
) -> tuple[Any, Any, Any]:
    """State derivative of eq. 2.

    ``X' = v cos(theta) + x_ICR w sin(theta)``, ``Y' = v sin(theta) - x_ICR w cos(theta)``,
    ``theta' = w``. ``v`` [m/s] is the body longitudinal speed, ``w`` [rad/s] the yaw rate;
    the lateral speed is ``v_y = -x_ICR w``. ``x`` and ``y`` do not enter: the model is
    invariant to translation.
    """
    c = ops.cos(theta)
    s = ops.sin(theta)
    xw = x_icr * w
    return v * c + xw * s, v * s - xw * c, w


def euler_step(
    x: Any, y: Any, theta: Any, v: Any, w: Any, x_icr: float, dt: float, ops: Any = SCALAR
) -> tuple[Any, Any, Any]:
    """One explicit Euler step of eq. 2 with ``(v, w)`` held over ``dt`` [s]."""
    dx, dy, dth = derivative(x, y, theta, v, w, x_icr, ops)
    return x + dt * dx, y + dt * dy, theta + dt * dth


def rk4_step(
    x: Any, y: Any, theta: Any, v: Any, w: Any, x_icr: float, dt: float, ops: Any = SCALAR
) -> tuple[Any, Any, Any]:
    """One classical Runge-Kutta step of eq. 2 with ``(v, w)`` held over ``dt`` [s].

    The input is a zero-order hold, as on the robot. Since the derivative does not depend on
    position, only the heading stages differ: ``theta + dt/2 w`` and ``theta + dt w``.
    """
    h = 0.5 * dt
    k1x, k1y, _ = derivative(x, y, theta, v, w, x_icr, ops)
    k2x, k2y, _ = derivative(x, y, theta + h * w, v, w, x_icr, ops)
    k4x, k4y, _ = derivative(x, y, theta + dt * w, v, w, x_icr, ops)
    # Stage 3 equals stage 2 here: the heading stage only depends on w, which is held.
    sixth = dt / 6.0
    return (
        x + sixth * (k1x + 4.0 * k2x + k4x),
        y + sixth * (k1y + 4.0 * k2y + k4y),
        theta + dt * w,
    )


INTEGRATORS = {"rk4": rk4_step, "euler": euler_step}


def wheel_speeds(v: Any, w: Any, c: float) -> tuple[Any, Any]:
    """Left and right track speeds, eq. 20: ``v_L = v - c w``, ``v_R = v + c w`` [m/s]."""
    return v - c * w, v + c * w


def icr_point(x: Any, y: Any, theta: Any, x_icr: float, ops: Any = SCALAR) -> tuple[Any, Any]:
    """The point P on the body axis at ``x_ICR``: ``P = (X + x_ICR cos, Y + x_ICR sin)``.

    From eq. 2, ``P' = v [cos(theta), sin(theta)]``: P moves like a unicycle.
    """
    return x + x_icr * ops.cos(theta), y + x_icr * ops.sin(theta)
