"""Posture laws: the paper's stated dynamics, the robust law's convergence, saturation."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from ssmr_control.core import (
    LAW_NAMES,
    ControlParams,
    ParamError,
    Pose,
    PostureSummary,
    in_rhombus,
    make_law,
    posture_command,
    rk4_step,
    saturate,
    signed_polar,
    simulate_posture,
)

TABLE2 = [(3, 2, 1), (-2.5, 1.5, -1), (1, 0, math.pi / 2), (2, 1, 0), (-1, -2, math.pi)]


@pytest.mark.parametrize("start", [(3, 2, 1), (2, 1, 0), (1, 0.5, 2.0), (-2.5, 1.5, -1), (-1, -2, 3.0)])
def test_unsaturated_paper_law_gives_rho_dot_minus_k1_rho_and_phi_dot_minus_k2_phi(start):
    """Eq. 13-15 with the exact polar kinematics: rho' = -k1 rho, phi' = -k2 phi.

    Integrate eq. 2 (not the polar model) under eq. 16-17 with no saturation, then compare
    log(rho) and phi with the predicted exponentials.
    """
    law = make_law("paper")
    p = law.params
    x, y, th = start
    rho0, phi0, _ = signed_polar(x, y, th)
    dt, n = 1e-4, 5000
    for _ in range(n):
        v, w = law(x, y, th)
        x, y, th = rk4_step(x, y, th, v, w, p.x_icr, dt)
    rho, phi, _ = signed_polar(x, y, th)
    t = dt * n
    assert rho == pytest.approx(rho0 * math.exp(-p.k1 * t), rel=1e-3)
    assert phi == pytest.approx(phi0 * math.exp(-p.k2 * t), rel=1e-3, abs=1e-9)


def test_paper_law_jump_across_x_zero_is_the_k2_term():
    """At X = 0, rho flips sign and phi jumps by pi: the k1 part of eq. 16-17 is continuous,
    the k2 phi part changes sign. Both sides stay bounded."""
    law = make_law("paper")
    p = law.params
    k1_only = make_law("paper", ControlParams(k2=1e-12))
    for y in (-1.5, -0.2, 0.3, 2.0):
        for th in (-2.0, 0.0, 0.4, 3.0):
            (vl, wl), (vr, wr) = law(-1e-12, y, th), law(1e-12, y, th)
            assert k1_only(-1e-12, y, th) == pytest.approx(k1_only(1e-12, y, th), abs=1e-9)
            rho, phi, psi = signed_polar(1e-12, y, th)
            # right minus left = 2 * (k2 phi) terms evaluated on the right
            assert vr - vl == pytest.approx(2 * rho * p.k2 * phi * math.sin(psi), abs=1e-6)
            assert wr - wl == pytest.approx(2 * rho / p.x_icr * p.k2 * phi * math.cos(psi), abs=1e-6)


def test_paper_law_is_zero_at_the_origin():
    assert make_law("paper")(0.0, 0.0, 1.0) == (0.0, 0.0)


def test_paper_law_leaves_heading_free_from_the_left_half_plane():
    """docs/method.md §7: from X < 0 (Table 2 case 2) theta goes to about +-pi, not 0."""
    traj = simulate_posture(make_law("paper"), Pose(-2.5, 1.5, -1.0), t_max=40.0)
    assert not traj.completed
    assert math.hypot(traj.x[-1], traj.y[-1]) < 1e-3  # position converges
    assert abs(abs(traj.theta[-1]) - math.pi) < 0.1  # heading does not


@pytest.mark.parametrize("case", range(5))
def test_robust_meets_sigma_ss_on_table2(case):
    law = make_law("robust")
    x, y, th = TABLE2[case]
    s = PostureSummary.of(simulate_posture(law, Pose(x, y, th)))
    assert s.converged                   # (Sigma_ss < 1e-3: the stopping rule of a converged run)
    # Geometry: Sigma_i is the start's distance to the goal in (X, Y, theta); the COG must
    # cover the XY distance at no more than v_max (1 + x_ICR / c) (eq. 2 in the rhombus).
    assert s.sigma_i == pytest.approx(math.sqrt(x * x + y * y + th * th), abs=1e-12)
    dist = math.hypot(x, y) - 1e-3
    p = law.params
    assert s.path_length >= dist
    assert s.t_end >= dist / (p.v_max * (1 + abs(p.x_icr) / p.c))
    assert s.tau is not None and 0.0 < s.tau <= s.t_end


def _random_starts(n, seed):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-4.0, 4.0, size=(n, 2))
    th = math.pi - rng.uniform(0.0, 2 * math.pi, size=n)  # (-pi, pi]
    return [Pose(float(a), float(b), float(t)) for (a, b), t in zip(xy, th)]


def _batch_failures(law, starts):
    """Starts that do not reach Sigma < 1e-3 within 120 s, with the vectorised simulator
    (the same eq. 2 and law as ``simulate_posture``; test_batch checks it against it)."""
    from ssmr_lab.batch import simulate_batch

    r = simulate_batch(law, np.array([tuple(s) for s in starts]), t_max=120.0, dt=5e-3)
    return [(starts[i], float(r.sigma_ss[i])) for i in np.flatnonzero(~r.converged)]


def test_robust_converges_from_200_random_poses():
    """Sigma < 1e-3 within 120 s from 200 seeded poses, |X|, |Y| <= 4 m, theta in (-pi, pi]."""
    assert not _batch_failures(make_law("robust"), _random_starts(200, seed=2024))


@pytest.mark.parametrize("x_icr", [-0.045, 0.1, 0.01])
def test_robust_converges_for_other_icr_offsets(x_icr):
    law = make_law("robust", ControlParams(x_icr=x_icr))
    assert not _batch_failures(law, _random_starts(25, seed=7) + [Pose(*c) for c in TABLE2])


def test_robust_converges_at_20hz_control():
    """The node runs at 20 Hz: a zero-order hold of 50 ms keeps convergence."""
    law = make_law("robust")
    for start in [Pose(*c) for c in TABLE2] + _random_starts(10, seed=3):
        traj = simulate_posture(law, start, t_max=120.0, dt=1e-3, control_dt=0.05)
        assert traj.completed, start


def test_paper_law_fails_where_robust_succeeds():
    """The comparison is meaningful: the same start, one law converges, the other does not."""
    start = Pose(-1.0, -2.0, math.pi)
    assert not simulate_posture(make_law("paper"), start, t_max=60.0).completed
    assert simulate_posture(make_law("robust"), start, t_max=60.0).completed


finite = st.floats(-1e6, 1e6, allow_nan=False)


@given(v=finite, w=finite, c=st.floats(0.01, 1.0), v_max=st.floats(0.01, 5.0))
def test_saturation_stays_in_rhombus_and_keeps_direction(v, w, c, v_max):
    vs, ws, zeta = saturate(v, w, c, v_max)
    assert in_rhombus(vs, ws, c, v_max)
    assert 0.0 < zeta <= 1.0
    assert vs == v * zeta and ws == w * zeta
    if abs(v) + c * abs(w) <= v_max:
        assert (vs, ws, zeta) == (v, w, 1.0)


def test_saturation_on_the_edge_is_nearly_exact():
    vs, ws, zeta = saturate(1.0, 10.0, 0.1435, 0.2)
    assert abs(vs) + 0.1435 * abs(ws) == pytest.approx(0.2, rel=1e-9)


big = st.floats(-1e4, 1e4, allow_nan=False)


@settings(max_examples=300)
@given(law=st.sampled_from(LAW_NAMES), x=big, y=big, th=st.floats(-100, 100), tx=big, ty=big, tth=st.floats(-10, 10))
def test_every_law_command_is_finite_and_inside_the_rhombus(law, x, y, th, tx, ty, tth):
    lw = make_law(law)
    cmd = posture_command(lw, Pose(x, y, th), Pose(tx, ty, tth))
    assert math.isfinite(cmd.v) and math.isfinite(cmd.w)
    assert in_rhombus(cmd.v, cmd.w, lw.params.c, lw.params.v_max)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_pose_gives_zero_command(bad):
    for name in LAW_NAMES:
        cmd = posture_command(make_law(name), Pose(bad, 0.0, 0.0), Pose(0.0, 0.0, 0.0))
        assert (cmd.v, cmd.w) == (0.0, 0.0)
        cmd = posture_command(make_law(name), Pose(1.0, 0.0, bad), Pose(0.0, 0.0, 0.0))
        assert (cmd.v, cmd.w) == (0.0, 0.0)


@pytest.mark.parametrize(
    "kw", [{"k1": 0.0}, {"k2": -1.0}, {"v_max": 0.0}, {"c": -0.1}, {"chi": 0.0}, {"k_rho": math.nan}]
)
def test_invalid_params_are_rejected(kw):
    with pytest.raises(ParamError):
        ControlParams(**kw)


def test_zero_x_icr_is_refused_only_by_the_law_that_divides_by_it():
    """A unicycle-like pose source (wheel odometry) has x_ICR = 0: eq. 17 cannot take it."""
    p = ControlParams(x_icr=0.0)
    with pytest.raises(ParamError, match="paper"):
        make_law("paper", p)
    for name in LAW_NAMES:
        if name != "paper":
            cmd = posture_command(make_law(name, p), Pose(1.0, 0.5, 0.3), Pose(0.0, 0.0, 0.0))
            assert math.isfinite(cmd.v) and math.isfinite(cmd.w) and (cmd.v, cmd.w) != (0.0, 0.0)


def test_unknown_law_is_rejected():
    with pytest.raises(ValueError, match="unknown law"):
        make_law("magic")


def _quantise(a):
    """The TurtleBot3 bridge: int32(a * 100) / 100, truncation toward zero."""
    return math.trunc(a * 100) / 100


def _run_quantised(params, start, t_max=60.0):
    law = make_law("robust", params)
    x, y, th = start
    for _ in range(int(t_max / 0.05)):
        cmd = posture_command(law, Pose(x, y, th), Pose(0.0, 0.0, 0.0))
        if cmd.sigma < 1e-3:
            return cmd.sigma
        v, w = _quantise(cmd.v), _quantise(cmd.w)
        for _ in range(50):
            x, y, th = rk4_step(x, y, th, v, w, params.x_icr, 1e-3)
    return cmd.sigma


@pytest.mark.parametrize("case", [0, 1, 4])
def test_deadband_lift_reaches_1e3_through_the_bridge_quantisation(case):
    """Without the lift, the dead band leaves Sigma_ss near 0.01 (the paper's experiment)."""
    plain = _run_quantised(ControlParams(), TABLE2[case])
    lifted = _run_quantised(ControlParams(deadband_v=0.01, deadband_w=0.01), TABLE2[case])
    assert 3e-3 < plain < 0.03
    assert lifted < 1e-3


_inside = st.floats(-0.0099, 0.0099).filter(lambda a: abs(a) >= 1e-6)


@given(v=_inside, w=_inside)
def test_deadband_lift_gets_a_command_inside_both_bands_through_the_bridge(v, w):
    """Every draw is inside both dead bands (|v| < 0.01 m/s, |w| < 0.01 rad/s): the lifted
    command survives int32(x * 100), keeps its direction and stays in the rhombus."""
    from ssmr_control.core.saturation import lift_deadband

    lv, lw = lift_deadband(v, w, 0.01, 0.01)
    assert (_quantise(v), _quantise(w)) == (0.0, 0.0)             # the bridge would drop it
    assert max(abs(_quantise(lv)), abs(_quantise(lw))) >= 0.01     # the lift gets it through
    assert in_rhombus(lv, lw, 0.1435, 0.2)
    assert lv * w == pytest.approx(lw * v, abs=1e-15)              # same curvature
    assert lv * v > 0 or lw * w > 0                                # same sense, not reversed


@given(v=st.floats(-0.2, 0.2), w=st.floats(-1.0, 1.0))
def test_deadband_lift_leaves_a_command_past_a_band_and_zero_alone(v, w):
    from ssmr_control.core.saturation import lift_deadband

    if abs(v) < 0.0101 and abs(w) < 0.0101:          # inside both (with the lift's margin)
        v = math.copysign(0.02, v)
    assert lift_deadband(v, w, 0.01, 0.01) == (v, w)
    assert lift_deadband(0.0, 0.0, 0.01, 0.01) == (0.0, 0.0)


# -- rotation_shim: turn, straight line, turn -------------------------------------------

FAST = {"k_rho": 17.0, "k_alpha": 17.0}


def _p_bearing(law, x, y, th):
    """The ICR point P, and the bearing of P_d from its direction of motion [rad]."""
    x_icr = law.params.x_icr
    px, py = x + x_icr * math.cos(th) - x_icr, y + x_icr * math.sin(th)
    fwd = (-px) * math.cos(th) + (-py) * math.sin(th) >= 0.0
    head = th if fwd else th + math.pi
    a = math.atan2(-py, -px) - head
    return px, py, math.atan2(math.sin(a), math.cos(a))


@pytest.mark.parametrize("start", [(3, 2, 1), (-2.5, 1.5, -1), (1, 0.5, 2.0), (2, -1, -0.3)])
def test_rotation_shim_turns_in_place_then_keeps_p_on_the_straight_line(start):
    """Unsaturated, on eq. 2 itself: v = 0 while the bearing is above SHIM_ALIGNED (P does
    not move), then the bearing decays as exp(-k_alpha t) and P stays on the straight line
    to P_d up to the angle that decay allows."""
    from ssmr_control.core.laws import SHIM_ALIGNED

    law = make_law("rotation_shim")
    p = law.params
    x, y, th = start
    p0x, p0y, a0 = _p_bearing(law, x, y, th)
    assert abs(a0) > SHIM_ALIGNED
    dt, turned, t_aligned = 1e-3, False, None
    for k in range(15000):
        v, w = law(x, y, th)
        px, py, a = _p_bearing(law, x, y, th)
        if abs(a) > SHIM_ALIGNED:
            assert t_aligned is None and v == 0.0  # turning only, and only before moving
            assert (px, py) == pytest.approx((p0x, p0y), abs=1e-9)
        else:
            if t_aligned is None:
                t_aligned, a_aligned, turned = k * dt, a, True
            # the line of sight turns at beta' = u sin(alpha) / e = k_rho cos(alpha) sin(alpha),
            # and alpha decays at k_alpha: in all by at most (k_rho / k_alpha) |alpha| from
            # P's start, so P stays on the straight line to P_d to that angle
            los = math.atan2(px * p0y - py * p0x, px * p0x + py * p0y)
            assert abs(los) <= (p.k_rho / p.k_alpha) * abs(a_aligned) * 1.001 + 1e-12
            if abs(a) > 1e-9:
                # alpha' = -k_alpha alpha under a command held over each step of dt
                expect = a_aligned * (1.0 - p.k_alpha * dt) ** round((k * dt - t_aligned) / dt)
                assert a == pytest.approx(expect, rel=5e-3, abs=1e-10)
        if math.hypot(px, py) < 1e-3:
            break
        x, y, th = rk4_step(x, y, th, v, w, p.x_icr, dt)
    assert turned and math.hypot(px, py) < 1e-3


def test_rotation_shim_converges_from_200_random_poses():
    """Sigma < 1e-3 within 120 s from the same 200 poses as robust, at the Table 1 gains and
    at fast ones, and at 20 Hz control with the fast ones."""
    starts = _random_starts(200, seed=2024)
    assert not _batch_failures(make_law("rotation_shim"), starts)
    fast = make_law("rotation_shim", ControlParams(**FAST))
    assert not _batch_failures(fast, starts)
    for start in [Pose(*c) for c in TABLE2]:
        assert simulate_posture(fast, start, t_max=60.0, control_dt=0.05).completed, start


def test_rotation_shim_reaches_the_time_bound_on_a_straight_reverse():
    """From (2, 0, 0) the goal is 2 m straight behind: the shortest motion is a 2 m reverse,
    t* = 2 / v_max = 10 s. Saturated at v_max for most of the way, the shim takes at most
    ln(e0 k_rho / v_max) / k_rho longer (the exponential tail below the saturated speed)."""
    law = make_law("rotation_shim", ControlParams(**FAST))
    p = law.params
    traj = simulate_posture(law, Pose(2.0, 0.0, 0.0), t_max=30.0, dt=1e-3)
    assert traj.completed
    t_star = 2.0 / p.v_max
    # tail from v_max down to the Sigma tolerance: e goes from v_max/k_rho to ~1e-3
    tail = math.log((p.v_max / p.k_rho) / 1e-3) / p.k_rho
    assert t_star <= traj.t_end <= t_star + tail + 0.05
    assert (traj.v[:-1] <= 0.0).all() and np.abs(traj.w).max() < 1e-9
