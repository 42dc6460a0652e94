"""The fake robot's kinematic plant: eq. 2 integrated with RK4 behind a chain of stages.

No ROS here. The fake robot node (:mod:`ssmr_control.ros.fake_robot`) and the DDS-free
closed loop (:mod:`ssmr_control.control.closedloop`) feed it commands with their receipt
time and ask it to advance to a time; it returns a :class:`Measurement`. The MuJoCo plant
(:mod:`ssmr_control.sim.mujoco_plant`) has the same interface.

Two extension points carry the faults of :mod:`ssmr_control.sim.faults`:

- :class:`CommandStage`: a filter on the command *before* it reaches the wheels
  (quantisation, delay, actuator lag, slip, the wheel-speed limit). Each stage is called
  once per internal integration step with the time, so a stage may hold state (a lag).
- :class:`MeasurementStage`: a filter on what the robot *reports* (noise, delay, drop, an
  IMU heading error). It returns the measurement to publish, or ``None`` to drop it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import Iterable, Protocol, Sequence

from ssmr_control.core.model import HALF_TRACK, WHEEL_RADIUS, rk4_step, wheel_speeds
from ssmr_control.core.transforms import Pose, wrap_angle

__all__ = [
    "CommandStage",
    "MeasurementStage",
    "Quantize",
    "WheelSpeedLimit",
    "Measurement",
    "SkidSteerPlant",
    "quantize_centi",
]



class CommandStage(Protocol):
    """Transforms the commanded ``(v [m/s], w [rad/s])`` at time ``t`` [s] before integration."""

    def __call__(self, v: float, w: float, t: float) -> tuple[float, float]: ...


@dataclass(frozen=True)
class Measurement:
    """What the robot knows about itself at time ``t``.

    Attributes:
        t: plant time [s].
        pose: COG pose in the odometry frame (eq. 2 state) [m, m, rad].
        v: body longitudinal speed actually applied [m/s].
        v_y: body lateral speed, ``-x_ICR w`` (eq. 2) [m/s].
        w: yaw rate actually applied [rad/s].
        v_left: left track speed, eq. 20 [m/s].
        v_right: right track speed, eq. 20 [m/s].
        wheel_angle_left: integrated left wheel angle [rad].
        wheel_angle_right: integrated right wheel angle [rad].
        ground_truth: the true pose of the body reference point, where a motion-capture marker
            would be (physics plant only; ``None`` on the kinematic plant, whose ``pose`` is
            already the truth) [m, m, rad].
        gyro_z: the IMU yaw rate (physics plant only) [rad/s].
        imu_yaw: the IMU heading, noise included (physics plant only) [rad].
        wheel_rate_left: measured left wheel joint rate (physics plant only) [rad/s].
        wheel_rate_right: measured right wheel joint rate (physics plant only) [rad/s].
    """

    t: float
    pose: Pose
    v: float
    v_y: float
    w: float
    v_left: float
    v_right: float
    wheel_angle_left: float
    wheel_angle_right: float
    ground_truth: Pose | None = None
    gyro_z: float | None = None
    imu_yaw: float | None = None
    wheel_rate_left: float | None = None
    wheel_rate_right: float | None = None


class MeasurementStage(Protocol):
    """Transforms (or drops, by returning ``None``) a measurement before it is published."""

    def __call__(self, m: Measurement) -> Measurement | None: ...


def quantize_centi(value: float) -> float:
    """The OpenCR bridge's ``int32(value * 100) / 100``: truncation toward zero to 0.01."""
    return float(int(value * 100.0)) / 100.0


@dataclass(frozen=True)
class Quantize:
    """Emulates the TurtleBot3 bridge: ``int32(v*100)/100`` and ``int32(w*100)/100``.

    Commands below 0.01 m/s or 0.01 rad/s become zero: a dead band near the goal.
    """

    def __call__(self, v: float, w: float, t: float) -> tuple[float, float]:
        return quantize_centi(v), quantize_centi(w)


@dataclass(frozen=True)
class WheelSpeedLimit:
    """Each track saturates on its own at ``limit`` [m/s], as motors do (eq. 20 inverted).

    Unlike Algorithm 2 this does not keep the curvature: it is the plant, not the controller.
    """

    limit: float
    c: float

    def __call__(self, v: float, w: float, t: float) -> tuple[float, float]:
        vl, vr = wheel_speeds(v, w, self.c)
        vl = max(-self.limit, min(self.limit, vl))
        vr = max(-self.limit, min(self.limit, vr))
        return 0.5 * (vl + vr), (vr - vl) / (2.0 * self.c)


