"""Loud failures and the geofence over real DDS.

Each failure of a robot that silently does not move is reported within 2 s of being
detectable, in the log, on /diagnostics and in ``~/status`` with a reason; a healthy run
reports none. The geofence rejects a mission with a way-point outside while the running one
goes on, and an odometry excursion stops the robot with a zero command.
"""

from __future__ import annotations

from pathlib import Path
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
import pytest

from ssmr_control.control.health import GRAPH_HOLD, GRAPH_PERIOD, STARTUP_GRACE

from rosutil import (
    RELIABLE,
    CmdWatch,
    Harness,
    OdomSource,
    StatusWatch,
    close_and_stop,
    qos,
    start_node,
    write_mission,
)

pytestmark = pytest.mark.dds

C = "/controller"
#: The bound of the requirement [s].
REPORT_WITHIN = 2.0


class Watch(StatusWatch):
    """The controller's status (:class:`StatusWatch`) and /diagnostics, each with its receipt
    time (monotonic)."""

    def __init__(self, h: Harness, node: str = C) -> None:
        super().__init__(h, f"{node}/status")
        self.diag: list[tuple[float, int, str]] = []
        self.node = node
        h.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, qos(RELIABLE))

    def _on_diag(self, m: DiagnosticArray) -> None:
        for st in m.status:
            if st.hardware_id == self.node:
                self.diag.append((time.monotonic(), st.level[0], st.message))

    def connected(self, h: Harness) -> bool:
        """The controller's status and /diagnostics publishers are on the harness's graph
        (so a report made from now on reaches the harness: /diagnostics is not latched)."""
        return h.node.count_publishers(f"{self.node}/status") > 0 and any(
            i.node_name == self.node.rsplit("/", 1)[-1]
            for i in h.node.get_publishers_info_by_topic("/diagnostics")
        )

    def first_finding(self, name: str) -> tuple[float, dict[str, Any]] | None:
        for t, s in self.timed():
            for f in s.get("health", []):
                if f["name"] == name:
                    return t, f
        return None

    def findings(self, since: int = 0) -> set[str]:
        """The names of the findings in the statuses from ``history[since]`` on."""
        return {f["name"] for s in self.history[since:] for f in s.get("health", [])}

    def first_diag(self, level: int, needle: str) -> float | None:
        return next((t for t, lv, msg in self.diag if lv == level and needle in msg), None)


def _settled_healthy(h: Harness, w: Watch) -> None:
    """Past the start-up grace, the controller reports nothing for a few graph checks.

    Discovery can take longer than the grace (a lost endpoint announcement is repeated after
    3 s), and the controller may then say "no odometry" for a moment at start-up; that is
    the healthy full mission's test (``test_a_healthy_mission_reports_nothing``, which starts
    the robot first). Here it only has to have cleared before the fault is made.
    """
    h.spin_for(STARTUP_GRACE + 0.5)
    assert h.spin_until(lambda: w.last.get("health") == [], 10.0), w.last["health"]
    n = len(w.history)
    h.spin_for(GRAPH_HOLD + 2 * GRAPH_PERIOD)
    assert w.findings(n) == set(), w.history[n:]


def _start(tmp: Path, params: list[str], name: str = "controller", ros_args=()) -> Any:
    return start_node(name, params, tmp / f"{name}.log", ros_args)


def _log(tmp: Path, name: str = "controller") -> str:
    return (tmp / f"{name}.log").read_text(errors="replace")


def _assert_reported(
    h: Harness,
    w: Watch,
    tmp: Path,
    name: str,
    level: int,
    t_detectable: float,
    needles: tuple[str, ...],
) -> dict[str, Any]:
    """The finding is in ~/status and /diagnostics within REPORT_WITHIN of ``t_detectable``
    (the first report that names everything in ``needles``)."""

    def named() -> tuple[float, dict[str, Any]] | None:
        for t, s in w.timed():
            if t < t_detectable:     # a report from before the fault is not its report
                continue
            for f in s.get("health", []):
                if f["name"] == name and all(n in f["reason"] for n in needles):
                    return t, f
        return None

    h.spin_until(
        lambda: named() is not None, t_detectable + REPORT_WITHIN + 3.0 - time.monotonic()
    )
    got = named()
    assert got is not None, (w.last, _log(tmp))
    t_status, finding = got
    assert finding["level"] == {1: "WARN", 2: "ERROR"}[level]
    for n in needles:
        assert n in finding["reason"], finding["reason"]
    assert t_status - t_detectable <= REPORT_WITHIN, t_status - t_detectable
    h.spin_until(lambda: w.first_diag(level, finding["reason"][:40]) is not None, 3.0)
    t_diag = w.first_diag(level, finding["reason"][:40])
    assert t_diag is not None, (finding, w.diag[-3:])
    assert t_diag - t_detectable <= REPORT_WITHIN, t_diag - t_detectable
    return finding


