"""The chi / x_ICR estimator and the excitation schedule, on synthetic data (no DDS)."""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
import pytest

from ssmr_control.control.excitation import Excitation, Segment, clip_to_rhombus, default_schedule
from ssmr_control.core.transforms import Pose
from ssmr_control.evaluation.identify import (
    RESULT_KEYS,
    IdentifyError,
    body_velocity_from_poses,
    fit_through_origin,
    identify,
    t_quantile_975,
    wheel_speeds_from_joints,
)

S = 0.287
C = 0.5 * S
#: (v [m/s], w_cmd [rad/s]) of a short excitation: spins, tight turns, pivots, arcs, straights.
SEGMENTS = [
    (0.0, 1.3),
    (0.0, -1.3),
    (0.05, 1.0),
    (0.05, -1.0),
    (0.1, 0.66),
    (0.1, -0.66),
    (0.14, 0.33),
    (0.14, -0.33),
    (0.15, 0.0),
    (-0.15, 0.0),
]


def synthetic_run(
    chi: float | Callable[[float], float] = 1.8,
    x_icr: float = 0.02,
    *,
    seed: int = 0,
    gyro_sd: float = 0.01,
    ar: float = 0.9,
    gt_sd: float = 0.0,
    dt: float = 0.05,
    seg_time: float = 3.0,
    segments: list[tuple[float, float]] | None = None,
    repeat: int = 2,
) -> dict[str, np.ndarray]:
    """A skid-steer robot with track multiplier ``chi`` and ICR offset ``x_icr``.

    The wheels follow the commanded track speeds with a 30 ms lag, the body yaw rate follows
    ``(v_R - v_L) / (chi S)`` with 120 ms (transients that the estimator must leave out;
    ``chi`` may be a function of the yaw rate's magnitude);
    the reference point moves by eq. 2. The gyro has AR(1) noise (autocorrelated samples),
    the ground truth white position noise.
    """
    rng = np.random.default_rng(seed)
    h = 0.005
    sub = int(round(dt / h))
    t = x = y = th = vl = vr = w = 0.0
    rows = []
    for v, wc in (segments or SEGMENTS) * repeat:
        tl, tr = v - C * wc, v + C * wc
        for _ in range(int(round(seg_time / dt))):
            for _ in range(sub):
                vl += (tl - vl) * h / 0.03
                vr += (tr - vr) * h / 0.03
                k = chi(abs(w)) if callable(chi) else chi
                w += ((vr - vl) / (k * S) - w) * h / 0.12
                vb = 0.5 * (vl + vr)
                x += h * (vb * math.cos(th) + x_icr * w * math.sin(th))
                y += h * (vb * math.sin(th) - x_icr * w * math.cos(th))
                th += h * w
                t += h
            rows.append((t, vl, vr, w, x, y, th))
    a = np.array(rows)
    n = len(a)
    e = np.zeros(n)
    z = rng.normal(0.0, gyro_sd * math.sqrt(1.0 - ar * ar), n)
    for i in range(1, n):
        e[i] = ar * e[i - 1] + z[i]
    return {
        "t": a[:, 0],
        "vl": a[:, 1],
        "vr": a[:, 2],
        "gyro": a[:, 3] + e,
        "x": a[:, 4] + rng.normal(0.0, gt_sd, n),
        "y": a[:, 5] + rng.normal(0.0, gt_sd, n),
        "yaw": a[:, 6],
    }


def run_identify(d: dict[str, np.ndarray], poses: bool = True, **kw: object):
    p = (d["t"], d["x"], d["y"], d["yaw"]) if poses else None
    return identify(d["t"], d["vl"], d["vr"], d["t"], d["gyro"], p, wheel_separation=S, **kw)


