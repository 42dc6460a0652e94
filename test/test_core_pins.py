"""Pins on the follower's extras: the slip compensation chi, the terminal latch's hysteresis and
the last finiteness check of a command, each driven on its own (no DDS).

These are the behaviours mutation testing (make mutation, docs/testing.md) found unpinned: a
change to any of them left every other test green.
"""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st
import pytest

from ssmr_control.core import ControlParams, Pose, WaypointFollower, make_law
from ssmr_control.core.follower import icr_error_polar, posture_command, terminal_command
from ssmr_control.core.laws import (
    FINAL_ROTATION_RADIUS,
    GRACEFUL_ROTATE_FIRST,
    SHIM_ALIGNED,
    Law,
    icr_error,
)
from ssmr_control.core.model import HALF_TRACK

GOAL = Pose(1.0, 0.0, 0.0)


# -- chi: the yaw rate sent is chi times the law's, the rhombus bounds the real wheels --------

@pytest.mark.parametrize("chi", [0.5, 1.7, 3.0])
def test_an_unsaturated_command_turns_chi_times_the_law(chi):
    """Near the target the law's command is far inside the rhombus, for chi = 1 and for this
    chi: the speed is the same and the yaw rate sent is chi times as large (the robot turns
    1/chi as fast as the ideal model, so the law's yaw rate is what it gets)."""
    pose, target = Pose(0.0, 0.0, 0.0), Pose(0.05, 0.001, 0.004)
    one = posture_command(make_law("robust", ControlParams(chi=1.0)), pose, target)
    law = make_law("robust", ControlParams(chi=chi))
    out = posture_command(law, pose, target)
    assert one.zeta == out.zeta == 1.0                 # unsaturated in both
    assert out.v == pytest.approx(one.v, rel=1e-12)
    assert out.w == pytest.approx(chi * one.w, rel=1e-12)
    assert abs(one.w) > 1e-3                          # a turn, so chi shows


@pytest.mark.parametrize("chi", [0.5, 2.0])
def test_a_saturated_command_keeps_the_real_wheels_inside_the_rhombus(chi):
    """Far from the target Algorithm 2 scales the law's command onto the rhombus at chi * c:
    with the yaw rate sent, chi times the law's, the wheel speeds the robot really makes
    (``v +- chi c w_law = v +- c w_sent``) reach v_max and not beyond, and the curvature the
    robot drives (w_sent / chi over v) is the law's."""
    pose, target = Pose(0.0, 0.0, 0.0), Pose(2.0, 1.5, 0.5)
    law = make_law("robust", ControlParams(chi=chi))
    v_law, w_law = law(*_error(pose, target))
    out = posture_command(law, pose, target)
    p = law.params
    assert out.zeta < 1.0
    assert abs(out.v) + p.c * abs(out.w) == pytest.approx(p.v_max, rel=1e-9)
    assert (out.w / chi) / out.v == pytest.approx(w_law / v_law, rel=1e-9)


def _error(pose: Pose, target: Pose) -> tuple[float, float, float]:
    from ssmr_control.core.transforms import target_frame_error
    return target_frame_error(*pose, *target)


# -- the terminal latch: enter inside r, leave only beyond 2 r ------------------------------

R = 0.05  # terminal radius [m]


HEADING = 0.05  # a small heading error, so that the two laws' yaw rates differ [rad]


def _pose_at(law: Law, e: float) -> Pose:
    """A pose on the goal axis, nearly facing along it, whose ICR point is about ``e`` behind
    the goal's."""
    pose = Pose(GOAL.x - e, 0.0, HEADING)
    got, lateral = icr_error_polar(law, pose, GOAL)
    assert got == pytest.approx(e, rel=0.01) and abs(lateral) < 0.1 * R
    return pose


def _latched(f: WaypointFollower, law: Law, pose: Pose) -> bool:
    """Whether the follower's command at ``pose`` is the final alignment's (the latch is on)
    or the polar law's (off): the two differ at every pose used here."""
    cmd = f.step(pose).command
    term = terminal_command(law, pose, GOAL)
    polar = posture_command(law, pose, GOAL)
    assert not math.isclose(term.w, polar.w, rel_tol=1e-3)
    if math.isclose(cmd.v, term.v, rel_tol=1e-12) and math.isclose(cmd.w, term.w, abs_tol=1e-12):
        return True
    assert cmd.v == pytest.approx(polar.v, rel=1e-12) and cmd.w == pytest.approx(polar.w,
                                                                                abs=1e-12)
    return False


