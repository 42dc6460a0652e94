"""Pure parts of the nodes, without DDS: plant, conversions, odometry guard, runner, parameters."""

from __future__ import annotations

import math

from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Path as PathMsg
import pytest

from ssmr_control.control.config import (
    CONTROLLER_PARAMS,
    NODE_V_MAX,
    ConfigError,
    controller_config,
)
from ssmr_control.control.guard import CONFIRM, OdomGuard, Verdict
from ssmr_control.control.robot_config import FAKE_ROBOT_PARAMS, fake_robot_config
from ssmr_control.control.runner import MissionRunner, State
from ssmr_control.core.laws import make_law
from ssmr_control.core.model import rk4_step
from ssmr_control.core.params import ControlParams
from ssmr_control.core.transforms import Pose
from ssmr_control.io.mission import MissionError, parse_mission
from ssmr_control.ros.conversions import (
    fill_twist,
    mission_from_path,
    odom_sample,
    quaternion_from_yaw,
    sec_to_stamp,
    stamp_to_sec,
    twist_values,
    yaw_from_quaternion,
)
from ssmr_control.sim.plant import Quantize, SkidSteerPlant, WheelSpeedLimit, quantize_centi

from rosutil import odom

angles = st.floats(-math.pi + 1e-9, math.pi, allow_nan=False)


# -- plant ------------------------------------------------------------------------------
def test_plant_matches_rk4_of_eq2_at_its_internal_step():
    p = SkidSteerPlant(x_icr=0.05, dt=1e-3, initial_pose=Pose(0.5, 0.2, 0.1), cmd_timeout=0.0)
    p.command(0.12, -0.7, 0.0)
    m = p.advance(2.0)
    x, y, th = 0.5, 0.2, 0.1
    for _ in range(2000):
        x, y, th = rk4_step(x, y, th, 0.12, -0.7, 0.05, 1e-3)
    assert (m.pose.x, m.pose.y) == pytest.approx((x, y), abs=1e-9)
    assert m.pose.theta == pytest.approx(math.atan2(math.sin(th), math.cos(th)))
    assert m.v_y == pytest.approx(-0.05 * -0.7)


def test_plant_command_timeout_stops_and_nonfinite_command_is_a_stop():
    p = SkidSteerPlant(cmd_timeout=0.5)
    p.command(0.1, 0.0, 0.0)
    a = p.advance(0.5).pose.x
    b = p.advance(3.0).pose.x
    assert a == pytest.approx(0.05, abs=1e-6) and b == pytest.approx(a, abs=2e-3)
    p.command(math.nan, 0.3, 3.0)
    m = p.advance(4.0)
    assert m.v == 0.0 and m.w == 0.0 and math.isfinite(m.pose.x)


def test_plant_reset_clears_the_command():
    p = SkidSteerPlant(initial_pose=Pose(1.0, 2.0, 0.5), cmd_timeout=0.0)
    p.command(0.2, 0.2, 0.0)
    p.advance(1.0)
    p.reset()
    assert p.pose == Pose(1.0, 2.0, 0.5)
    assert p.advance(3.0).pose == Pose(1.0, 2.0, 0.5)      # at rest: the old command is gone


def test_plant_clock_jump_back_moves_the_clock_without_integrating():
    """A command in force, then a time earlier than the plant's: no motion, the clock goes
    back; from there it integrates the command again (eq. 2, a straight line here)."""
    p = SkidSteerPlant(initial_pose=Pose(1.0, 2.0, 0.0), cmd_timeout=0.0)
    p.command(0.1, 0.0, 0.0)
    at = p.advance(1.0).pose
    assert at.x == pytest.approx(1.1, abs=1e-12)
    back = p.advance(0.2)
    assert (back.pose, back.t) == (at, 0.2)                 # the command holds, nothing moved
    assert p.advance(0.7).pose.x == pytest.approx(1.1 + 0.1 * 0.5, abs=1e-12)


#: The OpenCR bridge's int32(x * 100) / 100, worked out by hand: truncation toward zero.
QUANTIZE_TABLE = [
    (0.0, 0.0), (0.004, 0.0), (0.0099, 0.0), (0.01, 0.01), (0.0199, 0.01), (0.157, 0.15),
    (0.2, 0.2), (0.999, 0.99), (1.0, 1.0), (1.234, 1.23), (-0.004, 0.0), (-0.0099, 0.0),
    (-0.01, -0.01), (-0.033, -0.03), (-0.157, -0.15), (-0.999, -0.99), (-1.5, -1.5), (2.5, 2.5),
]


@pytest.mark.parametrize("value, expected", QUANTIZE_TABLE)
def test_quantize_matches_the_bridge_table(value, expected):
    assert quantize_centi(value) == pytest.approx(expected, abs=1e-12)


