"""The drive of the MuJoCo robot: Dynamixel XL430-W250 servos on a 3S LiPo battery (no MuJoCo).

Pure arithmetic, used by :mod:`ssmr_control.sim.mujoco_plant` and its tests.

**The motor.** The datasheet gives the stall torque and the no-load speed at three supply
voltages (:data:`XL430_DATASHEET`). Between and beyond them both are interpolated linearly in
the voltage. At a voltage ``V`` the servo's output torque at wheel rate ``omega`` lies on the
line of a DC gearmotor,

    tau = tau_stall(V) * u - b(V) * omega - f sign(omega),    |u| <= 1 (the PWM duty),

with ``b = (tau_stall - f) / omega_no_load`` so that the unloaded servo (``u = 1``, no torque
left) turns at the datasheet's no-load speed; ``f`` is the gearbox's Coulomb friction (not
published: :data:`DEFAULT_GEAR_FRICTION` is a choice). At full duty the torque available at
``omega`` is ``(tau_stall - f)(1 - omega / omega_no_load)``: nothing left at the no-load
speed (:func:`torque_limit`).

**The velocity loop.** The servo's firmware runs a PI loop from the goal velocity to the duty.
Here its gains put the closed-loop pole of the unloaded wheel at ``-1 / servo_time_constant``
(:func:`pi_gains`): the integral gain cancels the pole of the back-EMF damping,
``ki / kp = b / J``, and ``kp = J / servo_time_constant``, with ``J`` the inertia the wheel
drives (rotor, wheel and its share of the robot). The goal velocity is quantised as the
servo's register is, in units of 0.229 rev/min, truncated toward zero
(:func:`quantize_goal_velocity`).

**The battery.** An open-circuit voltage and an internal resistance: the servos' supply sags
by ``R I`` with the current ``I`` the four servos and the electronics draw
(:func:`battery_voltage`). A servo draws ``duty * tau_motor / k_tau`` from the supply
(``k_tau`` the datasheet's stall torque over stall current), nothing when it brakes.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence

__all__ = [
    "XL430_DATASHEET",
    "GEAR_RATIO",
    "ENCODER_TICKS",
    "TICK",
    "VELOCITY_UNIT",
    "IDLE_CURRENT",
    "DEFAULT_GEAR_FRICTION",
    "MotorPoint",
    "motor_at",
    "torque_limit",
    "pi_gains",
    "quantize_goal_velocity",
    "quantize_angle",
    "quantize_velocity",
    "battery_voltage",
    "supply_current",
]

RPM = 2.0 * math.pi / 60.0  # [rad/s] per rev/min

#: ROBOTIS e-Manual, XL430-W250: (supply [V], stall torque [N m], stall current [A], no-load
#: speed [rev/min]).
XL430_DATASHEET: tuple[tuple[float, float, float, float], ...] = (
    (9.0, 1.0, 1.0, 47.0),
    (11.1, 1.4, 1.3, 57.0),
    (12.0, 1.5, 1.4, 61.0),
)
#: The XL430-W250's gear ratio [-] (its reflected rotor inertia is the joint armature).
GEAR_RATIO = 258.5
#: Encoder resolution of the XL430 (and of the ``joint_states`` positions) [ticks/rev].
ENCODER_TICKS = 4096
#: One encoder tick [rad].
TICK = 2.0 * math.pi / ENCODER_TICKS
#: The unit of the servo's goal and present velocity registers, 0.229 rev/min [rad/s].
VELOCITY_UNIT = 0.229 * RPM
#: What the electronics draw from the battery besides the servos [A] (single-board computer,
#: OpenCR, laser scanner: a choice, of the order of a Raspberry Pi 3 and an LDS-01).
IDLE_CURRENT = 0.5
#: Coulomb friction of the XL430's gearbox at the output [N m]. Not published; a choice of
#: about 3.5 % of the stall torque (a 258:1 spur gearbox is barely back-drivable).
DEFAULT_GEAR_FRICTION = 0.05


@dataclass(frozen=True)
class MotorPoint:
    """The servo at one supply voltage.

    Attributes:
        voltage: supply [V].
        stall_torque: output torque at stall, full duty [N m].
        no_load_speed: output speed unloaded, full duty [rad/s].
        torque_constant: stall torque over stall current [N m / A].
        back_emf: the damping ``b`` of the torque-speed line (friction taken out) [N m s/rad].
    """

    voltage: float
    stall_torque: float
    no_load_speed: float
    torque_constant: float
    back_emf: float


def _interp(v: float, xs: Sequence[float], ys: Sequence[float]) -> float:
    """Piecewise-linear in ``xs`` (ascending), extrapolated along the end segments."""
    if v <= xs[1]:
        i = 0
    elif v >= xs[-2]:
        i = len(xs) - 2
    else:
        i = max(k for k in range(len(xs) - 1) if xs[k] <= v)
    t = (v - xs[i]) / (xs[i + 1] - xs[i])
    return ys[i] + t * (ys[i + 1] - ys[i])


def motor_at(voltage: float, gear_friction: float = DEFAULT_GEAR_FRICTION) -> MotorPoint:
    """The XL430-W250 at ``voltage`` [V] with gearbox friction ``gear_friction`` [N m].

    Raises:
        ValueError: the voltage is outside 5-13 V or the friction is not below the stall
            torque there.
    """
    if not (math.isfinite(voltage) and 5.0 <= voltage <= 13.0):
        raise ValueError(f"supply voltage {voltage!r} V is outside 5-13 V")
    xs = [p[0] for p in XL430_DATASHEET]
    tau = _interp(voltage, xs, [p[1] for p in XL430_DATASHEET])
    amps = _interp(voltage, xs, [p[2] for p in XL430_DATASHEET])
    speed = _interp(voltage, xs, [p[3] * RPM for p in XL430_DATASHEET])
    if not 0.0 <= gear_friction < tau:
        raise ValueError(f"gear friction {gear_friction!r} N m must be in [0, {tau:.3g}) "
                         f"(the stall torque at {voltage:g} V)")
    return MotorPoint(voltage, tau, speed, tau / amps, (tau - gear_friction) / speed)


def torque_limit(point: MotorPoint, omega: float, gear_friction: float) -> float:
    """Largest torque the servo can deliver to its load at ``omega`` [rad/s] (full duty),
    ``(tau_stall - f)(1 - |omega| / omega_no_load)`` [N m]; negative beyond the no-load speed.
    """
    return (point.stall_torque - gear_friction) * (1.0 - abs(omega) / point.no_load_speed)


def pi_gains(inertia: float, back_emf: float, time_constant: float) -> tuple[float, float]:
    """``(kp [N m s/rad], ki [N m/rad])`` of the velocity loop: closed-loop time constant
    ``time_constant`` [s] for a wheel of ``inertia`` [kg m^2] with back-EMF damping
    ``back_emf`` [N m s/rad] (the integral zero cancels the damping's pole).
    """
    if not (inertia > 0.0 and time_constant > 0.0 and back_emf >= 0.0):
        raise ValueError(f"pi_gains needs inertia > 0, time constant > 0, back-EMF >= 0; got "
                         f"{inertia}, {time_constant}, {back_emf}")
    kp = inertia / time_constant
    return kp, kp * back_emf / inertia


def quantize_goal_velocity(omega: float) -> float:
    """The goal velocity register: truncated toward zero to 0.229 rev/min [rad/s]."""
    return float(int(omega / VELOCITY_UNIT)) * VELOCITY_UNIT


def quantize_angle(theta: float) -> float:
    """An angle read through the 4096-tick encoder [rad] (floor to a whole tick)."""
    return math.floor(theta / TICK) * TICK


def quantize_velocity(omega: float) -> float:
    """The present velocity register: rounded to 0.229 rev/min [rad/s]."""
    return round(omega / VELOCITY_UNIT) * VELOCITY_UNIT


def supply_current(duty: float, motor_torque: float, torque_constant: float) -> float:
    """Current one servo draws from the supply [A]: ``duty * I_motor`` with ``I_motor =
    tau_motor / k_tau``; a braking servo (duty and torque of opposite signs) draws none.
    """
    return max(0.0, duty * motor_torque / torque_constant)


def battery_voltage(open_circuit: float, resistance: float, current: float) -> float:
    """Terminal voltage of the battery [V] under ``current`` [A]: ``V_oc - R I``."""
    return open_circuit - resistance * current
