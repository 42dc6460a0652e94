"""The batch simulator gives the scalar simulator's trajectories, for every law."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssmr_control.core import (
    LAW_NAMES,
    ControlParams,
    Pose,
    PostureSummary,
    make_law,
    simulate_posture,
)
from ssmr_control.core.sim import n_samples
from ssmr_lab.batch import simulate_batch

TABLE2 = [(3.0, 2.0, 1.0), (-2.5, 1.5, -1.0), (1.0, 0.0, math.pi / 2), (2.0, 1.0, 0.0), (-1.0, -2.0, math.pi)]
EDGE = [
    (0.0, 0.0, 0.0),        # already at the goal: stops at t = 0, tau = 0
    (0.0, 1.0, 0.0),        # on the X = 0 discontinuity of eq. 3-4
    (0.0, 0.0, 2.5),        # at the goal position, wrong heading (paper law cannot turn)
    (-3.0, 0.0, math.pi),   # a stated exception of the paper's Section 4.3
    (2e-4, -1e-4, 1e-3),    # just outside the tolerance
]
RNG = np.random.default_rng(7)
RANDOM = [tuple(r) for r in np.c_[RNG.uniform(-3, 3, (5, 2)), RNG.uniform(-math.pi, math.pi, 5)]]
STARTS = np.array(TABLE2 + EDGE + RANDOM)
TOL = 1e-9


def _check(law, starts, **kw):
    b = simulate_batch(law, starts, **kw)
    assert b.record is None  # nothing per-step is kept by default
    for i, s in enumerate(starts):
        ref = PostureSummary.of(simulate_posture(law, Pose(*s), **kw))
        where = f"{law.name} start {i} {tuple(s)}"
        assert bool(b.converged[i]) == ref.converged, where
        assert b.t_end[i] == pytest.approx(ref.t_end, abs=TOL), where
        if ref.tau is None:
            assert math.isnan(b.tau[i]), where
        else:
            assert b.tau[i] == pytest.approx(ref.tau, abs=TOL), where
        got = (b.x[i], b.y[i], b.theta[i], b.sigma_i[i], b.sigma_ss[i], b.max_wheel_speed[i], b.path_length[i])
        want = (ref.final.x, ref.final.y, ref.final.theta, ref.sigma_i, ref.sigma_ss,
                ref.max_wheel_speed, ref.path_length)
        np.testing.assert_allclose(got, want, rtol=0, atol=TOL, err_msg=where)
    return b


@pytest.mark.parametrize("name", LAW_NAMES)
def test_batch_equals_scalar_rk4(name):
    b = _check(make_law(name), STARTS, t_max=30.0, dt=1e-2)
    # the set is not trivial: some starts converge, and at least one start stops at t = 0
    assert b.converged.any()
    assert b.t_end[5] == 0.0 and b.tau[5] == 0.0


@pytest.mark.parametrize("name", ["paper", "robust", "pure_pursuit", "rotation_shim"])
def test_batch_equals_scalar_euler_and_held_command(name):
    law = make_law(name, ControlParams(x_icr=-0.045))
    _check(law, STARTS[::2], t_max=12.0, dt=1e-2, integrator="euler")
    _check(law, STARTS[::3], t_max=12.0, dt=2e-3, control_dt=1e-2, x_icr_plant=0.05)


@pytest.mark.parametrize("params", [
    dict(deadband_v=0.01, deadband_w=0.01),
    dict(deadband_v=0.01),                       # one band: the lift's other branches
    dict(deadband_w=0.01),
    dict(chi=1.6, deadband_v=0.02, deadband_w=0.005),   # chi scales the yaw rate sent
])
def test_batch_equals_scalar_through_the_output_stage(params):
    """Both simulators send the follower's output stage (Algorithm 2 at chi c, chi, the lift):
    a batch that skipped or changed any of it would leave the scalar run's poses."""
    law = make_law("robust", ControlParams(**params))
    _check(law, STARTS[::2], t_max=30.0, dt=1e-2)


def test_paper_law_fails_where_method_md_says():
    # Table 2 cases 2 and 5 (X < 0) end with the heading near +-pi, never reaching 3 % of Sigma_i.
    b = simulate_batch(make_law("paper"), STARTS[[1, 4]], t_max=60.0, dt=1e-2)
    assert not b.converged.any()
    assert np.all(np.isnan(b.tau))
    assert np.all(np.abs(np.abs(b.theta) - math.pi) < 0.1)


def test_record_matches_scalar_trajectory():
    law = make_law("robust")
    b = simulate_batch(law, STARTS[:4], t_max=5.0, dt=1e-2, record_every=10, record_robots=[1, 3])
    rec = b.record
    assert rec is not None and rec.x.shape == (rec.t.size, 2)
    ref = simulate_posture(law, Pose(*STARTS[3]), t_max=5.0, dt=1e-2)
    np.testing.assert_allclose(rec.x[:, 1], ref.x[::10], atol=TOL)
    np.testing.assert_allclose(rec.theta[:, 1], ref.theta[::10], atol=TOL)


def test_stopped_robot_is_frozen_in_the_record():
    law = make_law("robust")
    b = simulate_batch(law, [(2e-4, 0.0, 0.0), (1.0, 1.0, 0.0)], t_max=2.0, dt=1e-2, record_every=1)
    rec = b.record
    assert b.converged[0] and b.t_end[0] == 0.0
    assert np.all(rec.x[:, 0] == 2e-4) and np.all(np.isnan(rec.sigma[1:, 0]))


def test_progress_counts_every_robot_step():
    seen = []
    starts = STARTS[:6]
    simulate_batch(make_law("robust"), starts, t_max=3.0, dt=1e-2, chunk=4, progress=seen.append)
    n_max, _ = n_samples(3.0, 1e-2)
    assert sum(seen) == len(starts) * n_max


def test_workers_give_identical_results():
    law = make_law("paper")
    one = simulate_batch(law, STARTS, t_max=4.0, dt=1e-2, chunk=4)
    seen = []
    two = simulate_batch(law, STARTS, t_max=4.0, dt=1e-2, chunk=4, workers=2, progress=seen.append)
    for f in ("converged", "t_end", "tau", "x", "y", "theta", "sigma_ss", "max_wheel_speed"):
        np.testing.assert_array_equal(getattr(one, f), getattr(two, f), err_msg=f)
    # one report per block, weighted by its robot-steps: the bar ends at the total
    n_max, _ = n_samples(4.0, 1e-2)
    assert len(seen) > 1 and sum(seen) == len(STARTS) * n_max


@pytest.mark.parametrize(
    "kw", [dict(dt=0.0), dict(dt=math.nan), dict(t_max=-1.0), dict(tol=0.0), dict(integrator="rk5"),
           dict(control_dt=math.inf), dict(chunk=0)],
)
def test_bad_arguments_are_refused(kw):
    with pytest.raises(ValueError):
        simulate_batch(make_law("robust"), STARTS[:2], **kw)


def test_bad_start_shape_is_refused():
    with pytest.raises(ValueError, match="shape"):
        simulate_batch(make_law("robust"), np.zeros((3, 2)))