@pytest.mark.parametrize("chi,x_icr", [(1.0, 0.045), (1.8, 0.02), (2.5, -0.03), (1.5, 0.0)])
def test_recovers_chi_and_x_icr(chi: float, x_icr: float) -> None:
    r = run_identify(synthetic_run(chi, x_icr, gt_sd=0.0002))
    assert r.chi == pytest.approx(chi, rel=0.01)
    assert r.x_icr == pytest.approx(x_icr, abs=0.001)
    assert r.chi_ci95[0] < r.chi < r.chi_ci95[1]
    assert r.x_icr_ci95[0] < r.x_icr < r.x_icr_ci95[1]
    d = r.as_dict()
    assert tuple(d) == RESULT_KEYS
    assert isinstance(d["chi_ci95"], list) and len(d["chi_ci95"]) == 2
    assert d["samples"]["chi"] > 100 and d["samples"]["x_icr"] > 100
    assert d["duration"] == pytest.approx(59.95, abs=0.01)


def test_chi_curve_follows_a_chi_that_falls_with_the_yaw_rate() -> None:
    """chi 2.1 in gentle turns falling to 1.6 in fast ones: each band's chi is the robot's at
    the band's yaw rate, within its interval; the single chi lies between the ends."""
    def robot(w: float) -> float:
        return float(np.interp(w, [0.0, 0.1, 0.8], [2.1, 2.1, 1.6]))

    segs = [(0.0, 1.32), (0.0, -1.32), (0.05, 0.66), (0.05, -0.66), (0.12, 0.33),
            (0.12, -0.33), (0.15, 0.12), (0.15, -0.12), (0.15, 0.0)]
    r = run_identify(synthetic_run(robot, 0.02, segments=segs, repeat=2, gyro_sd=0.005))
    curve = r.chi_curve
    assert len(curve) >= 4
    assert [p.yaw_rate for p in curve] == sorted(p.yaw_rate for p in curve)
    for p in curve:
        assert p.chi == pytest.approx(robot(p.yaw_rate), rel=0.02), p
        assert p.chi_ci95[0] < p.chi < p.chi_ci95[1] and p.samples >= 20
    assert curve[0].chi > 2.0 and curve[-1].chi < 1.7 and curve[-1].chi < r.chi < curve[0].chi
    d = r.as_dict()["chi_curve"]
    assert set(d[0]) == {"yaw_rate", "chi", "chi_ci95", "samples"}
    # a constant chi gives a flat curve: every band's interval covers it
    flat = run_identify(synthetic_run(1.8, 0.02, segments=segs, repeat=2)).chi_curve
    assert len(flat) == len(curve)
    assert all(p.chi_ci95[0] < 1.8 < p.chi_ci95[1] and p.chi == pytest.approx(1.8, rel=0.03)
               for p in flat)


def test_transients_are_left_out() -> None:
    """With the settle window the steady-turn law is fitted; without it, the lagging body
    biases chi upwards (the yaw rate is below its steady value after each step)."""
    from ssmr_control.evaluation.identify import IdentifyOptions

    d = synthetic_run(2.0, 0.02, gyro_sd=0.0)
    steady = run_identify(d)
    naive = run_identify(d, options=IdentifyOptions(settle_time=0.06, steady_tolerance=10.0))
    assert abs(steady.chi - 2.0) < 0.01
    assert abs(naive.chi - 2.0) > 2 * abs(steady.chi - 2.0)


def test_intervals_cover_at_about_the_nominal_rate() -> None:
    """Autocorrelated gyro noise (AR(1), 0.95): the HAC intervals cover the truth in roughly
    95 % of independent runs; the plain i.i.d. standard error would cover far less."""
    chi, x_icr, n = 1.8, 0.02, 80
    hits_chi = hits_x = naive_hits = 0
    for seed in range(n):
        d = synthetic_run(chi, x_icr, seed=seed, gyro_sd=0.02, ar=0.95, gt_sd=0.0005, repeat=1)
        r = run_identify(d)
        hits_chi += r.chi_ci95[0] <= chi <= r.chi_ci95[1]
        hits_x += r.x_icr_ci95[0] <= x_icr <= r.x_icr_ci95[1]
        f = r.chi_fit
        xu = r.turn_rate[r.used]
        se_iid = f.residual_rms / math.sqrt(float(xu @ xu))
        naive_hits += abs(1.0 / chi - f.slope) <= 1.96 * se_iid
    assert 0.85 * n <= hits_chi <= n
    assert 0.85 * n <= hits_x <= n
    assert naive_hits < 0.8 * n