# -- type mismatch --------------------------------------------------------------------------------
def test_type_mismatch_is_an_error_within_2_s_and_then_no_motion_fails_the_mission(tmp_path):
    """fake_robot subscribes Twist, the controller publishes TwistStamped: the robot never
    moves. The mismatch is reported, and after stall_timeout the mission fails."""
    mission = write_mission(tmp_path / "m.yaml", [(1.0, 0.0, 0.0)], name="m")
    robot = _start(tmp_path, ["use_stamped_cmd_vel:=false"], "fake_robot")
    ctl = _start(tmp_path, [f"mission_file:={mission}", "stall_timeout:=3.0"])
    h = Harness("test_mismatch")
    try:
        w = Watch(h)

        def mismatched_on_graph() -> bool:
            infos = h.node.get_subscriptions_info_by_topic("/cmd_vel")
            pubs = h.node.get_publishers_info_by_topic("/cmd_vel")
            return any(i.topic_type == "geometry_msgs/msg/Twist" for i in infos) and any(
                i.node_name == "controller" for i in pubs
            )

        assert h.spin_until(lambda: mismatched_on_graph() and w.connected(h), 20.0), _log(tmp_path)
        t_detectable = time.monotonic()
        f = _assert_reported(
            h,
            w,
            tmp_path,
            "type_mismatch",
            2,
            t_detectable,
            ("/cmd_vel", "/fake_robot", "geometry_msgs/msg/Twist", "use_stamped_cmd_vel:=false"),
        )
        # The robot cannot move: no motion after stall_timeout, mission failed with the reason.
        assert h.spin_until(lambda: w.last.get("state") == "failed", 10.0), w.last
        assert "no motion" in w.last["reason"]
        assert {"type_mismatch", "no_motion"} <= {x["name"] for x in w.last["health"]}
    finally:
        close_and_stop(h, ctl, robot)
    log = _log(tmp_path)
    assert "[ERROR]" in log and "[type_mismatch]" in log and f["reason"][:60] in log
    assert "[no_motion]" in log


# -- no subscriber --------------------------------------------------------------------------------
def test_no_subscriber_while_running_is_a_warning_within_2_s_and_clears(tmp_path):
    """The only subscriber of /cmd_vel (the test) leaves while the mission runs."""
    mission = write_mission(tmp_path / "m.yaml", [(3.0, 0.0, 0.0)], name="m")
    ctl = _start(tmp_path, [f"mission_file:={mission}", "stall_timeout:=0.0"])
    h = Harness("test_nosub")
    try:
        w = Watch(h)
        OdomSource(h, (0.0, 0.0, 0.0))
        sub = CmdWatch(h)
        assert h.spin_until(
            lambda: w.last.get("state") == "running" and w.connected(h) and len(sub.samples) > 0,
            20.0,
        ), _log(tmp_path)
        _settled_healthy(h, w)
        for s in list(h.node.subscriptions):
            if s.topic_name == "/cmd_vel":
                h.node.destroy_subscription(s)
        t_detectable = time.monotonic()
        _assert_reported(
            h, w, tmp_path, "no_subscriber", 1, t_detectable, ("/cmd_vel", "no subscriber")
        )
        assert w.last["state"] == "running"  # a warning: the mission goes on
        CmdWatch(h)  # a subscriber appears
        assert h.spin_until(
            lambda: "no_subscriber" not in {f["name"] for f in w.last["health"]},
            REPORT_WITHIN + 1.0,
        ), w.last
    finally:
        close_and_stop(h, ctl)
    assert "[WARN]" in _log(tmp_path) and "[no_subscriber] cleared" in _log(tmp_path)


# -- no odometry ----------------------------------------------------------------------------------
def test_no_odometry_at_start_names_the_topic_waited_on_and_the_one_that_exists(tmp_path):
    """The robot runs in namespace /robot1, the controller in the root: /odom has no publisher,
    /robot1/odom exists. At start-up an absence is reported once discovery had its chance
    (STARTUP_GRACE), within 2 s of that."""
    mission = write_mission(tmp_path / "m.yaml", [(1.0, 0.0, 0.0)], name="m")
    robot = _start(tmp_path, [], "fake_robot", ros_args=["-r", "__ns:=/robot1"])
    h = Harness("test_noodom")
    w = Watch(h)
    assert h.spin_until(lambda: "/robot1/odom" in dict(h.node.get_topic_names_and_types()), 20.0)
    ctl = _start(tmp_path, [f"mission_file:={mission}"])
    try:
        # Detectable once the controller is on the graph (discovered, as it discovers others).
        assert h.spin_until(
            lambda: w.connected(h) and h.node.count_subscribers("/odom") > 0, 20.0
        ), _log(tmp_path)
        t_detectable = time.monotonic() + STARTUP_GRACE
        _assert_reported(
            h,
            w,
            tmp_path,
            "no_odometry",
            1,
            t_detectable,
            ("on /odom, the topic this controller waits on", "/robot1/odom"),
        )
        assert w.findings() <= {"no_odometry", "no_subscriber"}  # /cmd_vel has none either
    finally:
        close_and_stop(h, ctl, robot)
    assert "[WARN]" in _log(tmp_path) and "[no_odometry]" in _log(tmp_path)


