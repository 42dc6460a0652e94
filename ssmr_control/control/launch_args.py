"""Launch arguments of ``launch/sim.launch.py`` -> node parameters, without ``launch`` or rclpy
(and those of ``launch/robot.launch.py``, the controller alone: :func:`robot_launch_plan`).

``ros2 launch ssmr_control sim.launch.py name:=value ...`` passes each node, in this order,
the user's ``params_file`` (if given) and then a small parameter file of *overrides* built
here by :func:`launch_plan`. A parameter a launch argument maps to takes, per node:

1. the **launch argument**, if the user gave it (an empty value counts as not given);
2. else the **params file**, if it sets the parameter for that node (read as rcl and rclpy
   read it: ``/**:``, ``node:``, ``/node:``, ``/ns: node:`` or ``/ns/node:`` above
   ``ros__parameters``; nested mappings are ``a.b`` names; matching entries apply in file
   order, so a later one wins);
3. else, for the fake robot's ``initial_pose`` only, the **mission's start**
   (``Mission.start_pose()``: the file's ``start:``, else the odometry origin ``(0, 0, 0)``,
   as ``ssmr bringup`` does), and for the controller's ``mission_file`` only, the launch's
   default mission (the installed ``paper_case2.yaml``; a params file's ``""`` counts as unset);
4. else the **node default** (:data:`~ssmr_control.control.config.CONTROLLER_PARAMS`,
   :data:`~ssmr_control.control.robot_config.FAKE_ROBOT_PARAMS`).

So unset launch arguments never override the params file: only rules 1 and 3 produce
overrides. ``start_x``, ``start_y`` and ``start_theta`` given alone replace one component of the
pose rules 2-3 would give.

Overrides are written under the key ``/**/<node>`` (it matches the node in any namespace)
unless the user's file already uses that spelling. rcl merges all parameter files into one
list of entries, in order of first appearance, and rclpy applies every matching entry in that
order; a key the user's file does not contain is therefore applied last. (``launch_ros``
writes a parameter dictionary under ``/**`` instead, which a later ``node:`` entry of the
user's file would beat.)
"""

from __future__ import annotations

import atexit
from dataclasses import dataclass, field
import math
import os
from pathlib import Path
import re
import tempfile
from typing import Any, Callable, Mapping

import yaml

from ssmr_control.control.config import CONTROLLER_PARAMS, ODOM_POINTS, ParamSpec
from ssmr_control.control.robot_config import FAKE_ROBOT_PARAMS
from ssmr_control.core.laws import LAW_NAMES
from ssmr_control.core.mission import Mission
from ssmr_control.core.transforms import Pose
from ssmr_control.io.mission import load_mission as _load_mission

__all__ = [
    "NOT_GIVEN",
    "NODES",
    "LaunchArgument",
    "LAUNCH_ARGUMENTS",
    "LaunchArgError",
    "ParamsFile",
    "LaunchPlan",
    "given_arguments",
    "node_fqn",
    "key_matches",
    "parse_params_file",
    "params_file_from_text",
    "read_params_file",
    "launch_plan",
    "effective_parameters",
    "RESPAWN_MAX",
    "RESPAWN_DELAY",
    "write_overrides",
    "EXIT_BAD_PARAMETERS",
    "Respawn",
    "ROBOT_LAUNCH_ARGUMENTS",
    "RobotLaunchPlan",
    "robot_launch_plan",
]

#: The default of every launch argument: the user did not give it.
NOT_GIVEN = ""
#: The nodes the launch file starts (node name = executable name).
NODES: tuple[str, ...] = ("controller", "fake_robot")
_SPECS: dict[str, tuple[ParamSpec, ...]] = {
    "controller": CONTROLLER_PARAMS,
    "fake_robot": FAKE_ROBOT_PARAMS,
}
_PARAMS_KEY = "ros__parameters"
_START_ARGS = ("start_x", "start_y", "start_theta")
_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
#: A pose as the ``initial_pose`` parameter holds it: x [m], y [m], theta [rad].
Pose3 = tuple[float, float, float]


class LaunchArgError(ValueError):
    """A launch argument or the params file is unusable; the message names which and why."""


