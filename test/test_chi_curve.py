"""chi as a function of the yaw rate: validated, applied where the follower applies chi, and the
same in the batch simulator and the nodes' loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssmr_control.core import ControlParams, Pose, make_law
from ssmr_control.core.follower import posture_command
from ssmr_control.core.params import ParamError
from ssmr_control.core.saturation import chi_at, saturate_chi, turn_rate
from ssmr_control.core.sim import PostureSummary, simulate_posture
from ssmr_lab.batch import simulate_batch

CURVE = ((0.05, 2.0), (0.3, 1.8), (0.8, 1.5))


def test_the_curve_is_interpolated_and_held_beyond_its_ends() -> None:
    p = ControlParams(chi=1.7, chi_curve=CURVE)
    assert chi_at(p, 0.0) == 2.0 and chi_at(p, -0.01) == 2.0
    assert chi_at(p, 0.3) == pytest.approx(1.8) and chi_at(p, -0.3) == pytest.approx(1.8)
    assert chi_at(p, 0.55) == pytest.approx(1.65)
    assert chi_at(p, 5.0) == 1.5
    arr = chi_at(p, np.array([0.0, -0.55, 5.0]))
    assert isinstance(arr, np.ndarray) and list(arr) == pytest.approx([2.0, 1.65, 1.5])
    assert chi_at(ControlParams(chi=1.7), 0.4) == 1.7          # no curve: the single chi
    assert ControlParams(chi_curve=CURVE).chi_max == 2.0


@pytest.mark.parametrize("curve, match", [
    (((0.2, 1.8), (0.1, 1.7)), "point 1: yaw rates must increase"),
    (((-0.1, 1.8),), "point 0: yaw rate must be >= 0"),
    (((0.1, 11.0),), r"point 0: chi must be in \[0.2, 10\]"),
    (((0.1, math.nan),), "point 0 must be finite"),
    (((0.1,),), r"point 0 must be \(yaw rate, chi\)"),
])
def test_a_bad_curve_is_refused_with_the_point_named(curve, match) -> None:
    with pytest.raises(ParamError, match=match):
        ControlParams(chi_curve=curve)


def test_the_command_scales_by_the_curve_at_the_rate_the_robot_turns_and_stays_in_the_rhombus(
) -> None:
    p = ControlParams(chi=1.0, chi_curve=CURVE)
    c, v_max = p.c, p.v_max
    rng = np.random.default_rng(3)
    for v, w in rng.uniform(-1.0, 1.0, (200, 2)) * (0.4, 3.0):
        v1, w_cmd, zeta, chi = saturate_chi(float(v), float(w), p)
        assert abs(v1) + c * abs(w_cmd) <= v_max + 1e-12        # the real wheel speeds
        assert chi == pytest.approx(chi_at(p, w_cmd / chi), abs=0.02)
        assert w_cmd == pytest.approx(chi * zeta * w)
    # unsaturated: exactly chi(|w|) times the law's yaw rate
    v1, w_cmd, zeta, chi = saturate_chi(0.01, 0.55, p)
    assert zeta == 1.0 and chi == pytest.approx(1.65) and w_cmd == pytest.approx(1.65 * 0.55)


def test_a_flat_curve_is_the_single_chi() -> None:
    """The same chi from a curve or the parameter: the same commands, step by step."""
    flat = make_law("robust", ControlParams(chi=1.6, chi_curve=((0.1, 1.6), (1.0, 1.6))))
    single = make_law("robust", ControlParams(chi=1.6))
    a = simulate_posture(flat, Pose(1.0, 0.5, 0.3), t_max=20.0, dt=1e-2)
    b = simulate_posture(single, Pose(1.0, 0.5, 0.3), t_max=20.0, dt=1e-2)
    assert a.completed and np.array_equal(a.w, b.w) and np.array_equal(a.x, b.x)


def test_turn_rate_inverts_the_curve() -> None:
    p = ControlParams(chi_curve=CURVE)
    for w in (-0.7, -0.2, 0.0, 0.04, 0.3, 0.5, 2.0):
        assert turn_rate(p, w * chi_at(p, w)) == pytest.approx(w, abs=1e-12)
    ws = np.linspace(-2.0, 2.0, 41)
    assert turn_rate(p, ws * chi_at(p, ws)) == pytest.approx(ws, abs=1e-12)
    with pytest.raises(ParamError, match="point 1: chi falls too fast"):
        ControlParams(chi_curve=((0.1, 2.0), (0.2, 0.5)))


def test_turn_rate_with_one_chi_a_one_point_curve_and_a_flat_segment() -> None:
    """The command divided by chi: the constant, a curve of one point (held everywhere), and
    a flat segment (slope 0: the quadratic degenerates); below and above the curve the end
    values hold; a scalar gives a float, an array an array."""
    assert turn_rate(ControlParams(chi=1.6), 0.8) == pytest.approx(0.5)
    assert turn_rate(ControlParams(chi=1.6), -0.8) == pytest.approx(-0.5)
    one = ControlParams(chi_curve=((0.3, 2.0),))
    assert turn_rate(one, 0.1) == pytest.approx(0.05) and turn_rate(one, -3.0) == pytest.approx(-1.5)
    flat = ControlParams(chi_curve=((0.1, 1.5), (0.5, 1.5), (1.0, 2.0)))
    for w in (0.02, 0.1, 0.3, 0.5, 0.8, 1.0, 3.0):
        assert turn_rate(flat, w * chi_at(flat, w)) == pytest.approx(w, abs=1e-12)
    assert turn_rate(flat, 0.0) == 0.0
    out = turn_rate(flat, np.array([0.03, 4.0]))
    assert isinstance(out, np.ndarray) and out == pytest.approx([0.02, 2.0])
    assert isinstance(turn_rate(flat, 0.3), float)


def test_the_robot_with_the_curve_turns_as_the_law_asks() -> None:
    """With the plant's chi the controller's curve, the law's yaw rate is what the robot does:
    the closed loop is the chi = 1 loop (the same path), whatever the curve."""
    law = make_law("robust", ControlParams(chi_curve=CURVE, v_max=10.0))
    ideal = make_law("robust", ControlParams(v_max=10.0))
    a = simulate_posture(law, Pose(1.0, 0.5, 0.3), t_max=20.0, dt=1e-2)
    b = simulate_posture(ideal, Pose(1.0, 0.5, 0.3), t_max=20.0, dt=1e-2)
    assert a.completed and b.completed
    assert np.max(np.abs(a.x - b.x)) < 1e-5 and np.max(np.abs(a.theta - b.theta)) < 1e-5
    # the commands differ: chi(|w|) w was sent
    assert np.max(np.abs(a.w - b.w)) > 0.1


@pytest.mark.parametrize("name", ["robust", "astolfi", "pure_pursuit"])
def test_batch_equals_scalar_with_a_curve(name) -> None:
    law = make_law(name, ControlParams(chi=1.7, chi_curve=CURVE, deadband_v=0.01,
                                       deadband_w=0.01))
    starts = np.array([(3.0, 2.0, 1.0), (-2.5, 1.5, -1.0), (1.0, 0.0, math.pi / 2),
                       (0.3, -0.2, 2.0)])
    b = simulate_batch(law, starts, t_max=30.0, dt=1e-2)
    for i, s in enumerate(starts):
        ref = PostureSummary.of(simulate_posture(law, Pose(*s), t_max=30.0, dt=1e-2))
        assert bool(b.converged[i]) == ref.converged
        np.testing.assert_allclose(
            (b.x[i], b.y[i], b.theta[i], b.t_end[i], b.max_wheel_speed[i], b.path_length[i]),
            (ref.final.x, ref.final.y, ref.final.theta, ref.t_end, ref.max_wheel_speed,
             ref.path_length), rtol=0, atol=1e-9)


def test_the_follower_sends_the_curve() -> None:
    law = make_law("robust", ControlParams(chi_curve=CURVE))
    cmd = posture_command(law, Pose(0.3, 0.2, 0.5), Pose(0.0, 0.0, 0.0))
    one = posture_command(make_law("robust"), Pose(0.3, 0.2, 0.5), Pose(0.0, 0.0, 0.0))
    assert cmd.w != one.w and abs(cmd.v) + law.params.c * abs(cmd.w) <= law.params.v_max + 1e-12


def test_the_controller_parameters_carry_the_curve() -> None:
    from ssmr_control.control.config import CONTROLLER_PARAMS, ConfigError, controller_config

    values = {s.name: s.default for s in CONTROLLER_PARAMS}
    assert controller_config(values).control.chi_curve == ()
    values.update(chi_curve_yaw_rate=[0.05, 0.3, 0.8], chi_curve_chi=[2.0, 1.8, 1.5])
    assert controller_config(values).control.chi_curve == CURVE
    with pytest.raises(ConfigError, match="same length, got 3 and 2"):
        controller_config({**values, "chi_curve_chi": [2.0, 1.8]})
    with pytest.raises(ConfigError, match="chi_curve_yaw_rate/chi_curve_chi point 2: yaw rates "
                                          "must increase"):
        controller_config({**values, "chi_curve_yaw_rate": [0.05, 0.3, 0.2]})


def test_the_nodes_loop_applies_the_curve() -> None:
    """The controller core (the node's code, run without DDS) sends chi(|w|) w."""
    from ssmr_control.control.closedloop import node_configs, run_configs
    from ssmr_control.core.mission import Mission

    mission = Mission(name="one", waypoints=(Pose(0.6, 0.3, 0.0),), tolerance=1e-2,
                      goal_tolerance=1e-2)
    ctl, robot = node_configs({"chi_curve_yaw_rate": [0.05, 0.3, 0.8],
                               "chi_curve_chi": [2.0, 1.8, 1.5], "x_icr": 0.045})
    plain, _ = node_configs({"x_icr": 0.045})
    a = run_configs(ctl, robot, mission, t_max=40.0)
    b = run_configs(plain, robot, mission, t_max=40.0)
    w_a, w_b = np.asarray(a.true.w), np.asarray(b.true.w)
    k = int(np.flatnonzero(w_b)[0])          # the first command: the same pose, the same law
    assert np.array_equal(np.flatnonzero(w_a)[:1], [k]) and abs(w_b[k]) > 0.05
    start, goal = Pose(a.true.x[k], a.true.y[k], a.true.theta[k]), mission.waypoints[0]
    want_a = posture_command(make_law(ctl.law, ctl.control), start, goal).w
    want_b = posture_command(make_law(plain.law, plain.control), start, goal).w
    assert w_a[k] == pytest.approx(want_a, rel=1e-9) and w_b[k] == pytest.approx(want_b, rel=1e-9)
    assert abs(w_a[k]) > 1.2 * abs(w_b[k])   # chi about 1.7 where this turn is


def test_a_replay_reads_the_curve_from_the_status() -> None:
    """``ssmr replay`` rebuilds the controller's parameters from the status JSON, curve too."""
    from ssmr_control.io.bag_run import control_params

    p = control_params({"chi": 1.7, "chi_curve": [[0.05, 2.0], [0.3, 1.8], [0.8, 1.5]]})
    assert p.chi == 1.7 and p.chi_curve == CURVE
    assert control_params({"chi_curve": []}).chi_curve == ()
