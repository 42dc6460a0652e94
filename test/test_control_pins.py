"""Pins on the controller without ROS: the odometry guard's receipt-time rules, the wall-clock
timing of ControllerCore (the path a real robot takes), the IMU heading's freshness, and each
safety layer of the output path on its own (no DDS).

ControllerCore is driven with explicit times (``sim_time=False``: the system clock), so each
rule is checked at its edge, not by how long a test waited.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pytest

from ssmr_control.control import runner as runner_module
from ssmr_control.control.closedloop import node_configs
from ssmr_control.control.guard import JUMP_FACTOR, JUMP_MARGIN, OdomGuard, Verdict
from ssmr_control.control.health import (
    ODOMETRY,
    TWIST,
    TWIST_STAMPED,
    Finding,
    GraphHealth,
    HealthBoard,
    Level,
    no_odometry,
    no_subscriber,
    type_mismatch,
)
from ssmr_control.control.runner import MissionRunner, State
from ssmr_control.control.step import ControllerCore
from ssmr_control.core import Pose, make_law
from ssmr_control.core.follower import (
    Command,
    FollowerStatus,
    FollowerStep,
    WaypointFollower,
    posture_command,
)
from ssmr_control.core.mission import Mission
from ssmr_control.core.saturation import in_rhombus

SPEED = 0.3   # the guard's speed bound in these tests [m/s]
FAR = Mission("far", (Pose(5.0, 0.0, 0.0),), tolerance=0.1, goal_tolerance=1e-3)
T0 = 1000.0   # a system-clock time [s]


# -- the odometry guard --------------------------------------------------------------------

def _allowed(dt: float) -> float:
    return JUMP_FACTOR * SPEED * dt + JUMP_MARGIN


def test_receipt_time_going_back_is_time_backwards_even_with_stamps_going_forward():
    """A simulator reset or a looping bag can restart the receiving clock while the stamps
    still increase: the guard restarts from the new sample, as for stamps going back."""
    g = OdomGuard(SPEED)
    assert g.check(1.0, 50.0, Pose(0.0, 0.0, 0.0)) is Verdict.OK
    assert g.check(1.1, 50.1, Pose(0.01, 0.0, 0.0)) is Verdict.OK
    assert g.check(1.2, 10.0, Pose(0.02, 0.0, 0.0)) is Verdict.TIME_BACKWARDS
    # the new sample is the reference: a far jump from it is refused, a step from it is not
    assert g.check(1.3, 10.1, Pose(3.0, 0.0, 0.0)) is Verdict.JUMP
    assert g.check(1.3, 10.1, Pose(0.03, 0.0, 0.0)) is Verdict.OK


def test_frozen_stamps_allow_the_motion_of_the_receipt_gap():
    """After an odometry gap with stamps that did not advance (a driver that stamps late or
    not at all), the robot moved as far as the receipt times allow: not a jump."""
    g = OdomGuard(SPEED)
    assert g.check(5.0, 100.0, Pose(0.0, 0.0, 0.0)) is Verdict.OK
    d = 0.9 * _allowed(2.0)                  # 2 s by receipt, 0 s by stamp
    assert d > _allowed(0.0)
    assert g.check(5.0, 102.0, Pose(d, 0.0, 0.0)) is Verdict.OK
    # and beyond what the receipt gap allows it is one
    assert g.check(5.0, 102.5, Pose(d + 1.1 * _allowed(0.5), 0.0, 0.0)) is Verdict.JUMP


def test_a_burst_of_delayed_samples_is_judged_by_its_stamps():
    """Samples that waited in a queue arrive together (receipt gap about 0) with stamps a
    second apart: the motion their stamps allow is accepted."""
    g = OdomGuard(SPEED)
    assert g.check(0.0, 100.0, Pose(0.0, 0.0, 0.0)) is Verdict.OK
    d = 0.9 * _allowed(1.0)
    assert d > _allowed(0.0)
    assert g.check(1.0, 100.0, Pose(0.0, d, 0.0)) is Verdict.OK
    assert g.check(2.0, 100.0, Pose(0.0, 2 * d, 0.0)) is Verdict.OK


def test_relocation_samples_that_arrive_out_of_order_still_confirm_it():
    """After a jump, the samples at the new place may come out of order (a queue flushed): one
    older than the jumped sample is still consistent with it (no negative allowance), and the
    third sample at the new place accepts the relocation."""
    g = OdomGuard(SPEED)
    assert g.check(1.0, 1.0, Pose(0.0, 0.0, 0.0)) is Verdict.OK
    new = Pose(5.0, 0.0, 0.0)
    assert g.check(5.0, 5.0, new) is Verdict.JUMP
    assert g.check(2.0, 2.0, new) is Verdict.JUMP        # older than the jumped one
    assert g.check(3.0, 3.0, new) is Verdict.RELOCATED
    assert g.check(3.1, 3.1, Pose(5.01, 0.0, 0.0)) is Verdict.OK


def test_the_jump_allowance_at_its_edge():
    """Allowed: ``JUMP_FACTOR * max_speed * dt + JUMP_MARGIN``, inclusive."""
    for dt in (0.0, 0.05, 1.0):
        g = OdomGuard(SPEED)
        g.check(0.0, 0.0, Pose(0.0, 0.0, 0.0))
        assert g.check(dt, dt, Pose(_allowed(dt) * 0.999999, 0.0, 0.0)) is Verdict.OK
        g = OdomGuard(SPEED)
        g.check(0.0, 0.0, Pose(0.0, 0.0, 0.0))
        assert g.check(dt, dt, Pose(0.0, _allowed(dt) * 1.000001, 0.0)) is Verdict.JUMP


# -- ControllerCore on the system clock: the watchdog and the IMU heading -------------------

def _core(**overrides: object) -> ControllerCore:
    values = {"law": "robust", "stall_timeout": 0.0, "control_rate": 20.0,
              "odom_timeout": 0.5} | overrides
    ctl, _ = node_configs(values, {})
    core = ControllerCore(ctl, sim_time=False)
    core.set_mission(FAR, T0)
    return core


def test_the_timer_steps_only_once_odometry_is_quiet_for_1_5_periods():
    """With control_on_odom, each odometry sample is answered at once and the timer keeps
    quiet while odometry flows: it steps only when the last sample is more than 1.5 periods
    (75 ms at 20 Hz) old."""
    core = _core()
    first = core.on_odom(T0, T0, Pose(0.0, 0.0, 0.0))
    assert first is not None and first.v > 0.0 and first.stamp == T0
    assert core.on_timer(T0 + 0.05) is None
    assert core.on_timer(T0 + 0.074) is None
    out = core.on_timer(T0 + 0.076)
    assert out is not None and out.v > 0.0 and out.stamp == T0 + 0.076
    # a fresh sample silences it again
    assert core.on_odom(T0 + 0.1, T0 + 0.1, Pose(0.02, 0.0, 0.0)) is not None
    assert core.on_timer(T0 + 0.15) is None


def test_the_timer_holds_zero_once_odometry_is_older_than_odom_timeout():
    """When odometry stops on a real robot, the timer steps and the command is zero from the
    first step after ``odom_timeout`` (receipt time), counted as one stale event; a fresh
    sample resumes the mission."""
    core = _core(odom_timeout=0.3)
    core.on_odom(T0, T0, Pose(0.0, 0.0, 0.0))
    moving = core.on_timer(T0 + 0.29)
    assert moving is not None and moving.v > 0.0 and not core.runner.stale
    stopped = core.on_timer(T0 + 0.31)
    assert stopped is not None and (stopped.v, stopped.w) == (0.0, 0.0)
    assert core.runner.stale and core.runner.counters.stale_events == 1
    assert core.on_timer(T0 + 0.36) is not None
    assert core.runner.counters.stale_events == 1
    again = core.on_odom(T0 + 0.4, T0 + 0.4, Pose(0.0, 0.0, 0.0))
    assert again is not None and again.v > 0.0 and not core.runner.stale


def test_without_control_on_odom_the_timer_steps_every_period():
    core = _core(control_on_odom=False)
    assert core.on_odom(T0, T0, Pose(0.0, 0.0, 0.0)) is None
    out = core.on_timer(T0 + 0.01)
    assert out is not None and out.v > 0.0


def test_the_timer_steps_when_the_clock_reads_before_the_last_receipt():
    """A system clock stepped back below the last receipt: the odometry's age is negative,
    which is not 'fresh'; the timer steps (and the runner restarts on the time jump)."""
    core = _core()
    core.on_odom(T0, T0, Pose(0.0, 0.0, 0.0))
    assert core.on_timer(T0 - 0.01) is not None


def test_a_fresh_imu_heading_is_used_and_a_stale_one_is_not():
    """With use_imu_yaw the heading comes from the IMU (aligned to the odometry's by the first
    pair of samples) while its last sample is at most odom_timeout old (receipt time); beyond
    that, from odometry. The offset is held (imu_yaw_time_constant 0) to pin the rule."""
    core = _core(use_imu_yaw=True, odom_timeout=0.5, imu_yaw_time_constant=0.0)
    core.on_imu(T0, 0.0)
    core.on_odom(T0, T0, Pose(0.0, 0.0, 0.0))            # the pair that aligns: offset 0
    # the IMU turns, odometry's heading does not (a wheel odometry that misses the turn)
    core.on_imu(T0 + 0.1, 0.05)
    core.on_odom(T0 + 0.1, T0 + 0.1, Pose(0.01, 0.0, 0.0))
    assert core.control_pose(T0 + 0.1).theta == pytest.approx(0.05)
    assert core.control_pose(T0 + 0.6).theta == pytest.approx(0.05)     # 0.5 s old: fresh
    core.on_odom(T0 + 0.65, T0 + 0.65, Pose(0.02, 0.0, 0.0))
    assert core.control_pose(T0 + 0.65).theta == pytest.approx(0.0)    # 0.55 s old: stale
    # the command follows the heading used
    def command(use_imu_yaw: bool, imu_at: float) -> tuple[float, float]:
        c = _core(use_imu_yaw=use_imu_yaw, imu_yaw_time_constant=0.0)
        c.on_imu(T0, 0.0)
        c.on_odom(T0, T0, Pose(0.0, 0.0, 0.0))
        c.on_imu(imu_at, 0.05)
        out = c.on_odom(T0 + 0.7, T0 + 0.7, Pose(0.0, 0.0, 0.0))
        assert out is not None
        return out.v, out.w
    turned = command(True, T0 + 0.7)      # a fresh IMU turn: the heading used is 0.05
    stale = command(True, T0 + 0.1)       # 0.6 s old at the step: odometry's heading
    plain = command(False, T0 + 0.7)
    assert stale == plain and not math.isclose(turned[1], plain[1], abs_tol=1e-3)


def test_without_use_imu_yaw_the_heading_is_odometry_s():
    core = _core(use_imu_yaw=False)
    core.on_imu(T0, 0.3)
    core.on_odom(T0, T0, Pose(0.0, 0.0, 0.1))
    assert core.control_pose(T0).theta == 0.1


# -- the output path's own checks: last_line_guard, the one place on the way out -------------

@pytest.mark.parametrize("v, w", [(math.nan, 0.0), (0.1, math.inf), (-math.inf, math.nan)])
def test_the_output_path_turns_a_non_finite_command_into_zero_and_counts_it(v, w):
    core = _core()
    out = core.output(v, w, now=T0)
    assert (out.v, out.w, out.stamp) == (0.0, 0.0, T0)
    assert core.runner.counters.nonfinite_cmd == 1
    assert core.last_cmd == (0.0, 0.0)
    assert "nonfinite_cmd" in core.runner.counters.events_since({})


@pytest.mark.parametrize("v, w", [(1.0, 0.0), (0.1, 5.0), (-0.5, -2.0), (0.05, 0.3)])
def test_the_output_path_applies_algorithm_2(v, w):
    """Whatever it is handed, the command that leaves is inside the rhombus at the geometric
    track, with the curvature it was given (a command inside is kept as it is)."""
    core = _core()
    p = core.cfg.control
    out = core.output(v, w, now=T0)
    assert in_rhombus(out.v, out.w, p.c, p.v_max)
    if in_rhombus(v, w, p.c, p.v_max):
        assert (out.v, out.w) == (v, w)
    else:
        assert abs(out.v) + p.c * abs(out.w) == pytest.approx(p.v_max, rel=1e-9)
        assert out.v * w == pytest.approx(out.w * v, abs=1e-12)
        assert out.v * v >= 0.0 and out.w * w >= 0.0
    assert core.runner.counters.nonfinite_cmd == 0


def test_with_one_band_off_a_moving_command_is_not_lifted_and_leaves_unchanged():
    """With only the yaw-rate band on, a nearly straight command moves the robot (the speed has
    no band): the follower does not lift it (it once scaled it by the yaw rate alone, far out
    of the rhombus), and the last-line guard passes it as it is."""
    core = _core(deadband_v=0.0, deadband_w=0.01)
    p = core.cfg.control
    pose = Pose(0.0, 0.0, 5e-4)              # 5 m short of the goal, heading off by 0.5 mrad
    cmd = posture_command(core.runner.law, pose, FAR.waypoints[0])
    assert in_rhombus(cmd.v, cmd.w, p.c, p.v_max) and abs(cmd.w) < 0.01
    out = core.on_odom(T0, T0, pose)
    assert out is not None
    assert (out.v, out.w) == pytest.approx((cmd.v, cmd.w), rel=1e-12)


class _BrokenFollower(WaypointFollower):
    """A follower whose command is not finite (a stand-in for a numerical failure inside that
    breaks the core's contract)."""

    def step(self, pose: Pose) -> FollowerStep:
        return FollowerStep(Command(math.nan, 0.2, 1.0, 1.0), 0, 0, FollowerStatus.RUNNING)


def test_a_non_finite_command_of_the_loop_is_stopped_and_counted_once_on_the_way_out(
        monkeypatch):
    """The runner passes the follower's command on as it is; the output path turns it into a
    zero and counts it once per step (not once per layer), and the mission goes on."""
    monkeypatch.setattr(runner_module, "WaypointFollower", _BrokenFollower)
    r = MissionRunner(make_law("robust"))
    r.set_mission(FAR, autostart=True, now=0.0)
    v, w = r.tick(0.0, Pose(0.0, 0.0, 0.0), 0.0)
    assert math.isnan(v) and w == 0.2 and r.counters.nonfinite_cmd == 0
    core = _core()
    for k in (1, 2):
        out = core.on_odom(T0 + 0.05 * k, T0 + 0.05 * k, Pose(0.0, 0.0, 0.0))
        assert out is not None and (out.v, out.w) == (0.0, 0.0)
        assert core.runner.counters.nonfinite_cmd == k
    assert core.runner.state is State.RUNNING


# -- graph health: the findings' words, the grace, the board ---------------------------------

def _look(g: GraphHealth, t: float, *, subs=(), running: bool = True, pubs=(),
          ns: str = "/robot1") -> list[Finding]:
    return g.update(t, cmd_topic=f"{ns}/cmd_vel", cmd_type=TWIST_STAMPED,
                    cmd_subscriptions=list(subs), mission_running=running,
                    odom_topic=f"{ns}/odom", odom_publishers=list(pubs),
                    topics=[(f"{ns}/odom", [ODOMETRY])])


def test_the_graph_findings_name_the_topics_the_controller_uses():
    g = GraphHealth(hold=0.0, grace=0.0)
    found = _look(g, 100.0, subs=[("/tb3", TWIST)], pubs=[("/imu_node", "sensor_msgs/msg/Imu")])
    assert found == [
        type_mismatch("/robot1/cmd_vel", TWIST_STAMPED, [("/tb3", TWIST)]),
        no_odometry("/robot1/odom", [("/imu_node", "sensor_msgs/msg/Imu")],
                    [("/robot1/odom", [ODOMETRY])]),
    ]
    found = _look(GraphHealth(hold=0.0, grace=0.0), 100.0, pubs=[("/r", ODOMETRY)])
    assert found == [no_subscriber("/robot1/cmd_vel", [], True)]
    assert "/robot1/cmd_vel" in found[0].reason


def test_the_startup_grace_ends_exactly_grace_seconds_after_the_first_look():
    g = GraphHealth(hold=0.0, grace=3.0)
    assert _look(g, 100.0, pubs=[("/r", ODOMETRY)]) == []
    assert _look(g, 102.5, pubs=[("/r", ODOMETRY)]) == []
    assert [f.name for f in _look(g, 103.0, pubs=[("/r", ODOMETRY)])] == ["no_subscriber"]
    g.reset()                                         # a new start: the grace again
    assert _look(g, 200.0, pubs=[("/r", ODOMETRY)]) == []
    assert [f.name for f in _look(g, 203.0, pubs=[("/r", ODOMETRY)])] == ["no_subscriber"]
    # a clock that went back starts the grace again from there
    assert _look(g, 50.0, pubs=[("/r", ODOMETRY)]) == []


def test_the_fix_suggested_for_each_type_mismatch():
    def hint(own: str, other: str) -> str:
        f = type_mismatch("/cmd_vel", own, [("/r", other)])
        assert f is not None
        return f.reason.rsplit("; ", 1)[1]

    assert hint(TWIST_STAMPED, TWIST) == (
        "set use_stamped_cmd_vel:=false on the controller, or make the robot subscribe "
        "TwistStamped (turtlebot3_node: enable_stamped_cmd_vel:=true)")
    assert hint(TWIST, TWIST_STAMPED) == "set use_stamped_cmd_vel:=true on the controller"
    assert hint(TWIST_STAMPED, "std_msgs/msg/String") == f"the robot must subscribe {TWIST_STAMPED}"
    assert hint(TWIST, "std_msgs/msg/String") == f"the robot must subscribe {TWIST}"
    assert hint("pkg/msg/Other", TWIST) == "the robot must subscribe pkg/msg/Other"


def test_the_reasons_in_full():
    f = no_subscriber("/cmd_vel", [], True)
    assert f == Finding("no_subscriber", Level.WARN, (
        "no subscriber on /cmd_vel while a mission runs: the commands reach no robot "
        "(is the robot driver running, in this ROS_DOMAIN_ID and namespace?)"))
    g = no_odometry("/odom", [("/b", "pkg/msg/A"), ("", "pkg/msg/A"), ("/a", "pkg/msg/B")], [])
    assert g is not None and g.reason == (
        f"no odometry: nothing publishes {ODOMETRY} on /odom, the topic this controller waits "
        "on (its publishers /a, /b, <unknown node> send pkg/msg/A, pkg/msg/B); no odometry "
        "topic exists on the graph")


def test_the_board_lists_findings_worst_first_with_their_fields():
    b = HealthBoard()
    warn = Finding("no_odometry", Level.WARN, "w")
    err = Finding("type_mismatch", Level.ERROR, "e")
    b.set([warn, err])
    assert b.as_list() == [{"name": "type_mismatch", "level": "ERROR", "reason": "e"},
                           {"name": "no_odometry", "level": "WARN", "reason": "w"}]
    assert b.reason() == "e; w" and b.level is Level.ERROR


# -- smaller rules ------------------------------------------------------------------------------

def test_a_geofence_excursion_is_beyond_the_margin_not_at_it():
    from ssmr_control.control.geofence import Geofence

    fence = Geofence(True, -1.0, 1.0, -1.0, 1.0, margin=0.25)
    assert fence.excursion(1.25, 0.0) is None
    assert fence.excursion(0.0, -1.25) is None
    reason = fence.excursion(1.5, 0.0)
    assert reason is not None and reason.startswith("geofence excursion: odometry at (x=1.500")


def test_after_a_clock_jump_the_guard_takes_the_next_sample_as_it_is():
    core = _core()
    core.on_odom(T0, T0, Pose(0.0, 0.0, 0.0))
    core.on_timer(T0 - 10.0)                          # the clock went back: everything reset
    out = core.on_odom(T0 - 9.95, T0 - 9.95, Pose(3.0, 0.0, 0.0))   # far away: no reference
    assert out is not None and core.odom_pose == Pose(3.0, 0.0, 0.0)
    assert core.runner.counters.odom_jump == 0


def test_a_resumed_mission_times_out_from_its_first_step_after_the_resume():
    r = MissionRunner(make_law("robust"), mission_timeout=1.0)
    r.set_mission(FAR, autostart=True, now=0.0)
    r.tick(0.0, Pose(0.0, 0.0, 0.0), 0.0)
    r.resume_at(0, running=True, now=50.0, reason="resumed")
    assert r.tick(50.0, Pose(0.0, 0.0, 0.0), 0.0)[0] > 0.0       # not 50 s since the start
    assert r.tick(51.0, Pose(0.0, 0.0, 0.0), 0.0)[0] > 0.0
    assert r.tick(51.5, Pose(0.0, 0.0, 0.0), 0.0) == (0.0, 0.0) and r.state is State.FAILED


def test_the_state_file_is_named_after_the_node_under_ros_home(monkeypatch, tmp_path):
    from ssmr_control.control.progress import default_state_path, ros_home

    monkeypatch.setenv("ROS_HOME", str(tmp_path))
    assert ros_home() == tmp_path
    assert default_state_path("/robot1/controller") == (
        tmp_path / "ssmr_control" / "domain0" / "robot1.controller.progress.json")
    assert default_state_path("/a-b/c d", {"ROS_HOME": "/x"}, 7) == Path(
        "/x/ssmr_control/domain7/a_b.c_d.progress.json")
    assert default_state_path("/", {"ROS_HOME": "/x"}) == Path(
        "/x/ssmr_control/domain0/node.progress.json")
    assert default_state_path("/Robot_9/ctl.v2", {}, 42) == Path(
        "~/.ros/ssmr_control/domain42/Robot_9.ctl.v2.progress.json").expanduser()


# -- the progress file, the geofence and the findings: details that files and people read ----

def test_the_temporary_file_is_a_hidden_sibling_of_the_state_file(tmp_path, monkeypatch):
    """The rename that replaces the state file is atomic only within one file system: the
    temporary file is written next to it (hidden, named after it, ``.tmp``)."""
    from ssmr_control.control import progress as pg

    seen = []
    real = os.replace

    def replace(a, b):
        seen.append((Path(a), Path(b)))
        real(a, b)

    monkeypatch.setattr(pg.os, "replace", replace)
    f = tmp_path / "state" / "ctl.progress.json"
    pg.write_progress(f, pg.Progress("h", 1, 3))
    ((tmp, dst),) = seen
    assert dst == f and tmp.parent == f.parent
    assert tmp.name.startswith(".ctl.progress.json.") and tmp.name.endswith(".tmp")
    assert json.loads(f.read_text())["index"] == 1


def test_the_mission_hash_is_sha256_of_the_canonical_json():
    """The canonical form: sorted keys, no spaces, -0.0 as 0.0. The hash is kept in the state
    file, so a file written by one version must resume with the next."""
    import hashlib

    from ssmr_control.control.progress import mission_hash

    wps = [Pose(1.0, -0.0, 0.5), Pose(2.5, 1e-300, -3.0)]
    text = ('{"goal_tolerance":0.001,"tolerance":0.1,'
            '"waypoints":[[1.0,0.0,0.5],[2.5,1e-300,-3.0]]}')
    assert mission_hash(wps, 0.1, 1e-3) == hashlib.sha256(text.encode()).hexdigest()


def test_the_geofence_names_the_source_and_a_half_finite_point_is_infinitely_far():
    from ssmr_control.control.geofence import Geofence

    fence = Geofence(True, -1.0, 1.0, -1.0, 1.0)
    reason = fence.check_waypoints([Pose(0.0, 0.0, 0.0), Pose(2.0, 0.0, 0.0)])
    assert reason is not None and reason.startswith("mission: waypoint 1 at (x=2, y=0) m lies 1 m")
    assert fence.outside_by(0.0, math.nan) == math.inf
    assert fence.outside_by(math.inf, 0.0) == math.inf


def test_no_odometry_lists_at_most_six_topics_and_suggests_the_first():
    topics = [(f"/r{i}/odom", [ODOMETRY]) for i in range(7)] + [("/odom", [ODOMETRY])]
    f = no_odometry("/odom", [], topics)
    assert f is not None and f.reason.endswith(
        "; odometry topics on the graph: /r0/odom, /r1/odom, /r2/odom, /r3/odom, /r4/odom, "
        "/r5/odom ... (remap odom:=/r0/odom or start the controller in that namespace)")
    g = no_odometry("/odom", [], topics[:6])
    assert g is not None and "/r5/odom (remap odom:=/r0/odom" in g.reason
    assert "..." not in g.reason


def test_a_type_mismatch_names_every_other_type():
    f = type_mismatch("/cmd_vel", TWIST_STAMPED, [("/a", TWIST), ("/b", "pkg/msg/Other"),
                                                   ("/c", TWIST)])
    assert f is not None and f.reason.startswith(
        f"cmd_vel type mismatch on /cmd_vel: /a, /c subscribe(s) {TWIST}; /b subscribe(s) "
        f"pkg/msg/Other, but this controller publishes {TWIST_STAMPED}; those subscribers "
        "receive no command at all; ")


def test_the_rendered_params_file_is_every_spec_with_its_default_range_and_flag():
    """render_params_yaml: a ROS parameter file (``node: ros__parameters: {name: value}``)
    with every declared parameter at its default, of its type, each under a comment with its
    description, its range and whether it is read-only."""
    import yaml

    from ssmr_control.control.config import CONTROLLER_PARAMS, render_params_yaml
    from ssmr_control.control.robot_config import FAKE_ROBOT_PARAMS

    text = render_params_yaml()
    data = yaml.safe_load(text)
    assert list(data) == ["controller", "fake_robot"]
    sections = text.split("\nfake_robot:\n")
    for node, specs, section in (("controller", CONTROLLER_PARAMS, sections[0]),
                                 ("fake_robot", FAKE_ROBOT_PARAMS, sections[1])):
        values = data[node]["ros__parameters"]
        assert list(values) == [s.name for s in specs]
        lines = section.splitlines()
        for s in specs:
            assert values[s.name] == s.default and type(values[s.name]) is type(s.default)
            (at,) = [i for i, ln in enumerate(lines) if ln.startswith(f"    {s.name}: ")]
            want = f"    # {s.description}"
            if s.low is not None and s.high is not None:
                want += f" [{s.low:g}, {s.high:g}]"
            if s.read_only:
                want += " (read-only at run time)"
            assert lines[at - 1] == want
    assert text.endswith("\n") and not text.endswith("\n\n")
    assert '\n    odom_frame: "odom"\n' in text and "\n    initial_pose: [0.0, 0.0, 0.0]\n" in text
    assert "\n    quantize: false\n" in text and "\n    autostart: true\n" in text


# -- the state file's verdicts, word for word (the node logs them) ---------------------------

def _verdict(tmp_path, text, expected_hash="a" * 64, total=3):
    from ssmr_control.control.progress import load_progress

    f = tmp_path / "s.json"
    if text is not None:
        f.write_bytes(text if isinstance(text, bytes) else text.encode())
    return f, load_progress(f, expected_hash, total)


def _doc(**kw) -> str:
    d = {"format": "ssmr_control.progress", "version": 1, "mission_hash": "a" * 64,
         "mission": "m", "index": 1, "total": 3, "state": "running"} | kw
    return json.dumps({k: v for k, v in d.items() if v is not ...})


@pytest.mark.parametrize("text, why", [
    ("[1]", "expected a JSON object, got list"),
    (_doc(format="x"), "field 'format' is 'x', expected 'ssmr_control.progress'"),
    (_doc(version=2), "field 'version' is 2, expected 1"),
    (_doc(mission_hash="A" * 64), "field 'mission_hash' is not a SHA-256 hex digest"),
    (_doc(total=0), "field 'total' must be an integer >= 1, got 0"),
    (_doc(total=True), "field 'total' must be an integer >= 1, got True"),
    (_doc(index=3), "field 'index' must be an integer in [0, 2], got 3"),
    (_doc(index=-1), "field 'index' must be an integer in [0, 2], got -1"),
    (_doc(state="gone"), "field 'state' must be one of running, paused, succeeded, failed, "
                         "stopped, got 'gone'"),
    (_doc(mission=5), "field 'mission' must be a string"),
])
def test_a_corrupt_state_file_says_what_is_wrong(tmp_path, text, why):
    from ssmr_control.control.progress import Outcome

    f, r = _verdict(tmp_path, text)
    assert (r.outcome, r.index, r.saved) == (Outcome.CORRUPT, 0, None)
    assert r.reason == f"state file {f} is corrupt: {why}; starting fresh"


def test_the_state_file_verdicts_and_their_reasons(tmp_path):
    from ssmr_control.control.progress import MAX_BYTES, Outcome, Progress

    f, r = _verdict(tmp_path, None)
    assert (r.outcome, r.index) == (Outcome.MISSING, 0)
    assert r.reason == f"no state file {f}: starting the mission fresh"
    f, r = _verdict(tmp_path, _doc(index=0, total=1), total=1)          # the smallest mission
    assert (r.outcome, r.index) == (Outcome.RESUME, 0)
    f, r = _verdict(tmp_path, _doc())
    assert (r.outcome, r.index, r.saved) == (Outcome.RESUME, 1, Progress("a" * 64, 1, 3, "running",
                                                                          "m"))
    assert r.reason == f"state file {f}: resuming mission m at way-point 1 of 3"
    f, r = _verdict(tmp_path, _doc(mission=...))
    assert r.saved.mission == "" and r.reason.endswith("resuming mission unnamed at way-point 1 of 3")
    f, r = _verdict(tmp_path, _doc(state="succeeded"))
    assert (r.outcome, r.index) == (Outcome.ENDED, 0) and r.saved.state == "succeeded"
    assert r.reason == f"state file {f}: mission m had ended (succeeded): waiting for ~/start"
    f, r = _verdict(tmp_path, _doc(mission=..., state="failed"))
    assert r.reason == f"state file {f}: mission unnamed had ended (failed): waiting for ~/start"
    f, r = _verdict(tmp_path, _doc(state="stopped"))
    assert r.reason == f"state file {f}: mission m had ended (~/stop): waiting for ~/start"
    f, r = _verdict(tmp_path, _doc(index=2, end="SIGINT"))
    assert (r.outcome, r.index) == (Outcome.HALTED, 2)
    assert r.reason == (f"state file {f}: mission m was stopped cleanly (SIGINT) at way-point 2 "
                        "of 3: waiting")
    f, r = _verdict(tmp_path, _doc(mission_hash="0123456789abcdef" * 4))
    assert (r.outcome, r.index) == (Outcome.DIFFERENT, 0) and r.saved.mission == "m"
    assert r.reason == (f"state file {f} belongs to another mission (m, 3 way-points, hash "
                        "0123456789ab): starting fresh")
    f, r = _verdict(tmp_path, _doc(mission=...), total=4)
    assert r.outcome is Outcome.DIFFERENT and "(unnamed, 3 way-points" in r.reason
    f, r = _verdict(tmp_path, b"\xff\xfe")
    assert (r.outcome, r.index) == (Outcome.CORRUPT, 0)
    assert r.reason == f"state file {f} is not UTF-8 text: starting fresh"
    padded = _doc() + " " * (MAX_BYTES - len(_doc()))
    f, r = _verdict(tmp_path, padded)                              # exactly MAX_BYTES: read
    assert r.outcome is Outcome.RESUME
    f, r = _verdict(tmp_path, padded + " ")
    assert (r.outcome, r.index) == (Outcome.CORRUPT, 0)
    assert r.reason == f"state file {f} is larger than {MAX_BYTES} bytes: starting fresh"
    (tmp_path / "d").mkdir()
    from ssmr_control.control.progress import load_progress
    r = load_progress(tmp_path / "d", "a" * 64, 3)                  # a directory: unreadable
    assert (r.outcome, r.index) == (Outcome.CORRUPT, 0)
    assert r.reason.startswith(f"state file {tmp_path / 'd'} cannot be read (")
    assert r.reason.endswith("): starting fresh")


# -- the no-motion watch at its edges ----------------------------------------------------------

def _watch(timeout: float = 3.0):
    from ssmr_control.control.health import MotionWatch

    return MotionWatch(stall_timeout=timeout)


def test_motion_commanded_is_at_or_above_either_threshold_alone():
    from ssmr_control.control.health import V_MOVING, W_MOVING

    here = Pose(0.0, 0.0, 0.0)
    for cmd in ((V_MOVING, 0.0), (-V_MOVING, 0.0), (0.0, W_MOVING), (0.0, -W_MOVING)):
        m = _watch(1.0)
        assert m.update(10.0, cmd, here) is None
        assert m.update(11.0, cmd, here) is not None, cmd          # 1 s commanded, no motion
    for cmd in ((0.999 * V_MOVING, 0.999 * W_MOVING), None):
        m = _watch(1.0)
        m.update(10.0, cmd, here)
        assert m.update(20.0, cmd, here) is None, cmd


def test_a_stall_is_reported_exactly_at_the_timeout_with_what_was_commanded():
    m = _watch(0.5)
    here = Pose(1.0, 2.0, 0.3)
    assert m.update(10.0, (0.05, 0.1), here) is None
    assert m.update(10.25, (0.12, -0.2), Pose(1.001, 2.001, 0.3)) is None
    f = m.update(10.5, (0.02, 0.0), here)
    assert f is not None and f.name == "no_motion" and f.level is Level.ERROR
    assert f.reason == (
        "no motion: commanded up to |v|=0.120 m/s, |w|=0.200 rad/s for 0.5 s (stall_timeout "
        "0.5 s) but odometry moved 0.0000 m and turned 0.0000 rad (motors off, emergency stop, "
        "blocked, or the commands do not reach the robot): robot stopped, mission failed")
    assert m.update(10.6, None, here) is f                         # latched
    m.reset()
    assert m.update(10.7, (0.1, 0.0), here) is None


def test_motion_is_at_least_the_distance_or_the_angle_and_moves_the_anchor():
    from ssmr_control.control.health import MOVED_ANGLE, MOVED_DISTANCE

    for moved in (Pose(MOVED_DISTANCE, 0.0, 0.0), Pose(0.0, -MOVED_DISTANCE, 0.0),
                  Pose(0.0, 0.0, MOVED_ANGLE)):
        m = _watch(1.0)
        m.update(0.0, (0.1, 0.0), Pose(0.0, 0.0, 0.0))
        assert m.update(0.75, (0.1, 0.0), moved) is None
        assert m.update(1.5, (0.1, 0.0), moved) is None, moved       # anchored at 0.75 now
        f = m.update(1.75, (0.03, 0.2), moved)
        assert f is not None and "commanded up to |v|=0.100 m/s, |w|=0.200 rad/s for 1.0 s" in f.reason


def test_stopping_the_command_forgets_the_anchor():
    m = _watch(1.0)
    here = Pose(0.0, 0.0, 0.0)
    m.update(0.0, (0.1, 0.0), here)
    assert m.update(0.9, (0.0, 0.0), here) is None                  # not commanding motion
    assert m.update(1.5, (0.1, 0.0), here) is None                  # a new anchor at 1.5
    assert m.update(2.4, (0.1, 0.0), here) is None
    assert m.update(2.5, (0.1, 0.0), here) is not None
    off = _watch(0.0)
    assert off.update(0.0, (0.1, 0.0), here) is None and off.update(100.0, (0.1, 0.0), here) is None


def test_a_node_name_with_x_keeps_its_letters():
    from ssmr_control.control.progress import default_state_path

    assert default_state_path("/X1/ctlX", {"ROS_HOME": "/h"}) == Path(
        "/h/ssmr_control/domain0/X1.ctlX.progress.json")


def test_the_peak_command_is_kept_across_a_reanchor_and_a_repeated_time():
    m = _watch(1.0)
    m.update(0.0, (0.1, 0.0), Pose(0.0, 0.0, 0.0))
    m.update(0.5, (0.3, 0.05), Pose(0.01, 0.0, 0.0))      # moved: anchored here with its command
    m.update(0.5, (0.1, 0.0), Pose(0.01, 0.0, 0.0))       # the same instant again
    f = m.update(1.5, (0.1, 0.0), Pose(0.01, 0.0, 0.0))
    assert f is not None and "commanded up to |v|=0.300 m/s, |w|=0.050 rad/s for 1.0 s" in f.reason