@dataclass(frozen=True)
class LaunchArgument:
    """One argument of ``sim.launch.py``.

    Attributes:
        name: ``name:=value`` on the ``ros2 launch`` command line.
        kind: how the text is read: ``path``, ``law``, ``bool``, ``float``, ``int``, ``faults``,
            ``odom_point``.
        targets: the ``(node, parameter)`` pairs it sets (``initial_pose`` for ``start_*``: one
            component of it).
        description: for ``ros2 launch ... --show-args`` and the README.
    """

    name: str
    kind: str
    targets: tuple[tuple[str, str], ...]
    description: str


LAUNCH_ARGUMENTS: tuple[LaunchArgument, ...] = (
    LaunchArgument("mission_file", "path", (("controller", "mission_file"),),
                   "mission YAML; not given: the params file's mission_file, else the installed "
                   "config/missions/paper_case2.yaml"),
    LaunchArgument("law", "law", (("controller", "law"),),
                   f"posture law ({', '.join(LAW_NAMES)}); not given: the params file's, "
                   "else robust"),
    LaunchArgument("params_file", "path", (),
                   "parameter YAML for both nodes (ros__parameters); not given: none, the node "
                   "defaults (those of config/ssmr_params.yaml)"),
    LaunchArgument("use_stamped_cmd_vel", "bool",
                   (("controller", "use_stamped_cmd_vel"), ("fake_robot", "use_stamped_cmd_vel")),
                   "cmd_vel as TwistStamped (true) or Twist (false), both nodes; not given: the "
                   "params file's, else true"),
    LaunchArgument("x_icr_plant", "float", (("fake_robot", "x_icr"),),
                   "the fake robot's ICR offset [m], to study mismatch (with odom_point:=cog; "
                   "the default odometry of the ICR point does not depend on it); not given: the "
                   "params file's fake_robot x_icr, else 0.045"),
    LaunchArgument("odom_point", "odom_point", (("fake_robot", "odom_point"),),
                   "the point the fake robot's odometry reports: icr (as turtlebot3_node) or cog "
                   "(eq. 2's reference point; the controller then needs x_icr:=0.045 in the "
                   "params file); not given: the params file's, else icr"),
    LaunchArgument("start_x", "float", (("fake_robot", "initial_pose"),),
                   "the fake robot's start x [m]; not given: the params file's initial_pose, "
                   "else the mission's start, else 0"),
    LaunchArgument("start_y", "float", (("fake_robot", "initial_pose"),),
                   "the fake robot's start y [m]; as start_x"),
    LaunchArgument("start_theta", "float", (("fake_robot", "initial_pose"),),
                   "the fake robot's start heading [rad]; as start_x"),
    LaunchArgument("quantize", "bool", (("fake_robot", "quantize"),),
                   "emulate the OpenCR bridge's int32(x*100) dead band; not given: the params "
                   "file's, else false"),
    LaunchArgument("faults", "faults", (("fake_robot", "faults"),),
                   "fault profiles of the fake robot, comma-separated (drop30,noise), 'none' for "
                   "none; not given: the params file's, else none"),
    LaunchArgument("fault_seed", "int", (("fake_robot", "fault_seed"),),
                   "seed of the random faults; not given: the params file's, else 0"),
)
_BY_NAME = {a.name: a for a in LAUNCH_ARGUMENTS}

#: The arguments of ``launch/robot.launch.py``: the controller alone, on the remote PC, against
#: ``turtlebot3_node``. No default mission: without one the controller waits for a goal.
ROBOT_LAUNCH_ARGUMENTS: tuple[LaunchArgument, ...] = (
    LaunchArgument("params_file", "path", (),
                   "parameter YAML for the controller (ros__parameters; the robot.yaml of ssmr "
                   "identify); not given: none, the node defaults"),
    LaunchArgument("mission_file", "path", (("controller", "mission_file"),),
                   "mission YAML; not given: the params file's mission_file, else none (the "
                   "controller waits for a goal on goal_pose or ~/waypoints)"),
    LaunchArgument("law", "law", (("controller", "law"),),
                   f"posture law ({', '.join(LAW_NAMES)}); not given: the params file's, "
                   "else robust"),
    LaunchArgument("use_stamped_cmd_vel", "bool", (("controller", "use_stamped_cmd_vel"),),
                   "cmd_vel as TwistStamped (true) or Twist (false): turtlebot3_node's "
                   "enable_stamped_cmd_vel (true in the Jazzy bringup YAML); not given: the "
                   "params file's, else true"),
    LaunchArgument("namespace", "namespace", (),
                   "the robot's namespace (turtlebot3_node's, tb3_0): the controller then uses "
                   "<namespace>/odom, /imu, /cmd_vel; not given: none"),
)
_ROBOT_BY_NAME = {a.name: a for a in ROBOT_LAUNCH_ARGUMENTS}


