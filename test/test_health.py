"""Loud-failure detectors: each condition gives its finding in time, with the level and a reason
that names the cause; healthy input (including a whole paper mission on a TurtleBot3-like
plant) gives none."""

from __future__ import annotations

from dataclasses import dataclass
import math

from conftest import MISSIONS
import numpy as np
import pytest

from ssmr_control.control.config import NODE_TERMINAL_RADIUS
from ssmr_control.control.health import (
    GRAPH_HOLD,
    GRAPH_PERIOD,
    ODOMETRY,
    STARTUP_GRACE,
    TWIST,
    TWIST_STAMPED,
    Finding,
    GraphHealth,
    HealthBoard,
    Level,
    MotionWatch,
    ProgressWatch,
    no_odometry,
    no_subscriber,
    type_mismatch,
)
from ssmr_control.core.follower import FollowerStatus, WaypointFollower
from ssmr_control.core.laws import make_law
from ssmr_control.core.params import ControlParams
from ssmr_control.core.transforms import Pose
from ssmr_control.io.mission import load_mission
from ssmr_control.sim.plant import Quantize, SkidSteerPlant, WheelSpeedLimit

ROBOT = ("/fake_robot", TWIST_STAMPED)
REPORT_WITHIN = 2.0     # [s]
TOPICS_OK = [("/odom", [ODOMETRY]), ("/cmd_vel", [TWIST_STAMPED])]


# -- type mismatch --------------------------------------------------------------------------------
def test_type_mismatch_names_node_types_and_fix() -> None:
    f = type_mismatch("/cmd_vel", TWIST_STAMPED, [("/turtlebot3_node", TWIST)])
    assert f is not None and f.level is Level.ERROR and f.name == "type_mismatch"
    for needle in ("/cmd_vel", "/turtlebot3_node", TWIST, TWIST_STAMPED,
                   "use_stamped_cmd_vel:=false"):
        assert needle in f.reason
    g = type_mismatch("/cmd_vel", TWIST, [("/fake_robot", TWIST_STAMPED)])
    assert g is not None and "use_stamped_cmd_vel:=true" in g.reason


def test_matching_types_are_no_mismatch() -> None:
    assert type_mismatch("/cmd_vel", TWIST_STAMPED, [ROBOT, ("/recorder", TWIST_STAMPED)]) is None
    assert type_mismatch("/cmd_vel", TWIST_STAMPED, []) is None


def test_one_mismatched_subscriber_among_matching_ones_is_reported() -> None:
    f = type_mismatch("/cmd_vel", TWIST_STAMPED, [ROBOT, ("/old_driver", TWIST)])
    assert f is not None and "/old_driver" in f.reason and "/fake_robot" not in f.reason


# -- no subscriber --------------------------------------------------------------------------------
def test_no_subscriber_only_while_a_mission_runs() -> None:
    assert no_subscriber("/cmd_vel", [], mission_running=False) is None
    f = no_subscriber("/r1/cmd_vel", [], mission_running=True)
    assert f is not None and f.level is Level.WARN and "/r1/cmd_vel" in f.reason
    # a subscriber of the wrong type is a type mismatch, not a missing subscriber
    assert no_subscriber("/cmd_vel", [("/tb3", TWIST)], mission_running=True) is None


# -- no odometry ----------------------------------------------------------------------------------
def test_no_odometry_names_the_resolved_topic_and_the_ones_that_exist() -> None:
    topics = [("/robot1/odom", [ODOMETRY]), ("/robot1/cmd_vel", [TWIST_STAMPED]),
              ("/other/odometry/filtered", [ODOMETRY]), ("/chatter", ["std_msgs/msg/String"])]
    f = no_odometry("/odom", [], topics)
    assert f is not None and f.level is Level.WARN and f.name == "no_odometry"
    assert "/odom, the topic this controller waits on" in f.reason
    assert "/robot1/odom" in f.reason and "/other/odometry/filtered" in f.reason
    assert "/chatter" not in f.reason and "remap odom:=" in f.reason