@given(st.floats(-1.0, 1.0))
def test_quantize_truncates_toward_zero_to_a_hundredth(v):
    q = quantize_centi(v)
    assert abs(q) <= abs(v) + 1e-12 and abs(v - q) < 0.01 + 1e-12
    assert q == pytest.approx(round(q, 2), abs=1e-12)         # on the 0.01 grid
    assert math.copysign(1.0, q) == math.copysign(1.0, v) or q == 0.0


def test_quantize_dead_band_and_wheel_limit_stages():
    assert Quantize()(0.0099, -0.0099, 0.0) == (0.0, 0.0)
    assert Quantize()(0.157, -0.033, 0.0) == (0.15, -0.03)
    lim = WheelSpeedLimit(0.22, 0.1435)
    v, w = lim(0.3, 1.0, 0.0)
    assert max(abs(v - 0.1435 * w), abs(v + 0.1435 * w)) == pytest.approx(0.22)
    assert lim(0.1, 0.1, 0.0) == pytest.approx((0.1, 0.1))
    p = SkidSteerPlant(stages=[Quantize()], cmd_timeout=0.0)
    p.command(0.009, 0.009, 0.0)
    assert p.advance(1.0).pose == Pose(0.0, 0.0, 0.0)


# -- conversions --------------------------------------------------------------------------
@given(angles)
def test_yaw_quaternion_round_trip(theta):
    q = quaternion_from_yaw(theta)
    assert math.isclose(yaw_from_quaternion(q.x, q.y, q.z, q.w), theta, abs_tol=1e-9) or \
        abs(abs(theta) - math.pi) < 1e-9


@given(st.floats(0, 1e6))
def test_stamp_round_trip(t):
    assert stamp_to_sec(sec_to_stamp(t)) == pytest.approx(t, abs=1e-9 * max(1.0, t))


def test_odom_sample_flags_nonfinite_and_unnormalised():
    stamp = sec_to_stamp(1.5)
    assert odom_sample(odom(1.0, 2.0, 0.3, stamp)) == (1.5, Pose(1.0, 2.0, pytest.approx(0.3)), "")
    m = odom(1.0, 2.0, 0.3, stamp)
    m.pose.pose.position.x = math.nan
    assert odom_sample(m).problem == "nonfinite"
    m = odom(1.0, 2.0, 0.3, stamp)
    m.pose.pose.orientation.w = 2.0
    assert odom_sample(m).problem == "quaternion"


def test_twist_conversions_both_types():
    for msg in (Twist(), TwistStamped()):
        fill_twist(msg, 0.1, -0.2)
        assert twist_values(msg) == (0.1, -0.2)


def _path(poses, frame="odom"):
    msg = PathMsg()
    msg.header.frame_id = frame
    for x, y, th in poses:
        ps = PoseStamped()
        ps.pose.position.x, ps.pose.position.y = x, y
        ps.pose.orientation = quaternion_from_yaw(th)
        msg.poses.append(ps)
    return msg


def test_mission_from_path_takes_yaw_from_quaternions():
    m = mission_from_path(_path([(1.0, 0.5, 0.3), (2.0, 1.0, -1.0)]), frame_id="odom", tolerance=0.1, goal_tolerance=0.01)
    assert [tuple(round(v, 12) for v in w) for w in m.waypoints] == [(1.0, 0.5, 0.3), (2.0, 1.0, -1.0)]
    assert (m.tolerance, m.goal_tolerance) == (0.1, 0.01)


@pytest.mark.parametrize("mutate, words", [
    (lambda p: setattr(p.poses[1].pose.orientation, "w", 0.0), "waypoint 1: field 'orientation' has norm"),
    (lambda p: setattr(p.poses[0].pose.orientation, "z", math.nan), "waypoint 0: field 'orientation' is not finite"),
    (lambda p: setattr(p.poses[1].pose.position, "x", math.inf), "waypoint 1: field 'x'"),
    (lambda p: setattr(p.poses[0].pose.position, "y", 1e9), "waypoint 0: field 'y'"),
    (lambda p: setattr(p.header, "frame_id", "map"), "frame_id is 'map'"),
    (lambda p: p.poses.clear(), "empty"),
])
def test_mission_from_path_rejects_all_or_nothing(mutate, words):
    p = _path([(1.0, 0.5, 0.3), (2.0, 1.0, -1.0)])
    mutate(p)
    with pytest.raises(MissionError, match="~/waypoints") as e:
        mission_from_path(p, frame_id="odom", tolerance=0.1, goal_tolerance=0.01)
    assert words in str(e.value)