def given_arguments(values: Mapping[str, str],
                    arguments: tuple[LaunchArgument, ...] = LAUNCH_ARGUMENTS) -> dict[str, str]:
    """The launch arguments the user gave: ``values`` without the :data:`NOT_GIVEN` sentinel.

    Raises:
        LaunchArgError: a name that is not one of ``arguments`` (``sim.launch.py``'s by default).
    """
    known = [a.name for a in arguments]
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise LaunchArgError(f"unknown launch argument(s) {', '.join(unknown)} "
                             f"(known: {', '.join(known)})")
    return {k: str(v) for k, v in values.items() if str(v).strip() != NOT_GIVEN}


def _convert(name: str, text: str, by_name: Mapping[str, LaunchArgument] = _BY_NAME) -> Any:
    """The parameter value of launch argument ``name:=text`` (typed as the node declares it)."""
    kind = by_name[name].kind
    t = text.strip()
    if kind == "namespace":
        tokens = t.strip("/").split("/") if t.strip("/") else []
        if not all(_TOKEN.fullmatch(x) for x in tokens) or t.endswith("//"):
            raise LaunchArgError(f"{name}:={text}: not a valid namespace (tokens of letters, "
                                 "digits and _, not starting with a digit, separated by '/')")
        return "/" + "/".join(tokens)
    if kind == "bool":
        if t.lower() not in ("true", "false"):
            raise LaunchArgError(f"{name}:={text}: expected true or false")
        return t.lower() == "true"
    if kind == "float":
        try:
            v = float(t)
        except ValueError:
            raise LaunchArgError(f"{name}:={text}: expected a number") from None
        if not math.isfinite(v):
            raise LaunchArgError(f"{name}:={text}: must be finite")
        return v
    if kind == "int":
        try:
            i = int(t, 10)
        except ValueError:
            raise LaunchArgError(f"{name}:={text}: expected a whole number") from None
        if i < 0:
            raise LaunchArgError(f"{name}:={text}: must be >= 0")
        return i
    if kind == "law":
        if t not in LAW_NAMES:
            raise LaunchArgError(f"{name}:={text}: unknown law; choose one of "
                                 f"{', '.join(LAW_NAMES)}")
        return t
    if kind == "faults":
        return "" if t.lower() == "none" else t
    if kind == "odom_point":
        if t not in ODOM_POINTS:
            raise LaunchArgError(f"{name}:={text}: choose one of {', '.join(ODOM_POINTS)}")
        return t
    return t  # path


# --- the params file, read the way rcl (parser) and rclpy (matching) read it -----------------

@dataclass(frozen=True)
class ParamsFile:
    """A ROS parameter file: its entries in rcl's order.

    Attributes:
        source: the file (for messages).
        entries: ``(key, parameters)`` in order of first appearance; ``key`` is the node name as
            rcl stores it (nested levels joined with ``/``: ``/ns`` + ``node`` -> ``/ns/node``),
            ``parameters`` are flat (``fault.odom_drop``). A key that appears twice is one entry,
            its later values replacing the earlier ones, as rcl merges them.
    """

    source: str
    entries: tuple[tuple[str, Mapping[str, Any]], ...]

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(k for k, _ in self.entries)

    def for_node(self, fqn: str) -> dict[str, Any]:
        """The parameters this file gives the node ``fqn``: every matching entry, in order."""
        out: dict[str, Any] = {}
        for key, params in self.entries:
            if key_matches(key, fqn):
                out.update(params)
        return out


def node_fqn(name: str, namespace: str = "/") -> str:
    """Fully qualified node name: ``/controller``, ``/robot1/controller``."""
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    return f"{ns}/{name}"


