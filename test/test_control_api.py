"""The mission runner's and ControllerCore's public API without ROS: what each service answers,
the state and the reason it leaves (both are published on ``~/status``), the counters, and
the input paths of ControllerCore that only the DDS tests reached before (no DDS here).
"""

from __future__ import annotations

import math

import pytest

from ssmr_control.control.closedloop import node_configs
from ssmr_control.control.guard import OdomGuard
from ssmr_control.control.runner import INPUT_EVENTS, Counters, MissionRunner, State
from ssmr_control.control.step import ControllerCore, Output
from ssmr_control.core import Pose, make_law
from ssmr_control.core.mission import Mission

FAR = Mission("far", (Pose(5.0, 0.0, 0.0),), tolerance=0.1, goal_tolerance=1e-3)
TWO = Mission("two", (Pose(0.0, 0.0, 0.0), Pose(5.0, 0.0, 0.0)), tolerance=0.1,
              goal_tolerance=1e-3)
HERE = Pose(0.0, 0.0, 0.0)


def _runner(mission: Mission | None = FAR, autostart: bool = True, **kw) -> MissionRunner:
    r = MissionRunner(make_law("robust"), **kw)
    if mission is not None:
        r.set_mission(mission, autostart=autostart, now=0.0)
    return r


# -- services ---------------------------------------------------------------------------------

def test_without_a_mission_nothing_starts_and_the_runner_is_silent():
    r = _runner(None)
    assert (r.index, r.total, r.reached, r.target) == (0, 0, 0, None)
    assert r.start(0.0) == (False, "no mission loaded (set mission_file or publish ~/waypoints)")
    assert r.state is State.IDLE and r.reason == "no mission"
    assert r.tick(0.0, HERE, 0.0) is None
    r.fail("geofence")
    assert r.state is State.IDLE and r.reason == "no mission"   # nothing to fail
    assert r.stop() == (True, "stopped") and r.reason == "stopped"


def test_loading_a_mission_without_autostart_waits_for_start():
    r = _runner(FAR, autostart=False)
    assert r.state is State.IDLE and r.reason == "mission 'far' loaded"
    assert r.counters.missions_accepted == 1
    assert r.tick(0.0, HERE, 0.0) is None
    assert r.start(0.0) == (True, "running mission 'far' (1 way-points)")
    assert r.state is State.RUNNING and r.reason == "started"
    assert r.start(0.0) == (False, "already running (call ~/stop first to restart)")


def test_pause_resume_and_stop_answer_and_leave_their_reason():
    r = _runner()
    assert r.resume() == (False, "cannot resume: state is running")
    assert r.pause() == (True, "paused")
    assert r.state is State.PAUSED and r.reason == "paused"
    assert r.tick(0.1, HERE, 0.0) is None                        # paused: silent
    assert r.pause() == (False, "cannot pause: state is paused")
    assert r.resume() == (True, "resumed")
    assert r.state is State.RUNNING and r.reason == "resumed"
    v, w = r.tick(0.2, HERE, 0.0)
    assert v > 0.0
    assert r.stop() == (True, "stopped")
    assert r.state is State.IDLE and r.reason == "stopped" and r.index == 0
    assert r.pause() == (False, "cannot pause: state is idle")


def test_stop_sends_the_follower_back_to_the_first_waypoint():
    r = _runner(TWO)
    r.tick(0.0, HERE, 0.0)                       # on way-point 0: on to way-point 1
    assert r.index == 1 and r.reached == 1
    r.stop()
    assert r.index == 0 and r.reached == 0
    r.start(1.0)
    assert r.index == 0


def test_a_new_mission_while_running_keeps_running_from_its_first_waypoint():
    r = _runner(FAR)
    r.tick(0.0, HERE, 0.0)
    r.set_mission(TWO, autostart=False, now=1.0)
    assert r.state is State.RUNNING and r.reason == "new mission 'two'"
    assert (r.index, r.total, r.mission) == (0, 2, TWO) and math.isnan(r.sigma)
    assert r.counters.missions_accepted == 2
    r.pause()
    r.set_mission(FAR, autostart=True, now=2.0)
    assert r.state is State.PAUSED and r.reason == "new mission 'far'"