def test_the_terminal_latch_has_hysteresis_between_r_and_2r():
    """Arriving from outside, the latch turns on once the ICR point is inside ``r``; it stays
    on while the point is within ``2 r`` (noise or a slip near the edge does not toggle the
    law every step) and turns off beyond ``2 r``; then it needs ``r`` again."""
    law = make_law("robust", ControlParams(terminal_radius=R))
    f = WaypointFollower([GOAL], law, tolerance=0.1, goal_tolerance=1e-4)
    assert not _latched(f, law, _pose_at(law, 3.0 * R))
    assert not _latched(f, law, _pose_at(law, 1.5 * R))     # not yet: entry needs r
    assert _latched(f, law, _pose_at(law, 0.8 * R))         # inside r: on
    assert _latched(f, law, _pose_at(law, 1.5 * R))         # between r and 2 r: still on
    assert _latched(f, law, _pose_at(law, 1.95 * R))
    assert not _latched(f, law, _pose_at(law, 2.05 * R))    # beyond 2 r: off
    assert not _latched(f, law, _pose_at(law, 1.5 * R))     # and off again until r
    assert _latched(f, law, _pose_at(law, 0.9 * R))


def test_the_latch_needs_a_small_lateral_error_to_enter():
    """Entering the disc sideways (lateral error above a quarter of r) does not latch: the
    final alignment would keep that lateral error; the polar law goes on."""
    law = make_law("robust", ControlParams(terminal_radius=R))
    f = WaypointFollower([GOAL], law, tolerance=0.1, goal_tolerance=1e-4)
    assert not _latched(f, law, _pose_at(law, 2.5 * R))
    side = Pose(GOAL.x - 0.5 * R, 0.4 * R, 0.0)
    e, lateral = icr_error_polar(law, side, GOAL)
    assert e < R and abs(lateral) > 0.25 * R
    cmd = f.step(side).command
    polar = posture_command(law, side, GOAL)
    assert (cmd.v, cmd.w) == pytest.approx((polar.v, polar.w), abs=1e-12)


# -- the last finiteness check: a law that returns inf or nan stops the robot ---------------

class _Broken(Law):
    """A law whose every command is ``value`` (a stand-in for a numerical failure)."""

    def __init__(self, value: tuple[float, float], params: ControlParams) -> None:
        super().__init__("robust", params)
        object.__setattr__(self, "value", value)

    def __call__(self, ex: float, ey: float, eth: float) -> tuple[float, float]:
        return self.value  # type: ignore[attr-defined,no-any-return]


@pytest.mark.parametrize("value", [(math.inf, 0.0), (0.0, -math.inf), (math.nan, 0.1),
                                   (0.1, math.nan)])
@pytest.mark.parametrize("deadband", [0.0, 0.01])
def test_a_non_finite_law_command_becomes_zero(value, deadband):
    """posture_command never returns a non-finite command, whatever the law gives: with or
    without the dead-band lift it is exactly zero, and Sigma is kept."""
    law = _Broken(value, ControlParams(deadband_v=deadband, deadband_w=deadband))
    out = posture_command(law, Pose(0.0, 0.0, 0.0), GOAL)
    assert (out.v, out.w) == (0.0, 0.0)
    assert out.sigma == pytest.approx(1.0)
    f = WaypointFollower([GOAL], law)
    step = f.step(Pose(0.0, 0.0, 0.0)).command
    assert (step.v, step.w) == (0.0, 0.0)


# -- the baselines' phases, from their documented rules --------------------------------------

P = ControlParams()


def test_pure_pursuit_speed_is_capped_at_v_max_and_proportional_below():
    law = make_law("pure_pursuit")
    v, w = law(-1.0, 0.0, 0.0)              # 1 m behind the goal, facing it: k_rho e > v_max
    assert (v, w) == (P.v_max, 0.0)
    v, w = law(-0.1, 0.0, 0.0)              # k_rho e = 0.12 < v_max
    assert v == pytest.approx(P.k_rho * 0.1, rel=1e-12) and w == 0.0
    ex, ey = -0.5, 0.2                      # off the axis: curvature 2 sin(alpha) / e
    v, w = law(ex, ey, 0.0)
    e, alpha = math.hypot(ex, ey), math.atan2(-ey, -ex)
    assert v == P.v_max and w == pytest.approx(2.0 * v * math.sin(alpha) / e, rel=1e-12)


