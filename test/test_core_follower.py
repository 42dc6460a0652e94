"""Algorithm 1 (way-point following) and the closed-loop simulator."""

import math

import pytest

from ssmr_control.core import (
    ControlParams,
    LAW_NAMES,
    FollowerStatus,
    MissionSummary,
    Pose,
    WaypointFollower,
    make_law,
    simulate,
)
from ssmr_control.io.mission import load_mission

from conftest import MISSIONS


def test_follower_switches_at_epsilon_and_stops_at_goal_tolerance():
    law = make_law("robust")
    f = WaypointFollower([Pose(1, 0, 0), Pose(2, 0, 0)], law, tolerance=0.1, goal_tolerance=1e-3)
    assert f.step(Pose(0, 0, 0)).index == 0
    step = f.step(Pose(0.95, 0.0, 0.0))  # Sigma = 0.05 < epsilon: next target
    assert (step.index, step.advanced) == (1, 1) and f.reached == 1
    step = f.step(Pose(1.995, 0.0, 0.0))  # 5e-3 > goal_tolerance: keep stabilising
    assert step.status is FollowerStatus.RUNNING and step.command.v > 0
    step = f.step(Pose(2.0, 0.0, 0.0005))
    assert step.status is FollowerStatus.SUCCEEDED
    assert (step.command.v, step.command.w) == (0.0, 0.0)
    assert f.reached == f.total == 2
    assert f.step(Pose(5, 5, 1)).command.v == 0.0  # stays done
    f.reset()
    assert f.status is FollowerStatus.RUNNING and f.index == 0


def test_follower_skips_coincident_waypoints_in_one_step():
    f = WaypointFollower([Pose(0, 0, 0.5), Pose(0, 0, 0.5), Pose(1, 0, 0)], make_law("robust"))
    assert f.step(Pose(0, 0, 0.5)).advanced == 2


def test_follower_rejects_empty_and_bad_tolerances():
    with pytest.raises(ValueError):
        WaypointFollower([], make_law("robust"))
    with pytest.raises(ValueError):
        WaypointFollower([Pose(0, 0, 0)], make_law("robust"), tolerance=0.0)


@pytest.mark.parametrize("case", [1, 2, 3])
def test_robust_completes_the_paper_missions(case):
    m = load_mission(MISSIONS / f"paper_case{case}.yaml")
    traj = simulate(make_law("robust"), m.start, m.waypoints, tolerance=m.tolerance,
                    goal_tolerance=m.goal_tolerance, t_max=300.0)
    s = MissionSummary.of(traj)
    assert s.completed and s.reached == s.total == len(m.waypoints)
    assert s.gamma_pos_max <= m.tolerance
    assert traj.sigma[-1] < m.goal_tolerance
    assert max(s.gamma_pose[:-1]) < m.tolerance  # every intermediate way-point within epsilon
    assert s.max_wheel_speed <= make_law("robust").params.v_max


def test_paper_law_stalls_after_the_first_waypoint():
    """docs/method.md §7: Algorithm 1 with eq. 16-17 does not get past way-point 1 here."""
    m = load_mission(MISSIONS / "paper_case2.yaml")
    traj = simulate(make_law("paper"), m.start, m.waypoints, tolerance=m.tolerance, t_max=60.0)
    assert not traj.completed and traj.reached <= 2


@pytest.mark.parametrize("law", LAW_NAMES)
def test_simulated_wheel_speeds_never_exceed_v_max(law):
    m = load_mission(MISSIONS / "paper_case3.yaml")
    traj = simulate(make_law(law), m.start, m.waypoints, t_max=40.0, dt=5e-3)
    assert traj.max_wheel_speed() <= make_law(law).params.v_max


def test_control_period_holds_the_command():
    traj = simulate(make_law("robust"), Pose(1, 1, 0), [Pose(0, 0, 0)], control_dt=0.05, t_max=1.0)
    assert traj.t[1] - traj.t[0] == pytest.approx(0.05)


def test_plant_mismatch_is_applied():
    law = make_law("robust")
    a = simulate(law, Pose(1, 1, 0), [Pose(0, 0, 0)], t_max=2.0)
    b = simulate(law, Pose(1, 1, 0), [Pose(0, 0, 0)], t_max=2.0, x_icr_plant=0.1)
    assert not math.isclose(a.x[-1], b.x[-1])


TABLE2 = [(3, 2, 1), (-2.5, 1.5, -1), (1, 0, math.pi / 2), (2, 1, 0), (-1, -2, math.pi)]


@pytest.mark.parametrize("scale", [1.3, 0.7])
def test_final_alignment_survives_x_icr_mismatch(scale):
    """With x_ICR off by 30 %, the plain polar law spins near the goal; the latch does not."""
    plain = make_law("robust")
    latched = make_law("robust", ControlParams(terminal_radius=0.02))
    plain_ok = latched_ok = 0
    for start in TABLE2:
        kw = dict(tolerance=1e-2, goal_tolerance=1e-2, t_max=120.0, x_icr_plant=0.045 * scale,
                  control_dt=0.05, dt=5e-3)
        plain_ok += simulate(plain, Pose(*start), [Pose(0, 0, 0)], **kw).completed
        traj = simulate(latched, Pose(*start), [Pose(0, 0, 0)], **kw)
        latched_ok += traj.completed
        assert traj.max_wheel_speed() <= latched.params.v_max
    assert latched_ok == len(TABLE2)
    assert plain_ok <= 2


def test_final_alignment_keeps_nominal_convergence_including_starts_near_the_goal():
    import numpy as np

    law = make_law("robust", ControlParams(terminal_radius=0.02))
    rng = np.random.default_rng(11)
    far = list(zip(rng.uniform(-4, 4, 20), rng.uniform(-4, 4, 20), rng.uniform(-math.pi, math.pi, 20)))
    near = list(zip(rng.uniform(-0.03, 0.03, 20), rng.uniform(-0.03, 0.03, 20), rng.uniform(-math.pi, math.pi, 20)))
    for start in far + near + TABLE2:
        traj = simulate(law, Pose(*map(float, start)), [Pose(0, 0, 0)], tolerance=1e-3,
                        goal_tolerance=1e-3, t_max=120.0, dt=5e-3, control_dt=0.05)
        assert traj.completed, start
