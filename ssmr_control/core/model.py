"""SSMR kinematics (eq. 2), integrators and wheel speeds (eq. 20)."""

from __future__ import annotations

from ssmr_control.core._ops import SCALAR, Ops, Real

__all__ = ["derivative", "rk4_step", "euler_step", "wheel_speeds", "icr_point", "INTEGRATORS",
           "HALF_TRACK", "WHEEL_RADIUS", "WHEELBASE"]

#: The TurtleBot3-SSMR (paper Section 4): half the geometric track width, c of eq. 20 [m]; the
#: wheel separation S is 2c.
HALF_TRACK = 0.1435
#: Its tyre radius [m].
WHEEL_RADIUS = 0.033
#: Its wheelbase, front to rear axle [m].
WHEELBASE = 0.11


def derivative(
    x: Real, y: Real, theta: Real, v: Real, w: Real, x_icr: float, ops: Ops[Real] = SCALAR
) -> tuple[Real, Real, Real]:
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
    x: Real, y: Real, theta: Real, v: Real, w: Real, x_icr: float, dt: float,
    ops: Ops[Real] = SCALAR,
) -> tuple[Real, Real, Real]:
    """One explicit Euler step of eq. 2 with ``(v, w)`` held over ``dt`` [s]."""
    dx, dy, dth = derivative(x, y, theta, v, w, x_icr, ops)
    return x + dt * dx, y + dt * dy, theta + dt * dth


def rk4_step(
    x: Real, y: Real, theta: Real, v: Real, w: Real, x_icr: float, dt: float,
    ops: Ops[Real] = SCALAR,
) -> tuple[Real, Real, Real]:
    """One classical Runge-Kutta step of eq. 2 with ``(v, w)`` held over ``dt`` [s].

    The input is a zero-order hold, as on the robot. Since the derivative does not depend on
    position, only the heading stages differ: ``theta + dt/2 w`` and ``theta + dt w``.
    """
    # Stage 3 equals stage 2 here: the heading stage only depends on w, which is held. The stage
    # headings are theta, theta + a and theta + 2a with a = w dt / 2. With c_k, s_k the cosine
    # and sine of stage k, the weighted sums of the derivative are
    # c0 + 4 c1 + c2 = 2 (2 + cos a) c1 and s0 + 4 s1 + s2 = 2 (2 + cos a) s1 (angle addition
    # about the middle heading), so the middle heading's cosine and sine and cos a give all
    # three stages: three trig calls.
    a = 0.5 * dt * w
    ca = ops.cos(a)
    th1 = theta + a
    c1, s1 = ops.cos(th1), ops.sin(th1)                    # theta + a
    k = (dt / 3.0) * (2.0 + ca)                            # dt/6 * 2 (2 + cos a)
    xw = x_icr * w
    # derivative() at the middle heading: (v c1 + xw s1, v s1 - xw c1)
    return (
        x + k * (v * c1 + xw * s1),
        y + k * (v * s1 - xw * c1),
        theta + dt * w,
    )


INTEGRATORS = {"rk4": rk4_step, "euler": euler_step}


def wheel_speeds(v: Real, w: Real, c: float) -> tuple[Real, Real]:
    """Left and right track speeds, eq. 20: ``v_L = v - c w``, ``v_R = v + c w`` [m/s]."""
    return v - c * w, v + c * w


def icr_point(
    x: Real, y: Real, theta: Real, x_icr: float, ops: Ops[Real] = SCALAR
) -> tuple[Real, Real]:
    """The point P on the body axis at ``x_ICR``: ``P = (X + x_ICR cos, Y + x_ICR sin)``.

    From eq. 2, ``P' = v [cos(theta), sin(theta)]``: P moves like a unicycle.
    """
    return x + x_icr * ops.cos(theta), y + x_icr * ops.sin(theta)