def test_pure_pursuit_turns_in_place_to_a_goal_behind():
    v, w = make_law("pure_pursuit")(1.0, 0.1, 0.0)   # the goal behind: cos(alpha) < 0
    alpha = math.atan2(-0.1, -1.0)
    assert v == 0.0 and w == pytest.approx(P.k_alpha * alpha, rel=1e-12)


@pytest.mark.parametrize("name", ["pure_pursuit", "rotation_shim", "graceful"])
def test_the_baselines_turn_to_the_goal_heading_inside_the_final_radius(name):
    eth = 0.002
    law = make_law(name)
    ex = -1e-4
    px, py = icr_error(ex, 0.0, math.cos(eth), math.sin(eth), P.x_icr)
    assert math.hypot(px, py) < FINAL_ROTATION_RADIUS
    v, w = law(ex, 0.0, eth)
    assert v == 0.0 and w == pytest.approx(-P.k_alpha * eth, rel=1e-12)
    # just outside it, the law's own phase
    v, w = law(-2.0 * FINAL_ROTATION_RADIUS, 0.0, 0.0)
    assert v > 0.0


def test_rotation_shim_only_turns_until_the_bearing_is_aligned():
    law = make_law("rotation_shim")
    # P_d ahead and to the left: bearing above SHIM_ALIGNED, so a turn in place towards it
    v, w = law(-1.0, 0.1, 0.0)
    alpha = math.atan2(-0.1, 1.0)
    assert abs(alpha) > SHIM_ALIGNED
    assert v == 0.0 and w == pytest.approx(P.k_alpha * alpha, rel=1e-9)
    # aligned (bearing below SHIM_ALIGNED): it drives, without the approach-angle term
    v, w = law(-1.0, 0.01, 0.0)
    assert v == pytest.approx(P.k_rho * math.hypot(1.0, 0.01) * math.cos(math.atan2(-0.01, 1.0)),
                              rel=1e-9)
    # behind: the same, reversing
    v, _ = law(1.0, 0.005, 0.0)
    assert v < 0.0


def test_graceful_turns_in_place_first_when_the_goal_is_far_off_its_heading():
    law = make_law("graceful")
    v, w = law(1.0, 0.0, 0.0)               # the goal straight behind: |delta| = pi
    assert v == 0.0 and abs(w) == pytest.approx(P.k_alpha * math.pi, rel=1e-9)
    v, w = law(-1.0, 0.0, 0.0)              # straight ahead: full speed, no turn
    assert v == pytest.approx(P.v_max, rel=1e-12) and w == pytest.approx(0.0, abs=1e-12)
    v, _ = law(-0.1, 0.0, 0.0)              # inside the slow-down radius: v_max r / 0.2
    assert v == pytest.approx(P.v_max * 0.1 / 0.2, rel=1e-12)
    assert GRACEFUL_ROTATE_FIRST == pytest.approx(math.pi / 2)


# -- small closed forms --------------------------------------------------------------------------

def test_sigma_and_pose_distance_are_the_error_norm():
    import numpy as np

    from ssmr_control.core._ops import ARRAY
    from ssmr_control.core.transforms import pose_distance, sigma

    assert sigma(3.0, 4.0, 12.0) == 13.0
    assert sigma(-3.0, 0.0, -4.0) == 5.0
    got = sigma(np.array([3.0, 1.0]), np.array([4.0, 2.0]), np.array([12.0, 2.0]), ARRAY)
    assert got.tolist() == [13.0, 3.0]
    # the target frame turns the offset, not its length; the heading error adds in quadrature
    assert pose_distance(Pose(1.0, 2.0, 0.3), Pose(4.0, 6.0, 0.3 + 12.0 - 4 * math.pi)) == \
        pytest.approx(math.sqrt(25.0 + (12.0 - 4 * math.pi) ** 2), rel=1e-12)
    assert pose_distance(Pose(0.0, 0.0, 0.0), Pose(3.0, 4.0, 0.0)) == pytest.approx(5.0)


