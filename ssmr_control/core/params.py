"""Controller and robot parameters (paper Table 1), as frozen dataclasses.

No ROS in sight: the nodes fill these from ROS parameters, the CLI from argparse.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
import math

from ssmr_control.core.model import HALF_TRACK

__all__ = ["ControlParams", "ParamError"]


class ParamError(ValueError):
    """A parameter value is out of its allowed range."""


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

    def __post_init__(self) -> None:
        for f in fields(self):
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

    @property
    def w_max(self) -> float:
        """Largest yaw rate the rhombus allows, v_max / c [rad/s]."""
        return self.v_max / self.c
