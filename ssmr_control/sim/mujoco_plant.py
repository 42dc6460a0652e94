"""A physics plant: the TurtleBot3-SSMR in MuJoCo, with the interface of :class:`SkidSteerPlant`.

The kinematic plant integrates eq. 2 with a constant ``x_ICR``. Here nobody sets ``x_ICR`` or
the effective track ``chi``: the robot is four velocity-servoed wheels on a floor with
anisotropic Coulomb friction (``ssmr_control/models/tb3_ssmr.xml``), and skid steering comes
out of the contacts. The friction coefficients and the centre-of-mass offset are the
parameters (:class:`MujocoParams`).

What it reports is what ``turtlebot3_node`` reports, plus a motion-capture ground truth:

- ``Measurement.pose``: odometry as ``turtlebot3_node`` computes it, the mean of the left and
  right wheel angle increments times the radius, integrated along the IMU heading. That is a
  unicycle: it never sees the lateral slide (``v_y = 0``).
- ``Measurement.ground_truth``: the true pose of the body reference point, the geometric centre
  of the four wheel contacts (``base_footprint``).
- the IMU heading and yaw rate (with optional seeded Gaussian noise) and the wheel joint rates.

The body command ``(v, w)`` goes through the command stages (``Quantize`` etc.) and then becomes
wheel speeds with the *geometric* track, eq. 20 (``v_L = v - c w``, ``v_R = v + c w``), as the
OpenCR bridge does. ``mujoco`` is imported only when a :class:`MujocoPlant` is built.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
import math
from pathlib import Path
from typing import Any, Sequence

from ssmr_control.core.model import HALF_TRACK, WHEEL_RADIUS
from ssmr_control.core.transforms import Pose, wrap_angle, yaw_from_quaternion
from ssmr_control.sim.plant import CommandStage, Measurement

__all__ = [
    "MODEL_FILE",
    "TRACK",
    "MujocoParams",
    "MujocoPlant",
    "MujocoPlantError",
    "build_model",
]

#: The packaged MJCF model (``ssmr_control.io.resources.package_file(*MODEL_FILE)``).
MODEL_FILE = ("models", "tb3_ssmr.xml")
#: Geometric wheel separation S = 2 c of the model [m].
TRACK = 2.0 * HALF_TRACK
#: Actuators in the model: left wheels, then right wheels.
_LEFT_JOINTS = ("wheel_front_left_joint", "wheel_rear_left_joint")
_RIGHT_JOINTS = ("wheel_front_right_joint", "wheel_rear_right_joint")
_PAIRS = ("tyre_front_left", "tyre_rear_left", "tyre_front_right", "tyre_rear_right")
_BASE = "base_footprint"
#: Odometry is integrated every this many seconds of physics at most (turtlebot3_node: ~30 Hz).
_ODOM_PERIOD = 0.01
#: Settling time after a reset, with the wheels held [s].
_SETTLE = 0.3


class MujocoPlantError(ValueError):
    """Bad MuJoCo plant parameters, an unreadable model, or a diverged simulation."""


@dataclass(frozen=True)
class MujocoParams:
    """Physical parameters of the MuJoCo TurtleBot3-SSMR.

    Attributes:
        com_offset_x: centre of mass ahead of the reference point along body x [m]. The ICR
            offset follows it (its sign flips with it).
        mu_lateral: Coulomb friction across the wheel (scrubbing) [-].
        mu_longitudinal: Coulomb friction along the wheel (traction) [-]. The ratio to
            ``mu_lateral`` sets chi; with equal coefficients chi = 1 + (L/S)^2.
        torsional: torsional friction of each contact [m]; much above 1e-3 the robot cannot
            turn.
        timestep: physics step [s] (1-2 ms).
        imu_yaw_noise: standard deviation of the reported IMU heading (and odometry heading)
            [rad].
        imu_gyro_noise: standard deviation of the reported yaw rate [rad/s].
        seed: seed of the noise [-].
        model_file: an MJCF file with the same names as the packaged one ('' = packaged).
    """

    com_offset_x: float = 0.01
    mu_lateral: float = 1.0
    mu_longitudinal: float = 0.4
    torsional: float = 1e-3
    timestep: float = 0.002
    imu_yaw_noise: float = 0.0
    imu_gyro_noise: float = 0.0
    seed: int = 0
    model_file: str = ""

    def __post_init__(self) -> None:
        checks = (
            ("com_offset_x", -0.05 <= self.com_offset_x <= 0.05,
             "within [-0.05, 0.05] m (the axles)"),
            ("mu_lateral", 0.0 < self.mu_lateral <= 5.0, "in (0, 5]"),
            ("mu_longitudinal", 0.0 < self.mu_longitudinal <= 5.0, "in (0, 5]"),
            ("torsional", 0.0 <= self.torsional <= 0.1, "in [0, 0.1] m"),
            ("timestep", 1e-4 <= self.timestep <= 0.005, "in [1e-4, 5e-3] s"),
            ("imu_yaw_noise", 0.0 <= self.imu_yaw_noise <= 1.0, "in [0, 1] rad"),
            ("imu_gyro_noise", 0.0 <= self.imu_gyro_noise <= 10.0, "in [0, 10] rad/s"),
        )
        for name, ok, why in checks:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and ok):
                raise MujocoPlantError(f"MuJoCo plant: {name}={value!r} must be {why}")


def _model_path(params: MujocoParams) -> Path:
    if params.model_file:
        p = Path(params.model_file)
        if not p.is_file():
            raise MujocoPlantError(f"MuJoCo plant: model_file {p} does not exist")
        return p
    # importlib.resources, as ssmr_control.io.resources.package_file (sim may not import io)
    model = resources.files("ssmr_control")
    for part in MODEL_FILE:  # one name per joinpath: Python 3.10 takes no more
        model = model.joinpath(part)
    p = Path(str(model))
    if not p.is_file():
        raise MujocoPlantError(f"MuJoCo plant: packaged model not found at {p} "
                               "(is models/*.xml in setup.py package_data?)")
    return p


def build_model(params: MujocoParams = MujocoParams()) -> Any:
    """Compile the MJCF model with ``params`` patched in through ``mujoco.MjSpec``.

    The chassis inertial is moved so that the centre of mass of the whole robot (chassis and
    wheels) lies ``com_offset_x`` ahead of the reference point. Returns a ``mujoco.MjModel``.
    """
    import mujoco  # lazy: only the physics plant needs it

    path = _model_path(params)
    try:
        spec = mujoco.MjSpec.from_file(str(path))
        spec.option.timestep = params.timestep
        for name in _PAIRS:
            pair = spec.pair(name)
            if pair is None:
                raise MujocoPlantError(f"MuJoCo model {path}: no contact pair {name!r}")
            pair.friction = [params.mu_lateral, params.mu_longitudinal, params.torsional, 0.0, 0.0]
        base = spec.body(_BASE)
        if base is None:
            raise MujocoPlantError(f"MuJoCo model {path}: no body {_BASE!r}")
        model = spec.compile()
        bid = model.body(_BASE).id
        total = float(sum(model.body_mass[b] for b in range(model.nbody) if b != 0))
        chassis = float(model.body_mass[bid])
        base.ipos = [params.com_offset_x * total / chassis, base.ipos[1], base.ipos[2]]
        return spec.compile()
    except MujocoPlantError:
        raise
    except Exception as exc:  # noqa: BLE001 - mujoco raises ValueError for XML/compile errors
        raise MujocoPlantError(f"MuJoCo model {path}: {exc}") from None


@dataclass
class _Odometry:
    """turtlebot3_node's odometry state: pose, last wheel angles, last IMU yaw."""

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0
    wheel_left: float = 0.0
    wheel_right: float = 0.0
    imu_yaw: float = 0.0