def test_without_ground_truth_x_icr_is_null() -> None:
    r = run_identify(synthetic_run(), poses=False)
    d = r.as_dict()
    assert d["x_icr"] is None and d["x_icr_ci95"] is None and d["samples"]["x_icr"] is None
    assert d["residual_rms"]["lateral_velocity"] is None
    assert any("unobservable" in n for n in r.notes)


def test_straight_only_log_is_not_enough_turning() -> None:
    d = synthetic_run(segments=[(0.15, 0.0), (-0.15, 0.0)], repeat=3)
    with pytest.raises(IdentifyError) as exc:
        run_identify(d)
    msg = str(exc.value)
    assert "not enough turning to identify chi" in msg
    assert "0 of" in msg and "rad/s" in msg


def test_turning_only_briefly_is_not_enough() -> None:
    """Turns shorter than the settle time never reach a steady turn: refused, not fitted."""
    d = synthetic_run(segments=[(0.0, 1.3), (0.15, 0.0)], seg_time=0.3, repeat=10)
    with pytest.raises(IdentifyError, match="not enough turning"):
        run_identify(d)


def test_ground_truth_without_turns_names_x_icr() -> None:
    d = synthetic_run()
    late = d["t"] > 58.0  # the ground truth covers only the last straight
    p = (d["t"][late], d["x"][late], d["y"][late], d["yaw"][late])
    with pytest.raises(
        IdentifyError, match="not enough turning in the ground truth to identify x_icr"
    ):
        identify(d["t"], d["vl"], d["vr"], d["t"], d["gyro"], p, wheel_separation=S)


def test_swapped_wheels_are_refused() -> None:
    d = synthetic_run()
    with pytest.raises(IdentifyError, match="swapped"):
        identify(d["t"], d["vr"], d["vl"], d["t"], d["gyro"], wheel_separation=S)


def test_too_few_samples() -> None:
    with pytest.raises(IdentifyError, match="joint_states"):
        identify(np.arange(5.0), np.zeros(5), np.zeros(5), np.arange(100.0), np.zeros(100))
    d = synthetic_run()
    with pytest.raises(IdentifyError, match="overlap"):
        identify(d["t"], d["vl"], d["vr"], d["t"] + 1000.0, d["gyro"])


def test_wheel_speeds_from_two_or_four_joints() -> None:
    vel = np.array([[1.0, 3.0], [2.0, 4.0]])
    vl, vr = wheel_speeds_from_joints(["wheel_left_joint", "wheel_right_joint"], vel, 0.033)
    assert np.allclose(vl, [0.033, 0.066]) and np.allclose(vr, [0.099, 0.132])
    four = np.array([[1.0, 3.0, 5.0, 7.0]])
    names = [
        "wheel_front_left_joint",
        "wheel_rear_left_joint",
        "wheel_front_right_joint",
        "wheel_rear_right_joint",
    ]
    vl, vr = wheel_speeds_from_joints(names, four, 0.5)
    assert vl[0] == pytest.approx(1.0) and vr[0] == pytest.approx(3.0)
    with pytest.raises(IdentifyError, match="no right wheel joint.*caster"):
        wheel_speeds_from_joints(["wheel_left_joint", "caster"], np.zeros((1, 2)), 0.033)


def test_t_quantiles() -> None:
    # Published values of Student's t, 97.5 %.
    for dof, t in [
        (1, 12.706),
        (5, 2.571),
        (10, 2.228),
        (20, 2.086),
        (30, 2.042),
        (100, 1.984),
        (10**6, 1.960),
    ]:
        assert t_quantile_975(dof) == pytest.approx(t, abs=1e-3)


def test_fit_through_origin_is_least_squares() -> None:
    rng = np.random.default_rng(1)
    x = rng.normal(size=200)
    y = 3.0 * x + rng.normal(scale=0.1, size=200)
    used = np.ones(200, bool)
    used[::3] = False
    f = fit_through_origin(x, y, used)
    b = np.linalg.lstsq(x[used, None], y[used], rcond=None)[0][0]
    assert f.slope == pytest.approx(b, rel=1e-12)
    assert f.n == int(used.sum()) and f.ci95[0] < 3.0 < f.ci95[1]
    with pytest.raises(IdentifyError):
        fit_through_origin(np.zeros(10), np.ones(10), np.ones(10, bool))


