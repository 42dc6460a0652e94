"""``sim.launch.py``'s mapping of launch arguments to node parameters, without ``launch``.

Precedence under test: a launch argument the user gave > the params file > the mission's start
(fake robot's pose only; the launch's default mission for the controller's mission_file) > the
node default. Expected values come from the test's own files and constants, never from the code
under test. One test (``dds``) checks the model of rcl/rclpy's params-file merging against real
rclpy nodes.
"""

from __future__ import annotations

import re

from conftest import MISSIONS, REPO
import pytest
import yaml

from ssmr_control.control.config import CONTROLLER_PARAMS
from ssmr_control.control.launch_args import (
    LAUNCH_ARGUMENTS,
    NODES,
    LaunchArgError,
    effective_parameters,
    given_arguments,
    key_matches,
    launch_plan,
    node_fqn,
    params_file_from_text,
    read_params_file,
)
from ssmr_control.control.robot_config import FAKE_ROBOT_PARAMS
from ssmr_control.io.mission import MissionError, load_mission

DEFAULT_MISSION = str(MISSIONS / "paper_case2.yaml")
DEFAULTS = {"controller": {s.name: s.default for s in CONTROLLER_PARAMS},
            "fake_robot": {s.name: s.default for s in FAKE_ROBOT_PARAMS}}


def _yaml_start(path) -> list[float]:
    """A mission file's ``start:``, read straight from the YAML (not by the code under test)."""
    s = yaml.safe_load(path.read_text())["start"]
    return [float(s["x"]), float(s["y"]), float(s["theta"])]


def _plan(given, file_text=None, *, namespace="/"):
    pf = params_file_from_text(file_text, "user.yaml") if file_text is not None else None
    return launch_plan(given, pf, load_mission, default_mission=DEFAULT_MISSION,
                       namespace=namespace), pf


def _file(layout: str, node: str, params: dict) -> str:
    """A params file giving ``params`` to ``node`` in one of the ROS layouts."""
    body = {"ros__parameters": params}
    if layout == "node":
        data = {node: body}
    elif layout == "/node":
        data = {f"/{node}": body}
    elif layout == "/**":
        data = {"/**": body}
    elif layout == "/** then node":     # a wildcard entry first, the node's own entry after it
        data = {"/**": {"ros__parameters": {"use_sim_time": False}}, node: body}
    else:
        raise AssertionError(layout)
    return yaml.safe_dump(data, sort_keys=False)


# --- every mapped parameter: argument given / not given x params file sets it / does not --------

#: (argument, node, parameter, argument text, its value, the params file's value). Argument,
#: file and default values differ, so each outcome names the rule that produced it.
MAPPED = [
    ("law", "controller", "law", "astolfi", "astolfi", "paper"),
    ("mission_file", "controller", "mission_file", str(MISSIONS / "paper_case3.yaml"),
     str(MISSIONS / "paper_case3.yaml"), str(MISSIONS / "table2_case1.yaml")),
    ("use_stamped_cmd_vel", "controller", "use_stamped_cmd_vel", "false", False, True),
    ("use_stamped_cmd_vel", "controller", "use_stamped_cmd_vel", "true", True, False),
    ("use_stamped_cmd_vel", "fake_robot", "use_stamped_cmd_vel", "false", False, True),
    ("use_stamped_cmd_vel", "fake_robot", "use_stamped_cmd_vel", "true", True, False),
    ("x_icr_plant", "fake_robot", "x_icr", "0.05", 0.05, 0.06),
    ("quantize", "fake_robot", "quantize", "true", True, False),
    ("quantize", "fake_robot", "quantize", "false", False, True),
    ("faults", "fake_robot", "faults", "drop30", "drop30", "noise"),
    ("faults", "fake_robot", "faults", "none", "", "noise"),
    ("fault_seed", "fake_robot", "fault_seed", "7", 7, 3),
]
#: When neither gives it: the node default, except the controller's mission (the launch default).
NEITHER = {"mission_file": DEFAULT_MISSION}


#: A params file that sets the parameter, in each ROS layout, or no params file.
FILES = [*((True, layout) for layout in ("node", "/node", "/**", "/** then node")), (False, "")]


@pytest.mark.parametrize("file_sets, layout", FILES,
                         ids=[f"file {lay}" if f else "no-file" for f, lay in FILES])
@pytest.mark.parametrize("arg_given", [True, False], ids=["arg", "no-arg"])
@pytest.mark.parametrize("arg, node, param, text, value, file_value", MAPPED,
                         ids=[f"{m[0]}={m[3]}:{m[1]}" for m in MAPPED])
