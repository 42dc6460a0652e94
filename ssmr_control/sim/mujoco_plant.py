"""A physics plant: the TurtleBot3-SSMR in MuJoCo, with the interface of
:class:`~ssmr_control.sim.plant.SkidSteerPlant`.

The kinematic plant integrates eq. 2 with a constant ``x_ICR``. Here nobody sets ``x_ICR`` or
the effective track ``chi``: the robot is four servo-driven wheels on compliant tyres on a
floor with anisotropic Coulomb friction (``ssmr_control/models/tb3_ssmr.xml``), and skid
steering comes out of the contacts. The friction coefficients and the centre-of-mass offset
are the parameters that set chi and x_ICR (:class:`MujocoParams`); docs/physics.md says where
each value comes from.

**Drive** (:mod:`ssmr_control.sim.drive`): each wheel is a Dynamixel XL430-W250 in velocity
mode, a PI loop whose output is clamped at the stall torque, with back-EMF and gearbox
friction: the datasheet's torque-speed line at the battery's voltage, which sags under the
current the servos draw. The goal velocity is quantised to the servo's 0.229 rev/min.

**Ground** (:mod:`ssmr_control.sim.surface`): friction patches in the odometry frame at start,
and optional bumps (each tyre rides on the tangent plane of the height field under it).

What it reports is what ``turtlebot3_node`` reports, plus a motion-capture ground truth:

- ``Measurement.pose``: odometry as ``turtlebot3_node`` computes it with ``use_imu``: the mean
  of the left and right wheel angle increments (from the 4096-tick encoders) times the radius,
  integrated along the IMU heading. That is a unicycle: it never sees the lateral slide
  (``v_y = 0``), and a gyro bias bends it.
- ``Measurement.ground_truth``: the true pose of the body reference point, the geometric centre
  of the four wheel contacts (``base_footprint``).
- the IMU: its heading integrates the gyro, whose bias walks (seeded); optional white noise on
  the reported heading and yaw rate. The wheel angles in encoder ticks and the wheel rates in
  the servo's 0.229 rev/min, with optional noise.

The body command ``(v, w)`` goes through the command stages (``Quantize`` etc.) and then becomes
wheel speeds with the *geometric* track, eq. 20 (``v_L = v - c w``, ``v_R = v + c w``), as the
OpenCR bridge does. ``mujoco`` is imported only when a :class:`MujocoPlant` is built
(:func:`import_mujoco`): the rest of the package runs without MuJoCo installed.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
import math
from pathlib import Path
from typing import Any, Sequence

from ssmr_control.core.model import HALF_TRACK, WHEEL_RADIUS
from ssmr_control.core.transforms import Pose, wrap_angle, yaw_from_quaternion
from ssmr_control.sim.drive import (
    DEFAULT_GEAR_FRICTION,
    IDLE_CURRENT,
    VELOCITY_UNIT,
    MotorPoint,
    battery_voltage,
    motor_at,
    pi_gains,
    quantize_angle,
    quantize_goal_velocity,
    quantize_velocity,
    supply_current,
)
from ssmr_control.sim.plant import CommandStage, Measurement
from ssmr_control.sim.surface import FrictionPatch, Terrain, friction_at

__all__ = [
    "MODEL_FILE",
    "MUJOCO_INSTALL",
    "TRACK",
    "MujocoParams",
    "MujocoPlant",
    "MujocoPlantError",
    "MujocoMissingError",
    "build_model",
    "import_mujoco",
]

#: The packaged MJCF model (``ssmr_control.io.resources.package_file(*MODEL_FILE)``).
MODEL_FILE = ("models", "tb3_ssmr.xml")
#: Geometric wheel separation S = 2 c of the model [m].
TRACK = 2.0 * HALF_TRACK
#: The wheels: front left, rear left, front right, rear right (a body, joint, geom, ground
#: plane, contact pair and two actuators each).
_WHEELS = ("wheel_front_left", "wheel_rear_left", "wheel_front_right", "wheel_rear_right")
_PAIRS = ("tyre_front_left", "tyre_rear_left", "tyre_front_right", "tyre_rear_right")
_GROUNDS = ("ground_front_left", "ground_rear_left", "ground_front_right", "ground_rear_right")
_BASE = "base_footprint"
#: Odometry, the drive and the ground are updated every this many seconds of physics at most
#: (turtlebot3_node's odometry: ~30 Hz).
_ODOM_PERIOD = 0.01
#: Settling time after a reset, with the wheels held [s].
_SETTLE = 0.3
#: The voltage must move by this much before the drive's torque-speed line is recomputed [V].
_VOLTAGE_STEP = 0.005


class MujocoPlantError(ValueError):
    """Bad MuJoCo plant parameters, an unreadable model, or a diverged simulation."""


class MujocoMissingError(MujocoPlantError):
    """The ``mujoco`` Python package is not installed (an optional dependency)."""


#: How to install MuJoCo, the optional dependency of the physics plant.
MUJOCO_INSTALL = ("pip install mujoco==4.0.1 mujoco-core==4.0.1 (in a ROS workspace: README, "
                  "\"In a ROS 2 Jazzy workspace\")")


def import_mujoco() -> Any:
    """The ``mujoco`` module, or :class:`MujocoMissingError` saying how to install it.

    The one place the package imports MuJoCo: only the physics plant (``plant:=mujoco``,
    ``ssmr sim slip``/``plant``/``robot``) needs it.
    """
    try:
        import mujoco
    except ImportError as exc:
        raise MujocoMissingError(
            f"the MuJoCo physics plant needs the Python package mujoco ({exc}); install it "
            f"into the Python that runs ssmr_control: {MUJOCO_INSTALL}") from None
    return mujoco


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
        imu_yaw_noise: standard deviation of white noise on the reported IMU heading (and
            odometry heading) [rad].
        imu_gyro_noise: standard deviation of white noise on the reported yaw rate [rad/s].
        seed: seed of the noise, of the bias walk and of the terrain [-].
        model_file: an MJCF file with the same names as the packaged one ('' = packaged).
        battery_voltage: open-circuit voltage of the battery [V] (3S LiPo: 11.1 nominal, 12.6
            full).
        battery_resistance: internal resistance of the battery and its wiring [ohm]: the
            servos' supply sags by this times the current drawn.
        servo_time_constant: closed-loop time constant of each servo's velocity loop, unloaded
            [s].
        gear_friction: Coulomb friction of each servo's gearbox at the wheel [N m].
        wheel_rate_noise: standard deviation of the noise on the reported wheel rates, before
            their quantisation to 0.229 rev/min [rad/s].
        gyro_bias: constant gyro bias at start [rad/s]; the IMU heading (and so the odometry)
            turns by it.
        gyro_bias_walk: random walk of the gyro bias [rad/s/sqrt(s)].
        terrain_height: largest bump of the rough ground [m]; 0 = flat.
        terrain_scale: spacing of the bumps [m].
        friction_patches: surfaces with other friction, odometry frame at start
            (:func:`~ssmr_control.sim.surface.load_friction_patches`).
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
    battery_voltage: float = 11.1
    battery_resistance: float = 0.15
    servo_time_constant: float = 0.03
    gear_friction: float = DEFAULT_GEAR_FRICTION
    wheel_rate_noise: float = VELOCITY_UNIT
    gyro_bias: float = 0.0
    gyro_bias_walk: float = 5e-6
    terrain_height: float = 0.0
    terrain_scale: float = 0.15
    friction_patches: tuple[FrictionPatch, ...] = ()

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
            ("battery_voltage", 6.5 <= self.battery_voltage <= 12.6,
             "in [6.5, 12.6] V (the XL430's supply range; a full 3S LiPo)"),
            ("battery_resistance", 0.0 <= self.battery_resistance <= 2.0, "in [0, 2] ohm"),
            ("servo_time_constant", 0.005 <= self.servo_time_constant <= 0.5,
             "in [0.005, 0.5] s"),
            ("gear_friction", 0.0 <= self.gear_friction <= 0.5, "in [0, 0.5] N m"),
            ("wheel_rate_noise", 0.0 <= self.wheel_rate_noise <= 1.0, "in [0, 1] rad/s"),
            ("gyro_bias", -0.1 <= self.gyro_bias <= 0.1, "in [-0.1, 0.1] rad/s"),
            ("gyro_bias_walk", 0.0 <= self.gyro_bias_walk <= 0.01, "in [0, 0.01] rad/s/sqrt(s)"),
            ("terrain_height", 0.0 <= self.terrain_height <= 0.03,
             "in [0, 0.03] m (a TurtleBot3 climbs 10 mm)"),
            ("terrain_scale", 0.05 <= self.terrain_scale <= 2.0, "in [0.05, 2] m"),
        )
        for name, ok, why in checks:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and ok):
                raise MujocoPlantError(f"MuJoCo plant: {name}={value!r} must be {why}")
        if not all(isinstance(p, FrictionPatch) for p in self.friction_patches):
            raise MujocoPlantError("MuJoCo plant: friction_patches must be FrictionPatch values")
        try:
            motor_at(self.battery_voltage, self.gear_friction)
        except ValueError as exc:
            raise MujocoPlantError(f"MuJoCo plant: {exc}") from None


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


def _wheel_inertia(mujoco: Any, model: Any) -> float:
    """What one servo drives [kg m^2]: its rotor (armature) and wheel about the axle, and a
    quarter of the robot's mass at the wheel radius (all four wheels rolling together).
    """
    import numpy as np

    d = mujoco.MjData(model)
    mujoco.mj_forward(model, d)
    m = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, d, m)
    dof = int(model.joint(_WHEELS[0] + "_joint").dofadr[0])
    total = float(sum(model.body_mass[b] for b in range(1, model.nbody)))
    return float(m[dof, dof]) + 0.25 * total * WHEEL_RADIUS ** 2


def build_model(params: MujocoParams = MujocoParams()) -> Any:
    """Compile the MJCF model with ``params`` patched in through ``mujoco.MjSpec``.

    The chassis inertial is moved so that the centre of mass of the whole robot (chassis and
    wheels) lies ``com_offset_x`` ahead of the reference point; the servos get the PI gains
    of ``servo_time_constant``, and the torque-speed line and gear friction at the
    open-circuit voltage. Returns a ``mujoco.MjModel``.
    """
    mujoco = import_mujoco()  # lazy: only the physics plant needs it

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
        motor = motor_at(params.battery_voltage, params.gear_friction)
        joints = []
        for name in _WHEELS:
            joint = spec.joint(name + "_joint")
            if joint is None:
                raise MujocoPlantError(f"MuJoCo model {path}: no joint {name + '_joint'!r}")
            joint.damping[0] = motor.back_emf
            joint.frictionloss = params.gear_friction
            joint.actfrcrange = [-motor.stall_torque, motor.stall_torque]
            joints.append(joint)
        model = spec.compile()
        bid = model.body(_BASE).id
        total = float(sum(model.body_mass[b] for b in range(model.nbody) if b != 0))
        chassis = float(model.body_mass[bid])
        base.ipos = [params.com_offset_x * total / chassis, base.ipos[1], base.ipos[2]]
        kp, ki = pi_gains(_wheel_inertia(mujoco, spec.compile()), motor.back_emf,
                          params.servo_time_constant)
        for name in _WHEELS:
            p_act, i_act = spec.actuator(name), spec.actuator(name + "_integral")
            if p_act is None or i_act is None:
                raise MujocoPlantError(f"MuJoCo model {path}: no actuators {name!r} and "
                                       f"{name + '_integral'!r}")
            p_act.gainprm[0], p_act.biasprm[2] = kp, -kp
            i_act.gainprm[0], i_act.biasprm[1] = ki, -ki
        return spec.compile()
    except MujocoPlantError:
        raise
    except Exception as exc:  # noqa: BLE001 - mujoco raises ValueError for XML/compile errors
        raise MujocoPlantError(f"MuJoCo model {path}: {exc}") from None


@dataclass
class _Odometry:
    """turtlebot3_node's odometry state: pose, last wheel angles (ticks), last IMU yaw."""

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0
    wheel_left: float = 0.0
    wheel_right: float = 0.0
    imu_yaw: float = 0.0