def test_an_euler_step_on_arrays_is_eq_2_times_dt():
    import numpy as np

    from ssmr_control.core._ops import ARRAY
    from ssmr_control.core.model import euler_step

    th = np.array([0.0, math.pi / 2])
    x, y, t = euler_step(np.array([1.0, 2.0]), np.array([0.0, 1.0]), th, np.array([0.2, 0.1]),
                         np.array([1.0, -1.0]), 0.05, 0.1, ARRAY)
    # X' = v cos + x_ICR w sin, Y' = v sin - x_ICR w cos, theta' = w
    assert x == pytest.approx([1.0 + 0.1 * 0.2, 2.0 + 0.1 * (0.05 * -1.0)], abs=1e-15)
    assert y == pytest.approx([0.0 - 0.1 * 0.05, 1.0 + 0.1 * 0.1], abs=1e-15)
    assert t == pytest.approx([0.1, math.pi / 2 - 0.1], abs=1e-15)


# -- the law's two paths and the mission's dictionary -----------------------------------------

ERRORS = [(-1.0, 0.3, 0.2), (0.4, -0.7, -1.0), (-0.05, 0.01, 0.5), (2.0, 2.0, 3.0),
          (-0.3, -0.2, -2.5), (0.0, 0.5, 0.0)]


@pytest.mark.parametrize("name", ["paper", "robust", "astolfi", "graceful", "pure_pursuit",
                                  "rotation_shim"])
def test_a_pure_law_gives_the_same_command_on_every_path(name):
    """``__call__`` (scalar), ``plan`` (the follower's call for a stateful law: a pure law
    ignores the context) and ``batch`` (arrays) agree, error by error."""
    import numpy as np

    law = make_law(name)
    ex, ey, eth = (np.array(c) for c in zip(*ERRORS))
    bv, bw = law.batch(ex, ey, eth)
    for k, e in enumerate(ERRORS):
        v, w = law(*e)
        assert law.plan(*e, ahead=((1.0, 0.0, 0.0),), tolerance=0.1) == (v, w)
        assert (bv[k], bw[k]) == pytest.approx((v, w), rel=1e-12, abs=1e-15), (name, e)


def test_mppi_plans_with_the_mission_context():
    """mppi is seeded: two fresh laws given the same calls agree. Within epsilon of the target
    the way-point ahead and epsilon (its progress critic) change the plan."""
    a, b, c, d = (make_law("mppi") for _ in range(4))
    e = (-0.05, 0.0, 0.0)
    ahead = ((0.5, 0.3, 0.0),)
    first = a.plan(*e, ahead=ahead, tolerance=0.1)
    assert b.plan(*e, ahead=ahead, tolerance=0.1) == first
    assert c.plan(*e) != first
    assert d.plan(*e, ahead=ahead, tolerance=0.0) != first
    assert all(math.isfinite(x) for x in first)


def test_a_mission_as_a_dictionary():
    from ssmr_control.core.mission import Mission

    m = Mission("m", (Pose(1.0, 2.0, 0.5),), tolerance=0.2, goal_tolerance=0.01,
                start=Pose(0.0, 0.0, 1.0), description="text")
    assert m.to_dict() == {
        "name": "m", "description": "text", "tolerance": 0.2, "goal_tolerance": 0.01,
        "start": {"x": 0.0, "y": 0.0, "theta": 1.0},
        "waypoints": [{"x": 1.0, "y": 2.0, "theta": 0.5}]}
    assert Mission("m", (Pose(1.0, 2.0, 0.5),)).to_dict() == {
        "name": "m", "tolerance": 0.1, "goal_tolerance": 1e-3,
        "waypoints": [{"x": 1.0, "y": 2.0, "theta": 0.5}]}


# -- edges and formulas -------------------------------------------------------------------------

def test_the_final_rotation_starts_strictly_inside_its_radius():
    law = make_law("pure_pursuit")
    v, w = law(-FINAL_ROTATION_RADIUS, 0.0, 0.0)        # e exactly the radius: still driving
    assert v == pytest.approx(P.k_rho * FINAL_ROTATION_RADIUS, rel=1e-12) and w == 0.0
    v, _ = law(-0.999 * FINAL_ROTATION_RADIUS, 0.0, 0.0)
    assert v == 0.0


