"""The online chi estimator: gated, bounded, forgetting; on synthetic data and on the MuJoCo
plant driven directly (no DDS)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssmr_control.control.chi_estimator import ChiEstimator, ChiEstimatorConfig

R, S = 0.033, 0.287
DT = 0.05


def _robot(segments, chi_of_t, *, seed: int = 0, gyro_sd: float = 0.005, lag: float = 0.1):
    """Samples ``(t, omega_L, omega_R, w)`` at 20 Hz of a robot holding each ``(d [rad/s],
    seconds)`` of ``segments`` (d = the wheels' geometric yaw rate), whose yaw rate follows
    ``d / chi(t)`` with a first-order lag, plus white gyro noise."""
    rng = np.random.default_rng(seed)
    t, w, out = 0.0, 0.0, []
    for d, seconds in segments:
        for _ in range(int(round(seconds / DT))):
            t += DT
            w += (d / chi_of_t(t) - w) * (1.0 - math.exp(-DT / lag))
            omega = d * S / (2.0 * R)
            out.append((t, 0.5 - omega, 0.5 + omega, w + rng.normal(0.0, gyro_sd)))
    return out


def _feed(est: ChiEstimator, samples) -> list[float]:
    return [est.update(*s) for s in samples]


TURNS = [(0.4, 3.0), (-0.6, 3.0), (0.2, 3.0), (-0.3, 3.0)]


def test_converges_to_a_constant_chi() -> None:
    est = ChiEstimator()
    out = _feed(est, _robot(TURNS, lambda t: 1.8, gyro_sd=0.0))
    assert est.confident and out[-1] == pytest.approx(1.8, rel=1e-3)
    # with gyro noise (0.005 rad/s a sample) it wanders within a few per mille
    noisy = _feed(ChiEstimator(), _robot(TURNS, lambda t: 1.8))
    assert max(abs(e - 1.8) for e in noisy[60:]) < 0.03 * 1.8


def test_the_gate_keeps_the_prior_while_driving_straight_or_in_transients() -> None:
    cfg = ChiEstimatorConfig(chi0=1.5)
    est = ChiEstimator(cfg)
    out = _feed(est, _robot([(0.0, 5.0), (0.05, 5.0)], lambda t: 1.8))
    assert set(out) == {1.5} and not est.confident and est.accepted == 0
    # turns that change every 0.25 s never settle: nothing gets through
    est = ChiEstimator(cfg)
    out = _feed(est, _robot([(0.4 * (-1) ** k, 0.25) for k in range(40)], lambda t: 1.8))
    assert set(out) == {1.5} and est.accepted == 0
    # a gyro that turns against the wheels (swapped wheels, a bad IMU) is not learnt from
    est = ChiEstimator(cfg)
    flipped = [(t, wl, wr, -w) for t, wl, wr, w in _robot(TURNS, lambda t: 1.8)]
    assert set(_feed(est, flipped)) == {1.5}


def test_the_estimate_stays_in_its_bounds_and_skips_bad_samples() -> None:
    cfg = ChiEstimatorConfig(chi0=1.2, chi_min=1.2, chi_max=2.5)
    est = ChiEstimator(cfg)
    out = _feed(est, _robot(TURNS, lambda t: 4.0))       # a robot beyond the bound
    assert max(out) == 2.5 and min(out) >= 1.2
    est = ChiEstimator(cfg)
    out = _feed(est, _robot(TURNS, lambda t: 0.9))
    assert out[-1] == 1.2
    before = est.estimate
    for bad in ((math.nan, 1.0, 2.0, 0.1), (est._t + 1.0, math.inf, 2.0, 0.1),
                (est._t + 2.0, 1.0, 2.0, math.nan)):
        assert est.update(*bad) == before
    # a clock jump back is skipped and restarts the settle window
    assert est.update(0.0, 0.0, 10.0, 0.5) == before


def test_recovers_within_a_few_seconds_of_turning_after_a_surface_change() -> None:
    """chi 1.8, then 2.4 from t = 12 s: within 5 % of the new chi after 3.5 s of turning; the
    seconds driving straight in between forget nothing."""
    change = 12.0
    segs = TURNS + [(0.0, 4.0)] + [(0.35, 1.5), (-0.5, 1.5), (0.25, 1.5), (-0.4, 1.5)]
    samples = _robot(segs, lambda t: 1.8 if t < change else 2.4)
    est = ChiEstimator()
    times = [s[0] for s in samples]
    out = _feed(est, samples)
    straight = [e for t, e in zip(times, out) if change <= t < change + 4.0]
    assert straight[0] == pytest.approx(1.8, rel=0.01) and len(set(straight)) == 1
    # turning resumes at change + 4 s; the first 0.5 s settle, then it learns
    recovered = [t for t, e in zip(times, out) if abs(e - 2.4) <= 0.05 * 2.4 and t > change]
    assert recovered and recovered[0] - (change + 4.0) <= 3.5
    assert out[-1] == pytest.approx(2.4, rel=0.02)


def test_bad_settings_are_refused() -> None:
    with pytest.raises(ValueError, match="chi_min <= chi0 <= chi_max"):
        ChiEstimatorConfig(chi0=5.0)
    with pytest.raises(ValueError, match="half_life must be > 0"):
        ChiEstimatorConfig(half_life=0.0)


# -- on the MuJoCo plant, driven directly ------------------------------------------------------

def test_tracks_the_mujoco_robot_across_a_surface_change() -> None:
    """The plant turns on its floor, then drives onto a patch of lower longitudinal friction and
    turns there: the estimate from joint_states-like wheel rates (ticks, noise) and the gyro
    lands within 5 % of the plant's steady-turn chi on each surface, a few seconds after
    turning starts there."""
    pytest.importorskip("mujoco")
    from ssmr_control.core.transforms import Pose
    from ssmr_control.sim.mujoco_plant import MujocoParams, MujocoPlant
    from ssmr_control.sim.slip import steady_turn
    from ssmr_control.sim.surface import FrictionPatch

    patch = FrictionPatch(0.4, 5.0, -5.0, 5.0, mu_lateral=1.0, mu_longitudinal=0.3)
    params = MujocoParams(friction_patches=(patch,))
    # the references: steady turns on each surface
    floor = steady_turn(0.0, 0.8, params=MujocoParams(), settle=1.0, window=0.5)
    on_patch = steady_turn(0.0, 0.8, params=MujocoParams(mu_longitudinal=0.3), settle=1.0,
                           window=0.5)
    assert on_patch.chi > 1.2 * floor.chi

    plant = MujocoPlant(params, cmd_timeout=0.0, initial_pose=Pose(0.0, 0.0, 0.0))
    est = ChiEstimator(ChiEstimatorConfig(chi0=1.0))
    t = 0.0

    def drive(v: float, w: float, seconds: float) -> list[tuple[float, float]]:
        nonlocal t
        plant.command(v, w, t)
        out = []
        for _ in range(int(round(seconds / DT))):
            t += DT
            m = plant.advance(t)
            out.append((t, est.update(t, m.wheel_rate_left, m.wheel_rate_right, m.gyro_z)))
        return out

    drive(0.0, 0.8, 2.0)
    a = drive(0.0, -0.6, 2.0)
    assert plant.friction == ((1.0, 0.4),) * 4
    assert a[-1][1] == pytest.approx(floor.chi, rel=0.05)
    drive(0.15, 0.0, 6.0)                              # onto the patch, straight
    assert plant.friction == ((1.0, 0.3),) * 4
    start = t
    b = drive(0.0, 0.8, 2.0) + drive(0.0, -0.6, 2.5)
    within = [tt for tt, e in b if abs(e - on_patch.chi) <= 0.05 * on_patch.chi]
    assert within and within[0] - start <= 3.5, (b[::10], on_patch.chi)
    assert b[-1][1] == pytest.approx(on_patch.chi, rel=0.05)