def key_matches(key: str, fqn: str) -> bool:
    """Whether the params file key ``key`` applies to the node ``fqn``, as rclpy decides.

    A missing leading ``/`` is added; ``/*`` matches one name token and ``/**`` any number.
    """
    name = key if key.startswith("/") else "/" + key
    pattern = re.escape(name).replace(r"/\*\*", "(/\\w+)*").replace(r"/\*", "(/\\w+)")
    return re.fullmatch(pattern, fqn) is not None


def _check_key(key: str, source: str) -> None:
    """Rcl's check of a node key: ``/**``, or ``[namespace/]node`` with ``*`` for any node."""
    if key == "/**":
        return
    ns, sep, node = key.rpartition("/")
    if sep:
        absolute = ns if ns.startswith("/") else "/" + ns
        tokens = absolute.split("/")[1:] if absolute != "/" else []
        if absolute != "/**" and not all(_TOKEN.fullmatch(t) for t in tokens):
            raise LaunchArgError(f"{source}: node key {key!r}: {absolute!r} is not a valid "
                                 "namespace (or /**)")
    if node != "*" and not _TOKEN.fullmatch(node):
        raise LaunchArgError(f"{source}: node key {key!r}: {node!r} is not a valid node name "
                             "(or *)")


def _flatten(prefix: str, data: Mapping[Any, Any], out: dict[str, Any]) -> None:
    """Nested mappings as rcl names them: ``fault: {odom_drop: 0.3}`` -> ``fault.odom_drop``."""
    for k, v in data.items():
        name = f"{prefix}{k}"
        if isinstance(v, Mapping):
            _flatten(name + ".", v, out)
        else:
            out[name] = v


def parse_params_file(data: Any, source: str = "<memory>") -> ParamsFile:
    """Entries of a parameter file already parsed from YAML (``yaml.safe_load``).

    Raises:
        LaunchArgError: not a mapping, a value above ``ros__parameters``, a node with no name,
            ``ros__parameters`` that is not a mapping, an invalid node name.
    """
    if not isinstance(data, Mapping):
        raise LaunchArgError(f"{source}: a parameter file must be a mapping of node names, "
                             f"got {type(data).__name__}")
    merged: dict[str, dict[str, Any]] = {}

    def walk(node: Mapping[Any, Any], path: list[str]) -> None:
        for k, v in node.items():
            key = str(k)
            if key == _PARAMS_KEY:
                if not path:
                    raise LaunchArgError(f"{source}: {_PARAMS_KEY} needs a node name above it")
                name = "/".join(path)
                _check_key(name, source)
                if v is not None and not isinstance(v, Mapping):
                    raise LaunchArgError(f"{source}: {name}: {_PARAMS_KEY} must be a mapping of "
                                         f"parameters, got {type(v).__name__}")
                flat: dict[str, Any] = {}
                _flatten("", v or {}, flat)
                merged.setdefault(name, {}).update(flat)
            elif isinstance(v, Mapping):
                walk(v, [*path, key])
            else:
                where = "/".join([*path, key])
                raise LaunchArgError(f"{source}: {where}: a value above {_PARAMS_KEY} (expected "
                                     f"'<node>: {_PARAMS_KEY}: {{name: value}}')")

    walk(data, [])
    return ParamsFile(source, tuple((k, dict(v)) for k, v in merged.items()))


class _RclLoader(yaml.SafeLoader):
    """``yaml.SafeLoader``, except that a repeated key merges as rcl merges it.

    rcl reads the file as a stream of events: a node key seen again adds to the same entry,
    a parameter seen again takes the later value. PyYAML would drop the first mapping instead.
    """


def _merge(old: dict[Any, Any], new: Mapping[Any, Any]) -> dict[Any, Any]:
    for k, v in new.items():
        if k in old and isinstance(old[k], dict) and isinstance(v, Mapping):
            old[k] = _merge(old[k], v)
        else:
            old[k] = v
    return old


def _construct_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode) -> dict[Any, Any]:
    loader.flatten_mapping(node)
    out: dict[Any, Any] = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        value = loader.construct_object(value_node, deep=True)
        _merge(out, {key: value})
    return out


_RclLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def params_file_from_text(text: str, source: str = "<memory>") -> ParamsFile:
    """Parse parameter file text (repeated keys merge, as in rcl)."""
    try:
        data = yaml.load(text, Loader=_RclLoader)  # noqa: S506  (a SafeLoader subclass)
    except yaml.YAMLError as exc:
        raise LaunchArgError(f"{source}: not valid YAML: {exc}") from None
    return parse_params_file({} if data is None else data, source)


def read_params_file(path: str | Path) -> ParamsFile:
    """Read a parameter file (``params_file:=``)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise LaunchArgError(f"params_file {p}: cannot read: {exc}") from None
    return params_file_from_text(text, str(p))


# --- the plan -------------------------------------------------------------------------------

@dataclass(frozen=True)
class LaunchPlan:
    """What the launch file passes each node after the params file.

    Attributes:
        overrides: per node, the parameters to override (typed as the node declares them).
        override_keys: per node, the parameter file key to write them under.
        mission_file: the controller's mission, whichever rule chose it.
        start: the fake robot's start pose [m, m, rad] (``None``: the params file's value is
            not a pose; the node will reject it).
        start_from: which rule chose it: ``launch arguments``, ``params file``, ``mission``.
    """

    overrides: Mapping[str, Mapping[str, Any]]
    override_keys: Mapping[str, str]
    mission_file: str
    start: Pose3 | None
    start_from: str
    namespace: str = field(default="/")

    def override_yaml(self, node: str) -> str:
        """The overrides of ``node`` as a ROS parameter file ('' when there are none)."""
        params = dict(self.overrides.get(node, {}))
        if not params:
            return ""
        return yaml.safe_dump({self.override_keys[node]: {_PARAMS_KEY: params}},
                              default_flow_style=False, sort_keys=False)

    def summary(self) -> str:
        """One line for the launch log."""
        pose = "?" if self.start is None else ", ".join(f"{v:g}" for v in self.start)
        parts = [f"{n}: {', '.join(self.overrides[n]) or '-'}" for n in NODES]
        return (f"mission {self.mission_file}; fake_robot starts at ({pose}) from the "
                f"{self.start_from}; overrides after the params file: {'; '.join(parts)}")


def _pose3(p: Pose) -> Pose3:
    return (float(p[0]), float(p[1]), float(p[2]))


def _file_pose(value: Any) -> Pose3 | None:
    if (isinstance(value, (list, tuple)) and len(value) == 3
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        return (float(value[0]), float(value[1]), float(value[2]))
    return None


def _override_key(name: str, fqn: str, taken: tuple[str, ...]) -> str:
    """A key matching only nodes called ``name`` that the user's file does not use."""
    for key in (f"/**/{name}", fqn, fqn.lstrip("/")):
        if key not in taken:
            return key
    return f"/**/{name}"


