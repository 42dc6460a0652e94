"""Controller and robot parameters (paper Table 1), as frozen dataclasses.

No ROS in sight: the nodes fill these from ROS parameters, the CLI from argparse.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
import math
from typing import Sequence

from ssmr_control.core.model import HALF_TRACK

__all__ = ["ControlParams", "ParamError", "check_chi_curve", "NODE_X_ICR"]

#: The controller node's default x_ICR [m]: the offset of the ICR from the point the pose
#: reports. turtlebot3_node's odometry integrates the wheel travel along the IMU heading, so
#: the point it reports moves like the ICR point, a unicycle (docs/method.md §1, §8): 0. The
#: fake robot reports that point by default too (``odom_point``). :class:`ControlParams`'
#: default is the paper's Table 1 value, 0.045, for a pose of the reference point (eq. 2).
NODE_X_ICR = 0.0


class ParamError(ValueError):
    """A parameter value is out of its allowed range."""


def check_chi_curve(curve: Sequence[Sequence[float]]) -> tuple[tuple[float, float], ...]:
    """``((yaw rate [rad/s], chi [-]), ...)`` validated: finite pairs, yaw rates >= 0 and
    strictly increasing, each chi in [0.2, 10] (as ``chi``).

    Raises:
        ParamError: the first bad point, named by its index.
    """
    out: list[tuple[float, float]] = []
    for k, point in enumerate(curve):
        try:
            w, chi = (float(x) for x in point)
        except (TypeError, ValueError):
            raise ParamError(f"chi_curve point {k} must be (yaw rate, chi), "
                             f"got {point!r}") from None
        if not (math.isfinite(w) and math.isfinite(chi)):
            raise ParamError(f"chi_curve point {k} must be finite, got ({w}, {chi})")
        if w < 0.0:
            raise ParamError(f"chi_curve point {k}: yaw rate must be >= 0, got {w}")
        if out and not w > out[-1][0]:
            raise ParamError(f"chi_curve point {k}: yaw rates must increase, got {w} after "
                             f"{out[-1][0]}")
        if not 0.2 <= chi <= 10.0:
            raise ParamError(f"chi_curve point {k}: chi must be in [0.2, 10], got {chi}")
        if out:
            # |w| chi(|w|), the command for the yaw rate |w|, must keep increasing: chi may
            # not fall faster than 1/|w| (its slope at the segment's end)
            (w0, chi0) = out[-1]
            if not chi + w * (chi - chi0) / (w - w0) > 0.0:
                raise ParamError(f"chi_curve point {k}: chi falls too fast from point {k - 1} "
                                 "(the command |w| chi(|w|) must increase with |w|)")
        out.append((w, chi))
    return tuple(out)


@dataclass(frozen=True)
class ControlParams:
    """Gains and platform limits. Defaults are the paper's Table 1.

    Attributes:
        x_icr: longitudinal ICR offset from the pose's reference point, eq. 2 [m]; 0 for a
            pose that moves like a unicycle (wheel odometry); the ``paper`` law needs it non-zero.
        k1: distance gain of eq. 14 (``paper``) [1/s].
        k2: angle gain of eq. 15 (``paper``) [1/s].
        k_rho: distance gain of the Lyapunov polar law (``robust``, ``astolfi``) [1/s].
        k_alpha: bearing gain of the Lyapunov polar law [1/s].
        k_beta: approach-angle weight of the Lyapunov polar law [-].
        c: half the track width, eq. 20 [m].
        v_max: wheel speed limit of Algorithm 2 [m/s].
        deadband_v: speed dead band of the motor bridge to lift small commands past, 0 = off
            [m/s]. The TurtleBot3 bridge sends ``int32(v * 100)``: 0.01 m/s.
        deadband_w: yaw-rate dead band, 0 = off [rad/s]. TurtleBot3: 0.01 rad/s.
        terminal_radius: radius around the last way-point's ICR point inside which the
            follower switches to a final alignment that is robust to an x_ICR error, 0 = off
            [m]. See :class:`~ssmr_control.core.follower.WaypointFollower`.
        chi: effective-track multiplier of the real robot [-]: it turns at
            ``w = (v_R - v_L) / (chi * 2c)``, so a skid-steer robot needs ``chi`` times the
            geometric wheel-speed difference to turn (1.5-2.6 on real robots; 1 for eq. 2's
            ideal model). The controller sends ``chi * w`` for a yaw rate ``w`` and bounds the
            real wheel speeds with Algorithm 2's rhombus at ``chi * c``. Identify it with
            ``ssmr calibrate`` and ``ssmr identify``.
        chi_curve: chi as a function of the yaw rate, ``((|w| [rad/s], chi [-]), ...)`` in
            increasing yaw rate (``ssmr identify``'s ``chi_curve``); empty: the constant
            ``chi``. Between its points chi is interpolated linearly, beyond them held at the
            end values (:func:`~ssmr_control.core.saturation.chi_at`); it replaces ``chi``
            where the controller scales its yaw rate and bounds the wheel speeds.
        mppi_temperature: softmin temperature of the ``mppi`` law, relative to the spread of
            its sample costs [-] (:mod:`ssmr_control.core.mppi`).
        mppi_noise_v: speed noise of the ``mppi`` law far from the goal [m/s].
        mppi_noise_w: yaw-rate noise of the ``mppi`` law far from the goal [rad/s].
    """

    x_icr: float = 0.045
    k1: float = 1.2
    k2: float = 1.5
    k_rho: float = 1.2
    k_alpha: float = 3.0
    k_beta: float = 2.0
    c: float = HALF_TRACK
    v_max: float = 0.2
    deadband_v: float = 0.0
    deadband_w: float = 0.0
    terminal_radius: float = 0.0
    chi: float = 1.0
    mppi_temperature: float = 0.03
    mppi_noise_v: float = 0.05
    mppi_noise_w: float = 0.35
    chi_curve: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name == "chi_curve":
                continue
            value = getattr(self, f.name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ParamError(f"{f.name} must be a finite number, got {value!r}")
        if not 0.2 <= self.chi <= 10.0:
            raise ParamError(f"chi must be in [0.2, 10], got {self.chi}")
        for name in ("k1", "k2", "k_rho", "k_alpha", "k_beta", "c", "v_max", "mppi_temperature",
                     "mppi_noise_v", "mppi_noise_w"):
            if getattr(self, name) <= 0.0:
                raise ParamError(f"{name} must be > 0, got {getattr(self, name)}")

        for name in ("deadband_v", "deadband_w", "terminal_radius"):
            if getattr(self, name) < 0.0:
                raise ParamError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.deadband_v + self.c * self.deadband_w >= self.v_max:
            raise ParamError("deadband_v + c * deadband_w must be below v_max")
        object.__setattr__(self, "chi_curve", check_chi_curve(self.chi_curve))

    @property
    def chi_max(self) -> float:
        """The largest chi the controller may apply: ``chi``, or the curve's largest [-]."""
        return max(chi for _, chi in self.chi_curve) if self.chi_curve else self.chi

    @property
    def w_max(self) -> float:
        """Largest yaw rate the rhombus allows, v_max / c [rad/s]."""
        return self.v_max / self.c