def test_resume_at_continues_a_saved_mission_running_or_paused():
    r = _runner(TWO, autostart=False)
    r.resume_at(1, running=True, now=0.0, reason="resumed at way-point 1")
    assert (r.state, r.index, r.reason) == (State.RUNNING, 1, "resumed at way-point 1")
    assert math.isnan(r.sigma)
    assert r.tick(0.0, HERE, 0.0)[0] > 0.0       # steers to way-point 1, 5 m ahead
    r.resume_at(0, running=False, now=0.0, reason="paused at way-point 0")
    assert (r.state, r.index, r.reason) == (State.PAUSED, 0, "paused at way-point 0")
    for bad in (-1, 2):
        with pytest.raises(ValueError, match=f"cannot resume at way-point {bad}: 2 way-points"):
            r.resume_at(bad, running=True, now=0.0, reason="x")
    with pytest.raises(ValueError, match="0 way-points"):
        _runner(None).resume_at(0, running=True, now=0.0, reason="x")


def test_fail_ends_the_mission_with_the_reason():
    r = _runner()
    r.fail("geofence excursion")
    assert r.state is State.FAILED and r.reason == "geofence excursion"
    assert r.tick(0.0, HERE, 0.0) is None


def test_a_time_jump_restarts_the_mission_from_waypoint_0_even_after_it_ended():
    r = _runner(TWO)
    r.tick(0.0, HERE, 0.0)
    assert r.index == 1
    r.fail("x")
    r.restart_after_time_jump(0.0)
    assert r.state is State.RUNNING and r.index == 0
    assert r.reason == "time went backwards: follower reset"
    assert r.counters.time_backwards == 1
    r.pause()
    r.restart_after_time_jump(0.0)
    assert r.state is State.PAUSED and r.counters.time_backwards == 2
    idle = _runner(FAR, autostart=False)
    idle.restart_after_time_jump(0.0)
    assert idle.state is State.IDLE


def test_the_mission_timeout_runs_from_the_first_step_with_odometry():
    r = _runner(FAR, mission_timeout=2.0)
    assert r.tick(10.0, None, math.inf) == (0.0, 0.0)          # no odometry yet: no clock
    assert r.tick(11.0, HERE, 0.0)[0] > 0.0                    # the clock starts here
    assert r.tick(13.0, HERE, 0.0)[0] > 0.0                    # 2 s: not beyond
    assert r.tick(13.01, HERE, 0.0) == (0.0, 0.0)
    assert r.state is State.FAILED and r.reason == "mission_timeout 2 s exceeded"


def test_stale_odometry_is_held_at_zero_counted_once_and_resumed():
    r = _runner(FAR, odom_timeout=0.5)
    assert r.tick(0.0, HERE, 0.5)[0] > 0.0                     # 0.5 s old: still fresh
    assert r.tick(0.1, HERE, 0.51) == (0.0, 0.0)
    assert r.stale and r.reason == "odometry stale: holding zero"
    assert r.tick(0.2, None, math.inf) == (0.0, 0.0)
    assert r.counters.stale_events == 1
    assert r.tick(0.3, HERE, math.nan) == (0.0, 0.0)           # an age that is not a number
    assert r.tick(0.4, HERE, 0.0)[0] > 0.0
    assert r.stale is False and r.reason == "odometry fresh again: resumed"
    r.tick(0.5, HERE, 1.0)
    assert r.counters.stale_events == 2


def test_success_reports_every_waypoint_and_then_silence():
    r = _runner(TWO)
    assert r.tick(0.0, HERE, 0.0)[0] > 0.0                    # on way-point 0: on to 1
    assert r.tick(0.05, Pose(5.0, 0.0, 0.0), 0.0) == (0.0, 0.0)
    assert r.state is State.SUCCEEDED and r.reason == "all 2 way-points reached"
    assert r.reached == r.total == 2
    assert r.sigma == 0.0
    assert r.tick(0.1, HERE, 0.0) is None


def test_configure_applies_new_tolerances_and_law_to_the_running_mission():
    r = _runner(FAR)
    near = Pose(4.95, 0.0, 0.0)                                # Sigma 0.05
    assert r.tick(0.0, near, 0.0) is not None and r.state is State.RUNNING
    r.configure(make_law("astolfi"), tolerance=0.0, goal_tolerance=0.06, odom_timeout=0.2,
                mission_timeout=0.0)
    assert r.law.name == "astolfi" and (r.odom_timeout, r.goal_tolerance) == (0.2, 0.06)
    assert r.tick(0.1, near, 0.0) == (0.0, 0.0) and r.state is State.SUCCEEDED
    # a zero override means the mission's own value
    r = _runner(FAR, goal_tolerance=0.06)
    assert r.tick(0.0, near, 0.0) == (0.0, 0.0) and r.state is State.SUCCEEDED
    r = _runner(FAR, tolerance=0.0, goal_tolerance=0.0)
    assert r.tick(0.0, near, 0.0)[0] > 0.0