def test_no_odometry_when_the_graph_has_none_at_all() -> None:
    f = no_odometry("/odom", [], [("/chatter", ["std_msgs/msg/String"])])
    assert f is not None and "no odometry topic exists" in f.reason


def test_a_publisher_of_another_type_is_no_odometry() -> None:
    f = no_odometry("/odom", [("/bridge", "geometry_msgs/msg/PoseStamped")],
                    [("/odom", ["geometry_msgs/msg/PoseStamped"])])
    assert f is not None and "/bridge" in f.reason and "PoseStamped" in f.reason


def test_an_odometry_publisher_is_healthy() -> None:
    assert no_odometry("/odom", [("/fake_robot", ODOMETRY)], TOPICS_OK) is None


# -- graph timing ---------------------------------------------------------------------------------
def _graph(g: GraphHealth, t: float, *, subs=(ROBOT,), running=True,
           pubs=(("/fake_robot", ODOMETRY),)) -> list[Finding]:
    return g.update(t, cmd_topic="/cmd_vel", cmd_type=TWIST_STAMPED, cmd_subscriptions=list(subs),
                    mission_running=running, odom_topic="/odom", odom_publishers=list(pubs),
                    topics=TOPICS_OK)


def _first_report(cond: dict, name: str, onset: float = 5.0, t_end: float = 12.0) -> float | None:
    """Poll every GRAPH_PERIOD; healthy before ``onset``, ``cond`` from then on."""
    g = GraphHealth()
    t = 0.0
    while t < t_end:
        found = _graph(g, t, **(cond if t >= onset else {}))
        if t < onset:
            assert found == [], (t, found)
        elif any(f.name == name for f in found):
            return t - onset
        t += GRAPH_PERIOD
    return None


@pytest.mark.parametrize("name, cond", [
    ("type_mismatch", {"subs": [("/tb3", TWIST)]}),
    ("no_subscriber", {"subs": []}),
    ("no_odometry", {"pubs": []}),
])
def test_each_graph_finding_is_reported_within_2_s(name: str, cond: dict) -> None:
    delay = _first_report(cond, name)
    assert delay is not None and delay <= REPORT_WITHIN
    assert GRAPH_HOLD + GRAPH_PERIOD <= REPORT_WITHIN


