"""The controller as a ROS user drives it, over real DDS with the kinematic fake robot:
``goal_pose`` (RViz's 2D Goal Pose), the lifecycle services, the markers for a late viewer.

Two pairs of nodes: in the root namespace a controller with no mission (goals only), and in
``/lc`` one started with ``auto_activate:=false`` and driven through ``~/change_state``.
"""

from __future__ import annotations

import math
import time

from geometry_msgs.msg import PoseStamped
from lifecycle_msgs.msg import State as LState
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetAvailableStates, GetAvailableTransitions, GetState
from nav_msgs.msg import Odometry
import pytest
from rcl_interfaces.msg import Log

from rosutil import (
    BEST_EFFORT,
    RELIABLE,
    CmdWatch,
    Harness,
    StatusWatch,
    close_and_stop,
    qos,
    start_node,
    write_mission,
)

pytestmark = pytest.mark.dds

GOAL_TOL = 0.01      # [-] Sigma at the goal (controller parameter)
LC = "/lc"


class Odom:
    """The fake robot's odometry: the latest pose and its receipt time (monotonic)."""

    def __init__(self, h: Harness, topic: str) -> None:
        self.samples: list[tuple[float, float, float, float]] = []
        h.node.create_subscription(Odometry, topic, self._on, qos(BEST_EFFORT))

    def _on(self, m: Odometry) -> None:
        p, q = m.pose.pose.position, m.pose.pose.orientation
        self.samples.append((time.monotonic(), p.x, p.y, 2.0 * math.atan2(q.z, q.w)))

    @property
    def pose(self) -> tuple[float, float, float]:
        return self.samples[-1][1:]

    def since(self, t: float) -> list[tuple[float, float, float, float]]:
        return [s for s in self.samples if s[0] >= t]


def _goal(x: float, y: float, theta: float, frame: str = "odom") -> PoseStamped:
    g = PoseStamped()
    g.header.frame_id = frame
    g.pose.position.x, g.pose.position.y = x, y
    g.pose.orientation.z, g.pose.orientation.w = math.sin(theta / 2.0), math.cos(theta / 2.0)
    return g