def test_rotation_shim_drives_at_a_bearing_of_exactly_its_threshold():
    eth = -SHIM_ALIGNED                     # P on the goal axis: the bearing is -eth exactly
    ey = P.x_icr * math.sin(SHIM_ALIGNED)   # cancels the ICR point's lateral offset
    px, py = icr_error(-1.0, ey, math.cos(eth), math.sin(eth), P.x_icr)
    assert py == 0.0
    v, _ = make_law("rotation_shim")(-1.0, ey, eth)
    assert v > 0.0
    v, _ = make_law("rotation_shim")(-1.0, ey, math.nextafter(eth, -1.0))
    assert v == 0.0


def test_pure_pursuit_bearing_is_measured_from_the_heading():
    law = make_law("pure_pursuit")
    ex, ey, eth = -0.5, 0.2, 0.3
    px, py = icr_error(ex, ey, math.cos(eth), math.sin(eth), P.x_icr)
    e = math.hypot(px, py)
    alpha = math.atan2(-py, -px) - eth
    v, w = law(ex, ey, eth)
    assert v == P.v_max and w == pytest.approx(2.0 * v * math.sin(alpha) / e, rel=1e-12)


def _graceful_reference(ex: float, ey: float, eth: float) -> tuple[float, float]:
    """The graceful law as its docstring gives it (Park and Kuipers; Nav2's constants)."""
    def wrap(a: float) -> float:
        return math.atan2(math.sin(a), math.cos(a))

    k_phi, k_delta, beta, lam, slow = 2.0, 1.0, 0.4, 2.0, 0.2
    px, py = icr_error(ex, ey, math.cos(eth), math.sin(eth), P.x_icr)
    r = math.hypot(px, py)
    los = math.atan2(-py, -px)
    theta_t, delta = wrap(-los), wrap(eth - los)
    if abs(delta) > math.pi / 2:
        return 0.0, -P.k_alpha * delta
    kappa = -(1.0 / r) * (k_delta * (delta - math.atan(-k_phi * theta_t))
                          + (1.0 + k_phi / (1.0 + (k_phi * theta_t) ** 2)) * math.sin(delta))
    v = P.v_max * min(1.0, r / slow) / (1.0 + beta * abs(kappa) ** lam)
    return v, kappa * v


@pytest.mark.parametrize("e", [(-1.0, 0.3, 0.2), (-0.4, -0.7, -1.0), (-0.05, 0.03, 0.5),
                               (-2.0, 2.0, 0.9), (-0.3, -0.2, -0.5), (0.5, 0.5, 2.5)])
def test_graceful_is_the_park_kuipers_law_at_the_icr_point(e):
    assert make_law("graceful")(*e) == pytest.approx(_graceful_reference(*e), rel=1e-9, abs=1e-12)


def test_the_batch_path_refuses_a_stateful_law_naming_the_others():
    import numpy as np

    from ssmr_control.core.laws import LAW_NAMES

    with pytest.raises(ValueError) as exc:
        make_law("mppi").batch(np.zeros(1), np.zeros(1), np.zeros(1))
    assert str(exc.value) == ("law 'mppi' is stateful and runs on the scalar path only; the "
                              f"batch path takes {', '.join(LAW_NAMES)}")


def test_yaw_from_a_tilted_quaternion_is_the_zyx_yaw():
    from ssmr_control.core.transforms import yaw_from_quaternion

    roll, pitch, yaw = 0.3, -0.2, 0.5       # q = Rz(yaw) Ry(pitch) Rx(roll)
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    q = (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
         cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)
    assert yaw_from_quaternion(*q) == pytest.approx(yaw, rel=1e-12)


def test_the_deadband_lift_with_one_band_off():
    from ssmr_control.core.saturation import DEADBAND_MARGIN, lift_deadband

    # only the yaw-rate band: a pure turn inside it is lifted just past it
    v, w = lift_deadband(0.0, 0.002, 0.0, 0.01)
    assert (v, w) == pytest.approx((0.0, 0.01 * (1 + DEADBAND_MARGIN)), rel=1e-12)
    # a speed without a band passes the bridge: the robot moves, nothing is lifted (the
    # yaw-rate band alone would scale the speed 500 times, to 0.5 m/s)
    assert lift_deadband(0.001, 0.00002, 0.0, 0.01) == (0.001, 0.00002)
    # only the speed band
    assert lift_deadband(0.004, 0.5, 0.01, 0.0) == (0.004, 0.5)   # the turn passes
    v, w = lift_deadband(0.004, 0.0, 0.01, 0.0)
    assert v == pytest.approx(0.01 * (1 + DEADBAND_MARGIN), rel=1e-12) and w == 0.0
    assert lift_deadband(0.004, 0.0, 0.0, 0.0) == (0.004, 0.0)      # both off
    assert lift_deadband(0.0, 0.0, 0.01, 0.01) == (0.0, 0.0)        # a stop stays a stop