class MujocoPlant:
    """The TurtleBot3-SSMR in MuJoCo behind the same interface as :class:`SkidSteerPlant`.

    Args:
        params: the physical parameters (friction, centre of mass, timestep, IMU noise).
        c: half the geometric track used to turn ``(v, w)`` into wheel speeds, eq. 20 [m]
            (the bridge's; the model's own geometry is fixed).
        cmd_timeout: a command older than this [s] stops the robot (``<= 0``: never).
        initial_pose: the pose at start and after :meth:`reset` (ground truth and odometry).
        stages: command stages applied in order before the wheels.
        t0: the plant time at start [s].
    """

    def __init__(
        self,
        params: MujocoParams = MujocoParams(),
        *,
        c: float = HALF_TRACK,
        cmd_timeout: float = 1.0,
        initial_pose: Pose = Pose(0.0, 0.0, 0.0),
        stages: Sequence[CommandStage] = (),
        t0: float = 0.0,
    ) -> None:
        import mujoco  # lazy: only the physics plant needs it
        import numpy as np

        if not c > 0.0:
            raise MujocoPlantError(f"c must be > 0, got {c}")
        self._mj = mujoco
        self._np = np
        self.params = params
        self.model_path = _model_path(params)
        self.model = build_model(params)
        self.data = mujoco.MjData(self.model)
        self.c = float(c)
        self.cmd_timeout = float(cmd_timeout)
        self.initial_pose = Pose(*map(float, initial_pose))
        self.stages: list[CommandStage] = list(stages)
        self._t = self._phys_t = float(t0)
        self._rng = np.random.default_rng(params.seed)
        m = self.model
        self._qadr_l = [int(m.joint(j).qposadr[0]) for j in _LEFT_JOINTS]
        self._qadr_r = [int(m.joint(j).qposadr[0]) for j in _RIGHT_JOINTS]
        self._dadr_l = [int(m.joint(j).dofadr[0]) for j in _LEFT_JOINTS]
        self._dadr_r = [int(m.joint(j).dofadr[0]) for j in _RIGHT_JOINTS]
        self._free_q = int(m.joint("root").qposadr[0])
        self._free_v = int(m.joint("root").dofadr[0])
        self._act_l = [int(m.actuator(a).id) for a in ("wheel_front_left", "wheel_rear_left")]
        self._act_r = [int(m.actuator(a).id) for a in ("wheel_front_right", "wheel_rear_right")]
        self._chunk = max(1, int(round(_ODOM_PERIOD / m.opt.timestep)))
        self._odom = _Odometry()
        self._wheel_left = 0.0      # cumulative wheel angles reported in joint_states [rad]
        self._wheel_right = 0.0
        self.reset()

    # -- interface of SkidSteerPlant ---------------------------------------------------------
    @property
    def t(self) -> float:
        """Plant time [s]. Setting it (a node after a reset) moves the physics clock along."""
        return self._t

    @t.setter
    def t(self, value: float) -> None:
        self._t = self._phys_t = float(value)

    @property
    def dt(self) -> float:
        """Physics step [s] (fixed by the model)."""
        return float(self.model.opt.timestep)

    @property
    def pose(self) -> Pose:
        """The odometry pose (turtlebot3_node style), heading wrapped to (-pi, pi]."""
        o = self._odom
        return Pose(o.x, o.y, wrap_angle(o.theta))

    @property
    def ground_truth(self) -> Pose:
        """The true pose of the reference point (base_footprint) [m, m, rad]."""
        q = self.data.qpos
        a = self._free_q
        w, x, y, z = map(float, q[a + 3:a + 7])   # MuJoCo orders a quaternion w, x, y, z
        return Pose(float(q[a]), float(q[a + 1]), yaw_from_quaternion(x, y, z, w))

    def command(self, v: float, w: float, t: float) -> None:
        """Take a new command ``(v [m/s], w [rad/s])`` received at time ``t`` [s].

        A non-finite command is treated as a stop.
        """
        if not (math.isfinite(v) and math.isfinite(w)):
            v, w = 0.0, 0.0
        self._cmd = (float(v), float(w))
        self._cmd_t = float(t)

    def reset(self, pose: Pose | None = None) -> None:
        """Back to ``pose`` (default the initial pose), settled at rest, command cleared.

        Ground truth and odometry both start at the pose; the wheel angles keep counting.
        """
        mj = self._mj
        if pose is not None:
            self.initial_pose = Pose(*map(float, pose))
        x0, y0, th0 = self.initial_pose
        d = self.data
        mj.mj_resetData(self.model, d)
        a = self._free_q
        d.qpos[a:a + 7] = [x0, y0, 0.0, math.cos(0.5 * th0), 0.0, 0.0, math.sin(0.5 * th0)]
        d.ctrl[:] = 0.0
        mj.mj_step(self.model, d, nstep=max(1, int(round(_SETTLE / self.dt))))
        self._check_finite()
        self._cmd = (0.0, 0.0)
        self._cmd_t = -math.inf
        self._applied = (0.0, 0.0)
        self._phys_t = self._t
        wl, wr = self._wheel_angles()
        self._odom = _Odometry(x=x0, y=y0, theta=th0, wheel_left=wl, wheel_right=wr,
                               imu_yaw=self.ground_truth.theta)

    def _active_command(self, t: float) -> tuple[float, float]:
        if self.cmd_timeout > 0.0 and t - self._cmd_t > self.cmd_timeout:
            return 0.0, 0.0
        return self._cmd

    def advance(self, t: float) -> Measurement:
        """Simulate up to time ``t`` [s] and return the state (see :meth:`measure`).

        The physics steps at the model timestep; the command (after the stages) is applied
        and the odometry integrated every 10 ms of physics at most. A divergence raises
        :class:`MujocoPlantError` at the end of the call. A ``t`` earlier than the
        plant time (a clock jump back) moves the plant clock back without simulating.
        """
        if t <= self._t:
            self._t = float(t)
            self._phys_t = min(self._phys_t, self._t)
            return self.measure()
        mj, m, d = self._mj, self.model, self.data
        h = self.dt
        n = int(math.floor((t - self._phys_t) / h + 1e-9))
        while n > 0:
            k = min(n, self._chunk)
            v, w = self._active_command(self._phys_t)
            for stage in self.stages:
                v, w = stage(v, w, self._phys_t)
            self._applied = (v, w)
            ul = (v - self.c * w) / WHEEL_RADIUS     # eq. 20 with the geometric track
            ur = (v + self.c * w) / WHEEL_RADIUS
            for i in self._act_l:
                d.ctrl[i] = ul
            for i in self._act_r:
                d.ctrl[i] = ur
            mj.mj_step(m, d, nstep=k)
            self._phys_t += k * h
            n -= k
            self._integrate_odometry()
        # Once per call: a NaN stays in the state and MuJoCo's bad-acceleration warning
        # counts, so a divergence in any chunk is still caught (and dated to this call).
        self._check_finite()
        self._t = float(t)
        return self.measure()

    def measure(self) -> Measurement:
        """The state as turtlebot3_node and a motion-capture system would report it."""
        o = self._odom
        rl, rr = self._wheel_rates()
        gyro = self._gyro()
        yaw_noise = self.params.imu_yaw_noise
        gyro_noise = self.params.imu_gyro_noise
        dtheta = float(self._rng.normal(0.0, yaw_noise)) if yaw_noise > 0.0 else 0.0
        dgyro = float(self._rng.normal(0.0, gyro_noise)) if gyro_noise > 0.0 else 0.0
        theta = wrap_angle(o.theta + dtheta)
        vl, vr = rl * WHEEL_RADIUS, rr * WHEEL_RADIUS
        return Measurement(
            t=self.t, pose=Pose(o.x, o.y, theta), v=0.5 * (vl + vr), v_y=0.0, w=gyro + dgyro,
            v_left=vl, v_right=vr, wheel_angle_left=self._wheel_left,
            wheel_angle_right=self._wheel_right, ground_truth=self.ground_truth,
            gyro_z=gyro + dgyro, imu_yaw=theta, wheel_rate_left=rl, wheel_rate_right=rr,
        )

    # -- physics read-outs -------------------------------------------------------------------
    def body_velocity(self) -> tuple[float, float, float]:
        """True ``(v_x [m/s], v_y [m/s], w [rad/s])`` of the reference point, body frame."""
        qv = self.data.qvel
        a = self._free_v
        th = self.ground_truth.theta
        vx, vy = float(qv[a]), float(qv[a + 1])
        cs, sn = math.cos(th), math.sin(th)
        return cs * vx + sn * vy, -sn * vx + cs * vy, self._gyro()

    def wheel_speeds(self) -> tuple[float, float]:
        """Measured ``(v_L, v_R)`` [m/s]: the mean joint rate of each side times the radius."""
        rl, rr = self._wheel_rates()
        return rl * WHEEL_RADIUS, rr * WHEEL_RADIUS

    @property
    def applied(self) -> tuple[float, float]:
        """The last command after the stages, ``(v [m/s], w [rad/s])``."""
        return self._applied

    def _wheel_angles(self) -> tuple[float, float]:
        q = self.data.qpos
        return (0.5 * float(q[self._qadr_l[0]] + q[self._qadr_l[1]]),
                0.5 * float(q[self._qadr_r[0]] + q[self._qadr_r[1]]))

    def _wheel_rates(self) -> tuple[float, float]:
        qv = self.data.qvel
        return (0.5 * float(qv[self._dadr_l[0]] + qv[self._dadr_l[1]]),
                0.5 * float(qv[self._dadr_r[0]] + qv[self._dadr_r[1]]))

    def _gyro(self) -> float:
        """Yaw rate [rad/s]: the free joint's angular velocity is in the body frame."""
        a = self._free_v
        qv = self.data.qvel
        # world z component of the body-frame angular velocity (the robot stays level)
        return float(qv[a + 5])

    def _integrate_odometry(self) -> None:
        """turtlebot3_node: wheel travel (mean increment x r) along the IMU heading."""
        o = self._odom
        wl, wr = self._wheel_angles()
        dl, dr = wl - o.wheel_left, wr - o.wheel_right
        o.wheel_left, o.wheel_right = wl, wr
        self._wheel_left += dl
        self._wheel_right += dr
        yaw = self.ground_truth.theta
        dth = wrap_angle(yaw - o.imu_yaw)
        o.imu_yaw = yaw
        ds = 0.5 * WHEEL_RADIUS * (dl + dr)
        mid = o.theta + 0.5 * dth
        o.x += ds * math.cos(mid)
        o.y += ds * math.sin(mid)
        o.theta += dth

    def _check_finite(self) -> None:
        d = self.data
        if not (self._np.isfinite(d.qpos).all() and self._np.isfinite(d.qvel).all()):
            raise MujocoPlantError(f"MuJoCo plant diverged at t={self._phys_t:.3f} s (non-finite "
                                   "state); check timestep, friction and the servo gains")
        bad = d.warning[self._mj.mjtWarning.mjWARN_BADQACC].number
        if bad:
            raise MujocoPlantError(f"MuJoCo plant diverged at t={self._phys_t:.3f} s (bad "
                                   "acceleration, MuJoCo reset the state); check timestep, "
                                   "friction and the servo gains")
