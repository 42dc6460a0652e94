"""ssmr_control.evaluation.run on runs whose answers the core already knows (no bags, no ROS).

A closed-loop simulation (core.sim) records, per control step, the pose, the command, the
active way-point and Sigma. Evaluated as a recorded run, it must give back exactly what
the simulation and core.metrics say: the switching replay finds the follower's indices,
Sigma(t) is the follower's, gamma/tau/wheel speeds are the core's.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ssmr_control.core.laws import make_law
from ssmr_control.core.metrics import gamma, max_wheel_speed, saturated_fraction, tau
from ssmr_control.core.params import ControlParams
from ssmr_control.core.sim import Trajectory, simulate
from ssmr_control.core.transforms import Pose
from ssmr_control.evaluation.run import (
    JSON_KEYS,
    REFERENCE_KEYS,
    EvaluationError,
    RunData,
    active_indices,
    evaluate,
    hold,
)
from ssmr_control.io.mission import load_mission

MISSIONS = Path(__file__).resolve().parents[1] / "config" / "missions"
P = ControlParams()


def _sim(name: str, law: str = "robust") -> tuple[Trajectory, object]:
    m = load_mission(MISSIONS / f"{name}.yaml")
    tr = simulate(make_law(law, P), m.start, m.waypoints, tolerance=m.tolerance, goal_tolerance=m.goal_tolerance,
                  control_dt=0.05, t_max=90)
    return tr, m


def _run(tr: Trajectory, shift: float = 0.0, dy: float = 0.0) -> RunData:
    return RunData(t=tr.t + shift, x=tr.x, y=tr.y + dy, theta=tr.theta, t_cmd=tr.t + shift,
                   v_cmd=tr.v, w_cmd=tr.w, t_start=shift, t_stop=None)


@pytest.fixture(scope="module")
def case2() -> tuple[Trajectory, object]:
    return _sim("paper_case2")


@pytest.fixture(scope="module")
def posture() -> tuple[Trajectory, object]:
    return _sim("table2_case3")


def test_switching_replay_finds_the_followers_indices(case2: tuple) -> None:
    tr, m = case2
    idx = active_indices(tr.x, tr.y, tr.theta, m.waypoints, m.tolerance)
    assert np.array_equal(idx, tr.index)


def test_mission_metrics_equal_the_core(case2: tuple) -> None:
    tr, m = case2
    ev = evaluate(_run(tr), m.waypoints, tolerance=m.tolerance, goal_tolerance=m.goal_tolerance, params=P)
    assert np.allclose(ev.sigma, tr.sigma, rtol=0, atol=1e-12)
    g = gamma(tr.x, tr.y, tr.theta, m.waypoints)
    assert ev.gamma_pos == g.pos and ev.gamma_pose == g.pose and ev.gamma_pos_max == g.pos_max
    assert (ev.reached, ev.total) == (tr.reached, len(m.waypoints)) == (10, 10)
    assert ev.sigma_i == pytest.approx(tr.sigma[0], abs=1e-12)
    assert ev.sigma_ss < m.goal_tolerance
    assert ev.max_wheel_speed == max_wheel_speed(tr.v, tr.w, P.c)
    assert ev.saturated_fraction == saturated_fraction(tr.v, tr.w, P.c, P.v_max)
    assert ev.cmd_rate == pytest.approx(20.0, rel=1e-9)
    assert ev.duration == pytest.approx(tr.t[-1])


def test_posture_tau_is_the_papers(posture: tuple) -> None:
    tr, m = posture
    ev = evaluate(_run(tr), m.waypoints, tolerance=m.tolerance, goal_tolerance=m.goal_tolerance, params=P)
    assert ev.tau == tau(tr.t, tr.sigma)
    assert ev.sigma_i == pytest.approx(math.sqrt(1.0 + (math.pi / 2) ** 2), abs=1e-12)   # Table 2: 1.8621
    assert (ev.reached, ev.total) == (1, 1)


def test_mission_tau_is_the_last_legs(case2: tuple) -> None:
    tr, m = case2
    ev = evaluate(_run(tr), m.waypoints, tolerance=m.tolerance, goal_tolerance=m.goal_tolerance, params=P)
    k0 = int(np.flatnonzero(tr.index == 9)[0])
    assert ev.tau == pytest.approx(tr.t[k0] + tau(tr.t[k0:], tr.sigma[k0:]), abs=1e-12)
    assert tr.t[k0] < ev.tau <= tr.t[-1]


def test_reference_itself_gives_zero_drift_and_delay(case2: tuple) -> None:
    tr, m = case2
    ev = evaluate(_run(tr), m.waypoints, reference=_run(tr), params=P)
    assert ev.drift_max == 0.0 and ev.delay == 0.0
    assert list(ev.as_dict()) == list(JSON_KEYS + REFERENCE_KEYS)


def _late(tr: Trajectory, wait: float, dy: float = 0.0) -> RunData:
    """The same run, but standing still at the start pose for ``wait`` [s] after the start."""
    n = int(round(wait / 0.05))
    rest = np.arange(n) * 0.05
    return RunData(
        t=np.concatenate([rest, tr.t + wait]), x=np.concatenate([np.full(n, tr.x[0]), tr.x]),
        y=np.concatenate([np.full(n, tr.y[0]), tr.y]) + dy,
        theta=np.concatenate([np.full(n, tr.theta[0]), tr.theta]),
        t_cmd=tr.t + wait, v_cmd=tr.v, w_cmd=tr.w, t_start=0.0,
    )


def test_delay_against_a_late_reference(posture: tuple) -> None:
    """Run b waits 0.5 s at its start pose, then does the same: delay = tau_b - tau_a = 0.5 s."""
    tr, m = posture
    ref = RunData(t=tr.t, x=tr.x, y=tr.y, theta=tr.theta, t_start=0.0)
    ev = evaluate(_late(tr, 0.5), m.waypoints, tolerance=m.tolerance, goal_tolerance=m.goal_tolerance, reference=ref)
    assert ev.delay == pytest.approx(0.5, abs=1e-9)
    assert ev.drift_max == pytest.approx(0.0, abs=1e-12)        # same path, later
    ev = evaluate(ref, m.waypoints, tolerance=m.tolerance, goal_tolerance=m.goal_tolerance, reference=_late(tr, 0.5))
    assert ev.delay == pytest.approx(-0.5, abs=1e-9)             # the reference lags: negative


def test_drift_against_an_offset_reference(posture: tuple) -> None:
    """Offset by 3 cm in Y, the paths are 3 cm apart everywhere: Drift_max = 0.03 m."""
    tr, m = posture
    ref = RunData(t=tr.t, x=tr.x, y=tr.y, theta=tr.theta, t_start=0.0)
    ev = evaluate(_late(tr, 0.0, dy=0.03), m.waypoints, reference=ref)
    assert ev.drift_max == pytest.approx(0.03, abs=1e-9)


def test_without_a_mission_the_mission_keys_are_null(case2: tuple) -> None:
    tr, _ = case2
    d = evaluate(_run(tr), None, params=P).as_dict()
    assert list(d) == list(JSON_KEYS)
    for k in ("sigma_i", "sigma_ss", "tau", "reached", "total", "gamma_pos", "gamma_pose", "gamma_pos_max"):
        assert d[k] is None, k
    assert d["max_wheel_speed"] == pytest.approx(P.v_max, rel=1e-9) and d["cmd_rate"] == pytest.approx(20.0)


def test_window_keeps_the_start_pose_and_drops_what_is_outside() -> None:
    t = np.arange(10) * 0.1
    run = RunData(t=t, x=t.copy(), y=np.zeros(10), theta=np.zeros(10), t_cmd=np.array([0.05, 0.35, 0.95]),
                  v_cmd=np.ones(3), w_cmd=np.zeros(3), t_start=0.35, t_stop=0.71)
    w = run.window()
    assert w.t[0] == 0.0 and w.x[0] == pytest.approx(0.3)          # the last pose before the start, at t = 0
    assert w.x[-1] == pytest.approx(0.7) and np.all(np.diff(w.t) > 0)
    assert list(w.t_cmd) == [pytest.approx(0.0)]                    # commands outside the window dropped
    assert run.window(settle=0.2).x[-1] == pytest.approx(0.9)


def test_empty_window_is_an_error() -> None:
    run = RunData(t=np.array([0.0, 0.1]), x=np.zeros(2), y=np.zeros(2), theta=np.zeros(2), t_start=5.0, t_stop=6.0)
    with pytest.raises(EvaluationError, match="no pose samples in the run window"):
        evaluate(run, [Pose(0.0, 0.0, 0.0)])


def test_mismatched_arrays_are_refused() -> None:
    with pytest.raises(EvaluationError):
        RunData(t=np.zeros(3), x=np.zeros(2), y=np.zeros(3), theta=np.zeros(3))


def test_hold_is_a_zero_order_hold() -> None:
    out = hold(np.array([0.0, 0.5, 1.0, 1.5]), np.array([0.5, 1.2]), np.array([1.0, 2.0]), before=-1.0)
    assert list(out) == [-1.0, 1.0, 1.0, 2.0]


def test_evaluation_and_reading_need_no_ros() -> None:
    """``ssmr eval`` works on a laptop without ROS: these modules never import rclpy."""
    import subprocess
    import sys

    code = ("import sys, ssmr_control.evaluation.run, ssmr_control.io.bag, ssmr_control.io.bag_run, "
            "ssmr_control.io.bag_replay, ssmr_control.io.bag_write, ssmr_control.io.export\n"
            "bad = [m for m in sys.modules if m == 'rclpy' or m.startswith(('rclpy.', 'rosidl'))]\n"
            "sys.exit(1 if bad else 0)\n")
    assert subprocess.run([sys.executable, "-c", code], timeout=60).returncode == 0