# -- odometry guard ---------------------------------------------------------------------------
def test_guard_rejects_jumps_accepts_a_confirmed_relocation_and_detects_time_going_back():
    g = OdomGuard(OdomGuard.speed_bound(0.2, 0.045, 0.1435))
    assert g.check(0.0, 0.0, Pose(0, 0, 0)) is Verdict.OK
    assert g.check(0.05, 0.05, Pose(0.01, 0, 0)) is Verdict.OK
    verdicts = [g.check(0.05 * (2 + k), 0.05 * (2 + k), Pose(5.0, 0, 0)) for k in range(CONFIRM)]
    assert verdicts == [Verdict.JUMP] * (CONFIRM - 1) + [Verdict.RELOCATED]
    assert g.check(1.0, 1.0, Pose(5.01, 0, 0)) is Verdict.OK
    assert g.check(0.5, 1.1, Pose(5.01, 0, 0)) is Verdict.TIME_BACKWARDS
    # A single outlier between good samples is dropped and does not disturb the reference.
    assert g.check(0.6, 1.15, Pose(9.0, 9.0, 0)) is Verdict.JUMP
    assert g.check(0.65, 1.2, Pose(5.02, 0, 0)) is Verdict.OK


@settings(max_examples=50)
@given(st.floats(0.01, 1.0), st.floats(-1, 1), st.floats(-1, 1))
def test_guard_accepts_any_motion_the_rhombus_allows(dt, a, b):
    g = OdomGuard(OdomGuard.speed_bound(0.2, 0.045, 0.1435))
    g.check(0.0, 0.0, Pose(0, 0, 0))
    speed = 0.2 * (1 + 0.045 / 0.1435)
    d = speed * dt
    n = math.hypot(a, b) or 1.0
    assert g.check(dt, dt, Pose(d * a / n, d * b / n, 0)) is Verdict.OK


# -- runner ----------------------------------------------------------------------------------
def _runner(**kw):
    return MissionRunner(make_law("robust"), odom_timeout=0.5, **kw)


def test_runner_states_and_stale_zero():
    r = _runner()
    assert r.tick(0.0, Pose(0, 0, 0), 0.0) is None
    assert not r.start(0.0)[0]
    r.set_mission(parse_mission({"waypoints": [{"x": 1, "y": 0, "theta": 0}]}), autostart=True, now=0.0)
    assert r.state is State.RUNNING
    v, w = r.tick(0.05, Pose(0, 0, 0), 0.01)
    assert v > 0
    assert r.tick(0.1, Pose(0, 0, 0), 0.6) == (0.0, 0.0) and r.stale
    assert r.tick(0.15, Pose(0, 0, 0), 0.0)[0] > 0 and not r.stale
    assert r.pause()[0] and r.tick(0.2, Pose(0, 0, 0), 0.0) is None
    assert r.resume()[0] and r.state is State.RUNNING
    assert r.tick(0.25, Pose(1, 0, 0), 0.0) == (0.0, 0.0) and r.state is State.SUCCEEDED
    assert r.reached == 1 and r.tick(0.3, Pose(1, 0, 0), 0.0) is None


def test_runner_time_jump_restarts_and_mission_timeout_fails():
    r = _runner(mission_timeout=1.0)
    r.set_mission(parse_mission({"waypoints": [{"x": 1, "y": 0, "theta": 0}, {"x": 2, "y": 0, "theta": 0}]}),
                  autostart=True, now=0.0)
    r.tick(0.1, Pose(1, 0, 0), 0.0)
    assert r.index == 1
    r.restart_after_time_jump(0.0)
    assert r.index == 0 and r.state is State.RUNNING and r.counters.time_backwards == 1
    assert r.tick(2.0, Pose(0, 0, 0), 0.0)[0] > 0.0       # the restarted mission's first step
    assert r.tick(2.9, Pose(0, 0, 0), 0.0)[0] > 0.0 and r.state is State.RUNNING
    assert r.tick(3.1, Pose(0, 0, 0), 0.0) == (0.0, 0.0) and r.state is State.FAILED


def test_mission_timeout_counts_from_the_first_step_with_odometry():
    """On simulated time a mission_file is loaded (and started) before the first /clock, when
    the node's clock reads 0; the first odometry may come at t = 1.7e9 (a bag's time). The
    timeout counts from that first step, not from the load."""
    r = _runner(mission_timeout=10.0)
    r.set_mission(parse_mission({"waypoints": [{"x": 1, "y": 0, "theta": 0}]}), autostart=True, now=0.0)
    t0 = 1.7e9
    assert r.tick(t0 - 5.0, None, math.inf) == (0.0, 0.0) and r.stale   # no odometry yet
    assert r.tick(t0, Pose(0, 0, 0), 0.0)[0] > 0.0 and r.state is State.RUNNING
    assert r.tick(t0 + 9.9, Pose(0, 0, 0), 0.0)[0] > 0.0
    assert r.tick(t0 + 10.1, Pose(0, 0, 0), 0.0) == (0.0, 0.0) and r.state is State.FAILED
    assert "mission_timeout" in r.reason