def test_odometry_that_goes_away_is_reported_within_2_s(tmp_path):
    """The mission runs on the test's /odom; a robot in /robot1 publishes /robot1/odom. The
    test's publisher leaves the graph: the warning names /odom and /robot1/odom."""
    mission = write_mission(tmp_path / "m.yaml", [(3.0, 0.0, 0.0)], name="m")
    robot = _start(tmp_path, [], "fake_robot", ros_args=["-r", "__ns:=/robot1"])
    ctl = _start(tmp_path, [f"mission_file:={mission}", "stall_timeout:=0.0"])
    h = Harness("test_odom_lost")
    try:
        w = Watch(h)
        CmdWatch(h)
        src = OdomSource(h, (0.0, 0.0, 0.0))
        assert h.spin_until(lambda: w.last.get("state") == "running" and w.connected(h), 20.0), (
            _log(tmp_path)
        )
        _settled_healthy(h, w)
        src.enabled = False
        h.node.destroy_publisher(src.pub)
        t_detectable = time.monotonic()
        _assert_reported(
            h,
            w,
            tmp_path,
            "no_odometry",
            1,
            t_detectable,
            ("on /odom, the topic this controller waits on", "/robot1/odom"),
        )
    finally:
        close_and_stop(h, ctl, robot)


# -- no motion ------------------------------------------------------------------------------------
def test_no_motion_stops_and_fails_the_mission_within_2_s_of_stall_timeout(tmp_path):
    """The test is a robot with its motors off: it takes the commands, its odometry stays."""
    mission = write_mission(tmp_path / "m.yaml", [(3.0, 0.0, 0.0)], name="m")
    ctl = _start(tmp_path, [f"mission_file:={mission}", "stall_timeout:=2.0"])
    h = Harness("test_nomotion")
    try:
        w = Watch(h)
        cmd = CmdWatch(h)
        OdomSource(h, (0.0, 0.0, 0.0))
        assert h.spin_until(lambda: any(abs(v) > 0.01 for _, v, _ in cmd.samples), 20.0), _log(
            tmp_path
        )
        t_first = next(t for t, v, _ in cmd.samples if abs(v) > 0.01)
        # Detectable 2 s (stall_timeout) after the first command of motion.
        _assert_reported(
            h, w, tmp_path, "no_motion", 2, t_first + 2.0, ("no motion", "stall_timeout 2 s")
        )
        h.spin_for(0.5)
        t_fail = next(t for t, s in w.timed() if s.get("state") == "failed")
        assert t_fail >= t_first + 2.0 - 0.2  # not before stall_timeout
        assert "no motion" in w.last["reason"]
        after = cmd.since(t_fail + 0.2)
        assert cmd.samples[-1][1:] == (0.0, 0.0) and all(
            v == 0.0 and r == 0.0 for _, v, r in after
        )
    finally:
        close_and_stop(h, ctl)


# -- the healthy case -----------------------------------------------------------------------------
def test_a_healthy_mission_reports_nothing(tmp_path):
    mission = write_mission(
        tmp_path / "m.yaml",
        [(0.0, 0.0, 0.0), (0.6, 0.2, 0.3)],
        tolerance=0.1,
        goal_tolerance=0.01,
        name="short",
    )
    robot = _start(tmp_path, [], "fake_robot")
    h = Harness("test_healthy")
    w = Watch(h)
    # As on a robot, the driver is up before the controller starts (started together, the
    # controller may say "no odometry" until the robot is discovered).
    assert h.spin_until(lambda: "/odom" in dict(h.node.get_topic_names_and_types()), 20.0)
    ctl = _start(tmp_path, [f"mission_file:={mission}"])
    try:
        assert h.spin_until(lambda: w.last.get("state") == "succeeded", 60.0), (
            w.last,
            _log(tmp_path),
        )
        h.spin_for(1.5)  # a few more graph checks and a /diagnostics
    finally:
        close_and_stop(h, ctl, robot)
    assert w.findings() == set()
    assert all(lv == 0 for _, lv, _ in w.diag), w.diag
    log = _log(tmp_path)
    assert "[WARN]" not in log and "[ERROR]" not in log, log