def _jittered(k: int, jitter: float) -> float:
    """Look k of a timer: two looks late by ``jitter``, two early, and so on (so a first
    sighting taken late meets, two looks on, a look taken early)."""
    return k * GRAPH_PERIOD + (jitter if (k // 2) % 2 == 0 else -jitter)


@pytest.mark.parametrize("jitter", [0.0, 0.01, 0.1, 0.12])
def test_timer_jitter_does_not_push_a_report_a_period_later(jitter: float) -> None:
    """For every onset phase, a condition is still reported at most GRAPH_HOLD + GRAPH_PERIOD
    (plus the jitter) after it became true, and a gap of two looks still is not reported."""
    worst = 0.0
    for phase in np.linspace(0.0, GRAPH_PERIOD, 11)[:-1]:
        g = GraphHealth(grace=0.0)
        onset, first, k = 2.0 + phase, None, 0
        while first is None and k < 40:
            t = _jittered(k, jitter)
            if any(f.name == "no_odometry" for f in _graph(g, t, pubs=[] if t >= onset
                                                             else [("/r", ODOMETRY)])):
                first = t
            k += 1
        assert first is not None
        worst = max(worst, first - onset)
    assert worst <= GRAPH_HOLD + GRAPH_PERIOD + jitter + 1e-9, worst
    for gap in ((4, 5), (5, 6), (6, 7), (7, 8)):      # every alignment with the jitter
        g = GraphHealth(grace=0.0)
        for k in range(20):
            pubs = [] if k in gap else [("/r", ODOMETRY)]
            assert _graph(g, _jittered(k, jitter), pubs=pubs) == [], (gap, k)


def test_a_short_discovery_gap_is_not_reported() -> None:
    """The robot's endpoints show up a moment after the controller's (the hold alone)."""
    g = GraphHealth(grace=0.0)
    seen = []
    for k in range(40):
        t = k * GRAPH_PERIOD
        early = t < GRAPH_HOLD - 1e-9
        seen += _graph(g, t, subs=[] if early else [ROBOT],
                       pubs=[] if early else [("/r", ODOMETRY)])
    assert seen == []


@pytest.mark.parametrize("name, cond", [
    ("no_subscriber", {"subs": []}),
    ("no_odometry", {"pubs": []}),
])
def test_an_absence_from_the_start_waits_for_the_startup_grace(name: str, cond: dict) -> None:
    """Discovery may take seconds: an absence at start-up is reported once the grace is over
    (and within 2 s of its end), never during it."""
    g = GraphHealth()
    t, first = 0.0, None
    while t < 10.0 and first is None:
        if any(f.name == name for f in _graph(g, t, **cond)):
            first = t
        t += GRAPH_PERIOD
    assert first is not None and STARTUP_GRACE <= first <= STARTUP_GRACE + REPORT_WITHIN


def test_a_type_mismatch_is_reported_during_the_grace() -> None:
    g = GraphHealth()
    assert [f.name for f in _graph(g, 0.0, subs=[("/tb3", TWIST)])] == ["type_mismatch"]


def test_a_condition_that_clears_restarts_its_hold() -> None:
    g = GraphHealth(grace=0.0)
    assert _graph(g, 0.0, subs=[]) == []
    assert _graph(g, 0.9, subs=[ROBOT]) == []
    assert _graph(g, 1.2, subs=[]) == []      # would be 1.2 s since the first sighting
    assert [f.name for f in _graph(g, 2.2, subs=[])] == ["no_subscriber"]


# -- no motion ------------------------------------------------------------------------------------
def test_stall_reported_at_stall_timeout_not_before() -> None:
    w = MotionWatch(stall_timeout=3.0)
    dt, pose = 0.05, Pose(1.0, 2.0, 0.3)
    t, found = 0.0, None
    while found is None and t < 10.0:
        found = w.update(t, (0.1, 0.2), pose)
        if found is None:
            t += dt
    assert found is not None and found.level is Level.ERROR and found.name == "no_motion"
    assert 3.0 <= t <= 3.0 + dt + 1e-9
    assert "3.0 s" in found.reason and "|v|=0.100 m/s" in found.reason
    # latched until reset, even once the command is zero
    assert w.update(t + 1.0, (0.0, 0.0), pose) is found
    w.reset()
    assert w.update(t + 2.0, (0.1, 0.0), pose) is None


def test_no_stall_while_not_commanding_motion_or_without_odometry() -> None:
    w = MotionWatch(3.0)
    p = Pose(0.0, 0.0, 0.0)
    for k in range(200):
        t = 0.05 * k
        assert w.update(t, (0.005, 0.02), p) is None          # below the robot's quantum
        assert w.update(t, None, p) is None                     # paused, idle
    for k in range(200):
        assert w.update(10.0 + 0.05 * k, (0.2, 0.0), None) is None   # odometry stale


def test_stall_timeout_zero_is_off() -> None:
    w = MotionWatch(0.0)
    assert all(w.update(0.05 * k, (0.2, 0.0), Pose(0.0, 0.0, 0.0)) is None for k in range(400))


def test_slow_motion_and_turning_in_place_are_motion() -> None:
    w = MotionWatch(3.0)
    for k in range(400):                          # 0.01 m/s straight: 5 mm every 0.5 s
        t = 0.05 * k
        assert w.update(t, (0.01, 0.0), Pose(0.01 * t, 0.0, 0.0)) is None
    w = MotionWatch(3.0)
    for k in range(400):                          # turning on the spot at 0.05 rad/s
        t = 0.05 * k
        heading = math.remainder(0.05 * t + 3.1, math.tau)      # across the +-pi wrap
        assert w.update(t, (0.0, 0.05), Pose(0.0, 0.0, heading)) is None


@dataclass
class _MotorsOff:
    """A command stage: the wheels stop from ``t_off`` on (motors off, emergency stop)."""

    t_off: float

    def __call__(self, v: float, w: float, t: float) -> tuple[float, float]:
        return (0.0, 0.0) if t >= self.t_off else (v, w)


def _run(mission: str, t_off: float = math.inf, t_max: float = 120.0,
         tb3: bool = True) -> tuple[Finding | None, float, bool]:
    """A paper mission at 20 Hz with the node defaults, on the ideal plant or (``tb3``) on a
    TurtleBot3-like one (quantised bridge, wheel limit) with the dead-band lift it needs."""
    m = load_mission(MISSIONS / f"{mission}.yaml")
    db = 0.01 if tb3 else 0.0
    p = ControlParams(terminal_radius=NODE_TERMINAL_RADIUS, deadband_v=db, deadband_w=db)
    follower = WaypointFollower(m.waypoints, make_law("robust", p), m.tolerance, m.goal_tolerance)
    stages = [Quantize(), WheelSpeedLimit(0.22, p.c)] if tb3 else []
    plant = SkidSteerPlant(x_icr=p.x_icr, c=p.c, initial_pose=m.start or Pose(0.0, 0.0, 0.0),
                           stages=[*stages, _MotorsOff(t_off)])
    watch = MotionWatch(3.0)
    dt, t = 0.05, 0.0
    while t < t_max:
        pose = plant.advance(t).pose
        out = follower.step(pose)
        if out.status is FollowerStatus.SUCCEEDED:
            return None, t, True
        cmd = (out.command.v, out.command.w)
        found = watch.update(t, cmd, pose)
        if found is not None:
            return found, t, False
        plant.command(*cmd, t)
        t += dt
    return None, t, False


@pytest.mark.parametrize("tb3", [False, True], ids=["ideal", "tb3"])
@pytest.mark.parametrize("mission", ["paper_case1", "paper_case2", "paper_case3"])
def test_a_healthy_paper_mission_never_stalls(mission: str, tb3: bool) -> None:
    found, _, done = _run(mission, tb3=tb3)
    assert found is None and done


def test_motors_off_mid_mission_is_reported_within_the_timeout_plus_a_step() -> None:
    found, t, done = _run("paper_case2", t_off=4.0)
    assert not done and found is not None and found.name == "no_motion"
    assert 4.0 + 3.0 <= t <= 4.0 + 3.0 + 0.1


# -- the board ------------------------------------------------------------------------------------
def test_board_reports_onset_change_and_clear_once() -> None:
    b = HealthBoard()
    a = Finding("no_odometry", Level.WARN, "no odometry on /odom")
    e = Finding("type_mismatch", Level.ERROR, "mismatch")
    assert b.set([a]) == ([a], []) and b.level is Level.WARN
    assert b.set([a]) == ([], [])
    assert b.set([a, e]) == ([e], []) and b.level is Level.ERROR
    assert b.reason() == "mismatch; no odometry on /odom"
    assert [d["name"] for d in b.as_list()] == ["type_mismatch", "no_odometry"]
    a2 = Finding("no_odometry", Level.WARN, "no odometry on /odom; /r1/odom exists")
    assert b.set([a2, e]) == ([a2], [])
    assert b.set([]) == ([], [a2, e]) and b.level is Level.OK and b.reason() == ""


# -- no progress ------------------------------------------------------------------------------

DT = 0.05
V_MAX = 0.2


def _watch(timeout: float = 25.0) -> ProgressWatch:
    return ProgressWatch(timeout=timeout, fraction=0.1, v_max=V_MAX)


def _feed(w: ProgressWatch, seconds: float, errors, drive=V_MAX, t0: float = 0.0,
          key=(0, 0), active=lambda t: True) -> float | None:
    """Steps of ``errors(t) -> (position, heading)`` with the command's ``drive`` [m/s] (a
    number, or a function of the errors); the time of the finding, or None."""
    for k in range(int(round(seconds / DT))):
        t = t0 + k * DT
        p, h = errors(t)
        d = drive(p, h) if callable(drive) else drive
        if w.update(t, key, p, h, d, Pose(0.0, 0.0, 0.0), active=active(t)) is not None:
            return t
    return None


@pytest.mark.parametrize("k", [0.05, 0.3, 1.0, 3.0])
def test_exponential_convergence_is_always_progress(k):
    """The final convergence e ~ e^(-k t) counts as progress down to any size: the commands,
    which shrink with the error as the laws' do, never drive the wheels long without it."""
    w = _watch()
    law = lambda p, h: min(V_MAX, 1.2 * p + 0.1435 * 3.0 * h)   # noqa: E731
    assert _feed(w, 200.0, lambda t: (0.5 * math.exp(-k * t), 1.0 * math.exp(-k * t)),
                 drive=law) is None
    assert w.longest < 1.0      # never near the drive that would make a wait count


def test_spinning_on_the_spot_fails_at_the_timeout_and_names_both_errors():
    """1 m away, turning at 1 rad/s: the distance never improves; the heading passes the
    target's once a turn, but far from the way-point that is no progress."""
    w = _watch()
    t = _feed(w, 40.0, lambda t: (1.0, abs(wrap(t))))
    assert t == pytest.approx(25.0, abs=DT + 1e-9)
    f = w.stalled
    assert f is not None and f.name == "no_progress" and f.level is Level.ERROR
    assert "position error" in f.reason and "heading error" in f.reason
    assert "best 1 m" in f.reason and "progress_timeout 25 s" in f.reason


def test_circling_around_the_way_point_fails_within_a_period_and_the_timeout():
    """Orbiting at 0.3 m with the heading error cycling: records stop after the first cycle."""
    w = _watch()
    t = _feed(w, 60.0, lambda t: (0.3 + 0.05 * math.sin(0.5 * t), abs(wrap(0.5 * t))))
    assert t is not None and t <= 25.0 + 2 * math.pi / 0.5


def test_turning_on_the_spot_at_the_way_point_is_progress_until_it_repeats():
    """At the goal (5 mm) the heading alone counts, but only while it holds a better value:
    a robot that keeps spinning there fails too."""
    w = _watch()
    assert _feed(w, 3.0, lambda t: (0.005, 2.0 * math.exp(-3.0 * t))) is None   # alignment
    w = _watch()
    assert _feed(w, 40.0, lambda t: (0.005, abs(wrap(1.5 * t)))) is not None     # spinning


def test_a_robot_that_barely_moves_takes_a_quarter_of_the_full_drive_to_fail():
    """Settling at the goal under noise (errors at the noise floor, no record for long) with
    commands of 2 cm/s: the wheels must be driven v_max x timeout / 4 = 1.25 m without
    progress, here 62.5 s, before the mission fails; at full speed it is the timeout."""
    rng = np.random.default_rng(0)
    w = _watch()
    t = _feed(w, 300.0, lambda t: (abs(rng.normal(0.004, 0.002)), abs(rng.normal(0, 0.01))),
              drive=0.02)
    assert t is not None and t >= w.min_drive / 0.02 - DT
    assert w.min_drive == pytest.approx(0.25 * V_MAX * 25.0)


def test_time_with_stale_odometry_does_not_count():
    w = _watch()
    stale = lambda t: not 5.0 <= t < 35.0   # noqa: E731
    t = _feed(w, 60.0, lambda t: (1.0, 0.5), active=stale)
    assert t == pytest.approx(55.0, abs=DT + 1e-9)


def test_a_new_phase_restarts_the_records_and_zero_turns_it_off():
    w = _watch()
    assert _feed(w, 20.0, lambda t: (1.0, 0.5), key=(0, 0)) is None
    assert _feed(w, 20.0, lambda t: (1.0, 0.5), key=(1, 0), t0=20.0) is None   # a new way-point
    off = _watch(timeout=0.0)
    assert _feed(off, 100.0, lambda t: (1.0, 0.5)) is None


def wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))