def test_each_argument_against_the_params_file(arg, node, param, text, value, file_value,
                                               arg_given, file_sets, layout):
    given = {arg: text} if arg_given else {}
    file_text = _file(layout, node, {param: file_value}) if file_sets else None
    plan, pf = _plan(given, file_text)
    got = effective_parameters(node, plan, pf)[param]
    if arg_given:
        expected = value
    elif file_sets:
        expected = file_value
    else:
        expected = NEITHER.get(param, DEFAULTS[node][param])
    assert got == expected and type(got) is type(expected)
    # Only a given argument (or the launch's default mission) becomes an override: an unset
    # argument leaves the params file's value in place.
    overridden = param in plan.overrides[node]
    assert overridden == (arg_given or (param == "mission_file" and not file_sets))


@pytest.mark.parametrize("file_sets", [True, False], ids=["file", "no-file"])
@pytest.mark.parametrize("given", [{}, {"start_x": "1.5"}, {"start_y": "-2"}, {"start_theta": "3"},
                                   {"start_x": "1.5", "start_y": "-2", "start_theta": "3"}],
                         ids=["none", "x", "y", "theta", "all"])
def test_start_arguments_against_the_params_file_and_the_mission(given, file_sets):
    file_pose = [0.1, 0.2, 0.3]
    file_text = _file("node", "fake_robot", {"initial_pose": file_pose}) if file_sets else None
    plan, pf = _plan(given, file_text)
    base = file_pose if file_sets else _yaml_start(MISSIONS / "paper_case2.yaml")
    expected = [float(given.get(a, base[i])) for i, a in enumerate(("start_x", "start_y",
                                                                    "start_theta"))]
    got = effective_parameters("fake_robot", plan, pf)["initial_pose"]
    assert got == pytest.approx(expected) and all(type(v) is float for v in got)
    assert ("initial_pose" in plan.overrides["fake_robot"]) == (bool(given) or not file_sets)
    assert plan.start == pytest.approx(expected)


def test_a_given_argument_leaves_the_other_node_and_parameters_alone():
    text = yaml.safe_dump({"controller": {"ros__parameters": {"x_icr": 0.07, "law": "paper"}},
                           "fake_robot": {"ros__parameters": {"x_icr": 0.06, "c": 0.1}}})
    plan, pf = _plan({"x_icr_plant": "0.05"}, text)
    ctl = effective_parameters("controller", plan, pf)
    robot = effective_parameters("fake_robot", plan, pf)
    assert (ctl["x_icr"], ctl["law"], robot["x_icr"], robot["c"]) == (0.07, "paper", 0.05, 0.1)
    # The file names no mission, so the launch's default runs: the controller's only override.
    assert set(plan.overrides["controller"]) == {"mission_file"}
    assert ctl["mission_file"] == DEFAULT_MISSION


# --- the cases ---------------------------------------------------------------------------

def test_a_params_file_holds_without_launch_arguments():
    """law: paper, x_icr: 0.06, quantize: true and no launch arguments give those values."""
    text = yaml.safe_dump({"controller": {"ros__parameters": {"law": "paper"}},
                           "fake_robot": {"ros__parameters": {"x_icr": 0.06, "quantize": True}}})
    plan, pf = _plan({}, text)
    assert effective_parameters("controller", plan, pf)["law"] == "paper"
    robot = effective_parameters("fake_robot", plan, pf)
    assert robot["x_icr"] == 0.06 and robot["quantize"] is True
    assert not {"law", "use_stamped_cmd_vel", "autostart"} & set(plan.overrides["controller"])
    assert not {"x_icr", "quantize", "faults", "fault_seed"} & set(plan.overrides["fake_robot"])


