"""Fault profiles and stages, and the closed loop of the nodes run without DDS."""

import math
import random

from conftest import MISSIONS
import pytest

from ssmr_control.control.closedloop import run_mission
from ssmr_control.core import ControlParams, Pose, make_law
from ssmr_control.io.mission import load_mission
from ssmr_control.sim.faults import (
    PROFILES,
    ActuatorLag,
    CommandDelay,
    FaultError,
    FaultProfile,
    MeasurementDelay,
    OdomDrop,
    build_stages,
    parse_faults,
)
from ssmr_control.sim.plant import Measurement

REQUIRED = ["drop30", "delay100ms", "noise", "quantize", "xicr+30", "xicr-30", "experiment"]


def _m(t, x=0.0):
    return Measurement(t, Pose(x, 0.0, 0.0), 0, 0, 0, 0, 0, 0, 0)


def test_required_profiles_exist_and_combine():
    for name in REQUIRED:
        assert name in PROFILES
    p = parse_faults("drop30, noise,xicr+30")
    assert p.odom_drop == 0.3 and p.pose_noise == 0.005 and p.x_icr_scale == pytest.approx(1.3)
    assert parse_faults("") == FaultProfile() == parse_faults("none")
    assert parse_faults("xicr+30,xicr-30").x_icr_scale == pytest.approx(0.91)


@pytest.mark.parametrize("bad", ["drop31", "noise,,bogus", "XICR+30"])
def test_unknown_profile_is_a_clear_error(bad):
    with pytest.raises(FaultError, match="unknown fault profile"):
        parse_faults(bad)


@pytest.mark.parametrize("kw", [{"odom_drop": 1.0}, {"lag": -1.0}, {"x_icr_scale": 0.0}, {"slip": math.nan}])
def test_out_of_range_settings_are_rejected(kw):
    with pytest.raises(FaultError):
        FaultProfile(**kw)


def test_drop_rate_is_about_right_and_seeded():
    drop = OdomDrop(0.3, random.Random(1))
    kept = sum(drop(_m(i * 0.05)) is not None for i in range(4000))
    assert 0.67 < kept / 4000 < 0.73
    a = [s is None for s in map(OdomDrop(0.3, random.Random(2)), [_m(i) for i in range(50)])]
    b = [s is None for s in map(OdomDrop(0.3, random.Random(2)), [_m(i) for i in range(50)])]
    assert a == b


def test_measurement_delay_reports_old_samples_in_order():
    d = MeasurementDelay(0.1, 0.0, random.Random(0))
    out = [d(_m(round(i * 0.05, 6), x=i)) for i in range(10)]
    assert out[0] is None and out[1] is None
    assert [o.pose.x for o in out[2:]] == [0, 1, 2, 3, 4, 5, 6, 7]


def test_command_delay_and_lag():
    cd = CommandDelay(0.1)
    assert cd(1.0, 0.5, 0.0) == (0.0, 0.0)
    assert cd(1.0, 0.5, 0.05) == (0.0, 0.0)
    assert cd(2.0, 0.0, 0.1) == (1.0, 0.5)
    lag = ActuatorLag(0.2)
    lag(1.0, 0.0, 0.0)
    v, _ = lag(1.0, 0.0, 0.2)
    assert v == pytest.approx(1 - math.exp(-1))


def test_build_stages_matches_profile():
    cmd, meas = build_stages(parse_faults("experiment"))
    assert len(cmd) == 3 and len(meas) == 2
    assert build_stages(FaultProfile()) == ([], [])


def test_closed_loop_without_faults_matches_the_core_simulation():
    """The nodes' loop (20 Hz ZOH, measurement then command) equals simulate(control_dt=0.05)."""
    from ssmr_control.core import simulate

    m = load_mission(MISSIONS / "paper_case2.yaml")
    law = make_law("robust")
    loop = run_mission(law, m)
    sim = simulate(law, m.start, m.waypoints, tolerance=m.tolerance, goal_tolerance=m.goal_tolerance,
                   control_dt=0.05, t_max=300.0)
    assert loop.true.completed and sim.completed
    assert loop.true.t_end == pytest.approx(sim.t_end, abs=1e-9)
    assert loop.true.x[-1] == pytest.approx(sim.x[-1], abs=1e-9)


@pytest.mark.parametrize("fault", ["drop30", "delay100ms", "noise", "xicr+30", "xicr-30", "experiment"])
def test_missions_complete_under_faults(fault):
    """docs/reliability.md: goal tolerance 0.01 under faults (the paper's experimental Sigma_ss)."""
    law = make_law("robust", ControlParams(terminal_radius=0.02))
    m = load_mission(MISSIONS / "paper_case2.yaml")
    r = run_mission(law, m, faults=parse_faults(fault), goal_tolerance=0.01, t_max=200.0, seed=3)
    s = r.summary()
    assert s.completed and s.reached == s.total
    assert s.gamma_pos_max <= m.tolerance


def test_quantisation_needs_the_deadband_lift_for_1e3():
    m = load_mission(MISSIONS / "paper_case2.yaml")
    plain = run_mission(make_law("robust"), m, faults=parse_faults("quantize"), t_max=120.0)
    lifted = run_mission(make_law("robust", ControlParams(deadband_v=0.01, deadband_w=0.01)), m,
                         faults=parse_faults("quantize"), t_max=120.0)
    assert not plain.true.completed and 3e-3 < plain.true.sigma[-1] < 0.03
    assert lifted.true.completed


@pytest.mark.parametrize("fault,gtol", [("none", 1e-3), ("xicr+30", 1e-3), ("xicr-30", 1e-3)])
def test_short_random_missions_finish_thanks_to_the_back_off(fault, gtol):
    """Short missions arrive sideways; the latch alone kept up to 5 mm of lateral error (soak
    finding). The back-off and re-approach finish them, also under x_ICR off by 30 %.
    (Plant step 10 ms, five per 20 Hz command: without the back-off 12, 19 and 28 of the
    30 fail, as at 1 ms.)"""
    from ssmr_lab.soak import random_mission

    law = make_law("robust", ControlParams(terminal_radius=0.02))
    rng = random.Random(0)
    failed = []
    for k in range(30):
        m = random_mission(rng)
        r = run_mission(law, m, goal_tolerance=gtol, faults=parse_faults(fault), t_max=120.0, dt=1e-2)
        if not r.true.completed:
            failed.append((k, float(r.true.sigma[-1])))
    assert not failed


def test_the_dead_band_lift_limit_cycle_still_backs_off():
    """With the node defaults (dead-band lift 0.01 at 20 Hz) the smallest heading step is
    5e-4 rad: the final alignment cycles at |theta~| 2-3e-4 about zero, above the 2e-4 that
    the back-off used to wait for, and this arrival (a soak mission started 0.3 mm off) kept
    its 1.9 mm of lateral error until the mission timed out. It must back off and finish."""
    from ssmr_control.control.closedloop import node_configs, run_configs
    from ssmr_control.core.mission import Mission

    m = Mission("soak_random_1", (Pose(1.2762, 0.4638, 0.748), Pose(0.7384, 0.5741, 2.6554)),
                tolerance=0.1, goal_tolerance=1e-3)
    start = [0.6892917323936625, 0.5155310862209738, -0.49860929916371416]
    ctl, robot = node_configs({"law": "robust"}, {"initial_pose": start})
    assert ctl.control.deadband_w == 0.01 and ctl.control.terminal_radius > 0.0
    r = run_configs(ctl, robot, m, t_max=120.0)
    assert r.true.completed and r.true.sigma[-1] < 1e-3
