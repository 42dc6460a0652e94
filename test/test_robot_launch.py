"""``launch/robot.launch.py``: the controller alone for the remote PC, against turtlebot3_node.

``launch`` and ``launch_ros`` are not installed here: the test gives the launch file the
stand-ins of ``launch_stubs.py`` that record what it asks for and checks that: its
arguments, that it starts the controller and no fake robot, and which parameters reach it.
"""

from __future__ import annotations

from pathlib import Path
import re
import types
from typing import Any

from conftest import MISSIONS, REPO
from launch_stubs import load_launch_file
import pytest
import yaml

from ssmr_control.control.launch_args import (
    LAUNCH_ARGUMENTS,
    ROBOT_LAUNCH_ARGUMENTS,
    LaunchArgError,
    node_fqn,
    read_params_file,
    robot_launch_plan,
)


def _launch_file(monkeypatch: pytest.MonkeyPatch, given: dict[str, str]) -> Any:
    return load_launch_file(monkeypatch, "robot.launch.py", given)


def _nodes(monkeypatch: pytest.MonkeyPatch, given: dict[str, str]) -> list[dict[str, Any]]:
    mod = _launch_file(monkeypatch, given)
    actions = mod._nodes(types.SimpleNamespace(launch_configurations={}))
    return [a.kwargs for a in actions if "executable" in a.kwargs]


def _received(node: dict[str, Any]) -> dict[str, Any]:
    """The parameters the node gets from its parameter files, applied in order."""
    fqn = node_fqn(node["name"], node.get("namespace") or "/")
    out: dict[str, Any] = {}
    for f in node["parameters"]:
        out.update(read_params_file(f).for_node(fqn))
    return out


def test_it_declares_its_arguments_with_the_sentinel(monkeypatch):
    mod = _launch_file(monkeypatch, {})
    ld = mod.generate_launch_description()
    declared = [a for a in ld.args[0] if a.args]
    assert [a.args[0] for a in declared] == ["params_file", "mission_file", "law",
                                             "use_stamped_cmd_vel", "namespace"]
    assert all(a.kwargs["default_value"] == "" and a.kwargs["description"] for a in declared)


def test_it_starts_the_controller_and_no_fake_robot(monkeypatch):
    nodes = _nodes(monkeypatch, {})
    assert [n["executable"] for n in nodes] == ["controller"]
    assert nodes[0]["name"] == "controller" and nodes[0]["package"] == "ssmr_control"
    # nothing given: no parameter file at all, no mission (the controller waits for a goal)
    assert nodes[0]["parameters"] == []


def test_the_params_file_and_the_arguments_reach_the_controller(monkeypatch, tmp_path):
    user = tmp_path / "robot.yaml"
    user.write_text(yaml.safe_dump({"controller": {"ros__parameters": {
        "chi": 1.8, "law": "paper", "x_icr": 0.045, "use_stamped_cmd_vel": True}}}))
    mission = str(MISSIONS / "paper_case3.yaml")
    nodes = _nodes(monkeypatch, {"params_file": str(user), "mission_file": mission,
                                 "use_stamped_cmd_vel": "false"})
    (ctl,) = nodes
    assert ctl["parameters"][0] == str(user)            # the user's file first, the overrides after
    got = _received(ctl)
    assert got["chi"] == 1.8 and got["law"] == "paper" and got["x_icr"] == 0.045
    assert got["use_stamped_cmd_vel"] is False and got["mission_file"] == mission


def test_the_namespace_puts_the_controller_beside_the_robot(monkeypatch, tmp_path):
    user = tmp_path / "ns.yaml"
    user.write_text(yaml.safe_dump({"/tb3_0/controller": {"ros__parameters": {"law": "astolfi"}},
                                    "/tb3_1/controller": {"ros__parameters": {"law": "paper"}}}))
    (ctl,) = _nodes(monkeypatch, {"namespace": "tb3_0", "params_file": str(user),
                                  "law": ""})
    assert ctl["namespace"] == "/tb3_0"
    assert _received(ctl)["law"] == "astolfi"
    (ctl,) = _nodes(monkeypatch, {"namespace": "/tb3_1", "params_file": str(user),
                                  "law": "graceful"})
    assert _received(ctl)["law"] == "graceful"


def test_a_params_files_mission_is_kept_and_none_means_none(tmp_path):
    user = tmp_path / "m.yaml"
    user.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"mission_file": "a.yaml"}}}))
    plan = robot_launch_plan({}, read_params_file(user))
    assert plan.mission_file == "a.yaml" and "mission_file" not in plan.overrides
    assert robot_launch_plan({}, None).mission_file == ""
    assert robot_launch_plan({}, None).override_yaml() == ""


@pytest.mark.parametrize("given, message", [
    ({"use_stamped_cmd_vel": "yes"}, "use_stamped_cmd_vel:=yes: expected true or false"),
    ({"law": "fuzzy"}, "law:=fuzzy: unknown law"),
    ({"namespace": "9tb"}, "namespace:=9tb: not a valid namespace"),
    ({"faults": "drop30"}, "unknown launch argument(s) faults"),    # a fake robot's argument
    ({"start_x": "1"}, "unknown launch argument(s) start_x"),
])
def test_bad_arguments_are_named(given, message):
    with pytest.raises(LaunchArgError, match=re.escape(message)):
        robot_launch_plan(given, None)


def test_the_sim_arguments_that_apply_to_the_controller_alone_are_all_here():
    """Every sim.launch.py argument that sets only controller parameters, and params_file."""
    robot = {a.name for a in ROBOT_LAUNCH_ARGUMENTS}
    for a in LAUNCH_ARGUMENTS:
        if a.name == "params_file" or (a.targets and any(n == "controller" for n, _ in
                                                         a.targets)):
            assert a.name in robot, a.name


def test_restarts_name_this_launch_file(monkeypatch):
    (ctl,) = _nodes(monkeypatch, {})
    event = types.SimpleNamespace(returncode=-9)
    actions = ctl["on_exit"](event, types.SimpleNamespace(is_shutdown=False))
    assert any("robot.launch.py: the controller died" in a.kwargs.get("msg", "")
               for a in actions)
    assert any(a.kwargs.get("period") for a in actions)       # a TimerAction restarts it
    stop = ctl["on_exit"](types.SimpleNamespace(returncode=2),
                          types.SimpleNamespace(is_shutdown=False))
    assert not any(a.kwargs.get("period") for a in stop)


def test_setup_py_installs_it_with_sim_launch():
    assert "glob(\"launch/*.launch.py\")" in (REPO / "setup.py").read_text()
    assert {p.name for p in Path(REPO / "launch").glob("*.launch.py")} >= {
        "sim.launch.py", "robot.launch.py"}


def test_the_readme_quick_start_names_every_argument():
    text = (REPO / "README.md").read_text()
    section = text[text.index("### TurtleBot3 quick start"):]
    section = section[:section.index("\n## ")]
    assert "robot.launch.py" in section and "ssmr_control.rviz" in section
    for a in ROBOT_LAUNCH_ARGUMENTS:
        assert f"`{a.name}`" in section, a.name