@given(v=st.floats(-0.3, 0.3), w=st.floats(-3.0, 3.0),
       bv=st.sampled_from([0.0, 0.01, 0.02]), bw=st.sampled_from([0.0, 0.01, 0.02]))
def test_the_deadband_lift_never_leaves_the_rhombus_it_started_in(v, w, bv, bw):
    """Whatever the bands, a lifted command is no larger than its bands or the command was:
    the lift never creates speed beyond what the bridge needs to see motion."""
    from ssmr_control.core.saturation import DEADBAND_MARGIN, lift_deadband

    lv, lw = lift_deadband(v, w, bv, bw)
    bound = max(abs(v) + HALF_TRACK * abs(w),
                (bv + HALF_TRACK * bw) * (1 + DEADBAND_MARGIN) * (1 + 1e-9))
    assert abs(lv) + HALF_TRACK * abs(lw) <= bound
    assert (lv, lw) == (v, w) or (lv * w - lw * v) == pytest.approx(0.0, abs=1e-12)


# -- the final alignment and its back-off ---------------------------------------------------------

def test_the_final_alignment_command_in_closed_form():
    """``v = -k_rho x_b`` with ``x_b`` the ICR point's error along the body axis,
    ``w = -k_alpha theta~``, and Sigma of the pose; a non-finite pose gives zero and nan."""
    law = make_law("robust")
    pose, goal = Pose(0.97, 0.004, 0.01), Pose(1.0, 0.0, 0.0)
    ex, ey, eth = _error(pose, goal)
    px, py = icr_error(ex, ey, math.cos(eth), math.sin(eth), P.x_icr)
    out = terminal_command(law, pose, goal)
    assert out.v == pytest.approx(-P.k_rho * (px * math.cos(eth) + py * math.sin(eth)), rel=1e-12)
    assert out.w == pytest.approx(-P.k_alpha * eth, rel=1e-12)
    assert out.sigma == pytest.approx(math.sqrt(ex * ex + ey * ey + eth * eth), rel=1e-12)
    assert (out.zeta, icr_error_polar(law, pose, goal)) == (1.0, (math.hypot(px, py), py))
    bad = terminal_command(law, Pose(math.nan, 0.0, 0.0), goal)
    assert (bad.v, bad.w, bad.zeta) == (0.0, 0.0, 1.0) and math.isnan(bad.sigma)


def _aligning(goal_tolerance: float = 1e-3):
    """A follower latched into the final alignment, its ICR point 5 mm off the goal axis."""
    law = make_law("robust", ControlParams(terminal_radius=R))
    f = WaypointFollower([GOAL], law, tolerance=0.1, goal_tolerance=goal_tolerance)
    f.step(Pose(GOAL.x - 3 * R, 0.005, 0.0))
    assert _latched(f, law, Pose(GOAL.x - 0.5 * R, 0.005, 0.0))
    return f


def _backs_off(f: WaypointFollower, along: float, then: float = 0.0) -> bool:
    """Whether the step after one at ``along`` [m] (heading on the axis) is the back-off."""
    f.step(Pose(GOAL.x + along, 0.005, 0.0))
    v = f.step(Pose(GOAL.x + then, 0.005, 0.0)).command.v
    return v == pytest.approx(-0.25 * P.v_max, rel=1e-9)


def test_the_alignment_backs_off_once_settled_within_a_fifth_of_the_goal_tolerance():
    g = 1e-3
    assert _backs_off(_aligning(), -0.1 * g)                # within g / 5: settled
    f = _aligning()
    f.step(Pose(GOAL.x - 0.5 * g, 0.005, 0.0))
    assert not _backs_off(f, -0.5 * g, -0.5 * g)            # within g, no sign change: not yet