def test_counters_report_only_the_input_events_that_grew():
    c = Counters()
    before = c.as_dict()
    assert set(before) >= set(INPUT_EVENTS) and all(v == 0 for v in before.values())
    c.odom_jump += 2
    c.stale_events += 1                      # not an input event
    c.nonfinite_cmd += 1
    assert c.events_since(before) == {"odom_jump": 2, "nonfinite_cmd": 1}
    assert c.events_since(c.as_dict()) == {}
    assert c.events_since({}) == {"odom_jump": 2, "nonfinite_cmd": 1}


# -- ControllerCore -----------------------------------------------------------------------------

T0 = 1000.0


def _core(sim_time: bool = False, **overrides: object) -> tuple[ControllerCore, list, list]:
    values = {"law": "robust", "stall_timeout": 0.0} | overrides
    ctl, _ = node_configs(values, {})
    logs: list[tuple[str, str]] = []
    restarts: list[int] = []
    core = ControllerCore(ctl, sim_time=sim_time, log=lambda lv, m: logs.append((lv, m)),
                          on_restart=lambda: restarts.append(1))
    core.set_mission(FAR, T0)
    return core, logs, restarts


def test_before_odometry_a_running_mission_commands_zero_and_says_why():
    core, _, _ = _core()
    out = core.on_timer(T0)
    assert out == Output(0.0, 0.0, T0)
    assert core.runner.reason == "waiting for odometry" and core.runner.state is State.RUNNING
    out = core.on_odom(T0 + 0.05, T0 + 0.05, HERE)
    assert out is not None and out.v > 0.0
    assert core.runner.reason == "odometry received: running"


def test_rejected_odometry_is_counted_by_kind_and_moves_nothing():
    core, logs, _ = _core()
    assert core.on_odom(T0, T0, HERE, "nonfinite") is None
    assert core.on_odom(T0, T0, HERE, "quaternion") is None
    c = core.runner.counters
    assert (c.odom_nonfinite, c.odom_bad_quaternion) == (1, 1) and core.odom_pose is None
    core.on_odom(T0, T0, HERE)
    assert core.on_odom(T0 + 0.05, T0 + 0.05, Pose(3.0, 0.0, 0.0)) is None   # a jump
    assert c.odom_jump == 1 and core.odom_pose == HERE
    core.on_imu(T0 + 0.05, 0.0, "nonfinite")
    core.on_imu(T0 + 0.05, 0.0, "quaternion")
    assert (c.imu_nonfinite, c.imu_bad_quaternion) == (1, 1) and core.imu_yaw is None
    assert logs == []


def test_a_relocation_is_accepted_after_confirmation_and_logged():
    core, logs, restarts = _core()
    core.on_odom(T0, T0, HERE)
    far = Pose(2.0, 1.0, 0.0)
    for k in (1, 2):
        assert core.on_odom(T0 + 0.05 * k, T0 + 0.05 * k, far) is None
    out = core.on_odom(T0 + 0.15, T0 + 0.15, far)
    assert out is not None and core.odom_pose == far
    assert core.runner.counters.odom_relocated == 1
    assert logs == [("warning", "odometry relocated to (2.000, 1.000)")] and restarts == []


def test_stamps_going_back_restart_the_mission_and_tell_the_node():
    core, logs, restarts = _core()
    core.on_odom(T0, T0, HERE)
    core.on_odom(T0 + 0.05, T0 - 5.0, HERE)
    assert restarts == [1] and core.runner.counters.time_backwards == 1
    assert ("warning", "odometry stamps went backwards: follower reset") in logs
    assert core.odom_stamp == T0 - 5.0 and core.odom_rx == T0 + 0.05


