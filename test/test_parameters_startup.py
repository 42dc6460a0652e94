"""Start-up parameter errors of both nodes: one line, exit status 2, no traceback.

Every parameter of the ParamSpec tables (``CONTROLLER_PARAMS``, ``FAKE_ROBOT_PARAMS``) is given
a value of the wrong type, and (if it has a range) one out of its range, as a node's own
command line (``--ros-args -p NAME:=VALUE``, parsed by rcl as at start-up): the node refuses to
start with a :class:`ConfigError` of one line naming the parameter, the value and what is
allowed. The nodes are made in one shared context (a DDS participant per node would cost a
tenth of a second each; these cost about 20 ms). The entry points turn that error into one
line on stderr and exit status 2: checked for a few parameters through ``main()`` in this
process and as real processes (``python -m ssmr_control.ros.NODE``). An integer for a
floating-point parameter is accepted, at start-up (``-p k1:=2``, a params file) and at run
time (``set_parameters`` with an integer).
"""

from __future__ import annotations

import subprocess
import sys
from typing import Any

import pytest

from ssmr_control.control.config import CONTROLLER_PARAMS, ParamSpec
from ssmr_control.control.robot_config import FAKE_ROBOT_PARAMS

pytestmark = pytest.mark.dds

NODES = {"controller": CONTROLLER_PARAMS, "fake_robot": FAKE_ROBOT_PARAMS}


def _wrong_type(s: ParamSpec) -> str:
    """A command-line value of another type than the parameter's."""
    d = s.default
    if isinstance(d, bool):
        return "foo"
    if isinstance(d, int):
        return "1.5"
    if isinstance(d, float):
        return "fast"
    if isinstance(d, str):
        return "3"
    return "foo"          # a list


def _out_of_range(s: ParamSpec) -> str:
    assert s.high is not None
    if isinstance(s.default, int) and not isinstance(s.default, bool):
        return str(int(s.high) + 1)
    return repr(float(s.high) + max(1.0, abs(float(s.high))))


def _cases() -> list[Any]:
    out = []
    for node, specs in NODES.items():
        for s in specs:
            out.append(pytest.param(node, s.name, _wrong_type(s), "has the wrong type",
                                    id=f"{node}-{s.name}-type"))
            if s.low is not None and s.high is not None and not isinstance(s.default, bool):
                out.append(pytest.param(node, s.name, _out_of_range(s), "is out of range",
                                        id=f"{node}-{s.name}-range"))
    return out


@pytest.fixture(scope="module")
def context():  # noqa: ANN201
    import rclpy

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


def _node_class(node: str):  # noqa: ANN202
    if node == "controller":
        from ssmr_control.ros.controller import ControllerNode
        return ControllerNode
    from ssmr_control.ros.fake_robot import FakeRobotNode
    return FakeRobotNode


@pytest.mark.parametrize("node, name, value, words", _cases())
def test_a_bad_start_up_value_is_refused_in_one_line(context, node, name, value, words):
    from ssmr_control.control.config import ConfigError

    with pytest.raises(ConfigError) as err:
        _node_class(node)(context=context, cli_args=["--ros-args", "-p", f"{name}:={value}"],
                          start_parameter_services=False, enable_rosout=False)
    line = str(err.value)
    spec = next(s for s in NODES[node] if s.name == name)
    assert "\n" not in line and line.startswith(f"{name} := "), line
    assert words in line and f"allowed: {spec.allowed()}" in line, line


@pytest.mark.parametrize("node, name, value", [
    ("controller", "k1", "fast"), ("controller", "control_rate", "5000.0"),
    ("fake_robot", "fault_seed", "1.5"), ("fake_robot", "lockstep", "maybe"),
])
def test_the_entry_point_prints_one_line_and_exits_2(node, name, value):
    # A process of its own, as `ros2 run` gives: in-process, another test's node of the same
    # name would add rcl's "Publisher already registered" warning to stderr.
    module = "controller" if node == "controller" else "fake_robot"
    p = subprocess.run([sys.executable, "-m", f"ssmr_control.ros.{module}", "--ros-args", "-p",
                        f"{name}:={value}"], capture_output=True, text=True, timeout=60)
    rc, out, err = p.returncode, p.stdout, p.stderr
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2, (out, err)
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith(f"{node}: invalid parameters: {name} := "), lines[0]


def test_every_parameter_is_covered():
    ids = {p.id for p in _cases()}
    for node, specs in NODES.items():
        for s in specs:
            assert f"{node}-{s.name}-type" in ids


@pytest.mark.parametrize("node, args, needle", [
    ("controller", ["v_max:=-1.0"], "v_max := -1.0 is out of range"),
    ("controller", ["use_stamped_cmd_vel:=foo"], "use_stamped_cmd_vel := 'foo' has the wrong type"),
    ("fake_robot", ["initial_pose:=[1.0,2.0]"], "initial_pose := [1.0, 2.0] has the wrong type"),
], ids=["controller-range", "controller-type", "fake_robot-list"])
def test_as_a_real_process_too(node, args, needle):
    cmd = [sys.executable, "-m", f"ssmr_control.ros.{node}", "--ros-args"]
    for a in args:
        cmd += ["-p", a]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert p.returncode == 2 and len(lines) == 1 and needle in lines[0], p.stderr


def test_integers_are_taken_for_floating_point_parameters(tmp_path):
    """``-p k1:=2``, ``chi: 2`` in a params file and ``initial_pose:=[1,2,0]`` start; at run
    time an integer is set as the float it means."""
    import rclpy
    from rclpy.parameter import Parameter

    from ssmr_control.ros.controller import ControllerNode
    from ssmr_control.ros.fake_robot import FakeRobotNode

    params = tmp_path / "p.yaml"
    params.write_text("controller:\n  ros__parameters:\n    chi: 2\n    v_max: 1\n")
    ctx = rclpy.Context()
    rclpy.init(args=["--ros-args", "-p", "k1:=2", "-p", "initial_pose:=[1,2,0]",
                     "--params-file", str(params)], context=ctx)
    try:
        ctl = ControllerNode(context=ctx)
        robot = FakeRobotNode(context=ctx)
        try:
            for name, want in (("k1", 2.0), ("chi", 2.0), ("v_max", 1.0)):
                value = ctl.get_parameter(name).value
                assert value == want and isinstance(value, float), (name, value)
            pose = robot.get_parameter("initial_pose").value
            assert list(pose) == [1.0, 2.0, 0.0] and all(isinstance(v, float) for v in pose)
            (res,) = ctl.set_parameters([Parameter("k_rho", value=3)])
            assert res.successful, res.reason
            value = ctl.get_parameter("k_rho").value
            assert value == 3.0 and isinstance(value, float)
            (bad,) = ctl.set_parameters([Parameter("k_rho", value="fast")])
            assert not bad.successful
        finally:
            ctl.destroy_node()
            robot.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
