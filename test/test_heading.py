"""The IMU heading aligned to the odometry's (core/heading.py, control/heading.py). No DDS.

Properties: a constant offset of any size disappears after the first pair; a drift is followed
with a lag of drift x time constant; a jump of one source renews the offset at once; samples
too far apart in time never pair; the IMU's own changes pass through; the offline series
(``aligned_headings``) equals the filter sample by sample; the warning names both headings.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssmr_control.control.heading import HeadingAlign
from ssmr_control.core.heading import PAIR_WINDOW, HeadingOffset, aligned_headings
from ssmr_control.core.transforms import wrap_angle

DT = 0.05


def _diff(a: float, b: float) -> float:
    return abs(wrap_angle(a - b))


@pytest.mark.parametrize("offset", [0.2, 1.0, math.pi - 1e-9, -math.pi + 1e-9, -2.0, 0.0])
def test_a_constant_offset_of_any_size_is_gone_after_the_first_pair(offset):
    f = HeadingOffset()
    assert f.heading(0.3) is None            # before the first pair: the odometry's heading
    for k in range(400):
        theta = wrap_angle(0.7 * math.sin(0.03 * k) + 0.01 * k)   # the robot turns
        imu = wrap_angle(theta + offset)
        f.pair(k * DT, theta, imu, k * DT)
        assert _diff(f.heading(imu), theta) < 1e-9
    assert f.renewals == 0 and abs(f.drift) < 1e-9


@pytest.mark.parametrize("rate", [0.0005, 0.005, -0.01])
def test_a_drift_is_followed_with_a_lag_of_rate_times_the_time_constant(rate):
    f = HeadingOffset(time_constant=2.0)
    theta = 0.4
    for k in range(2000):                    # 100 s
        t = k * DT
        imu = wrap_angle(theta + 0.3 + rate * t)
        f.pair(t, theta, imu, t)
    lag = wrap_angle(f.heading(imu) - theta)
    assert lag == pytest.approx(rate * 2.0, rel=0.05)
    assert f.drift == pytest.approx(-rate * 99.95, rel=1e-6)


def test_time_constant_zero_keeps_the_offset_and_the_imu_changes_steer():
    f = HeadingOffset(time_constant=0.0)
    f.pair(0.0, 0.0, 0.5, 0.0)
    for k in range(1, 100):
        f.pair(k * DT, 0.0, 0.55, k * DT)    # the IMU turned 0.05 rad, the odometry did not
    assert f.heading(0.55) == pytest.approx(0.05, abs=1e-12)


@pytest.mark.parametrize("jump", [0.5, -1.0, 3.0])
def test_a_jump_of_one_source_renews_the_offset_at_once(jump):
    f = HeadingOffset(tolerance=0.1)
    for k in range(20):
        f.pair(k * DT, 0.1 * k * DT, 0.1 * k * DT + 0.3, k * DT)
    t = 20 * DT
    theta = 0.1 * t
    line = f.pair(t, theta, wrap_angle(theta + 0.3 + jump), t)   # the IMU reset
    assert f.renewals == 1 and line is not None and "renewed" in line
    assert _diff(f.heading(wrap_angle(theta + 0.3 + jump)), theta) < 1e-12


def test_samples_too_far_apart_never_pair_and_the_yaw_rate_moves_the_imu_on():
    f = HeadingOffset()
    assert f.pair(1.0, 0.0, 0.4, 1.0 - 1.5 * PAIR_WINDOW) is None
    assert f.offset is None
    # an IMU sample 10 ms older, turning at 1 rad/s: it points 0.01 rad further by now
    f.pair(2.0, 0.3, 0.29, 1.99, imu_rate=1.0)
    assert f.offset == pytest.approx(0.0, abs=1e-12)


def test_reset_aligns_again_on_the_next_pair():
    f = HeadingOffset()
    f.pair(0.0, 0.0, 1.0, 0.0)
    f.reset()
    assert f.offset is None and f.heading(1.0) is None
    f.pair(0.05, 0.5, 2.5, 0.05)
    assert f.offset == pytest.approx(-2.0)


def test_the_offline_series_equals_the_filter():
    rng = np.random.default_rng(3)
    t = np.arange(300) * DT
    theta = np.cumsum(rng.normal(0.0, 0.02, t.size))
    imu = theta + 0.7 + 0.004 * t + rng.normal(0.0, 0.002, t.size)
    got = aligned_headings(t, theta, t - 1e-6, imu)
    f = HeadingOffset()
    for k in range(t.size):
        f.pair(t[k], theta[k], imu[k], t[k] - 1e-6)
        assert got[k] == f.offset


def test_the_warning_names_both_headings_and_clears():
    a = HeadingAlign(tolerance=0.1, time_constant=2.0)
    t = 0.0
    for k in range(300):                     # drift 0.01 rad/s: past 0.1 rad after 10 s
        t = k * DT
        a.pair(t, 0.2, 0.2 + 0.01 * t, t)
    f = a.finding
    assert f is not None and f.name == "heading_mismatch" and f.level.name == "WARN"
    assert "odometry +0.200 rad" in f.reason and "IMU +0.30" in f.reason
    a.pair(t + DT, 0.2, 0.2 + 0.01 * t + 1.0, t + DT)      # a reset of the IMU: renewed
    assert a.finding is None and a.renewals == 1
