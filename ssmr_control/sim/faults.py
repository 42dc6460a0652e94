"""Fault injection for the fake robot: named profiles built from small plant stages.

No ROS here. A :class:`FaultProfile` is a frozen set of fault settings; named profiles
(``drop30``, ``delay100ms``, ``noise``, ``quantize``, ``xicr+30``, ``xicr-30``, ``slip``,
``lag``, ``imu``, ``experiment``) combine with commas: ``parse_faults("drop30,noise")``.
:func:`build_stages` turns a profile into the command and measurement stages of
:class:`~ssmr_control.sim.plant.SkidSteerPlant`, so the fake robot node and the pure
closed-loop simulation (:mod:`ssmr_control.control.closedloop`) inject exactly the same faults.

Stages on the command (before the wheels): delay, first-order actuator lag, slip, the
OpenCR quantisation dead band. Stages on the measurement (what the robot reports): delay
(fixed plus jitter), drop, Gaussian pose and yaw noise, IMU yaw bias and drift.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, fields, replace
import math
import random
from typing import Any, Mapping

from ssmr_control.core.transforms import Pose, wrap_angle
from ssmr_control.sim.plant import CommandStage, Measurement, MeasurementStage, Quantize, with_pose

__all__ = [
    "FaultProfile",
    "FaultError",
    "PROFILES",
    "parse_faults",
    "build_stages",
    "CommandDelay",
    "ActuatorLag",
    "Slip",
    "OdomDrop",
    "MeasurementDelay",
    "PoseNoise",
    "ImuYawError",
]


class FaultError(ValueError):
    """An unknown profile name or an out-of-range fault setting."""


@dataclass(frozen=True)
class FaultProfile:
    """Fault settings. The zero profile is a perfect robot.

    Attributes:
        odom_drop: probability that a published odometry/IMU sample is lost [-].
        odom_delay: fixed latency of what the robot reports [s].
        odom_jitter: extra latency, uniform in [0, jitter] per sample [s].
        cmd_delay: latency of commands on their way to the wheels [s].
        pose_noise: standard deviation of Gaussian position noise [m].
        yaw_noise: standard deviation of Gaussian heading noise [rad].
        imu_bias: constant heading offset of the IMU [rad].
        imu_drift: heading drift of the IMU [rad/s].
        slip: fraction of the commanded track speeds lost to slip [-].
        lag: time constant of a first-order actuator lag [s].
        quantize: emulate the OpenCR bridge's int32(x * 100) dead band.
        x_icr_scale: the plant's x_ICR is the nominal one times this [-].
    """

    odom_drop: float = 0.0
    odom_delay: float = 0.0
    odom_jitter: float = 0.0
    cmd_delay: float = 0.0
    pose_noise: float = 0.0
    yaw_noise: float = 0.0
    imu_bias: float = 0.0
    imu_drift: float = 0.0
    slip: float = 0.0
    lag: float = 0.0
    quantize: bool = False
    x_icr_scale: float = 1.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "quantize":
                continue
            if not math.isfinite(v):
                raise FaultError(f"fault {f.name} must be finite, got {v}")
        if not 0.0 <= self.odom_drop < 1.0:
            raise FaultError(f"odom_drop must be in [0, 1), got {self.odom_drop}")
        if not 0.0 <= self.slip < 1.0:
            raise FaultError(f"slip must be in [0, 1), got {self.slip}")
        for name in ("odom_delay", "odom_jitter", "cmd_delay", "pose_noise", "yaw_noise", "lag"):
            if getattr(self, name) < 0.0:
                raise FaultError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.x_icr_scale <= 0.0:
            raise FaultError(f"x_icr_scale must be > 0, got {self.x_icr_scale}")

    def combine(self, other: "FaultProfile") -> "FaultProfile":
        """Both sets of faults: the larger of each setting, multiplied scales."""
        kw = {}
        for f in fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            if f.name == "x_icr_scale":
                kw[f.name] = a * b
            elif f.name == "quantize":
                kw[f.name] = a or b
            else:
                kw[f.name] = max(a, b)
        return FaultProfile(**kw)

    def with_settings(self, **kw: float | bool) -> "FaultProfile":
        """A copy with some settings changed (validated); ``quantize`` is a bool."""
        changes: dict[str, Any] = kw  # float settings and the bool quantize, by name
        return replace(self, **changes)

    def as_dict(self) -> dict[str, float | bool]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


#: The ``experiment`` profile, calibrated against the paper's experiments (docs/reliability.md,
#: ``python -m ssmr_lab.paper.reliability --calibrate``): Wi-Fi latency on odometry
#: (20 ms plus up to 20 ms jitter) and on commands (20 ms), a 0.1 s first-order motor lag, the
#: OpenCR dead band and 2 mm / 2 mrad odometry noise. With the paper's law it lags the
#: simulation by 0.3-0.85 s in tau and stops at Sigma_ss of 0.007-0.02 (paper: 0.31-0.67 s,
#: 0.0075-0.0098).
EXPERIMENT = FaultProfile(
    odom_delay=0.02, odom_jitter=0.02, cmd_delay=0.02, pose_noise=0.002, yaw_noise=0.002,
    lag=0.1, quantize=True,
)

PROFILES: Mapping[str, FaultProfile] = {
    "none": FaultProfile(),
    "drop30": FaultProfile(odom_drop=0.3),
    "delay100ms": FaultProfile(odom_delay=0.1),
    "jitter": FaultProfile(odom_delay=0.05, odom_jitter=0.05),
    "noise": FaultProfile(pose_noise=0.005, yaw_noise=0.01),
    "imu": FaultProfile(imu_bias=0.01, imu_drift=0.0005),
    "quantize": FaultProfile(quantize=True),
    "slip": FaultProfile(slip=0.1),
    "lag": FaultProfile(lag=0.2),
    "xicr+30": FaultProfile(x_icr_scale=1.3),
    "xicr-30": FaultProfile(x_icr_scale=0.7),
    "experiment": EXPERIMENT,
}


def parse_faults(spec: str) -> FaultProfile:
    """``"drop30,noise"`` -> the combined profile. Empty or ``none`` is no fault."""
    profile = FaultProfile()
    for name in (s.strip() for s in spec.split(",")):
        if not name:
            continue
        if name not in PROFILES:
            raise FaultError(f"unknown fault profile {name!r}; choose from {', '.join(PROFILES)}")
        profile = profile.combine(PROFILES[name])
    return profile


# -- command stages (called once per internal plant step with the plant time) -------------------
class CommandDelay:
    """Commands reach the wheels ``delay`` [s] after the plant receives them."""

    def __init__(self, delay: float) -> None:
        self.delay = delay
        self._hist: deque[tuple[float, float, float]] = deque()

    def __call__(self, v: float, w: float, t: float) -> tuple[float, float]:
        self._hist.append((t, v, w))
        cut = t - self.delay
        while len(self._hist) > 1 and self._hist[1][0] <= cut:
            self._hist.popleft()
        t0, v0, w0 = self._hist[0]
        return (v0, w0) if t0 <= cut + 1e-12 else (0.0, 0.0)


class ActuatorLag:
    """First-order lag with time constant ``tau`` [s] on ``(v, w)``."""

    def __init__(self, tau: float) -> None:
        self.tau = tau
        self._state = (0.0, 0.0)
        self._t: float | None = None

    def __call__(self, v: float, w: float, t: float) -> tuple[float, float]:
        if self._t is None or t < self._t:
            self._t = t
            return self._state
        a = 1.0 - math.exp(-(t - self._t) / self.tau)
        self._t = t
        sv, sw = self._state
        self._state = (sv + a * (v - sv), sw + a * (w - sw))
        return self._state


@dataclass(frozen=True)
class Slip:
    """Both tracks lose a fraction ``fraction`` of their speed: ``(v, w) * (1 - s)``."""

    fraction: float

    def __call__(self, v: float, w: float, t: float) -> tuple[float, float]:
        k = 1.0 - self.fraction
        return v * k, w * k


# -- measurement stages (called once per published sample) ---------------------------------------
class OdomDrop:
    """Lose each sample with probability ``p``."""

    def __init__(self, p: float, rng: random.Random) -> None:
        self.p, self.rng = p, rng

    def __call__(self, m: Measurement) -> Measurement | None:
        return None if self.rng.random() < self.p else m


class MeasurementDelay:
    """Report samples ``delay + U(0, jitter)`` [s] late, in order (a sample never overtakes)."""

    def __init__(self, delay: float, jitter: float, rng: random.Random) -> None:
        self.delay, self.jitter, self.rng = delay, jitter, rng
        self._queue: deque[Measurement] = deque()
        self._last_out = -math.inf

    def __call__(self, m: Measurement) -> Measurement | None:
        self._queue.append(m)
        lag = self.delay + (self.rng.uniform(0.0, self.jitter) if self.jitter > 0.0 else 0.0)
        out = None
        while self._queue and self._queue[0].t <= m.t - lag + 1e-12:
            out = self._queue.popleft()
        if out is None or out.t <= self._last_out:
            return None
        self._last_out = out.t
        return out


class PoseNoise:
    """Gaussian noise on the reported position [m] and heading [rad]."""

    def __init__(self, sigma_xy: float, sigma_yaw: float, rng: random.Random) -> None:
        self.sxy, self.syaw, self.rng = sigma_xy, sigma_yaw, rng

    def __call__(self, m: Measurement) -> Measurement | None:
        p = m.pose
        g = self.rng.gauss
        return with_pose(m, Pose(p.x + g(0.0, self.sxy), p.y + g(0.0, self.sxy),
                                 wrap_angle(p.theta + g(0.0, self.syaw))))


@dataclass(frozen=True)
class ImuYawError:
    """The reported heading is off by ``bias + drift * t`` [rad]."""

    bias: float
    drift: float

    def __call__(self, m: Measurement) -> Measurement | None:
        p = m.pose
        return with_pose(m, Pose(p.x, p.y, wrap_angle(p.theta + self.bias + self.drift * m.t)))


def build_stages(
    profile: FaultProfile, seed: int = 0
) -> tuple[list[CommandStage], list[MeasurementStage]]:
    """Plant stages for ``profile``: ``(command_stages, measurement_stages)``.

    The x_ICR mismatch is not a stage: multiply the plant's x_ICR by ``profile.x_icr_scale``.
    ``seed`` makes drops, jitter and noise reproducible.
    """
    rng = random.Random(seed)
    cmd: list[CommandStage] = []
    if profile.cmd_delay > 0.0:
        cmd.append(CommandDelay(profile.cmd_delay))
    if profile.quantize:
        cmd.append(Quantize())
    if profile.lag > 0.0:
        cmd.append(ActuatorLag(profile.lag))
    if profile.slip > 0.0:
        cmd.append(Slip(profile.slip))
    meas: list[MeasurementStage] = []
    if profile.imu_bias != 0.0 or profile.imu_drift != 0.0:
        meas.append(ImuYawError(profile.imu_bias, profile.imu_drift))
    if profile.pose_noise > 0.0 or profile.yaw_noise > 0.0:
        meas.append(PoseNoise(profile.pose_noise, profile.yaw_noise, rng))
    if profile.odom_delay > 0.0 or profile.odom_jitter > 0.0:
        meas.append(MeasurementDelay(profile.odom_delay, profile.odom_jitter, rng))
    if profile.odom_drop > 0.0:
        meas.append(OdomDrop(profile.odom_drop, rng))
    return cmd, meas
