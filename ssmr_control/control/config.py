"""Node parameters as data: name, default, range, description, and their validation.

No ROS here. The nodes turn each :class:`ParamSpec` into a ``ParameterDescriptor``
(:mod:`.ros_params`); :func:`controller_config` turns a full set of values into the frozen
:class:`ControllerConfig` that the controller uses, or raises :class:`ConfigError` with a
reason that the parameter service hands back to the caller.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from ssmr_control.control.geofence import DEFAULT_MARGIN, OFF, Geofence, GeofenceError
from ssmr_control.control.health import DEFAULT_STALL_TIMEOUT
from ssmr_control.core.laws import ALL_LAW_NAMES, make_law
from ssmr_control.core.params import ControlParams, ParamError
from ssmr_control.core.transforms import Pose
from ssmr_control.sim.fault_config import FAULT_SETTINGS, NEUTRAL, FaultConfigError, fault_profile
from ssmr_control.sim.faults import PROFILES, FaultProfile
from ssmr_control.sim.mujoco_plant import MujocoParams, MujocoPlantError

__all__ = [
    "ParamSpec",
    "ConfigError",
    "ControllerConfig",
    "FakeRobotConfig",
    "CONTROLLER_PARAMS",
    "NODE_TERMINAL_RADIUS",
    "FAKE_ROBOT_PARAMS",
    "controller_config",
    "fake_robot_config",
]

_T = ControlParams()
#: The controller node's default final-alignment radius [m]. The core's default is 0 (the
#: paper's Algorithm 1, for a faithful reproduction); on a robot, polar laws without it spin on
#: the spot at the goal under an x_ICR error or latency (docs/reliability.md).
NODE_TERMINAL_RADIUS = 0.02
_CONTROL_FIELDS = ("x_icr", "k1", "k2", "k_rho", "k_alpha", "k_beta", "c", "v_max",
                   "deadband_v", "deadband_w", "terminal_radius", "chi",
                   "mppi_temperature", "mppi_noise_v", "mppi_noise_w")
#: The controller node's default dead bands [m/s], [rad/s]: the TurtleBot3 bridge truncates
#: int32(v * 100), so without the lift a mission stops about 1 cm short (the core's default
#: is 0: the paper's law as printed).
NODE_DEADBAND = 0.01


@dataclass(frozen=True)
class ParamSpec:
    """One declared parameter.

    Attributes:
        name: the ROS parameter name.
        default: its default; the type of the default is the parameter's type.
        description: one line for ``ros2 param describe``.
        low, high: inclusive range for numbers (``None``: no range).
        read_only: may only be set at start-up (``--ros-args -p``, a params file).
    """

    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    read_only: bool = False


class ConfigError(ValueError):
    """A parameter set is invalid; the message is the reason given to the caller."""


CONTROLLER_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("law", "robust", f"posture law: {', '.join(ALL_LAW_NAMES)}"),
    ParamSpec("x_icr", _T.x_icr,
              "ICR offset from the pose's reference point along the body x axis, eq. 2 [m]; "
              "0 with turtlebot3_node odometry (docs/method.md); law 'paper' needs it non-zero",
              -1.0, 1.0),
    ParamSpec("k1", _T.k1, "distance gain of eq. 14, law 'paper' [1/s]", 0.0, 100.0),
    ParamSpec("k2", _T.k2, "angle gain of eq. 15, law 'paper' [1/s]", 0.0, 100.0),
    ParamSpec("k_rho", _T.k_rho,
              "distance gain of the polar laws (robust, astolfi, pure_pursuit, rotation_shim) "
              "[1/s]", 0.0, 100.0),
    ParamSpec("k_alpha", _T.k_alpha, "bearing gain of the polar laws [1/s]", 0.0, 100.0),
    ParamSpec("k_beta", _T.k_beta, "approach-angle weight of the polar laws [-]", 0.0, 100.0),
    ParamSpec("c", _T.c, "half the track width, eq. 20 [m]", 0.0, 2.0),
    ParamSpec("v_max", _T.v_max, "wheel speed limit of Algorithm 2 [m/s]", 0.0, 10.0),
    ParamSpec("deadband_v", NODE_DEADBAND, "lift commands past this speed dead band [m/s]; "
              "0 = off; 0.01 = the TurtleBot3 bridge's int32(v*100)", 0.0, 1.0),
    ParamSpec("deadband_w", NODE_DEADBAND, "lift commands past this yaw-rate dead band [rad/s]; "
              "0 = off; 0.01 = the TurtleBot3 bridge's int32(w*100)", 0.0, 1.0),
    ParamSpec("chi", _T.chi,
              "effective-track multiplier of the robot (ssmr identify): the command's "
              "yaw rate is chi times the law's, the rhombus bounds the real wheel speeds [-]",
              0.2, 10.0),
    ParamSpec("terminal_radius", NODE_TERMINAL_RADIUS,
              "final alignment near the last way-point, robust to an "
              "x_icr error and latency [m]; 0 = off (the paper's Algorithm 1)", 0.0, 1.0),
    ParamSpec("mppi_temperature", _T.mppi_temperature,
              "law 'mppi': softmin temperature, relative to the "
              "spread of the sample costs [-]", 1e-4, 10.0),
    ParamSpec("mppi_noise_v", _T.mppi_noise_v, "law 'mppi': speed noise far from the goal [m/s]",
              1e-4, 10.0),
    ParamSpec("mppi_noise_w", _T.mppi_noise_w,
              "law 'mppi': yaw-rate noise far from the goal [rad/s]", 1e-4, 100.0),
    ParamSpec("tolerance", 0.0, "epsilon of Algorithm 1 [-]; 0 = the mission's value", 0.0, 10.0),
    ParamSpec("goal_tolerance", 0.0,
              "Sigma at which the last way-point is reached [-]; 0 = the mission's", 0.0, 10.0),
    ParamSpec("control_rate", 20.0, "control loop rate [Hz] (TurtleBot3 odometry is 20 Hz)",
              1.0, 1000.0),
    ParamSpec("control_on_odom", True,
              "run the control step on each accepted odometry sample (lowest latency); "
              "the timer at control_rate then only acts when odometry is older than 1.5 periods"),
    ParamSpec("odom_timeout", 0.5,
              "odometry older than this (receipt time) is stale: command zero [s]", 0.01, 60.0),
    ParamSpec("mission_timeout", 0.0, "a running mission fails this long after its first "
              "control step with odometry [s]; 0 = never", 0.0, 1e6),
    ParamSpec("mission_file", "", "YAML mission to load (validated; a bad file is rejected)"),
    ParamSpec("autostart", True, "start the mission as soon as it is loaded and odometry arrives"),
    ParamSpec("use_imu_yaw", True,
              "heading from the IMU orientation, position from odometry (as in the paper)"),
    ParamSpec("use_stamped_cmd_vel", True, "publish cmd_vel as TwistStamped (else Twist); match "
              "turtlebot3_node's enable_stamped_cmd_vel", read_only=True),
    ParamSpec("odom_frame", "odom", "fixed frame of odometry, way-points and the published path"),
    ParamSpec("base_frame", "base_footprint", "robot frame, stamped on cmd_vel"),
    ParamSpec("resume", True, "keep the mission progress in state_file and resume from it after a "
              "restart (same mission only); false: neither read nor write it", read_only=True),
    ParamSpec("state_file", "", "mission progress file; '' = "
              "<ROS_HOME or ~/.ros>/ssmr_control/<node name>.progress.json", read_only=True),
    ParamSpec("stall_timeout", DEFAULT_STALL_TIMEOUT, "motion commanded but odometry shows "
              "none for this long: stop and fail the mission [s]; 0 = off", 0.0, 600.0),
    ParamSpec("geofence_enabled", False, "reject missions with a way-point outside the box "
              "geofence_{x,y}_{min,max}, and stop on odometry beyond it by geofence_margin"),
    ParamSpec("geofence_x_min", -10.0, "geofence box, odometry frame [m]", -1e4, 1e4),
    ParamSpec("geofence_x_max", 10.0, "geofence box, odometry frame [m]", -1e4, 1e4),
    ParamSpec("geofence_y_min", -10.0, "geofence box, odometry frame [m]", -1e4, 1e4),
    ParamSpec("geofence_y_max", 10.0, "geofence box, odometry frame [m]", -1e4, 1e4),
    ParamSpec("geofence_margin", DEFAULT_MARGIN, "odometry this far outside the geofence box "
              "is still allowed (overshoot) [m]", 0.0, 100.0),
)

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
    ("seed", "seed of the IMU noise [-]", 0.0, 2.0 ** 31 - 1),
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
              read_only=True),
    *(ParamSpec(f"mujoco.{name}", getattr(_MJ, name), desc, lo, hi, read_only=True)
      for name, desc, lo, hi in _MUJOCO_SPECS),
)


@dataclass(frozen=True)
class ControllerConfig:
    """Accepted controller parameters. Built only by :func:`controller_config`."""

    law: str
    control: ControlParams
    tolerance: float
    goal_tolerance: float
    control_rate: float
    control_on_odom: bool
    odom_timeout: float
    mission_timeout: float
    mission_file: str
    autostart: bool
    use_imu_yaw: bool
    use_stamped_cmd_vel: bool
    odom_frame: str
    base_frame: str
    resume: bool = True
    state_file: str = ""
    stall_timeout: float = DEFAULT_STALL_TIMEOUT
    geofence: Geofence = OFF

    @property
    def period(self) -> float:
        """Control period [s]."""
        return 1.0 / self.control_rate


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


def _check_ranges(specs: tuple[ParamSpec, ...], values: Mapping[str, Any]) -> None:
    for s in specs:
        v = values[s.name]
        if s.low is not None and s.high is not None and not s.low <= v <= s.high:
            raise ConfigError(f"{s.name} = {v} is outside [{s.low:g}, {s.high:g}]")


def controller_config(values: Mapping[str, Any]) -> ControllerConfig:
    """Validate a complete set of controller parameter values.

    Raises:
        ConfigError: the first problem, worded for the caller (``k1 must be > 0, got -1.0``).
    """
    _check_ranges(CONTROLLER_PARAMS, values)
    law = str(values["law"])
    if law not in ALL_LAW_NAMES:
        raise ConfigError(f"law {law!r} is unknown; choose one of {', '.join(ALL_LAW_NAMES)}")
    try:
        control = ControlParams(**{k: float(values[k]) for k in
                                   _CONTROL_FIELDS})
        make_law(law, control)
    except ParamError as exc:
        raise ConfigError(str(exc)) from None
    for name in ("odom_frame", "base_frame"):
        if not str(values[name]).strip():
            raise ConfigError(f"{name} must not be empty")
    try:
        x_min, x_max, y_min, y_max = (
            float(values[f"geofence_{k}"]) for k in ("x_min", "x_max", "y_min", "y_max")
        )
        fence = Geofence(bool(values["geofence_enabled"]), x_min, x_max, y_min, y_max,
                         margin=float(values["geofence_margin"]))
    except GeofenceError as exc:
        raise ConfigError(str(exc)) from None
    return ControllerConfig(
        law=law, control=control,
        tolerance=float(values["tolerance"]), goal_tolerance=float(values["goal_tolerance"]),
        control_rate=float(values["control_rate"]),
        control_on_odom=bool(values["control_on_odom"]),
        odom_timeout=float(values["odom_timeout"]),
        mission_timeout=float(values["mission_timeout"]), mission_file=str(values["mission_file"]),
        autostart=bool(values["autostart"]), use_imu_yaw=bool(values["use_imu_yaw"]),
        use_stamped_cmd_vel=bool(values["use_stamped_cmd_vel"]),
        odom_frame=str(values["odom_frame"]), base_frame=str(values["base_frame"]),
        resume=bool(values["resume"]), state_file=str(values["state_file"]),
        stall_timeout=float(values["stall_timeout"]), geofence=fence,
    )


def fake_robot_config(values: Mapping[str, Any]) -> FakeRobotConfig:
    """Validate a complete set of fake robot parameter values (raises :class:`ConfigError`)."""
    _check_ranges(FAKE_ROBOT_PARAMS, values)
    pose = list(values["initial_pose"])
    if len(pose) != 3 or not all(isinstance(p, (int, float)) for p in pose):
        raise ConfigError(f"initial_pose must be [x, y, theta], got {pose!r}")
    if not all(abs(float(p)) < 1e4 for p in pose):
        raise ConfigError(f"initial_pose {pose!r} must be finite and within 1e4")
    plant = str(values.get("plant", "kinematic"))
    if plant not in ("kinematic", "mujoco"):
        raise ConfigError(f"plant must be 'kinematic' or 'mujoco', got {plant!r}")
    try:
        # Keyword arguments of several types (an int seed, float settings).
        settings: dict[str, Any] = {
            n: int(values[f"mujoco.{n}"]) if n == "seed" else float(values[f"mujoco.{n}"])
            for n, *_ in _MUJOCO_SPECS if f"mujoco.{n}" in values
        }
        mujoco = MujocoParams(**settings)
    except MujocoPlantError as exc:
        raise ConfigError(str(exc)) from None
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
        plant=plant, mujoco=mujoco,
    )


def _yaml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_yaml_value(x) for x in v) + "]"
    return repr(v)


def render_params_yaml() -> str:
    """``config/ssmr_params.yaml``: every parameter of both nodes with its default and range.

    Regenerate with ``python -c "from ssmr_control.control.config import render_params_yaml as r;
    print(r(), end='')" > config/ssmr_params.yaml``.
    """
    out = [
        "# Every parameter of the ssmr_control nodes, in the ros__parameters convention.",
        "#   ros2 run ssmr_control controller --ros-args --params-file config/ssmr_params.yaml",
        "#   ssmr node fake_robot --ros-args --params-file config/ssmr_params.yaml",
        "# Defaults are the paper's Table 1 and the TurtleBot3 bridge's. Doubles must be written",
        "# with a decimal point (2.0, not 2): rclpy refuses an integer for a double parameter.",
        "# Generated by ssmr_control.control.config.render_params_yaml; "
        "test_install.py checks it.",
    ]
    for node, specs in (("controller", CONTROLLER_PARAMS), ("fake_robot", FAKE_ROBOT_PARAMS)):
        out += [f"{node}:", "  ros__parameters:"]
        for s in specs:
            rng = f" [{s.low:g}, {s.high:g}]" if s.low is not None and s.high is not None else ""
            ro = " (read-only at run time)" if s.read_only else ""
            out += [f"    # {s.description}{rng}{ro}", f"    {s.name}: {_yaml_value(s.default)}"]
    return "\n".join(out) + "\n"