class SkidSteerPlant:
    """Eq. 2 with a zero-order-hold command, integrated by RK4 at ``dt`` [s].

    Args:
        x_icr: the plant's ICR offset [m]; may differ from the controller's (mismatch).
        c: half the track width, eq. 20 [m].
        dt: internal integration step [s].
        cmd_timeout: a command older than this [s] stops the robot (``<= 0``: never).
        initial_pose: the pose at start and after :meth:`reset`.
        stages: command stages applied in order on every internal step.
        t0: the plant time at start [s].
    """

    def __init__(
        self,
        *,
        x_icr: float = 0.045,
        c: float = HALF_TRACK,
        dt: float = 1e-3,
        cmd_timeout: float = 1.0,
        initial_pose: Pose = Pose(0.0, 0.0, 0.0),
        stages: Sequence[CommandStage] = (),
        t0: float = 0.0,
    ) -> None:
        if not dt > 0.0:
            raise ValueError(f"dt must be > 0, got {dt}")
        if not c > 0.0:
            raise ValueError(f"c must be > 0, got {c}")
        self.x_icr = float(x_icr)
        self.c = float(c)
        self.dt = float(dt)
        self.cmd_timeout = float(cmd_timeout)
        self.initial_pose = Pose(*map(float, initial_pose))
        self.stages: list[CommandStage] = list(stages)
        self.t = float(t0)
        self._x, self._y, self._theta = self.initial_pose
        self._cmd = (0.0, 0.0)
        self._cmd_t = -math.inf
        self._applied = (0.0, 0.0)
        self._wheel_left = 0.0
        self._wheel_right = 0.0

    @property
    def pose(self) -> Pose:
        """Current COG pose, heading wrapped to (-pi, pi]."""
        return Pose(self._x, self._y, wrap_angle(self._theta))

    def command(self, v: float, w: float, t: float) -> None:
        """Take a new command ``(v [m/s], w [rad/s])`` received at time ``t`` [s].

        A non-finite command is treated as a stop (the plant never integrates NaN).
        """
        if not (math.isfinite(v) and math.isfinite(w)):
            v, w = 0.0, 0.0
        self._cmd = (float(v), float(w))
        self._cmd_t = float(t)

    def reset(self, pose: Pose | None = None) -> None:
        """Back to ``pose`` (default the initial pose), at rest, command cleared."""
        if pose is not None:
            self.initial_pose = Pose(*map(float, pose))
        self._x, self._y, self._theta = self.initial_pose
        self._cmd = (0.0, 0.0)
        self._cmd_t = -math.inf
        self._applied = (0.0, 0.0)

    def _active_command(self, t: float) -> tuple[float, float]:
        if self.cmd_timeout > 0.0 and t - self._cmd_t > self.cmd_timeout:
            return 0.0, 0.0
        return self._cmd

    def advance(self, t: float) -> Measurement:
        """Integrate up to time ``t`` [s] in steps of at most ``dt`` and return the state.

        A ``t`` earlier than the plant time (a clock jump back) moves the plant clock back
        without integrating.
        """
        if t <= self.t:
            self.t = float(t)
            return self.measure()
        while self.t < t - 1e-12:
            h = min(self.dt, t - self.t)
            v, w = self._active_command(self.t)
            for stage in self.stages:
                v, w = stage(v, w, self.t)
            self._x, self._y, self._theta = rk4_step(self._x, self._y, self._theta, v, w,
                                                     self.x_icr, h)
            vl, vr = wheel_speeds(v, w, self.c)
            self._wheel_left += h * vl / WHEEL_RADIUS
            self._wheel_right += h * vr / WHEEL_RADIUS
            self._applied = (v, w)
            self.t += h
        self.t = float(t)
        return self.measure()

    def measure(self) -> Measurement:
        """The current state as a :class:`Measurement` (applied command, not the request)."""
        v, w = self._applied
        vl, vr = wheel_speeds(v, w, self.c)
        return Measurement(
            t=self.t, pose=self.pose, v=v, v_y=-self.x_icr * w, w=w, v_left=vl, v_right=vr,
            wheel_angle_left=self._wheel_left, wheel_angle_right=self._wheel_right,
        )


def apply_measurement_stages(m: Measurement,
                             stages: Iterable[MeasurementStage]) -> Measurement | None:
    """Run ``m`` through ``stages`` in order; ``None`` as soon as one drops it."""
    out: Measurement | None = m
    for stage in stages:
        if out is None:
            return None
        out = stage(out)
    return out


def with_pose(m: Measurement, pose: Pose) -> Measurement:
    """A copy of ``m`` with another pose (for measurement stages such as noise)."""
    return replace(m, pose=pose)