def _angle(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


@pytest.fixture(scope="module")
def goal(tmp_path_factory):
    d = tmp_path_factory.mktemp("goal")
    robot = start_node("fake_robot", [], d / "fake_robot.log")
    ctl = start_node("controller", [f"goal_tolerance:={GOAL_TOL}", "resume:=false"], d / "controller.log")
    h = Harness("test_goal")
    logs: list[Log] = []
    h.node.create_subscription(Log, "/rosout", logs.append, qos(RELIABLE))
    st, odom = StatusWatch(h), Odom(h, "/odom")
    pub = h.node.create_publisher(PoseStamped, "/goal_pose", qos(RELIABLE))
    try:
        assert h.spin_until(lambda: bool(st.last) and bool(odom.samples) and pub.get_subscription_count() >= 1,
                            30.0), (d / "controller.log").read_text()
        yield {"h": h, "st": st, "odom": odom, "pub": pub, "logs": logs, "dir": d}
    finally:
        assert close_and_stop(h, ctl, robot) == [0, 0]


def _controller_logs(logs: list[Log], since: int = 0) -> list[Log]:
    return [m for m in logs[since:] if m.name == "controller"]


def test_a_goal_in_another_frame_is_refused_with_a_warning_and_the_robot_stays(goal):
    h, st, odom, pub, logs = goal["h"], goal["st"], goal["odom"], goal["pub"], goal["logs"]
    rejected = st.last["counters"]["missions_rejected"]
    n_logs = len(logs)
    x0, y0, _ = odom.pose
    t0 = time.monotonic()
    pub.publish(_goal(1.0, 0.5, 0.0, frame="map"))
    assert h.spin_until(lambda: st.last["counters"]["missions_rejected"] == rejected + 1, 5.0), st.last
    assert st.last["reason"] == ("goal_pose rejected: goal_pose: header.frame_id is 'map', expected 'odom' "
                                 "(or empty)")
    assert st.last["mission"] is None and st.last["state"] == "idle"
    assert h.spin_until(lambda: any("goal_pose rejected" in m.msg for m in _controller_logs(logs, n_logs)), 3.0)
    line = next(m for m in _controller_logs(logs, n_logs) if "goal_pose rejected" in m.msg)
    assert line.level == Log.WARN and "'map'" in line.msg and "'odom'" in line.msg
    h.spin_for(1.5)
    assert all(math.hypot(x - x0, y - y0) < 1e-3 for _, x, y, _ in odom.since(t0)), "the robot moved"


def test_a_goal_drives_the_robot_to_it_and_markers_reach_a_late_viewer(goal):
    from visualization_msgs.msg import MarkerArray

    h, st, odom, pub, logs = goal["h"], goal["st"], goal["odom"], goal["pub"], goal["logs"]
    n_logs = len(logs)
    gx, gy, gth = 0.5, 0.25, 0.6
    pub.publish(_goal(gx, gy, gth))
    assert h.spin_until(lambda: st.last.get("mission") == "goal_pose" and st.last["total"] == 1, 5.0), st.last
    assert h.spin_until(lambda: st.last.get("state") == "succeeded", 60.0), st.last
    h.spin_for(0.5)
    x, y, th = odom.pose
    assert math.hypot(x - gx, y - gy) < 2 * GOAL_TOL and abs(_angle(th - gth)) < 2 * GOAL_TOL, (x, y, th)
    msgs = [m.msg for m in _controller_logs(logs, n_logs)]
    assert any(m == "mission 'goal_pose' started: 1 way-points" for m in msgs), msgs
    assert any(m.startswith("mission 'goal_pose' succeeded: 1 of 1 way-points, t_end") for m in msgs), msgs
    # A viewer that joins now (volatile, as RViz subscribes) gets the markers without a target
    # change: they are sent again every second.
    markers: list[MarkerArray] = []
    h.node.create_subscription(MarkerArray, "/controller/markers", markers.append, qos(RELIABLE))
    assert h.spin_until(lambda: bool(markers), 2.5), "no markers for a late volatile subscriber"
    arrows = [m for m in markers[-1].markers if m.ns == "waypoints"]
    assert len(arrows) == 1 and abs(arrows[0].pose.position.x - gx) < 1e-9


def test_a_second_goal_replaces_the_first_and_the_robot_ends_at_the_second(goal):
    h, st, odom, pub, logs = goal["h"], goal["st"], goal["odom"], goal["pub"], goal["logs"]
    n_logs = len(logs)
    x0, y0, _ = odom.pose
    first, second = (x0 + 1.5, y0, 0.0), (x0, y0 - 0.3, -0.5)
    accepted = st.last["counters"]["missions_accepted"]
    pub.publish(_goal(*first))
    assert h.spin_until(lambda: st.last["counters"]["missions_accepted"] == accepted + 1
                        and st.last["state"] == "running", 5.0), st.last
    t0 = time.monotonic()
    assert h.spin_until(lambda: any(math.hypot(x - x0, y - y0) > 0.05 for _, x, y, _ in odom.since(t0)), 10.0)
    pub.publish(_goal(*second))
    assert h.spin_until(lambda: st.last["counters"]["missions_accepted"] == accepted + 2, 5.0), st.last
    assert h.spin_until(lambda: st.last.get("state") == "succeeded", 60.0), st.last
    h.spin_for(0.5)
    x, y, th = odom.pose
    assert math.hypot(x - second[0], y - second[1]) < 2 * GOAL_TOL, (x, y)
    assert abs(_angle(th - second[2])) < 2 * GOAL_TOL, th
    msgs = [m.msg for m in _controller_logs(logs, n_logs)]
    replaced = [m for m in msgs if m.startswith("mission 'goal_pose' replaced by 'goal_pose' (goal_pose)")]
    assert len(replaced) == 1, msgs


# -- lifecycle -------------------------------------------------------------------------------

def _state(h: Harness) -> tuple[int, str]:
    s = h.call(GetState, f"{LC}/controller/get_state", GetState.Request()).current_state
    return s.id, s.label


def _change(h: Harness, transition: int) -> bool:
    req = ChangeState.Request()
    req.transition.id = transition
    return bool(h.call(ChangeState, f"{LC}/controller/change_state", req).success)


def test_lifecycle_states_gate_the_commands_and_activation_resumes_the_mission(tmp_path):
    mission = write_mission(tmp_path / "line.yaml", [(0.4, 0.0, 0.0), (0.8, 0.0, 0.0)],
                            goal_tolerance=GOAL_TOL, name="line")
    ns = ["-r", f"__ns:={LC}"]
    robot = start_node("fake_robot", [], tmp_path / "fake_robot.log", ros_args=ns)
    ctl = start_node("controller", [f"mission_file:={mission}", "auto_activate:=false", "resume:=false"],
                     tmp_path / "controller.log", ros_args=ns)
    h = Harness("test_lifecycle")
    try:
        st, cmd = StatusWatch(h, f"{LC}/controller/status"), CmdWatch(h, topic=f"{LC}/cmd_vel")
        odom = Odom(h, f"{LC}/odom")
        assert h.spin_until(lambda: bool(st.last) and len(odom.samples) > 5, 30.0), \
            (tmp_path / "controller.log").read_text()
        assert _state(h) == (LState.PRIMARY_STATE_UNCONFIGURED, "unconfigured")
        assert st.last["lifecycle"] == "unconfigured" and st.last["mission"] is None
        states = h.call(GetAvailableStates, f"{LC}/controller/get_available_states",
                        GetAvailableStates.Request()).available_states
        assert {"unconfigured", "inactive", "active", "finalized"} <= {s.label for s in states}
        transitions = h.call(GetAvailableTransitions, f"{LC}/controller/get_available_transitions",
                             GetAvailableTransitions.Request()).available_transitions
        assert "configure" in {t.transition.label for t in transitions}

        # configure -> inactive: the mission is loaded, odometry flows, nothing moves
        assert _change(h, Transition.TRANSITION_CONFIGURE)
        assert _state(h) == (LState.PRIMARY_STATE_INACTIVE, "inactive")
        assert h.spin_until(lambda: st.last.get("mission") == "line" and st.last["lifecycle"] == "inactive", 5.0)
        t0 = time.monotonic()
        h.spin_for(1.5)
        assert len(odom.since(t0)) > 10
        assert all((v, w) == (0.0, 0.0) for _, v, w in cmd.samples), "motion commanded while inactive"
        x0 = odom.pose[0]
        assert abs(x0) < 1e-3

        # activate -> active: the robot moves and the mission proceeds
        assert _change(h, Transition.TRANSITION_ACTIVATE)
        assert _state(h) == (LState.PRIMARY_STATE_ACTIVE, "active")
        assert h.spin_until(lambda: odom.pose[0] > 0.1, 20.0), (odom.pose, st.last)

        # deactivate: exactly one zero, then nothing while odometry flows
        t1 = time.monotonic()
        assert _change(h, Transition.TRANSITION_DEACTIVATE)
        assert _state(h) == (LState.PRIMARY_STATE_INACTIVE, "inactive")
        h.spin_for(1.5)
        after = [(v, w) for _, v, w in cmd.since(t1)]
        zeros = [i for i, c in enumerate(after) if c == (0.0, 0.0)]
        assert len(zeros) == 1 and zeros[0] == len(after) - 1, after   # in-flight motion, then one zero
        assert len(odom.since(t1 + 1.0)) > 5
        x1 = odom.pose[0]
        assert 0.1 < x1 < 0.8

        # activate again: the mission goes on to its end
        assert _change(h, Transition.TRANSITION_ACTIVATE)
        assert h.spin_until(lambda: st.last.get("state") == "succeeded", 60.0), st.last
        h.spin_for(0.5)
        x, y, _ = odom.pose
        assert math.hypot(x - 0.8, y) < 2 * GOAL_TOL, (x, y)
        assert st.last["reached"] == 2
    finally:
        assert close_and_stop(h, ctl, robot) == [0, 0]
