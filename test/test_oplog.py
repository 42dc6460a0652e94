"""The operator's log (control/oplog.py) through the controller's own core, without DDS: a
completed mission logs its start, each way-point and its end, in order and once each; a failing
one logs the reason; no line per control step."""

from __future__ import annotations

import math
import re

from ssmr_control.control.closedloop import node_configs
from ssmr_control.control.step import ControllerCore
from ssmr_control.core.mission import Mission
from ssmr_control.core.transforms import Pose
from ssmr_control.io.mission import parse_mission

DT = 0.05


def _mission(points: list[tuple[float, float, float]], name: str = "line") -> Mission:
    return parse_mission({"name": name, "tolerance": 0.1, "goal_tolerance": 0.01,
                          "waypoints": [{"x": x, "y": y, "theta": t} for x, y, t in points]})


def _run(mission: Mission, robot, controller=None, t_max: float = 120.0):
    """Drive a unicycle with the core's commands (``robot(pose, v, w) -> pose``); the INFO
    lines and the number of control steps."""
    cfg, _ = node_configs({"use_imu_yaw": False, **(controller or {})})
    lines: list[tuple[str, str]] = []
    core = ControllerCore(cfg, mission_log=lambda level, msg: lines.append((level, msg)))
    core.set_mission(mission, 0.0)
    pose, v, w, steps = Pose(0.0, 0.0, 0.0), 0.0, 0.0, 0
    for k in range(int(t_max / DT)):
        t = k * DT
        out = core.on_odom(t, t, pose)
        if out is not None:
            v, w, steps = out.v, out.w, steps + 1
        if core.runner.state.value in ("succeeded", "failed"):
            break
        pose = robot(pose, v, w)
    return [m for level, m in lines if level == "info"], core, steps


def _obedient(pose: Pose, v: float, w: float) -> Pose:
    return Pose(pose.x + v * math.cos(pose.theta) * DT, pose.y + v * math.sin(pose.theta) * DT,
                pose.theta + w * DT)


def test_a_completed_mission_logs_start_each_waypoint_and_success_in_order():
    m = _mission([(0.5, 0.0, 0.0), (1.0, 0.0, 0.0), (1.5, 0.0, 0.0)])
    info, core, steps = _run(m, _obedient)
    assert core.runner.state.value == "succeeded"
    ours = [x for x in info if x.startswith("mission 'line'")]
    assert ours[0] == "mission 'line' started: 3 way-points"
    for i, line in enumerate(ours[1:4], start=1):
        got = re.fullmatch(rf"mission 'line': way-point {i} of 3 reached "
                           r"\(Sigma ([0-9.e-]+), ([0-9.]+) s\)", line)
        assert got, line
        tol = 0.1 if i < 3 else 0.01
        assert 0.0 <= float(got.group(1)) < tol           # Sigma to it when it was passed
    elapsed = [float(re.search(r", ([0-9.]+) s\)", x).group(1)) for x in ours[1:4]]
    assert elapsed == sorted(elapsed) and elapsed[0] > 0.0
    end = re.fullmatch(r"mission 'line' succeeded: 3 of 3 way-points, t_end ([0-9.]+) s", ours[4])
    assert end, ours
    assert float(end.group(1)) >= elapsed[-1]
    assert len(ours) == 5, ours          # nothing per step (there were hundreds of steps)
    assert steps > 50


def test_a_mission_stopped_by_the_progress_check_logs_failed_with_the_reason():
    # The robot turns on the spot whatever it is told: it moves, it never gets closer.
    m = _mission([(3.0, 0.0, 0.0)], name="far")

    def spinner(pose: Pose, v: float, w: float) -> Pose:
        return Pose(pose.x, pose.y, pose.theta + 0.5 * DT)

    info, core, _ = _run(m, spinner, {"progress_timeout": 5.0})
    assert core.runner.state.value == "failed"
    ours = [x for x in info if x.startswith("mission 'far'")]
    assert ours[0] == "mission 'far' started: 1 way-points"
    got = re.fullmatch(r"mission 'far' failed: (.+); t_end ([0-9.]+) s", ours[-1])
    assert got, ours
    assert got.group(1) == core.runner.reason and "no progress" in got.group(1)
    assert 5.0 <= float(got.group(2)) <= 15.0
    assert len(ours) == 2, ours


def test_replacing_pausing_and_stopping_are_logged():
    cfg, _ = node_configs({"use_imu_yaw": False})
    lines: list[str] = []
    core = ControllerCore(cfg, mission_log=lambda level, msg: lines.append(msg))
    core.set_mission(_mission([(3.0, 0.0, 0.0)], name="a"), 0.0)
    core.on_odom(0.0, 0.0, Pose(0.0, 0.0, 0.0))
    core.set_mission(_mission([(1.0, 1.0, 0.0)], name="b"), 2.0)
    assert lines[-2].startswith("mission 'a' replaced by 'b' (<memory>) after 0 of 1 way-points")
    assert lines[-1] == "mission 'b' started: 1 way-points"
    core.runner.pause()
    core.report(3.0)
    assert lines[-1] == "mission 'b' paused at way-point 1 of 1"
    core.runner.resume()
    core.report(4.0)
    assert lines[-1] == "mission 'b' resumed at way-point 1 of 1"
    core.runner.stop()
    core.report(5.0)
    assert lines[-1] == "mission 'b' stopped after 0 of 1 way-points, 3.0 s"
    n = len(lines)
    core.report(6.0)
    assert len(lines) == n        # nothing changed: nothing logged