# -- parameters ---------------------------------------------------------------------------------
def _defaults(specs):
    return {s.name: s.default for s in specs}


def test_default_parameters_are_valid_and_are_table1():
    cfg = controller_config(_defaults(CONTROLLER_PARAMS))
    assert (cfg.law, cfg.control.k1, cfg.control_rate, cfg.odom_timeout) == \
        ("robust", 1.2, 20.0, 0.5)
    # v_max is the node's: below the paper's 0.2, which the TurtleBot3's drive cannot reach at
    # its nominal battery voltage (test_mujoco_plant.py shows the effect on steering)
    assert cfg.control.v_max == NODE_V_MAX < ControlParams().v_max
    assert cfg.use_stamped_cmd_vel and cfg.use_imu_yaw
    fr = fake_robot_config(_defaults(FAKE_ROBOT_PARAMS))
    assert fr.cmd_timeout == 1.0 and fr.publish_rate == 20.0 and not fr.quantize


@pytest.mark.parametrize("name, value, words", [
    ("k1", 0.0, "k1 must be > 0"), ("v_max", 0.0, "v_max must be > 0"), ("law", "x", "unknown"),
    ("x_icr", 0.0, "non-zero"), ("control_rate", 0.0, "outside"), ("odom_frame", " ", "empty"),
    ("deadband_v", 0.5, "below v_max"), ("chi", 20.0, "outside"),
])
def test_invalid_controller_values_have_reasons(name, value, words):
    values = _defaults(CONTROLLER_PARAMS) | {name: value}
    if name == "x_icr":   # zero is a unicycle-like pose source: only eq. 17 refuses it
        controller_config(values)
        values["law"] = "paper"
    with pytest.raises(ConfigError, match=words):
        controller_config(values)


def test_invalid_fake_robot_pose():
    with pytest.raises(ConfigError, match="initial_pose"):
        fake_robot_config(_defaults(FAKE_ROBOT_PARAMS) | {"initial_pose": [1.0, 2.0]})


@pytest.mark.parametrize("sim_time", [True, False])
def test_a_sample_received_before_the_first_clock_is_not_stale_at_it(sim_time):
    """In simulated time the clock reads 0 until the first /clock. Odometry that came before
    it is as fresh as the first clock time, so the first step after the clock moves; on the
    system clock a sample 1.05 s old is stale, and the step holds zero."""
    from ssmr_control.control.closedloop import node_configs
    from ssmr_control.control.step import ControllerCore
    from ssmr_control.core.mission import Mission
    from ssmr_control.core.transforms import Pose

    ctl, _ = node_configs({"law": "robust", "odom_timeout": 0.52, "stall_timeout": 0.0}, {})
    core = ControllerCore(ctl, sim_time=sim_time)
    core.set_mission(Mission("far", (Pose(3.0, 0.0, 0.0),), tolerance=0.1, goal_tolerance=1e-3), 0.0)
    first = core.on_odom(0.0, 1.0, Pose(0.0, 0.0, 0.0))   # stamped ahead: answered on arrival
    assert first is not None and first.v > 0.1
    out = core.step(1.05)                                  # the first step on the clock
    assert out is not None
    if sim_time:
        assert out.v == pytest.approx(first.v) and not core.runner.stale
    else:
        assert (out.v, out.w) == (0.0, 0.0) and core.runner.stale


def test_steps_before_the_first_clock_do_not_count_as_time_without_motion():
    """Simulated time: a sample answered while the clock still reads 0 (its /clock came late,
    a loaded machine), then the clock at 3.5 s: that is not 3.5 s of motion commanded and none
    seen (no_motion fired so on a busy machine), nor of no progress."""
    from ssmr_control.control.closedloop import node_configs
    from ssmr_control.control.step import ControllerCore
    from ssmr_control.core.mission import Mission
    from ssmr_control.core.transforms import Pose

    ctl, _ = node_configs({"law": "robust", "stall_timeout": 3.0}, {})
    core = ControllerCore(ctl, sim_time=True)
    core.set_mission(Mission("far", (Pose(3.0, 0.0, 0.0),), tolerance=0.1, goal_tolerance=1e-3), 0.0)
    first = core.on_odom(0.0, 3.45, Pose(0.0, 0.0, 0.0))   # answered while the clock reads 0
    assert first is not None and first.v > 0.1
    out = core.on_odom(3.45, 3.5, Pose(0.0, 0.0, 0.0))      # the clock arrived: 3.45 s
    assert out is not None and out.v > 0.1, core.runner.reason
    assert core.runner.state.value == "running" and not core.findings