def test_the_clock_going_back_restarts_and_forgets_the_old_samples():
    core, logs, restarts = _core()
    core.on_imu(T0, 0.2)
    core.on_odom(T0, T0, HERE)
    out = core.on_timer(T0 - 2.0)
    assert restarts == [1] and core.runner.counters.time_backwards == 1
    assert logs[0][0] == "info" and logs[0][1].startswith("IMU heading aligned")   # the pair
    assert logs[1:] == [("warning", "time went backwards by 2.000 s: follower reset")]
    assert (core.odom_rx, core.imu_rx) == (None, None)
    assert core.odom_stamp == -math.inf
    assert out is not None and (out.v, out.w) == (0.0, 0.0)   # its odometry is forgotten: stale
    core.check_clock(T0 - 2.0 + 0.5e-6)                       # within a microsecond: not back
    assert restarts == [1]


def test_configure_takes_the_new_law_and_speed_bound_and_keeps_the_mission():
    core, _, _ = _core()
    core.on_odom(T0, T0, HERE)
    ctl, _ = node_configs({"law": "astolfi", "v_max": 0.3, "c": 0.2, "x_icr": 0.05,
                           "stall_timeout": 0.0}, {})
    core.configure(ctl)
    assert core.cfg is ctl and core.runner.law.name == "astolfi"
    assert core.guard.max_speed == OdomGuard.speed_bound(0.3, 0.05, 0.2)
    assert core.runner.mission == FAR and core.runner.state is State.RUNNING
    out = core.on_odom(T0 + 0.05, T0 + 0.05, HERE)
    assert out is not None and abs(out.v) + 0.2 * abs(out.w) == pytest.approx(0.3, rel=1e-9)


def test_zero_goes_out_through_the_output_path_with_the_stamp_rule():
    core, _, _ = _core()
    core.on_odom(T0, T0, HERE)
    assert core.zero(T0 + 1.0) == Output(0.0, 0.0, T0 + 1.0)
    assert core.last_cmd == (0.0, 0.0) and core.cmd_stamp == T0 + 1.0
    assert core.status_time(T0 + 1.0) == T0 + 1.0
    # simulated time: a sample stamped ahead of the clock is the coming tick's state, and what
    # answers it (a command, the status) carries its stamp
    sim, _, _ = _core(sim_time=True)
    sim.check_clock(10.0)
    out = sim.on_odom(10.0, 10.05, HERE)
    assert out is not None and out.stamp == 10.05 and sim.status_time(10.0) == 10.05
    assert sim.zero(10.0).stamp == 10.05
    assert sim.status_time(10.1) == 10.1
    late = sim.on_odom(10.2, 10.1, HERE)          # a late sample: the tick's timer answers it
    assert late is None
    assert sim.on_timer(10.2).stamp == 10.2


def test_in_simulated_time_the_timer_steps_once_per_tick_without_an_answer():
    sim, _, _ = _core(sim_time=True)
    sim.check_clock(10.0)
    assert sim.on_odom(10.0, 10.05, HERE) is not None            # answered: stamped 10.05
    assert sim.on_timer(10.05) is None                           # the tick had its command
    out = sim.on_timer(10.1)                                     # no sample for 10.1: steps
    assert out is not None and out.stamp == 10.1
    assert sim.on_timer(10.1 - 5e-10) is None



# -- ControllerCore: edges of its timing rules, counters that count, the defaults ---------------

def test_counters_count_every_event():
    core, _, _ = _core()
    for k in range(2):
        core.on_odom(T0, T0, HERE, "nonfinite")
        core.on_odom(T0, T0, HERE, "quaternion")
        core.on_imu(T0, 0.0, "nonfinite")
        core.on_imu(T0, 0.0, "quaternion")
        core.output(math.nan, 0.0, T0)
    core.on_odom(T0, T0, HERE)
    for k in (1, 2):
        core.on_odom(T0 + 0.01 * k, T0 + 0.01 * k, Pose(3.0, 0.0, 0.0))     # jumps
    c = core.runner.counters
    assert (c.odom_nonfinite, c.odom_bad_quaternion, c.imu_nonfinite, c.imu_bad_quaternion,
            c.nonfinite_cmd, c.odom_jump) == (2, 2, 2, 2, 2, 2)


def test_two_relocations_count_two():
    core, _, _ = _core()
    t = T0
    for place in (HERE, Pose(2.0, 0.0, 0.0), HERE):
        for _ in range(3 if place is not HERE or t > T0 else 1):
            t += 0.01
            core.on_odom(t, t, place)
    assert core.runner.counters.odom_relocated == 2