def test_an_edited_copy_of_the_shipped_params_file_holds(tmp_path):
    """The full config/ssmr_params.yaml with four values changed: all four hold."""
    text = (REPO / "config" / "ssmr_params.yaml").read_text()
    text = re.sub(r'(?m)^(    law: ).*$', r'\1"paper"', text)
    text = re.sub(r'(?m)^(    x_icr: ).*$', r'\g<1>0.045', text, count=1)   # the controller's
    text = re.sub(r'(?m)^(    quantize: ).*$', r'\1true', text)
    head, robot_part = text.split("fake_robot:", 1)
    robot_part = re.sub(r'(?m)^(    x_icr: ).*$', r'\g<1>0.06', robot_part, count=1)
    path = tmp_path / "mine.yaml"
    path.write_text(head + "fake_robot:" + robot_part)
    pf = read_params_file(path)
    plan = launch_plan({}, pf, load_mission, default_mission=DEFAULT_MISSION)
    ctl = effective_parameters("controller", plan, pf)
    robot = effective_parameters("fake_robot", plan, pf)
    assert (ctl["law"], ctl["x_icr"], robot["x_icr"], robot["quantize"]) == ("paper", 0.045, 0.06,
                                                                             True)
    # Its mission_file is "": the launch's default mission runs. Its initial_pose [0, 0, 0]
    # is the user's choice and holds over the mission's start.
    assert ctl["mission_file"] == DEFAULT_MISSION
    assert robot["initial_pose"] == [0.0, 0.0, 0.0] and plan.start_from == "params file"


@pytest.mark.parametrize("name", ["paper_case1", "paper_case2", "paper_case3", *(
    f"table2_case{i}" for i in range(1, 6))])
def test_the_fake_robot_starts_at_the_missions_start_under_the_launch_defaults(name):
    path = MISSIONS / f"{name}.yaml"
    plan, pf = _plan({"mission_file": str(path)})
    assert effective_parameters("fake_robot", plan, pf)["initial_pose"] == pytest.approx(
        _yaml_start(path))
    assert plan.start_from == "mission"
    assert effective_parameters("controller", plan, pf)["mission_file"] == str(path)


def test_the_default_mission_and_its_start_with_no_argument_at_all():
    plan, pf = _plan({})
    assert effective_parameters("controller", plan, pf)["mission_file"] == DEFAULT_MISSION
    assert plan.overrides["fake_robot"]["initial_pose"] == pytest.approx(
        _yaml_start(MISSIONS / "paper_case2.yaml"))


def test_a_mission_without_start_begins_at_the_origin(tmp_path):
    """As ``ssmr bringup`` does: where the robot's odometry starts, not on way-point 1."""
    path = tmp_path / "nostart.yaml"
    path.write_text(yaml.safe_dump({"name": "nostart", "waypoints": [
        {"x": 2.0, "y": 1.0, "theta": 0.7}, {"x": 3.0, "y": 1.0, "theta": 0.0}]}))
    plan, _ = _plan({"mission_file": str(path)})
    assert plan.overrides["fake_robot"]["initial_pose"] == [0.0, 0.0, 0.0]


def test_a_params_files_mission_gives_the_start(tmp_path):
    path = MISSIONS / "table2_case2.yaml"
    text = _file("node", "controller", {"mission_file": str(path)})
    plan, pf = _plan({}, text)
    assert "mission_file" not in plan.overrides["controller"]
    assert plan.overrides["fake_robot"]["initial_pose"] == pytest.approx(_yaml_start(path))


def test_given_start_beats_the_missions_start():
    path = MISSIONS / "table2_case1.yaml"
    plan, pf = _plan({"mission_file": str(path), "start_x": "-1", "start_y": "0.5",
                      "start_theta": "0.25"})
    assert effective_parameters("fake_robot", plan, pf)["initial_pose"] == [-1.0, 0.5, 0.25]
    plan, pf = _plan({"mission_file": str(path), "start_theta": "0.25"})
    x, y, _ = _yaml_start(path)
    assert effective_parameters("fake_robot", plan, pf)["initial_pose"] == [x, y, 0.25]


def test_the_mission_is_not_read_when_the_start_is_given(tmp_path):
    """All three start_* given: a mission the launch cannot read is the controller's problem."""
    plan, _ = _plan({"mission_file": str(tmp_path / "absent.yaml"), "start_x": "0",
                     "start_y": "0", "start_theta": "0"})
    assert plan.start == (0.0, 0.0, 0.0)
    with pytest.raises(MissionError, match="absent.yaml"):
        _plan({"mission_file": str(tmp_path / "absent.yaml")})


# --- the params file, read the ROS way -----------------------------------------------------------

@pytest.mark.parametrize("key, fqn, matches", [
    ("/**", "/controller", True), ("/**", "/ns/controller", True),
    ("controller", "/controller", True), ("/controller", "/controller", True),
    ("fake_robot", "/controller", False), ("/ns/controller", "/controller", False),
    ("/ns/controller", "/ns/controller", True), ("ns/controller", "/ns/controller", True),
    ("controller", "/ns/controller", False), ("/*", "/controller", True),
    ("/*", "/ns/controller", False), ("/ns/*", "/ns/controller", True),
    ("/**/controller", "/controller", True), ("/**/controller", "/a/b/controller", True),
    ("/**/controller", "/fake_robot", False), ("/**/controller", "/a/controller2", False),
])
def test_node_keys_match_as_rclpy_matches_them(key, fqn, matches):
    assert key_matches(key, fqn) is matches