def test_a_sign_change_within_the_goal_tolerance_counts_as_settled():
    g = 2.0 ** -10                                          # exact, so |e| = g exactly below
    f = _aligning(g)
    f.step(Pose(GOAL.x - 0.5 * g, 0.005, 0.0))
    assert _backs_off(f, 0.5 * g, 0.5 * g)                  # crossed zero inside g
    f = _aligning(g)
    f.step(Pose(GOAL.x - 0.5 * g, 0.005, 0.0))
    assert not _backs_off(f, g, g)                          # crossed, but to |e| = g: outside
    f = _aligning(g)
    assert _backs_off(f, 0.2 * g * 0.999, 0.0)              # under a fifth: settled at once
    # the heading from exactly 0 (the latch step) to half the tolerance is no sign change
    f = _aligning(g)
    f.step(Pose(GOAL.x, 0.005, 0.5 * g))
    assert f.step(Pose(GOAL.x, 0.005, 0.5 * g)).command.v != pytest.approx(-0.25 * P.v_max)
    f.step(Pose(GOAL.x, 0.005, 0.0))                        # and back to 0: settled
    assert f.step(Pose(GOAL.x, 0.005, 0.0)).command.v == pytest.approx(-0.25 * P.v_max)
    # exactly a fifth of the tolerance is not "under" it
    f = _aligning(g)
    f.step(Pose(GOAL.x, 0.005, 0.2 * g))
    assert f.step(Pose(GOAL.x, 0.005, 0.2 * g)).command.v != pytest.approx(-0.25 * P.v_max)


def test_the_mission_errors_word_for_word():
    from ssmr_control.core.mission import MissionError, parse_mission

    def why(data) -> str:
        with pytest.raises(MissionError) as exc:
            parse_mission(data)
        return str(exc.value)

    wp = {"x": 1.0, "y": 2.0, "theta": 0.0}
    assert why("x") == "<memory>: a mission must be a mapping, got str"
    assert why({"waypoints": [wp], "zz": 1, "aa": 2}) == (
        "<memory>: unknown key(s) aa, zz (allowed: description, goal_tolerance, name, start, "
        "tolerance, waypoints)")
    assert why({"waypoints": [wp | {"theta": 2e4}]}) == (
        "<memory>: waypoint 0: field 'theta' = 20000.0 rad is not a plausible heading")
    assert why({"waypoints": [wp | {"q": 1, "b": 2}]}) == (
        "<memory>: waypoint 0: unknown key(s) b, q (allowed: x, y, theta)")
    assert parse_mission({"waypoints": [wp]}).name == "mission"          # no file: no stem
    assert parse_mission({"waypoints": [wp]}, "dir/case_7.yaml").name == "case_7"


def test_the_alignment_backs_off_at_most_max_retries_times_then_stays():
    """Each approach that settles with the lateral error kept backs off along the goal axis
    (at a quarter of v_max, turning back to the goal heading) until the ICR point is
    BACKOFF_DISTANCE radii behind the goal; after MAX_RETRIES of them the alignment stays."""
    from ssmr_control.core.follower import BACKOFF_DISTANCE, MAX_RETRIES

    g = 1e-3
    f = _aligning(g)
    backoffs = 0
    for cycle in range(MAX_RETRIES + 2):
        if cycle:
            f.step(Pose(GOAL.x - 0.5 * R, 0.005, 0.0))          # back inside r: latched again
        f.step(Pose(GOAL.x - 0.1 * g, 0.005, 0.0))              # settled
        turned = Pose(GOAL.x - 0.1 * g, 0.005, 0.01)
        out = f.step(turned).command
        if out.v == pytest.approx(-0.25 * P.v_max, rel=1e-9):
            backoffs += 1
            assert out.w == pytest.approx(-P.k_alpha * 0.01, rel=1e-9)   # back to the heading
            assert out.sigma == pytest.approx(math.sqrt(sum(x * x for x in _error(turned, GOAL))))
            # still backing just short of the distance, done beyond it
            near = Pose(GOAL.x - 0.99 * BACKOFF_DISTANCE * R, 0.005, 0.0)
            assert f.step(near).command.v == pytest.approx(-0.25 * P.v_max, rel=1e-9)
            far = Pose(GOAL.x - BACKOFF_DISTANCE * R - 1e-3, 0.005, 0.0)
            assert f.step(far).command.v > 0.0                  # the polar law again
    assert backoffs == MAX_RETRIES
