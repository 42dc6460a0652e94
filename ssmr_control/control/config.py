"""Node parameters as data: name, default, range, description, and their validation.

No ROS here. The nodes turn each :class:`ParamSpec` into a ``ParameterDescriptor``
(:mod:`ssmr_control.ros.parameters`); :func:`controller_config` turns a full set of values
into the frozen :class:`ControllerConfig` that the controller uses, or raises
:class:`ConfigError` with a reason that the parameter service hands back to the caller. The
fake robot's parameters are in :mod:`.robot_config` (they bring the plants and the faults,
which the controller does not load).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from ssmr_control.control.geofence import DEFAULT_MARGIN, OFF, Geofence, GeofenceError
from ssmr_control.control.health import (
    DEFAULT_PROGRESS_FRACTION,
    DEFAULT_PROGRESS_TIMEOUT,
    DEFAULT_STALL_TIMEOUT,
)
from ssmr_control.core.heading import (
    DEFAULT_IMU_YAW_TIME_CONSTANT,
    DEFAULT_IMU_YAW_TOLERANCE,
)
from ssmr_control.core.laws import ALL_LAW_NAMES, make_law
from ssmr_control.core.params import NODE_X_ICR, ControlParams, ParamError

__all__ = [
    "ParamSpec",
    "ConfigError",
    "ControllerConfig",
    "CONTROLLER_PARAMS",
    "NODE_TERMINAL_RADIUS",
    "NODE_V_MAX",
    "NODE_X_ICR",
    "ODOM_POINTS",
    "controller_config",
    "law_defaults",
    "check_ranges",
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
#: The controller node's default wheel speed limit [m/s]. The core's default is the paper's
#: 0.2 (Table 1); a TurtleBot3's XL430 drive delivers about 0.194 m/s under load at the 3S
#: battery's nominal 11.1 V, and a command the wheels cannot reach leaves no speed difference
#: to steer with (docs/coverage.md, docs/physics.md). Lower it further for a low battery.
NODE_V_MAX = 0.19
#: The points the kinematic fake robot's odometry can report (``odom_point``).
ODOM_POINTS = ("icr", "cog")


@dataclass(frozen=True)
class ParamSpec:
    """One declared parameter.

    Attributes:
        name: the ROS parameter name.
        default: its default; the type of the default is the parameter's type.
        description: one line for ``ros2 param describe``.
        low, high: inclusive range for numbers (``None``: no range).
        read_only: may only be set at start-up (``--ros-args -p``, a params file).
        choices: the values a string may take (empty: any string), for the error message;
            the validators (:func:`controller_config`, :func:`fake_robot_config`) enforce them.
    """

    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    read_only: bool = False
    choices: tuple[str, ...] = ()

    def allowed(self) -> str:
        """What a value of this parameter may be, in words (``a floating-point number in
        [0, 10] (an integer is taken as one)``).
        """
        d = self.default
        rng = (f" in [{_num(self.low)}, {_num(self.high)}]"
               if self.low is not None and self.high is not None else "")
        if isinstance(d, bool):
            return "true or false"
        if isinstance(d, int):
            return f"an integer{rng}"
        if isinstance(d, float):
            return f"a floating-point number{rng} (an integer is taken as one)"
        if isinstance(d, str):
            return f"one of {', '.join(self.choices)}" if self.choices else "a string"
        if isinstance(d, list):
            return f"a list of {len(d)} numbers" if d else "a list of numbers"
        return f"a value of type {type(d).__name__}"

    def check(self, value: Any) -> Any:
        """``value`` as this parameter takes it (an integer for a floating-point parameter
        becomes a float, in a list too), or :class:`ConfigError` with one line: the parameter,
        the value and what is allowed. Checks the type and the declared range only; the
        validators check the rest.
        """
        d = self.default
        bad_type = ConfigError(f"{self.name} := {value!r} has the wrong type ({_kind(value)}); "
                               f"allowed: {self.allowed()}")
        if isinstance(d, bool) or isinstance(d, str):
            if type(value) is not type(d):
                raise bad_type
            return value
        if isinstance(d, list):
            # an empty default: a list of any length (chi_curve_*); else of the default's
            if not isinstance(value, (list, tuple)) or (d and len(value) != len(d)) or not all(
                    isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
                raise bad_type
            return [float(v) for v in value]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise bad_type
        if isinstance(d, int) and not isinstance(value, int):
            raise bad_type
        out = float(value) if isinstance(d, float) else value
        if self.low is not None and self.high is not None and not self.low <= out <= self.high:
            raise ConfigError(f"{self.name} := {value!r} is out of range; allowed: "
                              f"{self.allowed()}")
        return out


def _num(x: float) -> str:
    """A range bound for people: ``2147483647`` rather than ``2.14748e+09``."""
    return str(int(x)) if float(x).is_integer() and abs(x) < 1e15 else f"{x:g}"


def _kind(value: Any) -> str:
    """``a string``, ``an integer``, ... for an error message."""
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, int):
        return "an integer"
    if isinstance(value, float):
        return "a floating-point number"
    if isinstance(value, str):
        return "a string"
    if isinstance(value, (list, tuple)):
        return f"a list of {len(value)}"
    return type(value).__name__


class ConfigError(ValueError):
    """A parameter set is invalid; the message is the reason given to the caller."""


CONTROLLER_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("law", "robust", f"posture law: {', '.join(ALL_LAW_NAMES)}",
              choices=tuple(ALL_LAW_NAMES)),
    ParamSpec("x_icr", NODE_X_ICR,
              "ICR offset from the point the pose reports, along the body x axis, eq. 2 [m]: "
              "0 for turtlebot3_node odometry (and the fake robot's default odom_point icr), "
              "the identified value for a pose of the reference point (motion capture; the fake "
              "robot's odom_point cog: 0.045); law 'paper' needs it non-zero", -1.0, 1.0),
    ParamSpec("k1", _T.k1, "distance gain of eq. 14, law 'paper' [1/s]", 0.0, 100.0),
    ParamSpec("k2", _T.k2, "angle gain of eq. 15, law 'paper' [1/s]", 0.0, 100.0),
    ParamSpec("k_rho", _T.k_rho,
              "distance gain of the polar laws (robust, astolfi, pure_pursuit, rotation_shim) "
              "[1/s]", 0.0, 100.0),
    ParamSpec("k_alpha", _T.k_alpha, "bearing gain of the polar laws [1/s]", 0.0, 100.0),
    ParamSpec("k_beta", _T.k_beta, "approach-angle weight of the polar laws [-]", 0.0, 100.0),
    ParamSpec("c", _T.c, "half the track width, eq. 20 [m]", 0.0, 2.0),
    ParamSpec("v_max", NODE_V_MAX, "wheel speed limit of Algorithm 2 [m/s]; keep it below the "
              "drive's top speed (TurtleBot3 XL430 at 11.1 V: 0.194)", 0.0, 10.0),
    ParamSpec("deadband_v", NODE_DEADBAND, "lift commands past this speed dead band [m/s]; "
              "0 = off; 0.01 = the TurtleBot3 bridge's int32(v*100)", 0.0, 1.0),
    ParamSpec("deadband_w", NODE_DEADBAND, "lift commands past this yaw-rate dead band [rad/s]; "
              "0 = off; 0.01 = the TurtleBot3 bridge's int32(w*100)", 0.0, 1.0),
    ParamSpec("chi", _T.chi,
              "effective-track multiplier of the robot (ssmr identify): the command's "
              "yaw rate is chi times the law's, the rhombus bounds the real wheel speeds [-]",
              0.2, 10.0),
    ParamSpec("chi_curve_yaw_rate", [],
              "chi as a function of the yaw rate (ssmr identify's chi_curve): the yaw rates "
              "[rad/s], increasing; with chi_curve_chi, same length (set both in one call); "
              "[] = off (the constant chi)"),
    ParamSpec("chi_curve_chi", [],
              "chi at each of chi_curve_yaw_rate [-], interpolated linearly between them and "
              "held beyond; [] = off"),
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
    ParamSpec("auto_activate", True, "lifecycle: configure and activate the node at start-up "
              "(as an unmanaged node); false: it waits unconfigured for ~/change_state",
              read_only=True),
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
    ParamSpec("progress_timeout", DEFAULT_PROGRESS_TIMEOUT, "the error to the active way-point "
              "(Sigma) has not improved by progress_fraction for this long (spinning, circling): "
              "stop and fail the mission [s]; 0 = off", 0.0, 3600.0),
    ParamSpec("progress_fraction", DEFAULT_PROGRESS_FRACTION, "the relative improvement of the "
              "best Sigma reached for the active way-point that counts as progress [-]",
              0.001, 0.9),
    ParamSpec("imu_yaw_tolerance", DEFAULT_IMU_YAW_TOLERANCE, "use_imu_yaw: the IMU heading is "
              "aligned to the odometry's; a drift of their difference beyond this warns, a jump "
              "beyond it between two samples renews the alignment [rad]", 0.001, 3.2),
    ParamSpec("imu_yaw_time_constant", DEFAULT_IMU_YAW_TIME_CONSTANT, "use_imu_yaw: time "
              "constant with which the IMU-to-odometry heading offset follows a drift [s]; 0 = "
              "keep the offset of the alignment (renewed on a jump only)", 0.0, 3600.0),
    ParamSpec("chi_adapt", False,
              "estimate chi on the move from joint_states and the IMU yaw rate, starting from "
              "chi, and use the estimate (~/status chi_estimate); not with chi_curve"),
    ParamSpec("chi_adapt_half_life", 0.6,
              "chi_adapt: the weight of old data halves with each this many seconds of "
              "steady turning [s]", 0.05, 60.0),
    ParamSpec("geofence_enabled", False, "reject missions with a way-point outside the box "
              "geofence_{x,y}_{min,max}, and stop on odometry beyond it by geofence_margin"),
    ParamSpec("geofence_x_min", -10.0, "geofence box, odometry frame [m]", -1e4, 1e4),
    ParamSpec("geofence_x_max", 10.0, "geofence box, odometry frame [m]", -1e4, 1e4),
    ParamSpec("geofence_y_min", -10.0, "geofence box, odometry frame [m]", -1e4, 1e4),
    ParamSpec("geofence_y_max", 10.0, "geofence box, odometry frame [m]", -1e4, 1e4),
    ParamSpec("geofence_margin", DEFAULT_MARGIN, "odometry this far outside the geofence box "
              "is still allowed (overshoot) [m]", 0.0, 100.0),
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
    auto_activate: bool = True
    stall_timeout: float = DEFAULT_STALL_TIMEOUT
    geofence: Geofence = OFF
    progress_timeout: float = DEFAULT_PROGRESS_TIMEOUT
    progress_fraction: float = DEFAULT_PROGRESS_FRACTION
    imu_yaw_tolerance: float = DEFAULT_IMU_YAW_TOLERANCE
    imu_yaw_time_constant: float = DEFAULT_IMU_YAW_TIME_CONSTANT
    chi_adapt: bool = False
    chi_adapt_half_life: float = 0.6

    @property
    def period(self) -> float:
        """Control period [s]."""
        return 1.0 / self.control_rate




def check_ranges(specs: tuple[ParamSpec, ...], values: Mapping[str, Any]) -> None:
    for s in specs:
        v = values[s.name]
        if s.low is not None and s.high is not None and not s.low <= v <= s.high:
            raise ConfigError(f"{s.name} = {v} is outside [{s.low:g}, {s.high:g}]")


def controller_config(values: Mapping[str, Any]) -> ControllerConfig:
    """Validate a complete set of controller parameter values.

    Raises:
        ConfigError: the first problem, worded for the caller (``k1 must be > 0, got -1.0``).
    """
    check_ranges(CONTROLLER_PARAMS, values)
    law = str(values["law"])
    if law not in ALL_LAW_NAMES:
        raise ConfigError(f"law {law!r} is unknown; choose one of {', '.join(ALL_LAW_NAMES)}")
    rates = [float(x) for x in values.get("chi_curve_yaw_rate", [])]
    chis = [float(x) for x in values.get("chi_curve_chi", [])]
    if len(rates) != len(chis):
        raise ConfigError(f"chi_curve_yaw_rate and chi_curve_chi must have the same length, got "
                          f"{len(rates)} and {len(chis)}")
    try:
        kwargs: dict[str, Any] = {k: float(values[k]) for k in _CONTROL_FIELDS}
        control = ControlParams(**kwargs, chi_curve=tuple(zip(rates, chis)))
        make_law(law, control)
    except ParamError as exc:
        hint = ""
        if law == "paper" and float(values["x_icr"]) == 0.0:
            hint = (f" (x_icr is 0 by default, for turtlebot3_node odometry; the paper's value "
                    f"is {_T.x_icr:g} m, for a pose of the reference point: the fake robot's "
                    "odom_point cog)")
        message = str(exc).replace("chi_curve point", "chi_curve_yaw_rate/chi_curve_chi point")
        raise ConfigError(f"{message}{hint}") from None
    for name in ("odom_frame", "base_frame"):
        if not str(values[name]).strip():
            raise ConfigError(f"{name} must not be empty")
    chi_adapt = bool(values.get("chi_adapt", False))
    if chi_adapt and control.chi_curve:
        raise ConfigError("chi_adapt and chi_curve_yaw_rate/chi_curve_chi: choose one (the "
                          "online estimate is one chi; set the curve to [] to adapt)")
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
        auto_activate=bool(values.get("auto_activate", True)),
        stall_timeout=float(values["stall_timeout"]), geofence=fence,
        progress_timeout=float(values["progress_timeout"]),
        progress_fraction=float(values["progress_fraction"]),
        imu_yaw_tolerance=float(values["imu_yaw_tolerance"]),
        imu_yaw_time_constant=float(values["imu_yaw_time_constant"]),
        chi_adapt=chi_adapt,
        chi_adapt_half_life=float(values.get("chi_adapt_half_life", 0.6)),
    )




def law_defaults(law: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """Controller and fake robot parameters that ``law`` needs beyond the node defaults
    (``ssmr bringup --law``): ``paper`` regulates the reference point of eq. 2 and divides by
    x_ICR (eq. 17), so it gets the paper's x_ICR (Table 1) and a fake robot whose odometry
    reports that point (``odom_point`` cog). Given parameters override these.
    """
    if law == "paper":
        return {"x_icr": _T.x_icr}, {"odom_point": "cog"}
    return {}, {}


def _yaml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_yaml_value(x) for x in v) + "]"
    text = repr(v)
    if isinstance(v, float) and "e" in text and "." not in text:
        mantissa, exponent = text.split("e")     # YAML reads 2e-05 as a string: 2.0e-05
        text = f"{mantissa}.0e{exponent}"
    return text


def render_params_yaml() -> str:
    """``config/ssmr_params.yaml``: every parameter of both nodes with its default and range.

    Regenerate with ``python -c "from ssmr_control.control.config import render_params_yaml as r;
    print(r(), end='')" > config/ssmr_params.yaml``.
    """
    out = [
        "# Every parameter of the ssmr_control nodes, in the ros__parameters convention.",
        "#   ros2 run ssmr_control controller --ros-args --params-file config/ssmr_params.yaml",
        "#   ssmr node fake_robot --ros-args --params-file config/ssmr_params.yaml",
        "# Defaults are the paper's Table 1 gains and what turtlebot3_node and its bridge need",
        "# (x_icr 0 for its odometry). An integer is taken for a floating-point parameter",
        "# (k1: 2 is 2.0).",
        "# Generated by ssmr_control.control.config.render_params_yaml; "
        "test_install.py checks it.",
    ]
    from ssmr_control.control.robot_config import FAKE_ROBOT_PARAMS

    for node, specs in (("controller", CONTROLLER_PARAMS), ("fake_robot", FAKE_ROBOT_PARAMS)):
        out += [f"{node}:", "  ros__parameters:"]
        for s in specs:
            rng = f" [{s.low:g}, {s.high:g}]" if s.low is not None and s.high is not None else ""
            ro = " (read-only at run time)" if s.read_only else ""
            out += [f"    # {s.description}{rng}{ro}", f"    {s.name}: {_yaml_value(s.default)}"]
    return "\n".join(out) + "\n"