def test_the_default_clock_is_the_system_clock():
    ctl, _ = node_configs({"law": "robust", "stall_timeout": 0.0}, {})
    core = ControllerCore(ctl)
    assert core.sim_time is False and core.last_cmd == (0.0, 0.0)
    core.set_mission(FAR, T0)
    out = core.on_odom(T0, T0 - 1.0, HERE)            # stamped in the past: answered at once
    assert out is not None and out.stamp == T0


def test_the_mission_timeout_reaches_the_runner():
    core, _, _ = _core(mission_timeout=1.0)
    assert core.on_odom(T0, T0, HERE).v > 0.0
    assert core.on_odom(T0 + 1.0, T0 + 1.0, HERE).v > 0.0
    out = core.on_odom(T0 + 1.01, T0 + 1.01, HERE)
    assert (out.v, out.w) == (0.0, 0.0) and core.runner.state is State.FAILED
    assert core.on_timer(T0 + 1.2) is None                   # ended: nothing more to send


def test_the_watchdog_edges_on_an_exact_period():
    core, _, _ = _core(control_rate=16.0)                    # period 1/16 s, exact in binary
    core.on_odom(T0, T0, HERE)
    assert core.on_timer(T0) is None                         # age 0: fresh
    assert core.on_timer(T0 + 0.09375) is None               # exactly 1.5 periods
    assert core.on_timer(T0 + 0.09375 + 1e-9) is not None


def test_the_clock_going_back_by_more_than_a_microsecond_restarts():
    core, logs, restarts = _core()
    core.check_clock(1.0)
    core.check_clock(1.0 - 1e-6)                              # exactly a microsecond: not yet
    assert restarts == []
    core.check_clock(1.0 - 1e-6)
    core.check_clock(0.5)
    assert restarts == [1] and core.runner.counters.time_backwards == 1


def test_in_simulated_time_what_came_before_the_first_clock_is_retimed_once():
    core, _, _ = _core(sim_time=True, use_imu_yaw=True, odom_timeout=0.5)
    core.on_imu(0.0, HERE.theta)
    core.on_odom(0.0, 0.0, HERE)                              # the pair that aligns the IMU
    core.on_imu(0.0, HERE.theta + 0.05)                       # then it turns a little
    core.check_clock(5.0)                                     # the first clock
    assert (core.odom_rx, core.imu_rx) == (5.0, 5.0)
    assert core.control_pose(5.2).theta == pytest.approx(HERE.theta + 0.05)   # IMU: fresh
    # later, a clock that went back to 0 is a time jump, not "no clock yet"
    core.check_clock(0.0)
    core.on_odom(0.0, 0.05, HERE)
    core.check_clock(0.6)
    assert core.odom_rx == 0.0
    assert core.step(0.6) == Output(0.0, 0.0, 0.6) and core.runner.stale


def test_in_simulated_time_a_sample_stamped_at_the_clock_is_answered_unless_the_tick_was():
    """The tick's /clock came before its state: the state is answered at once, stamped at the
    tick (ROS resets a sim-time timer when the first /clock arrives, so no timer would answer
    tick 0 and lock-step would wait for ever); if the tick's timer answered first, the late
    state waits for the next tick."""
    core, _, _ = _core(sim_time=True)
    core.check_clock(10.0)
    out = core.on_odom(10.0, 10.0, HERE)                      # no command for 10.0 yet
    assert out is not None and out.stamp == 10.0 and out.v > 0.0
    assert core.on_timer(10.0) is None                         # the tick had its command
    assert core.on_odom(10.0, 10.0, HERE) is None              # a resent copy: answered already
    assert core.status_time(10.0) == 10.0
    timer_first, _, _ = _core(sim_time=True)
    timer_first.check_clock(10.0)
    timer_first.on_odom(10.0, 10.05, HERE)                     # tick 10.05 answered ahead
    timer_first.check_clock(10.1)
    first = timer_first.on_timer(10.1)                         # no sample for 10.1 yet
    assert first is not None and first.stamp == 10.1
    assert timer_first.on_odom(10.1, 10.1, HERE) is None       # its state came after