# -- geofence -------------------------------------------------------------------------------------
FENCE = [
    "geofence_enabled:=true",
    "geofence_x_min:=-1.0",
    "geofence_x_max:=4.0",
    "geofence_y_min:=-1.0",
    "geofence_y_max:=1.0",
    "geofence_margin:=0.2",
]


def _path(points: list[tuple[float, float]]) -> PathMsg:
    msg = PathMsg()
    msg.header.frame_id = "odom"
    for x, y in points:
        ps = PoseStamped()
        ps.header.frame_id = "odom"
        ps.pose.position.x, ps.pose.position.y = x, y
        ps.pose.orientation.w = 1.0
        msg.poses.append(ps)
    return msg


def test_a_fenced_plan_is_rejected_while_the_running_mission_goes_on(tmp_path):
    mission = write_mission(tmp_path / "m.yaml", [(3.0, 0.0, 0.0)], name="inside")
    ctl = _start(tmp_path, [f"mission_file:={mission}", "stall_timeout:=0.0", *FENCE])
    h = Harness("test_fence_plan")
    try:
        w = Watch(h)
        cmd = CmdWatch(h)
        OdomSource(h, (0.0, 0.0, 0.0))
        pub = h.node.create_publisher(PathMsg, f"{C}/waypoints", qos(RELIABLE))
        assert h.spin_until(
            lambda: w.last.get("state") == "running" and pub.get_subscription_count() > 0, 20.0
        ), _log(tmp_path)
        pub.publish(_path([(1.0, 0.0), (2.0, 0.5), (2.5, 1.5), (3.0, 0.0)]))
        assert h.spin_until(lambda: "rejected" in w.last.get("reason", ""), 5.0), w.last
        reason = w.last["reason"]
        assert "waypoint 2 at (x=2.5, y=1.5)" in reason and "geofence" in reason
        assert (
            w.last["mission"] == "inside" and w.last["state"] == "running" and w.last["total"] == 1
        )
        t0 = time.monotonic()
        assert h.spin_until(lambda: any(abs(v) > 0.01 for _, v, _ in cmd.since(t0)), 3.0)
        # an inside plan is accepted
        pub.publish(_path([(1.0, 0.0), (2.0, 0.5)]))
        assert h.spin_until(lambda: w.last.get("total") == 2, 5.0), w.last
    finally:
        close_and_stop(h, ctl)


def test_a_fenced_mission_file_is_rejected_at_start(tmp_path):
    mission = write_mission(tmp_path / "m.yaml", [(1.0, 0.0, 0.0), (5.0, 0.0, 0.0)], name="out")
    ctl = _start(tmp_path, [f"mission_file:={mission}", *FENCE])
    h = Harness("test_fence_file")
    try:
        w = Watch(h)
        assert h.spin_until(lambda: bool(w.history), 20.0), _log(tmp_path)
        assert w.last["mission"] is None and w.last["state"] == "idle"
        assert (
            "mission_file rejected" in w.last["reason"]
            and "waypoint 1 at (x=5, y=0)" in w.last["reason"]
        )
    finally:
        close_and_stop(h, ctl)


def test_an_odometry_excursion_stops_the_robot_with_a_zero_command(tmp_path):
    mission = write_mission(tmp_path / "m.yaml", [(3.0, 0.0, 0.0)], name="inside")
    ctl = _start(tmp_path, [f"mission_file:={mission}", "stall_timeout:=0.0", *FENCE])
    h = Harness("test_fence_excursion")
    try:
        w = Watch(h)
        cmd = CmdWatch(h)
        src = OdomSource(h, (0.0, 0.0, 0.0))
        assert h.spin_until(lambda: any(abs(v) > 0.01 for _, v, _ in cmd.samples), 20.0), _log(
            tmp_path
        )
        src.pose = (0.0, 1.15, 0.0)  # outside, within the margin: goes on
        h.spin_for(0.5)
        assert w.last["state"] == "running"
        src.pose = (0.0, 1.3, 0.0)  # 0.3 m out: beyond the 0.2 m margin
        t_out = time.monotonic()
        assert h.spin_until(lambda: w.last.get("state") == "failed", 2.0), w.last
        assert "geofence excursion" in w.last["reason"]
        assert h.spin_until(
            lambda: bool(cmd.since(t_out)) and cmd.samples[-1][1:] == (0.0, 0.0), 1.0
        )
        t_zero = next(t for t, v, r in cmd.since(t_out) if v == 0.0 and r == 0.0)
        h.spin_for(0.5)
        assert all(v == 0.0 and r == 0.0 for _, v, r in cmd.since(t_zero))
        assert w.first_diag(2, "geofence excursion") is not None or h.spin_until(
            lambda: w.first_diag(2, "geofence excursion") is not None, 2.0
        )
    finally:
        close_and_stop(h, ctl)
