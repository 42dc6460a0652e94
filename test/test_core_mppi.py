"""The MPPI law (core/mppi.py) and its place among the laws and in the follower."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssmr_control.core.follower import WaypointFollower, posture_command
from ssmr_control.core.laws import ALL_LAW_NAMES, LAW_NAMES, make_law
from ssmr_control.core.model import rk4_step
from ssmr_control.core.mppi import Mppi, MppiConfig, project_rhombus, rollout
from ssmr_control.core.params import ControlParams
from ssmr_control.core.sim import simulate
from ssmr_control.core.transforms import Pose

C, VMAX, XI = 0.1435, 0.2, 0.045


def test_rollout_is_the_exact_arc_of_eq2_for_the_icr_point():
    """P moves like a unicycle (eq. 2); the closed-form arc matches a fine RK4 of eq. 2."""
    rng = np.random.default_rng(3)
    v = rng.uniform(-VMAX, VMAX, (10, 6))
    w = rng.uniform(-1.4, 1.4, (10, 6))
    x, y, th = rollout(0.3, -0.2, 0.5, v, w, 0.05)
    for k in range(6):
        # integrate the COG with eq. 2 and map it to P = COG + x_ICR (cos, sin)
        X, Y, T = 0.3 - XI * math.cos(0.5), -0.2 - XI * math.sin(0.5), 0.5
        for t in range(10):
            for _ in range(50):
                X, Y, T = rk4_step(X, Y, T, float(v[t, k]), float(w[t, k]), XI, 0.001)
            assert x[t, k] == pytest.approx(X + XI * math.cos(T), abs=1e-5)
            assert y[t, k] == pytest.approx(Y + XI * math.sin(T), abs=1e-5)
            assert th[t, k] == pytest.approx(T, abs=1e-5)


def test_project_rhombus_keeps_commands_inside_and_their_curvature():
    rng = np.random.default_rng(0)
    v = rng.normal(0.0, 0.5, 500)
    w = rng.normal(0.0, 5.0, 500)
    pv, pw = project_rhombus(v, w, C, VMAX)
    assert np.all(np.abs(pv) + C * np.abs(pw) <= VMAX)
    inside = np.abs(v) + C * np.abs(w) <= VMAX * (1 - 1e-6)
    assert np.allclose(pv[inside], v[inside]) and np.allclose(pw[inside], w[inside])
    assert np.allclose(pv * w, pw * v)  # same direction: w / v kept


def test_mppi_is_seeded_and_reset_replays_the_same_commands():
    law = Mppi(XI, C, VMAX, MppiConfig(samples=200, seed=7))
    first = [law.command(1.0 - 0.01 * i, 0.5, 0.3) for i in range(5)]
    law.reset()
    again = [law.command(1.0 - 0.01 * i, 0.5, 0.3) for i in range(5)]
    assert first == again
    other = Mppi(XI, C, VMAX, MppiConfig(samples=200, seed=8))
    assert [other.command(1.0 - 0.01 * i, 0.5, 0.3) for i in range(5)] != first


def test_mppi_commands_stay_in_the_rhombus_and_non_finite_input_stops():
    law = make_law("mppi")
    rng = np.random.default_rng(1)
    for _ in range(30):
        pose = Pose(*rng.uniform(-3, 3, 2), rng.uniform(-math.pi, math.pi))
        cmd = posture_command(law, pose, Pose(0.0, 0.0, 0.0))
        assert abs(cmd.v) + C * abs(cmd.w) <= VMAX
    assert law(math.nan, 0.0, 0.0) == (0.0, 0.0)


def test_mppi_drives_towards_the_goal_with_the_goal_behind():
    """Goal 1 m behind the robot: the first commands reverse (bidirectional critics)."""
    law = Mppi(XI, C, VMAX)
    v = [law.command(1.0, 0.0, 0.0)[0] for _ in range(5)]
    assert v[-1] < -0.05


def test_progress_critic_prefers_rollouts_that_go_on_to_the_next_waypoint():
    """Two rollouts that reach the active target (within epsilon): the one that continues
    towards the next way-point costs less than the one that stops at the target.
    """
    law = Mppi(XI, C, VMAX, MppiConfig(samples=3, steps=4))
    # P - P_d coordinates; COG at the target from the first state on (Sigma < epsilon)
    x = np.zeros((4, 3), np.float32)
    y = np.zeros((4, 3), np.float32)
    x[2:, 1] = [0.05, 0.1]  # the second rollout moves on along +x, towards the next one
    th = np.zeros((4, 3), np.float32)
    q0 = np.full((4, 3), 1.0, np.float32)
    q = law._progress(
        q0.copy(), x, y, th, np.cos(th), np.sin(th), np.abs(th), (1.0, 0.0, 0.0), 0.1
    )
    assert q[:, 1].sum() < q[:, 0].sum()
    # without a way-point reached nothing changes
    far = np.full((4, 3), 5.0, np.float32)
    assert np.array_equal(
        law._progress(
            q0.copy(), far, far, th, np.cos(th), np.sin(th), np.abs(th), (1.0, 0.0, 0.0), 0.1
        ),
        q0,
    )


def test_mppi_is_a_law_of_the_follower_but_not_of_the_batch_path():
    assert "mppi" in ALL_LAW_NAMES and "mppi" not in LAW_NAMES
    law = make_law("mppi")
    assert law.stateful and not make_law("robust").stateful
    with pytest.raises(ValueError, match="stateful"):
        law.batch(np.zeros(2), np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError):
        MppiConfig(samples=1)


@pytest.mark.parametrize("start", [Pose(0.8, -0.4, 1.0), Pose(-0.6, 0.5, -2.5)])
def test_mppi_reaches_a_goal_in_the_follower_with_the_node_final_alignment(start):
    law = make_law("mppi", ControlParams(terminal_radius=0.02))
    traj = simulate(
        law,
        start,
        [Pose(0.0, 0.0, 0.0)],
        tolerance=1e-3,
        goal_tolerance=1e-3,
        dt=0.01,
        control_dt=0.05,
        t_max=30.0,
    )
    assert traj.completed
    assert np.all(np.abs(traj.v) + C * np.abs(traj.w) <= VMAX)


def test_follower_calls_a_stateful_law_once_per_step():
    """Way-points passed inside one step do not run the law (its warm start would shift)."""
    calls = []
    law = make_law("mppi")
    orig = law._mppi.command  # type: ignore[attr-defined]

    def counting(*a, **k):  # type: ignore[no-untyped-def]
        calls.append(a[:3])
        return orig(*a, **k)

    law._mppi.command = counting  # type: ignore[attr-defined]
    wps = [Pose(0.01, 0.0, 0.0), Pose(0.02, 0.0, 0.0), Pose(1.0, 0.0, 0.0)]
    f = WaypointFollower(wps, law, tolerance=0.1, goal_tolerance=1e-3)
    step = f.step(Pose(0.0, 0.0, 0.0))
    assert step.advanced == 2 and len(calls) == 1


def test_controller_config_accepts_law_mppi_and_its_parameters():
    from ssmr_control.control.config import CONTROLLER_PARAMS, ConfigError, controller_config

    values = {s.name: s.default for s in CONTROLLER_PARAMS}
    values.update(law="mppi", mppi_temperature=0.1, mppi_noise_v=0.08)
    cfg = controller_config(values)
    assert cfg.law == "mppi" and cfg.control.mppi_temperature == 0.1
    law = make_law(cfg.law, cfg.control)
    assert law._mppi.config.noise_v == 0.08  # type: ignore[attr-defined]
    values.update(mppi_noise_w=0.0)
    with pytest.raises(ConfigError, match="mppi_noise_w"):
        controller_config(values)