def test_before_any_sample_the_status_refers_to_the_clock():
    core, _, _ = _core(sim_time=True)
    core.check_clock(3.0)
    assert core.status_time(3.0) == 3.0
    assert core.zero(3.0).stamp == 3.0
    late, _, _ = _core(sim_time=True)
    late.check_clock(3.0)
    assert late.on_odom(3.0, 2.95, HERE) is None              # late: no command yet
    out = late.on_timer(3.0)
    assert out is not None and out.v > 0.0


def test_a_paused_core_sends_nothing():
    core, _, _ = _core()
    core.on_odom(T0, T0, HERE)
    core.runner.pause()
    assert core.step(T0 + 0.05) is None
    assert core.on_odom(T0 + 0.1, T0 + 0.1, HERE) is None


def test_the_configuration_carries_every_value_and_names_what_is_wrong():
    from ssmr_control.control.config import ConfigError
    from ssmr_control.control.geofence import Geofence
    from ssmr_control.core.laws import ALL_LAW_NAMES

    ctl, _ = node_configs({"geofence_enabled": True, "geofence_x_min": -1.0,
                           "geofence_x_max": 2.0, "geofence_y_min": -3.0, "geofence_y_max": 4.0,
                           "geofence_margin": 0.5, "mission_file": "/m.yaml",
                           "odom_frame": "map", "base_frame": "base_link", "resume": False,
                           "state_file": "/s.json", "stall_timeout": 7.0}, {})
    assert ctl.geofence == Geofence(True, -1.0, 2.0, -3.0, 4.0, margin=0.5)
    assert (ctl.mission_file, ctl.odom_frame, ctl.base_frame) == ("/m.yaml", "map", "base_link")
    assert (ctl.resume, ctl.state_file, ctl.stall_timeout) == (False, "/s.json", 7.0)
    default, _ = node_configs({}, {})
    assert default.resume is True and default.state_file == ""
    with pytest.raises(ConfigError) as exc:
        node_configs({"law": "nope"}, {})
    assert str(exc.value) == f"law 'nope' is unknown; choose one of {', '.join(ALL_LAW_NAMES)}"
    with pytest.raises(ConfigError) as exc:
        node_configs({"deadband_v": 0.15, "deadband_w": 0.5}, {})
    assert str(exc.value) == "deadband_v + c * deadband_w must be below v_max"
    with pytest.raises(ConfigError) as exc:
        node_configs({"geofence_enabled": True, "geofence_x_min": 1.0, "geofence_x_max": 0.0}, {})
    assert str(exc.value) == "geofence_x_min (1) must be < geofence_x_max (0)"


def test_the_fake_robot_configuration_carries_every_value():
    from ssmr_control.control.config import ConfigError
    from ssmr_control.control.robot_config import FAKE_ROBOT_PARAMS, fake_robot_config

    base = {s.name: s.default for s in FAKE_ROBOT_PARAMS}
    over = {"quantize": True, "faults": "noise", "fault_seed": 7, "use_stamped_cmd_vel": False,
            "lockstep": True, "lockstep_dt": 0.02, "lockstep_wait": 0.1,
            "lockstep_patience": 3.0, "publish_tf": True, "odom_frame": "o", "base_frame": "b",
            "imu_frame": "i", "plant": "mujoco", "mujoco.seed": 5.0, "mujoco.timestep": 0.002,
            "initial_pose": [1.0, -2.0, 0.5], "fault.pose_noise": 0.01}
    r = fake_robot_config(base | over)
    assert (r.quantize, r.fault_spec, r.fault_seed, r.use_stamped_cmd_vel, r.lockstep,
            r.lockstep_dt, r.lockstep_wait, r.lockstep_patience, r.publish_tf, r.odom_frame,
            r.base_frame, r.imu_frame, r.plant) == (
        True, "noise", 7, False, True, 0.02, 0.1, 3.0, True, "o", "b", "i", "mujoco")
    assert r.initial_pose == Pose(1.0, -2.0, 0.5)
    assert r.faults.quantize and r.faults.pose_noise == 0.01
    assert r.mujoco.seed == 5 and isinstance(r.mujoco.seed, int) and r.mujoco.timestep == 0.002
    plain = fake_robot_config(base)
    assert plain.plant == "kinematic" and not plain.faults.quantize
    from ssmr_control.sim.mujoco_plant import MujocoParams
    assert plain.mujoco == MujocoParams()             # the declared defaults are its own
    # the edges: a range includes its ends; a start pose is within (not at) 1e4
    assert fake_robot_config(base | {"cmd_timeout": 60.0}).cmd_timeout == 60.0
    assert fake_robot_config(base | {"initial_pose": [9999.0, 0.0, 0.0]}).initial_pose.x == 9999.0
    with pytest.raises(ConfigError) as exc:
        fake_robot_config(base | {"initial_pose": [1e4, 0.0, 0.0]})
    assert str(exc.value) == "initial_pose [10000.0, 0.0, 0.0] must be finite and within 1e4"
    with pytest.raises(ConfigError) as exc:
        fake_robot_config(base | {"plant": "MUJOCO"})
    assert str(exc.value) == "plant must be 'kinematic' or 'mujoco', got 'MUJOCO'"
    with pytest.raises(ConfigError) as exc:
        fake_robot_config(base | {"faults": "bogus"})
    assert "bogus" in str(exc.value)