class MujocoPlant:
    """The TurtleBot3-SSMR in MuJoCo behind the same interface as
    :class:`~ssmr_control.sim.plant.SkidSteerPlant`.

    Args:
        params: the physical parameters (friction, centre of mass, drive, sensors, ground).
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
        mujoco = import_mujoco()  # lazy: only the physics plant needs it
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
        # separate streams: the reported noise, the wheel-rate noise, the gyro's bias walk
        self._rng = np.random.default_rng(params.seed)
        self._rng_wheels = np.random.default_rng([params.seed, 1])
        self._rng_gyro = np.random.default_rng([params.seed, 2])
        m = self.model
        joints = [m.joint(w + "_joint") for w in _WHEELS]
        self._qadr = [int(j.qposadr[0]) for j in joints]
        self._dadr = [int(j.dofadr[0]) for j in joints]
        self._jid = [int(j.id) for j in joints]
        self._free_q = int(m.joint("root").qposadr[0])
        self._free_v = int(m.joint("root").dofadr[0])
        self._act_p = [int(m.actuator(w).id) for w in _WHEELS]
        self._act_i = [int(m.actuator(w + "_integral").id) for w in _WHEELS]
        self._actadr = [int(m.actuator_actadr[a]) for a in self._act_i]
        # the servos' velocity limit: the goal register's range
        self._goal_limit = float(m.actuator_ctrlrange[self._act_p[0], 1])
        self._kp = float(m.actuator_gainprm[self._act_p[0], 0])
        self._ki = float(m.actuator_gainprm[self._act_i[0], 0])
        self._bodies = [int(m.body(w).id) for w in _WHEELS]
        self._pairs = [int(m.pair(p).id) for p in _PAIRS]
        self._grounds = [int(m.geom(g).id) for g in _GROUNDS]
        self._wheel_geoms = [int(m.geom(w).id) for w in _WHEELS]
        self._chunk = max(1, int(round(_ODOM_PERIOD / m.opt.timestep)))
        self.terrain = Terrain(params.terrain_height, params.terrain_scale, params.seed)
        if not self.terrain.flat:
            for g in self._grounds:     # the planes move: their pose is not the body's
                m.geom_sameframe[g] = 0
        self._patches = tuple(params.friction_patches)
        self._base_mu = (params.mu_lateral, params.mu_longitudinal)
        self._mu = [self._base_mu] * 4
        self._odom = _Odometry()
        self._wheel_left = 0.0      # cumulative wheel angles reported in joint_states [rad]
        self._wheel_right = 0.0
        self._gyro_bias = float(params.gyro_bias)
        self._imu_heading = 0.0     # the IMU's integrated heading [rad]
        self._truth_yaw = 0.0       # the true yaw at the last IMU update [rad]
        self._goal = (0.0, 0.0)     # the goal velocities of the left and right servos [rad/s]
        self._open_motor = motor_at(params.battery_voltage, params.gear_friction)
        self._motor = self._open_motor
        self.voltage = params.battery_voltage
        self.supply_current = 0.0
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

    @property
    def motor(self) -> MotorPoint:
        """The servos' torque-speed line at the present supply voltage."""
        return self._motor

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

        Ground truth and odometry both start at the pose (on terrain, at the ground's height
        there); the wheel angles keep counting, the gyro bias keeps its value.
        """
        mj = self._mj
        if pose is not None:
            self.initial_pose = Pose(*map(float, pose))
        x0, y0, th0 = self.initial_pose
        m, d = self.model, self.data
        mj.mj_resetData(m, d)
        for i, pid in enumerate(self._pairs):
            m.pair_friction[pid, 0:2] = self._base_mu
            self._mu[i] = self._base_mu
        z0 = 0.0
        if not self.terrain.flat:
            cs, sn = math.cos(th0), math.sin(th0)
            z0 = max(self.terrain.height_and_slope(x0 + cs * bx - sn * by,
                                                   y0 + sn * bx + cs * by)[0]
                     for bx in (-0.055, 0.055) for by in (-0.1435, 0.1435))
        a = self._free_q
        d.qpos[a:a + 7] = [x0, y0, z0, math.cos(0.5 * th0), 0.0, 0.0, math.sin(0.5 * th0)]
        mj.mj_forward(m, d)
        self._goal = (0.0, 0.0)
        d.ctrl[:] = 0.0
        self._motor = self._open_motor
        self.voltage = self.params.battery_voltage
        self.supply_current = 0.0
        self._set_drive(self._motor)
        self._update_ground()
        self._physics(max(1, int(round(_SETTLE / self.dt))))
        self._check_finite()
        self._cmd = (0.0, 0.0)
        self._cmd_t = -math.inf
        self._applied = (0.0, 0.0)
        self._phys_t = self._t
        wl, wr = self._tick_angles()
        self._truth_yaw = self.ground_truth.theta
        self._imu_heading = th0
        self._odom = _Odometry(x=x0, y=y0, theta=th0, wheel_left=wl, wheel_right=wr,
                               imu_yaw=th0)

    def _active_command(self, t: float) -> tuple[float, float]:
        if self.cmd_timeout > 0.0 and t - self._cmd_t > self.cmd_timeout:
            return 0.0, 0.0
        return self._cmd

    def advance(self, t: float) -> Measurement:
        """Simulate up to time ``t`` [s] and return the state (see :meth:`measure`).

        The physics steps at the model timestep; the command (after the stages) is applied,
        and the drive, the ground, the IMU and the odometry updated, every 10 ms of physics at
        most. A divergence raises :class:`MujocoPlantError` at the end of the call. A ``t``
        earlier than the plant time (a clock jump back) moves the plant clock back without
        simulating.
        """
        if t <= self._t:
            self._t = float(t)
            self._phys_t = min(self._phys_t, self._t)
            return self.measure()
        h = self.dt
        R = WHEEL_RADIUS
        n = int(math.floor((t - self._phys_t) / h + 1e-9))
        while n > 0:
            k = min(n, self._chunk)
            v, w = self._active_command(self._phys_t)
            for stage in self.stages:
                v, w = stage(v, w, self._phys_t)
            self._applied = (v, w)
            # eq. 20 with the geometric track, in the servos' goal-velocity units and limit
            lim = self._goal_limit
            self._goal = (quantize_goal_velocity(max(-lim, min(lim, (v - self.c * w) / R))),
                          quantize_goal_velocity(max(-lim, min(lim, (v + self.c * w) / R))))
            self._physics(k)
            self._phys_t += k * h
            n -= k
            self._integrate_odometry(k * h)
        # Once per call: a NaN stays in the state and MuJoCo's bad-acceleration warning
        # counts, so a divergence in any chunk is still caught (and dated to this call).
        self._check_finite()
        self._t = float(t)
        return self.measure()

    def measure(self) -> Measurement:
        """The state as turtlebot3_node and a motion-capture system would report it."""
        o = self._odom
        rl, rr = self._reported_rates()
        gyro = self._gyro() + self._gyro_bias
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
            gyro_z=gyro + dgyro, imu_yaw=wrap_angle(self._imu_heading + dtheta),
            wheel_rate_left=rl, wheel_rate_right=rr,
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
        """True ``(v_L, v_R)`` [m/s]: the mean joint rate of each side times the radius."""
        rl, rr = self._wheel_rates()
        return rl * WHEEL_RADIUS, rr * WHEEL_RADIUS

    def wheel_rates(self) -> tuple[float, float, float, float]:
        """True joint rates [rad/s]: front left, rear left, front right, rear right."""
        qv = self.data.qvel
        a, b, c, e = self._dadr
        return float(qv[a]), float(qv[b]), float(qv[c]), float(qv[e])

    def wheel_torques(self) -> tuple[float, float, float, float]:
        """Each servo's actuator torque now, after the stall clamp [N m]."""
        f = self.data.qfrc_actuator
        return tuple(float(f[i]) for i in self._dadr)  # type: ignore[return-value]

    def wheel_loads(self) -> tuple[float, float, float, float]:
        """Normal force of the ground on each tyre now [N] (0: the wheel is off the floor)."""
        mj, m, d = self._mj, self.model, self.data
        loads = [0.0, 0.0, 0.0, 0.0]
        index = {g: i for i, g in enumerate(self._wheel_geoms)}
        f6 = self._np.zeros(6)
        for k in range(d.ncon):
            con = d.contact[k]
            i = index.get(int(con.geom2), index.get(int(con.geom1)))
            if i is None or con.efc_address < 0:
                continue
            mj.mj_contactForce(m, d, k, f6)
            loads[i] += float(f6[0])
        return tuple(loads)  # type: ignore[return-value]

    @property
    def applied(self) -> tuple[float, float]:
        """The last command after the stages, ``(v [m/s], w [rad/s])``."""
        return self._applied

    @property
    def friction(self) -> tuple[tuple[float, float], ...]:
        """``(mu_lateral, mu_longitudinal)`` under each wheel (the patches')."""
        return tuple(self._mu)

    def _tick_angles(self) -> tuple[float, float]:
        """Left and right wheel angles as the encoders read them (mean of front and rear)."""
        q = self.data.qpos
        a, b, c, e = self._qadr
        return (0.5 * (quantize_angle(float(q[a])) + quantize_angle(float(q[b]))),
                0.5 * (quantize_angle(float(q[c])) + quantize_angle(float(q[e]))))

    def _wheel_rates(self) -> tuple[float, float]:
        qv = self.data.qvel
        a, b, c, e = self._dadr
        return 0.5 * float(qv[a] + qv[b]), 0.5 * float(qv[c] + qv[e])

    def _reported_rates(self) -> tuple[float, float]:
        """The servos' present velocities (noise, then 0.229 rev/min units), side means."""
        sd = self.params.wheel_rate_noise
        rates = self.wheel_rates()
        noise = self._rng_wheels.normal(0.0, sd, 4) if sd > 0.0 else (0.0, 0.0, 0.0, 0.0)
        r = [quantize_velocity(x + float(e)) for x, e in zip(rates, noise)]
        return 0.5 * (r[0] + r[1]), 0.5 * (r[2] + r[3])

    def _gyro(self) -> float:
        """True yaw rate [rad/s]: the free joint's angular velocity is in the body frame."""
        a = self._free_v
        qv = self.data.qvel
        # world z component of the body-frame angular velocity (the robot stays level)
        return float(qv[a + 5])

    # -- the drive, the ground, the physics -------------------------------------------------------
    def _set_drive(self, motor: MotorPoint) -> None:
        """The servos' stall clamp and back-EMF at ``motor``'s voltage."""
        m = self.model
        for j, dof in zip(self._jid, self._dadr):
            m.jnt_actfrcrange[j] = (-motor.stall_torque, motor.stall_torque)
            m.dof_damping[dof] = motor.back_emf
        self._motor = motor

    def _update_drive(self) -> None:
        """Anti-windup of the servos' integrators, the supply current and voltage sag."""
        d = self.data
        q, qv, act = d.qpos, d.qvel, d.act
        motor = self._motor
        tau_max = motor.stall_torque
        kp, ki = self._kp, self._ki
        goal = self._goal
        current = IDLE_CURRENT
        for i in range(4):
            rate = float(qv[self._dadr[i]])
            p_term = kp * (goal[0 if i < 2 else 1] - rate)
            a = self._actadr[i]
            angle = float(q[self._qadr[i]])
            tau = p_term + ki * (float(act[a]) - angle)
            if tau > tau_max or tau < -tau_max:        # saturated: hold the integrator
                tau = math.copysign(tau_max, tau)
                act[a] = angle + (tau - p_term) / ki
            duty = tau / tau_max
            current += supply_current(duty, tau - motor.back_emf * rate, motor.torque_constant)
        self.supply_current = current
        p = self.params
        self.voltage = battery_voltage(p.battery_voltage, p.battery_resistance, current)
        if abs(self.voltage - motor.voltage) > _VOLTAGE_STEP:
            self._set_drive(motor_at(min(13.0, max(5.0, self.voltage)), p.gear_friction))

    def _update_ground(self) -> None:
        """Each tyre's friction (patches) and ground plane (terrain) from where its wheel is."""
        if not self._patches and self.terrain.flat:
            return
        m, xpos = self.model, self.data.xpos
        for i, b in enumerate(self._bodies):
            x, y = float(xpos[b, 0]), float(xpos[b, 1])
            if self._patches:
                mu = friction_at(self._patches, x, y, self._base_mu)
                if mu != self._mu[i]:
                    m.pair_friction[self._pairs[i], 0:2] = mu
                    self._mu[i] = mu
            if not self.terrain.flat:
                z, gx, gy = self.terrain.height_and_slope(x, y)
                g = self._grounds[i]
                m.geom_pos[g] = (x, y, z)
                # rotate z onto the normal (-gx, -gy, 1): about (gy, -gx, 0) by atan(|grad|)
                slope = math.hypot(gx, gy)
                if slope > 0.0:
                    half = 0.5 * math.atan(slope)
                    s = math.sin(half) / slope
                    m.geom_quat[g] = (math.cos(half), gy * s, -gx * s, 0.0)
                else:
                    m.geom_quat[g] = (1.0, 0.0, 0.0, 0.0)

    def _physics(self, steps: int) -> None:
        """``steps`` physics steps in chunks, the drive and the ground updated between them."""
        mj, m, d = self._mj, self.model, self.data
        gl, gr = self._goal
        for i in range(4):
            d.ctrl[self._act_p[i]] = d.ctrl[self._act_i[i]] = gl if i < 2 else gr
        while steps > 0:
            k = min(steps, self._chunk)
            mj.mj_step(m, d, nstep=k)
            steps -= k
            self._update_drive()
            self._update_ground()

    def _integrate_odometry(self, elapsed: float) -> None:
        """The IMU heading (true turn plus the gyro bias, which walks) and turtlebot3_node's
        odometry: the encoders' wheel travel (mean increment x r) along the IMU heading.
        """
        truth = self.ground_truth.theta
        turn = wrap_angle(truth - self._truth_yaw)
        self._truth_yaw = truth
        self._imu_heading += turn + self._gyro_bias * elapsed
        walk = self.params.gyro_bias_walk
        if walk > 0.0:
            self._gyro_bias += walk * math.sqrt(elapsed) * float(self._rng_gyro.normal())
        o = self._odom
        wl, wr = self._tick_angles()
        dl, dr = wl - o.wheel_left, wr - o.wheel_right
        o.wheel_left, o.wheel_right = wl, wr
        self._wheel_left += dl
        self._wheel_right += dr
        yaw = self._imu_heading
        dth = yaw - o.imu_yaw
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