def test_namespaced_layouts_and_nested_parameters():
    text = """
/robot1:
  controller:
    ros__parameters:
      law: paper
/robot2/controller:
  ros__parameters:
    law: astolfi
fake_robot:
  ros__parameters:
    fault:
      odom_drop: 0.3
"""
    pf = params_file_from_text(text, "ns.yaml")
    assert pf.keys == ("/robot1/controller", "/robot2/controller", "fake_robot")
    assert pf.for_node("/robot1/controller") == {"law": "paper"}
    assert pf.for_node("/robot2/controller") == {"law": "astolfi"}
    assert pf.for_node("/controller") == {}
    assert pf.for_node("/fake_robot") == {"fault.odom_drop": 0.3}
    plan, pf = _plan({}, text, namespace="/robot1")
    assert effective_parameters("controller", plan, pf)["law"] == "paper"
    assert node_fqn("controller", "robot1") == "/robot1/controller" == node_fqn("controller",
                                                                                "/robot1/")


def test_later_matching_entries_win_and_repeated_keys_merge():
    text = """
controller:
  ros__parameters: {law: paper, k1: 2.0}
/**:
  ros__parameters: {law: astolfi}
controller :
  ros__parameters: {k2: 3.0}
"""
    pf = params_file_from_text(text, "order.yaml")
    assert pf.for_node("/controller") == {"law": "astolfi", "k1": 2.0, "k2": 3.0}


def test_a_given_argument_beats_a_node_entry_after_a_wildcard():
    """launch_ros's own dictionary key ``/**`` would lose here; the plan's key does not."""
    text = _file("/** then node", "controller", {"law": "paper"})
    plan, pf = _plan({"law": "astolfi"}, text)
    assert plan.override_keys["controller"] not in pf.keys
    assert effective_parameters("controller", plan, pf)["law"] == "astolfi"
    taken = yaml.safe_dump({"/**/controller": {"ros__parameters": {"law": "paper"}}})
    plan, pf = _plan({"law": "astolfi"}, taken)
    assert plan.override_keys["controller"] == "/controller"


def test_the_override_file_reads_back_with_the_declared_types():
    plan, _ = _plan({"x_icr_plant": "1", "fault_seed": "5", "quantize": "TRUE", "law": "paper",
                     "faults": "drop30,noise", "start_x": "2"})
    for node in NODES:
        back = params_file_from_text(plan.override_yaml(node), "override.yaml")
        got = back.for_node(node_fqn(node))
        assert got == plan.overrides[node]
        for name, value in got.items():
            default = DEFAULTS[node][name]
            assert type(value) is type(default), (node, name, value)
    assert plan.overrides["fake_robot"]["x_icr"] == 1.0


@pytest.mark.parametrize("given, message", [
    ({"quantize": "yes please"}, "quantize:=yes please: expected true or false"),
    ({"x_icr_plant": "fast"}, "x_icr_plant:=fast: expected a number"),
    ({"start_x": "nan"}, "start_x:=nan: must be finite"),
    ({"fault_seed": "-1"}, "fault_seed:=-1: must be >= 0"),
    ({"fault_seed": "1.5"}, "fault_seed:=1.5: expected a whole number"),
    ({"law": "fuzzy"}, "law:=fuzzy: unknown law"),
    ({"lawz": "paper"}, "unknown launch argument(s) lawz"),
])
def test_bad_arguments_are_named(given, message):
    with pytest.raises(LaunchArgError, match=re.escape(message)):
        _plan(given)


@pytest.mark.parametrize("text, message", [
    ("- a\n- b\n", "must be a mapping of node names"),
    ("controller:\n  law: paper\n", "controller/law: a value above ros__parameters"),
    ("ros__parameters:\n  law: paper\n", "needs a node name above it"),
    ("controller:\n  ros__parameters: [1, 2]\n", "must be a mapping of parameters"),
    ("/9bad:\n  ros__parameters: {law: paper}\n", "'9bad' is not a valid node name"),
    ("/ns-x/controller:\n  ros__parameters: {law: paper}\n", "is not a valid namespace"),
    ("controller: {ros__parameters: {law: [unclosed}\n", "not valid YAML"),
])
def test_bad_params_files_are_named(text, message):
    with pytest.raises(LaunchArgError, match=re.escape(message)) as err:
        params_file_from_text(text, "user.yaml")
    assert "user.yaml" in str(err.value)