def launch_plan(
    given: Mapping[str, str],
    params_file: ParamsFile | None,
    load_mission: Callable[[str], Mission] = _load_mission,
    *,
    default_mission: str,
    namespace: str = "/",
) -> LaunchPlan:
    """The overrides each node gets after the params file (precedence: see the module).

    Args:
        given: the launch arguments the user gave (:func:`given_arguments`; absent = not given).
        params_file: the parsed ``params_file`` if one was given.
        load_mission: reads a mission file (default ``ssmr_control.io.mission.load_mission``);
            called only when the mission decides the start pose (a :class:`MissionError` of an
            unreadable or invalid mission then stops the launch, naming the file).
        default_mission: the mission when neither the argument nor the params file names one.
        namespace: the nodes' namespace (``PushRosNamespace``), for matching the file's keys.

    Raises:
        LaunchArgError: a bad argument value, an unknown argument, a params file whose
            ``mission_file`` is not a string or whose ``initial_pose`` is not ``[x, y, theta]``
            while ``start_*`` replace part of it.
    """
    given = given_arguments(given)
    values = {k: _convert(k, v) for k, v in given.items()}
    fqn = {n: node_fqn(n, namespace) for n in NODES}
    in_file = {n: (params_file.for_node(fqn[n]) if params_file else {}) for n in NODES}
    source = params_file.source if params_file else ""
    over: dict[str, dict[str, Any]] = {n: {} for n in NODES}

    for name, value in values.items():
        if name in _START_ARGS:
            continue
        for node, param in _BY_NAME[name].targets:
            over[node][param] = value

    # The controller's mission: the argument, else the params file's (non-empty), else the default.
    if "mission_file" in values:
        mission_file = values["mission_file"]
    else:
        from_file = in_file["controller"].get("mission_file")
        if from_file is not None and not isinstance(from_file, str):
            raise LaunchArgError(f"{source}: controller mission_file must be a string, "
                                 f"got {from_file!r}")
        if from_file:
            mission_file = from_file
        else:
            mission_file = default_mission
            over["controller"]["mission_file"] = default_mission

    # The fake robot's start: start_* > the params file's initial_pose > the mission's start.
    parts = {i: values[a] for i, a in enumerate(_START_ARGS) if a in values}
    file_value = in_file["fake_robot"].get("initial_pose")
    start: Pose3 | None
    if len(parts) == 3:
        start, start_from = (parts[0], parts[1], parts[2]), "launch arguments"
    elif parts:
        if file_value is None:
            base = _pose3(load_mission(mission_file).start_pose())
        else:
            from_file = _file_pose(file_value)
            if from_file is None:
                names = ", ".join(a for a in _START_ARGS if a in values)
                raise LaunchArgError(f"{source}: fake_robot initial_pose must be [x, y, theta] "
                                     f"to combine with {names}, got {file_value!r}")
            base = from_file
        start = (parts.get(0, base[0]), parts.get(1, base[1]), parts.get(2, base[2]))
        start_from = "launch arguments"
    elif file_value is not None:
        start, start_from = _file_pose(file_value), "params file"
    else:
        start, start_from = _pose3(load_mission(mission_file).start_pose()), "mission"
    if start is not None and start_from != "params file":
        over["fake_robot"]["initial_pose"] = list(start)

    taken = params_file.keys if params_file else ()
    keys = {n: _override_key(n, fqn[n], taken) for n in NODES}
    return LaunchPlan(over, keys, mission_file, start, start_from, namespace)


def effective_parameters(node: str, plan: LaunchPlan,
                         params_file: ParamsFile | None) -> dict[str, Any]:
    """The values ``node`` starts with: its defaults, then the merged parameter files.

    The model of rcl and rclpy the launch file relies on: rcl merges the params file and the
    overrides into one list of entries (a key already present takes the new values in place,
    a new key goes to the end), and rclpy applies every entry that matches the node, in order.
    """
    entries = [(k, dict(v)) for k, v in (params_file.entries if params_file else ())]
    key, params = plan.override_keys[node], dict(plan.overrides.get(node, {}))
    for k, v in entries:
        if k == key:
            v.update(params)
            break
    else:
        entries.append((key, params))
    merged = ParamsFile("merged", tuple(entries))
    out: dict[str, Any] = {s.name: s.default for s in _SPECS[node]}
    out.update(merged.for_node(node_fqn(node, plan.namespace)))
    return out


# --- the controller's restarts ---------------------------------------------------------------

#: How often ``sim.launch.py`` restarts a controller that died, before it gives up.
RESPAWN_MAX = 3
#: Wait before a restart [s].
RESPAWN_DELAY = 1.0
#: The exit status of a node that refused its start-up parameters (``ssmr_control.ros.spin``):
#: a restart would fail the same way, so it is never restarted.
EXIT_BAD_PARAMETERS = 2