# -- more edges -----------------------------------------------------------------------------------

def test_the_speed_bound_and_the_exact_jump_allowance():
    assert OdomGuard.speed_bound(0.2, 0.045, 0.1435) == pytest.approx(0.2 * (1 + 0.045 / 0.1435))
    assert OdomGuard.speed_bound(0.5, -0.1, 0.25) == pytest.approx(0.5 * 1.4)
    from ssmr_control.control.guard import JUMP_MARGIN, Verdict

    g = OdomGuard(0.3)
    g.check(1.0, 1.0, HERE)
    assert g.check(1.0, 1.0, Pose(JUMP_MARGIN, 0.0, 0.0)) is Verdict.OK    # exactly allowed


def test_a_geofence_may_have_no_margin_but_not_an_empty_box():
    from ssmr_control.control.geofence import Geofence, GeofenceError

    assert Geofence(True, 0.0, 1.0, 0.0, 1.0, margin=0.0).excursion(1.0, 1.0) is None
    with pytest.raises(GeofenceError, match="geofence_y_min"):
        Geofence(True, 0.0, 1.0, 2.0, 2.0)


def test_a_tolerance_override_below_one_is_used():
    r = MissionRunner(make_law("robust"), tolerance=0.5)
    r.set_mission(TWO, autostart=True, now=0.0)
    r.tick(0.0, Pose(0.3, 0.0, 0.0), 0.0)              # Sigma 0.3 to way-point 0: passed
    assert r.index == 1


def test_a_new_mission_while_running_restarts_the_mission_clock():
    r = MissionRunner(make_law("robust"), mission_timeout=1.0)
    r.set_mission(FAR, autostart=True, now=0.0)
    r.tick(0.0, HERE, 0.0)
    r.set_mission(TWO, autostart=True, now=5.0)
    assert r.tick(5.0, Pose(-1.0, 0.0, 0.0), 0.0)[0] > 0.0      # not 5 s since the first start
    assert r.tick(6.5, Pose(-1.0, 0.0, 0.0), 0.0) == (0.0, 0.0) and r.state is State.FAILED


def test_events_since_is_the_increase():
    c = Counters()
    c.odom_jump = 3
    assert c.events_since({"odom_jump": 1}) == {"odom_jump": 2}


def test_in_simulated_time_the_timer_edge_is_a_nanosecond():
    core, _, _ = _core(sim_time=True)
    core.check_clock(10.0)
    core.on_odom(10.0, 10.05, HERE)                            # answered, stamped 10.05
    assert core.on_timer(10.05 + 1e-9) is None                 # within a nanosecond of it
    assert core.on_timer(10.05 + 3e-9) is not None


def test_the_stamped_command_flag_defaults_to_true():
    from ssmr_control.control.robot_config import FAKE_ROBOT_PARAMS, fake_robot_config

    r = fake_robot_config({s.name: s.default for s in FAKE_ROBOT_PARAMS})
    assert r.use_stamped_cmd_vel is True and r.lockstep is False


def test_graceful_drives_at_a_bearing_of_exactly_a_right_angle():
    v, _ = make_law("graceful")(0.0, -1.0, 0.0)               # the goal exactly abeam
    assert v > 0.0


def test_mppi_reset_starts_it_afresh():
    a, b = make_law("mppi"), make_law("mppi")
    e = (-0.4, 0.1, 0.2)
    first = a.plan(*e)
    a.plan(*e)
    a.reset()
    assert a.plan(*e) == first == b.plan(*e)