def test_body_velocity_of_a_circle_is_exact() -> None:
    """A point on a circle about the ICR: the chord correction gives v_y = -x_ICR w exactly."""
    w, x_icr, v = 1.3, 0.04, 0.05
    t = np.arange(0.0, 5.0, 0.05)
    th = w * t
    # eq. 2 integrated in closed form for constant (v, w)
    x = v / w * np.sin(th) + x_icr * (1.0 - np.cos(th))
    y = v / w * (1.0 - np.cos(th)) - x_icr * np.sin(th)
    _, vx, vy, wg, _ = body_velocity_from_poses(t, x, y, th, 0.05)
    assert np.allclose(vx, v, rtol=1e-9) and np.allclose(vy, -x_icr * w, rtol=1e-9)
    assert np.allclose(wg, w, rtol=1e-12)


# -- excitation ---------------------------------------------------------------------------


def _drive(
    ex: Excitation, chi: float, theta0: float, dt: float = 0.05
) -> tuple[float, list[tuple[float, float]]]:
    """Unicycle with the yaw rate divided by chi: the largest excursion and the commands."""
    x = y = 0.0
    th = theta0
    ex.start(Pose(x, y, th))
    t, worst, cmds = 0.0, 0.0, []
    while not ex.done(t):
        v, w = ex.command(t, Pose(x, y, th))
        cmds.append((v, w))
        for _ in range(5):
            x += v * math.cos(th) * dt / 5
            y += v * math.sin(th) * dt / 5
            th += w / chi * dt / 5
        t += dt
        lx, ly, _ = ex.local(Pose(x, y, th))
        worst = max(worst, abs(lx), abs(ly))
    return worst, cmds


@pytest.mark.parametrize("chi", [1.0, 1.6, 2.6])
@pytest.mark.parametrize("theta0", [0.0, 2.0])
def test_excitation_stays_in_the_square_and_the_rhombus(chi: float, theta0: float) -> None:
    ex = Excitation(default_schedule(60.0, 0.2, C), v_max=0.2, c=C)
    worst, cmds = _drive(ex, chi, theta0)
    assert worst <= 0.75
    assert all(abs(v) + C * abs(w) <= 0.2 + 1e-12 for v, w in cmds)


def test_default_schedule_excites_both_ways() -> None:
    sched = default_schedule(60.0, 0.2, C)
    assert sum(s.duration for s in sched) == pytest.approx(60.0)
    turns = [s for s in sched if s.w != 0.0]
    curvatures = {round(abs(s.v) / (C * abs(s.w)), 3) for s in turns}  # v / (c w): 0 is a spin
    assert len(curvatures) >= 4
    assert any(s.w > 0 for s in turns) and any(s.w < 0 for s in turns)
    assert any(s.w == 0 and s.v > 0 for s in sched) and any(s.w == 0 and s.v < 0 for s in sched)
    assert len({round(abs(s.v) + C * abs(s.w), 6) for s in turns}) >= 2  # two speeds
    assert all(s.duration >= 2.0 for s in turns)


def test_excitation_reverses_at_the_edge() -> None:
    """A long straight would leave the square: it reverses at the inner square, stays in."""
    ex = Excitation([Segment(0.19, 0.0, 30.0, "straight")], v_max=0.2, c=C)
    worst, cmds = _drive(ex, 1.0, 0.3)
    assert worst <= 0.75 and ex.reversals >= 3
    assert any(v < 0 for v, _ in cmds) and any(v > 0 for v, _ in cmds)


def test_clip_to_rhombus_keeps_the_curvature() -> None:
    v, w = clip_to_rhombus(0.2, 1.0, 0.2, C)
    assert abs(v) + C * abs(w) == pytest.approx(0.2) and v / w == pytest.approx(0.2)
    assert clip_to_rhombus(0.05, 0.1, 0.2, C) == (0.05, 0.1)