@dataclass
class Respawn:
    """When ``sim.launch.py`` restarts the controller: after a crash, at most ``max_restarts``
    times. Not after a parameter error (exit status 2: it would fail again, every second), not
    after a clean end (status 0: somebody stopped it), and not while the launch shuts down.

    Attributes:
        max_restarts: restarts allowed in all.
        restarts: restarts made so far.
        launch_file: the launch file that names itself in the messages.
    """

    max_restarts: int = RESPAWN_MAX
    restarts: int = 0
    launch_file: str = "sim.launch.py"

    def after_exit(self, returncode: int | None, shutting_down: bool) -> tuple[bool, bool, str]:
        """The controller exited with ``returncode`` (negative: killed by that signal).

        Returns:
            ``(restart, stop_launch, message)``: start it again (after :data:`RESPAWN_DELAY`),
            shut the whole launch down, and a line for the launch log (``""``: none).
        """
        if shutting_down:
            return False, False, ""
        if returncode == EXIT_BAD_PARAMETERS:
            return False, True, (f"{self.launch_file}: the controller refused its parameters "
                                 "(exit status 2, the line above says which): not restarted; "
                                 "fix the parameter and launch again")
        if returncode == 0:
            return False, False, (f"{self.launch_file}: the controller ended cleanly (exit "
                                  "status 0): not restarted")
        how = (f"killed by signal {-returncode}" if returncode is not None and returncode < 0
               else f"exit status {returncode}")
        if self.restarts >= self.max_restarts:
            return False, True, (f"{self.launch_file}: the controller died ({how}) after "
                                 f"{self.restarts} restart(s): not restarted again (at most "
                                 f"{self.max_restarts}); stopping the launch")
        self.restarts += 1
        return True, False, (f"{self.launch_file}: the controller died ({how}): restarting it in "
                             f"{RESPAWN_DELAY:g} s (restart {self.restarts} of at most "
                             f"{self.max_restarts}); it resumes its mission from its state file")


def write_overrides(prefix: str, text: str) -> str:
    """``text`` as a parameter file (``<prefix>....yaml`` in the temporary folder), removed when
    the process (``ros2 launch``) exits; its path.
    """
    fd, path = tempfile.mkstemp(prefix=prefix, suffix=".yaml")
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(text)
    atexit.register(_remove, path)
    return path


def _remove(path: str) -> None:
    try:
        os.unlink(path)
    except OSError:
        pass


# --- robot.launch.py: the controller alone ----------------------------------------------------

@dataclass(frozen=True)
class RobotLaunchPlan:
    """What ``robot.launch.py`` passes the controller after the params file.

    Attributes:
        overrides: the controller's parameters the launch arguments set.
        override_key: the parameter file key to write them under.
        namespace: the controller's namespace (``/`` for none).
        mission_file: the mission, or ``""``: none (the controller waits for a goal).
    """

    overrides: Mapping[str, Any]
    override_key: str
    namespace: str
    mission_file: str

    def override_yaml(self) -> str:
        """The overrides as a ROS parameter file ('' when there are none)."""
        if not self.overrides:
            return ""
        return yaml.safe_dump({self.override_key: {_PARAMS_KEY: dict(self.overrides)}},
                              default_flow_style=False, sort_keys=False)

    def summary(self) -> str:
        """One line for the launch log."""
        return (f"controller in namespace {self.namespace}; mission "
                f"{self.mission_file or '(none: waiting for a goal)'}; overrides after the "
                f"params file: {', '.join(self.overrides) or '-'}")


def robot_launch_plan(given: Mapping[str, str],
                      params_file: ParamsFile | None) -> RobotLaunchPlan:
    """The controller's overrides for ``robot.launch.py``: a launch argument the user gave >
    the params file > the node default (no fake robot, no default mission).

    Raises:
        LaunchArgError: a bad argument value, an unknown argument, a params file whose
            ``mission_file`` is not a string.
    """
    given = given_arguments(given, ROBOT_LAUNCH_ARGUMENTS)
    values = {k: _convert(k, v, _ROBOT_BY_NAME) for k, v in given.items()}
    namespace = values.get("namespace", "/")
    fqn = node_fqn("controller", namespace)
    over: dict[str, Any] = {}
    for name, value in values.items():
        for _, param in _ROBOT_BY_NAME[name].targets:
            over[param] = value
    mission_file = values.get("mission_file")
    if mission_file is None:
        from_file = params_file.for_node(fqn).get("mission_file") if params_file else None
        if from_file is not None and not isinstance(from_file, str):
            raise LaunchArgError(f"{params_file.source if params_file else ''}: controller "
                                 f"mission_file must be a string, got {from_file!r}")
        mission_file = from_file or ""
    taken = params_file.keys if params_file else ()
    return RobotLaunchPlan(over, _override_key("controller", fqn, taken), namespace,
                           mission_file)
