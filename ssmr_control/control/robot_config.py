"""The fake robot's parameters as data (:class:`~.config.ParamSpec`), and their validation.

Apart from :mod:`.config` because they bring the plants (kinematic and MuJoCo) and the fault
stages, which the controller never loads: :func:`fake_robot_config` turns a full set of values
into the frozen :class:`FakeRobotConfig` or raises :class:`~.config.ConfigError`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from ssmr_control.control.config import ODOM_POINTS, ConfigError, ParamSpec, check_ranges
from ssmr_control.core.params import ControlParams
from ssmr_control.core.transforms import Pose
from ssmr_control.sim.build import make_plant
from ssmr_control.sim.fault_config import (
    FAULT_SETTINGS,
    NEUTRAL,
    FaultConfigError,
    Sensors,
    fault_profile,
)
from ssmr_control.sim.faults import PROFILES, FaultProfile
from ssmr_control.sim.mujoco_plant import (
    MujocoMissingError,
    MujocoParams,
    MujocoPlantError,
    import_mujoco,
)
from ssmr_control.sim.surface import SurfaceError, load_friction_patches

__all__ = ["FAKE_ROBOT_PARAMS", "FakeRobotConfig", "fake_robot_config", "build_plant"]

_T = ControlParams()

#: ``fault.<name>`` parameters: name, description, range (FaultProfile validates further).
_FAULT_SETTING_SPECS: tuple[tuple[str, str, float, float], ...] = (
    ("odom_drop", "probability that an odom/imu sample is lost [-]", 0.0, 1.0),
    ("odom_delay", "latency of odom/imu (published with their original stamp) [s]", 0.0, 10.0),
    ("odom_jitter", "extra odom/imu latency, uniform in [0, jitter] [s]", 0.0, 10.0),
    ("cmd_delay", "latency of commands on their way to the wheels [s]", 0.0, 10.0),
    ("pose_noise", "standard deviation of Gaussian position noise [m]", 0.0, 10.0),
    ("yaw_noise", "standard deviation of Gaussian heading noise [rad]", 0.0, 3.2),
    ("imu_bias", "constant IMU heading offset [rad]", -3.2, 3.2),
    ("imu_drift", "IMU heading drift [rad/s]", -1.0, 1.0),
    ("slip", "fraction of the track speeds lost to slip [-]", 0.0, 1.0),
    ("lag", "time constant of a first-order actuator lag [s]", 0.0, 10.0),
    ("x_icr_scale", "the plant's x_icr is x_icr times this (mismatch against the controller) [-]",
     0.01, 10.0),
)
assert tuple(n for n, *_ in _FAULT_SETTING_SPECS) == FAULT_SETTINGS

_MJ = MujocoParams()
#: ``mujoco.<name>`` parameters of plant:=mujoco: name, description, range.
_MUJOCO_SPECS: tuple[tuple[str, str, float, float], ...] = (
    ("com_offset_x", "centre of mass ahead of base_footprint [m]; x_ICR follows it", -0.05, 0.05),
    ("mu_lateral", "Coulomb friction across the wheels (scrubbing) [-]", 0.01, 5.0),
    ("mu_longitudinal", "Coulomb friction along the wheels (traction) [-]; the ratio sets chi",
     0.01, 5.0),
    ("torsional", "torsional friction per contact [m]; much above 1e-3 the robot cannot turn",
     0.0, 0.1),
    ("timestep", "physics step [s]", 1e-4, 0.005),
    ("imu_yaw_noise", "standard deviation of the IMU (and odometry) heading [rad]", 0.0, 1.0),
    ("imu_gyro_noise", "standard deviation of the IMU yaw rate [rad/s]", 0.0, 10.0),
    ("seed", "seed of the sensor noise, the gyro bias walk and the terrain [-]", 0.0,
     2.0 ** 31 - 1),
    ("battery_voltage", "open-circuit voltage of the 3S LiPo [V]: the servos' torque-speed "
     "line (XL430-W250 datasheet) follows it", 6.5, 12.6),
    ("battery_resistance", "internal resistance of the battery [ohm]: the supply sags by it "
     "times the current", 0.0, 2.0),
    ("servo_time_constant", "closed-loop time constant of each servo's PI velocity loop [s]",
     0.005, 0.5),
    ("gear_friction", "Coulomb friction of each servo's gearbox [N m]", 0.0, 0.5),
    ("wheel_rate_noise", "standard deviation of the joint_states wheel-rate noise, before the "
     "0.229 rev/min quantisation [rad/s]", 0.0, 1.0),
    ("gyro_bias", "gyro bias at start [rad/s]; the IMU heading and so the odometry turn by it",
     -0.1, 0.1),
    ("gyro_bias_walk", "random walk of the gyro bias [rad/s/sqrt(s)]", 0.0, 0.01),
    ("terrain_height", "largest bump of the rough ground [m]; 0 = flat", 0.0, 0.03),
    ("terrain_scale", "spacing of the terrain's bumps [m]", 0.05, 2.0),
)
FAKE_ROBOT_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("x_icr", _T.x_icr,
              "the plant's ICR offset, eq. 2 [m] (may differ from the controller's)", -1.0, 1.0),
    ParamSpec("c", _T.c, "half the track width, eq. 20 [m]", 0.001, 2.0),
    ParamSpec("wheel_speed_limit", 0.22,
              "each track saturates at this speed [m/s] (TurtleBot3: 0.22)", 0.001, 10.0),
    ParamSpec("publish_rate", 20.0, "odom, imu and joint_states rate [Hz]", 1.0, 1000.0),
    ParamSpec("integration_dt", 1e-3, "internal RK4 step of eq. 2 [s]", 1e-5, 0.1),
    ParamSpec("cmd_timeout", 1.0, "a command older than this stops the robot [s]; 0 = never",
              0.0, 60.0),
    ParamSpec("initial_pose", [0.0, 0.0, 0.0],
              "start pose [x m, y m, theta rad]; ~/reset returns here"),
    ParamSpec("quantize", False, "emulate the OpenCR bridge: int32(v*100)/100, int32(w*100)/100"),
    ParamSpec("faults", "",
              "fault profiles, comma-separated: " + ", ".join(PROFILES) + ", or those of "
              "fault_file; '' = none (docs/reliability.md)"),
    ParamSpec("fault_seed", 0, "seed of the random faults (drop, jitter, noise) [-]",
              0.0, 2.0 ** 31 - 1),
    ParamSpec("fault_file", "",
              "YAML file of named fault profiles ('profiles: {name: {setting: value}}')"),
    *(ParamSpec(f"fault.{name}", NEUTRAL[name],
                f"{desc}; replaces the profiles' value unless {NEUTRAL[name]:g}",
                lo, hi) for name, desc, lo, hi in _FAULT_SETTING_SPECS),
    ParamSpec("use_stamped_cmd_vel", True, "subscribe cmd_vel as TwistStamped (else Twist)",
              read_only=True),
    ParamSpec("lockstep", False,
              "own the clock: publish /clock and step the simulation as fast as the "
              "controller answers (controller with use_sim_time:=true)", read_only=True),
    ParamSpec("lockstep_dt", 0.05, "lock-step: simulated time per step [s]; one control period",
              0.001, 1.0,
              read_only=True),
    ParamSpec("lockstep_wait", 0.05,
              "lock-step: wall time to wait for an answer before stepping anyway [s] "
              "(so time never runs slower than real time)", 0.001, 10.0),
    ParamSpec("lockstep_patience", 2.0,
              "lock-step: while the last answer commanded motion, wall time to wait for the "
              "next one before stepping anyway [s] (a slow controller is waited for)",
              0.001, 60.0),
    ParamSpec("publish_tf", False, "also broadcast odom -> base_footprint on /tf (needs tf2_msgs)",
              read_only=True),
    ParamSpec("odom_frame", "odom", "odometry frame", read_only=True),
    ParamSpec("base_frame", "base_footprint", "robot frame (COG)", read_only=True),
    ParamSpec("imu_frame", "imu_link", "IMU frame", read_only=True),
    ParamSpec("plant", "kinematic", "kinematic (eq. 2 with x_icr) or mujoco (physics: slip "
              "emerges from contact; publishes ground_truth/pose; needs pip mujoco)",
              read_only=True, choices=("kinematic", "mujoco")),
    ParamSpec("odom_point", "icr", "the point the kinematic robot's odometry reports: icr (as "
              "turtlebot3_node: the wheel travel along the heading, which is the ICR point's "
              "motion, a unicycle, v_y = 0; x_icr then changes nothing) or cog (the reference "
              "point of eq. 2, x_icr behind it, v_y = -x_icr w); mujoco: icr only",
              read_only=True, choices=ODOM_POINTS),
    *(ParamSpec(f"mujoco.{name}", getattr(_MJ, name), desc, lo, hi, read_only=True)
      for name, desc, lo, hi in _MUJOCO_SPECS),
    ParamSpec("mujoco.friction_file", "",
              "YAML file of friction patches in the odometry frame at start ('patches: [{x: "
              "[min, max], y: [min, max], mu_lateral: .., mu_longitudinal: ..}]'); '' = none",
              read_only=True),
)


@dataclass(frozen=True)
class FakeRobotConfig:
    """Accepted fake robot parameters."""

    x_icr: float
    c: float
    wheel_speed_limit: float
    publish_rate: float
    integration_dt: float
    cmd_timeout: float
    initial_pose: Pose
    quantize: bool
    faults: FaultProfile
    fault_spec: str
    fault_seed: int
    use_stamped_cmd_vel: bool
    lockstep: bool
    lockstep_dt: float
    lockstep_wait: float
    lockstep_patience: float
    publish_tf: bool
    odom_frame: str
    base_frame: str
    imu_frame: str
    plant: str = "kinematic"
    mujoco: MujocoParams = MujocoParams()
    odom_point: str = "icr"

    @property
    def plant_x_icr(self) -> float:
        """The kinematic plant's x_ICR [m] relative to the point its odometry reports: 0 for
        ``odom_point`` icr (that point moves like a unicycle), else ``x_icr`` times the
        fault's x_ICR scale.
        """
        return self.x_icr * self.faults.x_icr_scale if self.odom_point == "cog" else 0.0


def fake_robot_config(values: Mapping[str, Any]) -> FakeRobotConfig:
    """Validate a complete set of fake robot parameter values (raises :class:`ConfigError`)."""
    check_ranges(FAKE_ROBOT_PARAMS, values)
    pose = list(values["initial_pose"])
    if len(pose) != 3 or not all(isinstance(p, (int, float)) for p in pose):
        raise ConfigError(f"initial_pose must be [x, y, theta], got {pose!r}")
    if not all(abs(float(p)) < 1e4 for p in pose):
        raise ConfigError(f"initial_pose {pose!r} must be finite and within 1e4")
    plant = str(values.get("plant", "kinematic"))
    if plant not in ("kinematic", "mujoco"):
        raise ConfigError(f"plant must be 'kinematic' or 'mujoco', got {plant!r}")
    odom_point = str(values.get("odom_point", "icr"))
    if odom_point not in ODOM_POINTS:
        raise ConfigError(f"odom_point must be one of {', '.join(ODOM_POINTS)}, "
                          f"got {odom_point!r}")
    if plant == "mujoco" and odom_point != "icr":
        raise ConfigError("odom_point: plant mujoco reports turtlebot3_node's odometry "
                          "(odom_point icr); cog is for the kinematic plant")
    if plant == "mujoco":   # MuJoCo is optional: say how to get it before anything starts
        try:
            import_mujoco()
        except MujocoMissingError as exc:
            raise ConfigError(f"plant mujoco: {exc}") from None
    try:
        # Keyword arguments of several types (an int seed, float settings).
        settings: dict[str, Any] = {
            n: int(values[f"mujoco.{n}"]) if n == "seed" else float(values[f"mujoco.{n}"])
            for n, *_ in _MUJOCO_SPECS if f"mujoco.{n}" in values
        }
        friction_file = str(values.get("mujoco.friction_file", ""))
        if friction_file:
            settings["friction_patches"] = load_friction_patches(friction_file)
        mujoco = MujocoParams(**settings)
    except (MujocoPlantError, SurfaceError) as exc:
        raise ConfigError(f"mujoco.friction_file: {exc}" if isinstance(exc, SurfaceError)
                          else str(exc)) from None
    try:
        faults = fault_profile(str(values["faults"]),
                               {k: values[f"fault.{k}"] for k in FAULT_SETTINGS},
                               fault_file=str(values["fault_file"]),
                               quantize=bool(values["quantize"]))
    except FaultConfigError as exc:
        raise ConfigError(str(exc)) from None
    return FakeRobotConfig(
        x_icr=float(values["x_icr"]), c=float(values["c"]),
        wheel_speed_limit=float(values["wheel_speed_limit"]),
        publish_rate=float(values["publish_rate"]), integration_dt=float(values["integration_dt"]),
        cmd_timeout=float(values["cmd_timeout"]), initial_pose=Pose(*map(float, pose)),
        quantize=bool(values["quantize"]), faults=faults, fault_spec=str(values["faults"]),
        fault_seed=int(values["fault_seed"]),
        use_stamped_cmd_vel=bool(values["use_stamped_cmd_vel"]),
        lockstep=bool(values["lockstep"]), lockstep_dt=float(values["lockstep_dt"]),
        lockstep_wait=float(values["lockstep_wait"]),
        lockstep_patience=float(values["lockstep_patience"]),
        publish_tf=bool(values["publish_tf"]), odom_frame=str(values["odom_frame"]),
        base_frame=str(values["base_frame"]), imu_frame=str(values["imu_frame"]),
        plant=plant, mujoco=mujoco, odom_point=odom_point,
    )


def build_plant(cfg: FakeRobotConfig, t0: float = 0.0) -> tuple[Any, Sensors]:
    """The fake robot's plant, command stages and sensors for these parameters
    (:func:`~ssmr_control.sim.build.make_plant`): the x_ICR mismatch multiplies the plant's
    ``x_icr``, which is 0 when the odometry reports the ICR point (``odom_point`` icr, the
    default: :attr:`FakeRobotConfig.plant_x_icr`).
    """
    return make_plant(cfg.plant, faults=cfg.faults, fault_seed=cfg.fault_seed, c=cfg.c,
                      cmd_timeout=cfg.cmd_timeout, initial_pose=cfg.initial_pose,
                      x_icr=cfg.plant_x_icr, integration_dt=cfg.integration_dt,
                      wheel_speed_limit=cfg.wheel_speed_limit, mujoco=cfg.mujoco, t0=t0)
