"""χ on the move in the controller, without ROS: ``chi_adapt`` feeds the estimator from the
wheels' rates and the IMU's yaw rate, and the law takes the estimate (ControllerCore, on the
system clock); the JointState conversion; the settings that are refused."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from ssmr_control.control.closedloop import node_configs
from ssmr_control.control.config import ConfigError
from ssmr_control.control.step import CHI_STEP, ControllerCore
from ssmr_control.core import Pose
from ssmr_control.core.mission import Mission
from ssmr_control.core.model import HALF_TRACK, WHEEL_RADIUS
from ssmr_control.ros.conversions import wheel_rates

T0 = 1000.0
FAR = Mission("far", (Pose(5.0, 0.0, 0.0),), tolerance=0.1, goal_tolerance=1e-3)
DT = 0.05


def _core(**overrides: object) -> ControllerCore:
    values = {"law": "robust", "stall_timeout": 0.0, "progress_timeout": 0.0,
              "odom_timeout": 0.5} | overrides
    ctl, _ = node_configs(values, {})
    core = ControllerCore(ctl, sim_time=False)
    core.set_mission(FAR, T0)
    return core


def _turn(core: ControllerCore, chi: float, seconds: float, t: float, d: float = 0.4,
          imu: bool = True) -> float:
    """A steady turn: wheels at a yaw-rate difference ``d`` [rad/s] (``(v_R - v_L)/S``), the
    gyro at ``d / chi``. Returns the time at the end."""
    rate = d * HALF_TRACK / WHEEL_RADIUS        # each wheel's joint rate, opposite signs
    for _ in range(int(round(seconds / DT))):
        t += DT
        if imu:
            core.on_imu(t, 0.0, stamp=t, rate=d / chi)
        core.on_joint_states(t, -rate, rate, stamp=t)
    return t


def test_without_chi_adapt_the_wheels_are_ignored() -> None:
    core = _core()
    assert core.chi_estimator is None and core.chi_estimate is None
    _turn(core, 2.0, 5.0, T0)
    assert core.chi_applied == 1.0 and core.runner.law.params.chi == 1.0


def test_the_law_takes_the_estimate_and_the_command_follows_it() -> None:
    """chi 2 under the wheels: the estimate converges, the law's chi follows it, and for the
    same pose the command turns chi times as hard for its speed as the one with chi 1."""
    fixed = _core()
    core = _core(chi_adapt=True)
    pose = Pose(0.0, 0.3, 0.4)                 # off the line to the goal: the law turns
    before = core.on_odom(T0, T0, pose)
    base = fixed.on_odom(T0, T0, pose)
    assert before is not None and base is not None and before.w == pytest.approx(base.w)
    assert core.chi_estimate == 1.0
    t = _turn(core, 2.0, 6.0, T0)
    assert core.chi_estimate == pytest.approx(2.0, rel=1e-3)
    assert abs(core.chi_applied - 2.0) <= CHI_STEP * 2.0
    assert core.runner.law.params.chi == core.chi_applied
    after = core.on_odom(t, t, pose)
    again = fixed.on_odom(t, t, pose)
    assert after is not None and again is not None
    # Algorithm 2 scales v and the law's w alike, so the sent w / v is chi times the law's
    assert after.w / after.v == pytest.approx(core.chi_applied * again.w / again.v, rel=1e-6)
    # and the real wheel speeds stay in the rhombus at chi c
    c, v_max = core.cfg.control.c, core.cfg.control.v_max
    assert abs(after.v) + core.chi_applied * c * abs(after.w / core.chi_applied) <= v_max + 1e-9


def test_small_moves_of_the_estimate_do_not_rebuild_the_law() -> None:
    core = _core(chi_adapt=True, chi=2.0)
    law = core.runner.law
    _turn(core, 2.0 * (1.0 + 0.5 * CHI_STEP), 6.0, T0)
    assert core.chi_estimate == pytest.approx(2.0 * (1.0 + 0.5 * CHI_STEP), rel=1e-4)
    assert core.chi_applied == 2.0 and core.runner.law is law


def test_nothing_is_learnt_without_a_fresh_imu() -> None:
    core = _core(chi_adapt=True)
    _turn(core, 2.0, 6.0, T0, imu=False)
    assert core.chi_estimate == 1.0 and core.chi_estimator is not None
    assert core.chi_estimator.accepted == 0
    core.on_imu(T0, 0.0, stamp=T0, rate=0.2)   # one sample, then it goes stale
    t = T0 + 0.6
    for _ in range(40):
        t += DT
        core.on_joint_states(t, -1.7, 1.7, stamp=t)
    assert core.chi_estimator.accepted == 0


def test_a_parameter_change_keeps_the_estimate_and_a_new_chi_restarts_it() -> None:
    core = _core(chi_adapt=True)
    _turn(core, 2.0, 6.0, T0)
    learnt = core.chi_applied
    ctl, _ = node_configs({"law": "robust", "chi_adapt": True, "k_rho": 1.0,
                           "stall_timeout": 0.0, "progress_timeout": 0.0}, {})
    core.configure(ctl)
    assert core.chi_applied == learnt and core.runner.law.params.chi == learnt
    assert core.runner.law.params.k_rho == 1.0
    ctl2, _ = node_configs({"law": "robust", "chi_adapt": True, "chi": 1.5,
                            "stall_timeout": 0.0, "progress_timeout": 0.0}, {})
    core.configure(ctl2)
    assert core.chi_applied == 1.5 and core.chi_estimate == 1.5
    ctl3, _ = node_configs({"law": "robust", "stall_timeout": 0.0, "progress_timeout": 0.0}, {})
    core.configure(ctl3)
    assert core.chi_estimate is None and core.runner.law.params.chi == 1.0


def test_chi_adapt_with_a_chi_curve_is_refused() -> None:
    with pytest.raises(ConfigError, match="chi_adapt and chi_curve"):
        node_configs({"chi_adapt": True, "chi_curve_yaw_rate": [0.1, 0.5],
                      "chi_curve_chi": [1.8, 1.7]}, {})


@pytest.mark.parametrize("names, velocity, expected", [
    (["wheel_left_joint", "wheel_right_joint"], [1.0, 3.0], (1.0, 3.0)),
    (["wheel_front_left_joint", "wheel_rear_left_joint", "wheel_front_right_joint",
      "wheel_rear_right_joint"], [1.0, 2.0, 3.0, 5.0], (1.5, 4.0)),
    (["wheel_left_joint", "wheel_right_joint"], [], None),          # no velocities
    (["wheel_left_joint", "caster"], [1.0, 2.0], None),              # no right wheel
    (["wheel_left_joint", "wheel_right_joint"], [1.0, math.nan], None),
])
def test_wheel_rates_from_joint_states(names, velocity, expected) -> None:
    assert wheel_rates(SimpleNamespace(name=names, velocity=velocity)) == expected


def test_the_estimator_starts_at_chi_within_its_bounds_on_the_controller_s_track() -> None:
    core = _core(chi_adapt=True, chi=1.5, chi_adapt_half_life=2.0, c=0.2)
    assert core.chi_estimator is not None
    cfg = core.chi_estimator.config
    assert (cfg.chi0, cfg.chi_min, cfg.chi_max, cfg.half_life, cfg.wheel_separation) == \
        (1.5, 1.0, 4.0, 2.0, 0.4)
    low = _core(chi_adapt=True, chi=0.8).chi_estimator
    high = _core(chi_adapt=True, chi=5.0).chi_estimator
    assert low is not None and high is not None
    assert (low.config.chi_min, low.config.chi_max) == (0.8, 4.0)
    assert (high.config.chi_min, high.config.chi_max) == (1.0, 5.0)


def test_the_samples_are_timed_by_their_stamps() -> None:
    """joint_states delivered in a burst (one receipt time) but stamped 50 ms apart are
    learnt from as the robot turned; without stamps they would be one instant."""
    core = _core(chi_adapt=True)
    rate = 0.4 * HALF_TRACK / WHEEL_RADIUS
    now = T0 + 10.0
    core.on_imu(now, 0.0, stamp=now, rate=0.4 / 2.0)
    for k in range(120):
        core.on_joint_states(now, -rate, rate, stamp=T0 + k * DT)
    assert core.chi_estimate == pytest.approx(2.0, rel=1e-3)
    burst = _core(chi_adapt=True)
    burst.on_imu(now, 0.0, stamp=now, rate=0.2)
    for _ in range(120):
        burst.on_joint_states(now, -rate, rate)
    assert burst.chi_estimate == 1.0
