"""Angle wrapping, the target frame (eq. 10) and signed polar coordinates (eq. 3-5)."""

import math

from hypothesis import given
from hypothesis import strategies as st
import numpy as np
import pytest

from ssmr_control.core import Pose, pose_distance, signed_polar, target_frame_error, wrap_angle
from ssmr_control.core._ops import ARRAY
from ssmr_control.core.transforms import yaw_from_quaternion

coords = st.floats(-50.0, 50.0)
angles = st.floats(-50.0, 50.0)


@given(a=angles)
def test_wrap_is_in_half_open_interval_and_same_angle(a):
    w = wrap_angle(a)
    assert -math.pi < w <= math.pi
    assert math.cos(w) == pytest.approx(math.cos(a), abs=1e-9)
    assert math.sin(w) == pytest.approx(math.sin(a), abs=1e-9)


def test_wrap_endpoints():
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3 * math.pi) == pytest.approx(math.pi)
    # Table 4 case 1: -3.14 -> 2.35 is a turn of about +0.79 rad, not -5.49
    assert wrap_angle(2.35 - (-3.14)) == pytest.approx(5.49 - 2 * math.pi)


@given(x=coords, y=coords, th=angles, xd=coords, yd=coords, thd=angles)
def test_target_frame_preserves_distance_and_inverts(x, y, th, xd, yd, thd):
    ex, ey, eth = target_frame_error(x, y, th, xd, yd, thd)
    assert math.hypot(ex, ey) == pytest.approx(math.hypot(x - xd, y - yd), abs=1e-9)
    # back to the world frame
    c, s = math.cos(thd), math.sin(thd)
    assert xd + c * ex - s * ey == pytest.approx(x, abs=1e-9)
    assert yd + s * ex + c * ey == pytest.approx(y, abs=1e-9)
    assert -math.pi < eth <= math.pi


def test_target_frame_example_and_pose_distance():
    ex, ey, eth = target_frame_error(1.0, 1.0, math.pi / 2, 1.0, 0.0, math.pi / 2)
    assert (ex, ey, eth) == pytest.approx((1.0, 0.0, 0.0), abs=1e-12)
    assert pose_distance(Pose(1, 1, math.pi / 2), Pose(1, 0, math.pi / 2)) == pytest.approx(1.0)


@given(x=coords.filter(lambda v: abs(v) > 1e-9), y=coords, th=angles)
def test_signed_polar_inverts_eq5(x, y, th):
    rho, phi, psi = signed_polar(x, y, th)
    assert (rho > 0) == (x > 0)
    assert -math.pi / 2 <= phi <= math.pi / 2
    assert rho * math.cos(psi + th) == pytest.approx(x, abs=1e-9)
    assert rho * math.sin(psi + th) == pytest.approx(y, abs=1e-9)


def test_signed_polar_at_x_zero_and_origin():
    assert signed_polar(0.0, 2.0, 0.0) == pytest.approx((2.0, math.pi / 2, math.pi / 2))
    assert signed_polar(0.0, -2.0, 0.3) == pytest.approx((2.0, -math.pi / 2, -math.pi / 2 - 0.3))
    assert signed_polar(-0.0, 1.0, 0.0)[0] == 1.0  # sgn(-0) = +1 too
    assert signed_polar(0.0, 0.0, 0.7) == (0.0, 0.0, -0.7)
    # approaching X = 0 from the right is continuous; from the left rho and phi jump
    assert signed_polar(1e-12, 2.0, 0.0)[:2] == pytest.approx((2.0, math.pi / 2))
    assert signed_polar(-1e-12, 2.0, 0.0)[:2] == pytest.approx((-2.0, -math.pi / 2))


def test_array_path_matches_scalar():
    """numpy and libm may differ by an ulp (atan2), never more."""
    rng = np.random.default_rng(0)
    x, y, th = rng.uniform(-3, 3, (3, 100))
    x[:5] = 0.0
    y[:2] = 0.0
    a = signed_polar(x, y, th, ARRAY)
    for i in range(100):
        assert np.allclose([b[i] for b in a], signed_polar(x[i], y[i], th[i]), atol=1e-14, rtol=0)


@given(st.floats(-math.pi, math.pi), st.floats(0.1, 10.0))
def test_yaw_from_quaternion_inverts_a_rotation_about_z_at_any_scale_and_per_element(yaw, scale):
    z, w = math.sin(yaw / 2), math.cos(yaw / 2)
    got = yaw_from_quaternion(0.0, 0.0, z, w)
    assert abs(wrap_angle(got - yaw)) < 1e-12
    # a batch: the same element by element (numpy's arctan2 may differ from libm's by an ulp)
    qz = np.array([z, -z, 0.0]) * scale
    qw = np.array([w, w, 1.0]) * scale
    zero = np.zeros(3)
    batch = yaw_from_quaternion(zero, zero, qz, qw, ARRAY)
    scalar = yaw_from_quaternion(0.0, 0.0, z * scale, w * scale)
    assert batch[0] == pytest.approx(scalar, abs=1e-15)
    assert batch[1] == pytest.approx(-batch[0], abs=1e-12) and batch[2] == 0.0