def test_params_file_errors_name_the_file_and_field(tmp_path):
    with pytest.raises(LaunchArgError, match="params_file .*absent.yaml: cannot read"):
        read_params_file(tmp_path / "absent.yaml")
    with pytest.raises(LaunchArgError, match="controller mission_file must be a string"):
        _plan({}, _file("node", "controller", {"mission_file": 3}))
    with pytest.raises(LaunchArgError, match=r"initial_pose must be \[x, y, theta\]"):
        _plan({"start_x": "1"}, _file("node", "fake_robot", {"initial_pose": [1.0, 2.0]}))


def test_the_sentinel_means_not_given():
    assert given_arguments({"law": "", "quantize": "true", "faults": "  "}) == {"quantize": "true"}


# --- the README and the launch file agree with the table ----------------------------------------

def test_the_readme_launch_section_lists_every_argument_and_the_precedence():
    text = (REPO / "README.md").read_text()
    section = text[text.index("### In a ROS 2 Jazzy workspace"):]
    section = section[:section.index("\n## ")]
    for a in LAUNCH_ARGUMENTS:
        assert f"`{a.name}`" in section, a.name
    assert "composition_interfaces" in section


def test_the_launch_file_declares_the_tables_arguments_with_the_sentinel():
    src = (REPO / "launch" / "sim.launch.py").read_text()
    assert "DeclareLaunchArgument(a.name, default_value=NOT_GIVEN" in src
    assert "for a in LAUNCH_ARGUMENTS" in src and "launch_plan(" in src


# --- the model of rcl/rclpy merging, against real rclpy nodes ------------------------------------

LAYOUTS = {
    "node keys": {"controller": {"ros__parameters": {"law": "paper", "k1": 2.0}},
                  "fake_robot": {"ros__parameters": {"x_icr": 0.06, "quantize": True}}},
    "wildcard then node": {"/**": {"ros__parameters": {"law": "pure_pursuit", "x_icr": 0.05}},
                           "controller": {"ros__parameters": {"law": "paper"}},
                           "/fake_robot": {"ros__parameters": {"quantize": True}}},
    "node then wildcard": {"controller": {"ros__parameters": {"law": "paper"}},
                           "/**": {"ros__parameters": {"law": "graceful", "x_icr": 0.05}}},
    "both spellings": {"/controller": {"ros__parameters": {"law": "paper"}},
                       "/**/controller": {"ros__parameters": {"k1": 3.0}},
                       "fake_robot": {"ros__parameters": {"initial_pose": [1.0, 2.0, 0.5]}}},
}


@pytest.mark.dds
@pytest.mark.parametrize("given", [{}, {"law": "astolfi", "x_icr_plant": "0.04", "start_y": "1"}],
                         ids=["no-args", "args"])
@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_rclpy_sees_what_the_model_says(tmp_path, layout, given):
    import rclpy
    from rclpy.node import Node

    user = tmp_path / "user.yaml"
    user.write_text(yaml.safe_dump(LAYOUTS[layout], sort_keys=False))
    pf = read_params_file(user)
    plan = launch_plan(given, pf, load_mission, default_mission=DEFAULT_MISSION)
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        for node in NODES:
            files = [str(user)]
            if plan.override_yaml(node):
                (tmp_path / f"{node}.yaml").write_text(plan.override_yaml(node))
                files.append(str(tmp_path / f"{node}.yaml"))
            args = ["--ros-args", *[x for f in files for x in ("--params-file", f)]]
            n = Node(node, context=context, cli_args=args, use_global_arguments=False,
                     automatically_declare_parameters_from_overrides=True)
            try:
                seen = {x: n.get_parameter(x).value for x in n.list_parameters([], 0).names}
            finally:
                n.destroy_node()
            seen = {k: (v if isinstance(v, (str, bool, int, float)) else list(v))
                    for k, v in seen.items()}
            model = effective_parameters(node, plan, pf)
            # Every parameter the file or the overrides set reaches the node, with the value
            # the model gives it (the others keep their defaults, which rclpy never sees here).
            set_here = set(pf.for_node(node_fqn(node))) | set(plan.overrides[node])
            assert set_here and set_here <= set(seen), (node, layout)
            assert {k: seen[k] for k in set_here} == {k: model[k] for k in set_here}, \
                (node, layout)
    finally:
        rclpy.shutdown(context=context)
