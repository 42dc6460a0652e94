"""The paper's metrics on runs with known answers."""

import math

import numpy as np
import pytest

from ssmr_control.core import Pose
from ssmr_control.core.metrics import (
    delay,
    drift_max,
    fmt,
    gamma,
    max_wheel_speed,
    path_length,
    saturated_fraction,
    sigma_series,
    tau,
)


def test_tau_is_first_time_at_3_percent():
    t = np.linspace(0, 10, 1001)
    s = 2.0 * np.exp(-t)
    assert tau(t, s) == pytest.approx(-math.log(0.03), abs=0.011)
    assert tau(t, np.full_like(t, 1.0)) is None
    assert tau(t[:0], s[:0]) is None


def test_sigma_series_is_target_frame_norm():
    s = sigma_series(np.array([1.0, 0.0]), np.array([0.0, 0.0]), np.array([0.0, 0.5]), Pose(0, 0, 0))
    assert s == pytest.approx([1.0, 0.5])


def test_gamma_both_readings():
    x = np.linspace(0, 2, 201)
    y = np.full_like(x, 0.05)
    th = np.zeros_like(x)
    g = gamma(x, y, th, [Pose(1.0, 0.0, 0.0), Pose(2.0, 0.0, 0.3)])
    assert g.pos == pytest.approx((0.05, 0.05))
    assert g.pose[0] == pytest.approx(0.05)
    assert g.pose[1] == pytest.approx(math.hypot(0.05, 0.3))
    assert g.pos_max == pytest.approx(0.05)


def test_drift_max_of_offset_and_bent_paths():
    x = np.linspace(0, 3, 3001)
    a = np.column_stack([x, np.zeros_like(x)])
    b = np.column_stack([x, 0.02 + 0.01 * np.sin(x)])
    assert drift_max(a, b) == pytest.approx(0.03, abs=1e-4)
    assert drift_max(a, a) == pytest.approx(0.0, abs=1e-12)
    # a path that overshoots the other's end: the normal distance is to the end point
    c = np.column_stack([np.linspace(0, 3.5, 100), np.zeros(100)])
    assert drift_max(a, c) == pytest.approx(0.5, abs=1e-9)


def test_delay_is_difference_of_taus():
    t = np.linspace(0, 20, 2001)
    a = np.exp(-t)
    b = np.exp(-(np.clip(t - 0.5, 0, None)))
    assert delay(t, a, t, b) == pytest.approx(0.5, abs=0.02)


def test_path_length_wheel_speed_and_saturation():
    assert path_length(np.array([0, 3.0]), np.array([0, 4.0])) == 5.0
    assert max_wheel_speed(np.array([0.1, 0.0]), np.array([0.0, 1.0]), 0.1435) == pytest.approx(0.1435)
    v = np.array([0.2, 0.1, 0.0])
    assert saturated_fraction(v, np.zeros(3), 0.1435, 0.2) == pytest.approx(1 / 3)


@pytest.mark.parametrize("missing", [None, math.nan, math.inf, -math.inf, np.float64("nan")])
def test_fmt_writes_a_missing_or_non_finite_metric_as_the_placeholder(missing):
    assert fmt(missing) == "-"
    assert fmt(missing, ".2f", unit=" s", missing="never") == "never"


def test_fmt_formats_numbers_with_the_spec_and_unit_and_other_values_with_str():
    assert fmt(0.123456) == "0.1235"
    assert fmt(np.float64(2.0) / 3.0, ".3f", unit=" m") == "0.667 m"
    assert fmt(7, "d") == "7"
    assert fmt(np.int64(12), ".1f") == "12.0"
    assert fmt(True) == "True"          # a bool is not formatted as the number 1
    assert fmt("ok", unit="!") == "ok!"
