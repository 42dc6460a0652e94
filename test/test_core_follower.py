"""Algorithm 1 (way-point following) and the closed-loop simulator."""

import math

from conftest import MISSIONS
import pytest

from ssmr_control.core import (
    LAW_NAMES,
    ControlParams,
    FollowerStatus,
    MissionSummary,
    Pose,
    WaypointFollower,
    make_law,
    simulate,
)
from ssmr_control.io.mission import load_mission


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
    # (gamma <= epsilon follows from completing: each switch needs Sigma < epsilon.)
    assert s.max_wheel_speed <= make_law("robust").params.v_max
    # Geometry: the path visits the way-points in order, so it is at least as long as the
    # polyline through them, and the COG moves at most v_max (1 + x_ICR / c) (eq. 2, 20).
    p = make_law("robust").params
    pts = [m.start_pose()] + list(m.waypoints)
    polyline = sum(math.dist(a[:2], b[:2]) for a, b in zip(pts, pts[1:]))
    assert s.path_length >= polyline - len(pts) * m.tolerance
    assert traj.t_end >= (polyline - len(pts) * m.tolerance) / (p.v_max * (1 + abs(p.x_icr) / p.c))


def test_a_straight_mission_passes_through_every_waypoint():
    """Way-points on the x axis, start on it facing along it: by symmetry the robot drives the
    line (y = 0, theta = 0), so it passes through each intermediate way-point; the nearest
    sample is at most half an integration step away (v_max dt / 2)."""
    dt = 1e-3
    law = make_law("robust")
    wps = [Pose(1.0, 0, 0), Pose(2.0, 0, 0), Pose(3.5, 0, 0)]
    traj = simulate(law, Pose(0, 0, 0), wps, tolerance=0.1, goal_tolerance=1e-3, dt=dt, t_max=60.0)
    s = MissionSummary.of(traj)
    assert s.completed
    assert max(abs(traj.y)) == 0.0 and max(abs(traj.theta)) == 0.0
    half_step = law.params.v_max * dt / 2
    assert max(s.gamma_pos[:-1]) <= half_step + 1e-12      # epsilon = 0.1 would allow 1000x more
    assert s.gamma_pos[-1] <= 1e-3                               # the goal: Sigma < goal_tolerance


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


def _zoh(pose, v, w, x_icr, h):
    """Eq. 2 in closed form for a command (v, w) held for h [s]: the point x_ICR ahead of the
    COG moves as a unicycle, on a circle of radius v / w (a line for w = 0)."""
    x, y, th = pose
    px, py = x + x_icr * math.cos(th), y + x_icr * math.sin(th)
    th1 = th + w * h
    if abs(w) < 1e-12:
        px, py = px + v * h * math.cos(th), py + v * h * math.sin(th)
    else:
        px += v / w * (math.sin(th1) - math.sin(th))
        py -= v / w * (math.cos(th1) - math.cos(th))
    return px - x_icr * math.cos(th1), py - x_icr * math.sin(th1), th1


def _zoh_error(traj, x_icr, h, chi=1.0):
    """Largest distance between each sample and the held command's arc from the one before."""
    worst = 0.0
    for k in range(len(traj.t) - 1):
        pose = (traj.x[k], traj.y[k], traj.theta[k])
        x, y, th = _zoh(pose, traj.v[k], traj.w[k] / chi, x_icr, h)
        dth = math.remainder(th - traj.theta[k + 1], 2 * math.pi)
        worst = max(worst, math.hypot(x - traj.x[k + 1], y - traj.y[k + 1]), abs(dth))
    return worst


def test_control_period_holds_the_command():
    """Between two control instants the plant integrates the command of the first, held
    (zero-order hold): each sample is the closed-form arc of the command before it."""
    law = make_law("robust")
    traj = simulate(law, Pose(1, 1, 0), [Pose(0, 0, 0)], control_dt=0.05, dt=1e-3, t_max=3.0)
    assert list(traj.t[:3]) == pytest.approx([0.0, 0.05, 0.1])
    assert _zoh_error(traj, law.params.x_icr, 0.05) < 1e-9
    # the reference can tell: a command updated every 1 ms over the same period is not this
    fine = simulate(law, Pose(1, 1, 0), [Pose(0, 0, 0)], dt=1e-3, t_max=3.0)
    pose = (fine.x[0], fine.y[0], fine.theta[0])
    x, y, th = _zoh(pose, fine.v[0], fine.w[0], law.params.x_icr, 0.05)
    assert math.hypot(x - fine.x[50], y - fine.y[50]) + abs(th - fine.theta[50]) > 1e-4


def test_plant_mismatch_is_applied():
    """The plant integrates eq. 2 with its own x_ICR: the arcs fit 0.1 m, not the law's."""
    law = make_law("robust")
    b = simulate(law, Pose(1, 1, 0), [Pose(0, 0, 0)], t_max=2.0, control_dt=0.05, x_icr_plant=0.1)
    assert _zoh_error(b, 0.1, 0.05) < 1e-9
    assert _zoh_error(b, law.params.x_icr, 0.05) > 1e-4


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
