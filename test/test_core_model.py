"""Model (eq. 2), integrators and wheel speeds (eq. 20)."""

import math

from hypothesis import given
from hypothesis import strategies as st
import numpy as np
import pytest

from ssmr_control.core import derivative, euler_step, icr_point, rk4_step, wheel_speeds
from ssmr_control.core._ops import ARRAY

angles = st.floats(-10.0, 10.0)
speeds = st.floats(-1.0, 1.0)
x_icrs = st.floats(-0.2, 0.2).filter(lambda v: abs(v) > 1e-3)


@given(theta=angles, v=speeds, w=speeds, x_icr=x_icrs)
def test_lateral_velocity_is_minus_x_icr_omega(theta, v, w, x_icr):
    """Eq. 2 is eq. 1 with v_y = -x_ICR w: the body-frame velocity has that lateral part."""
    dx, dy, dth = derivative(0.0, 0.0, theta, v, w, x_icr)
    c, s = math.cos(theta), math.sin(theta)
    assert c * dx + s * dy == pytest.approx(v, abs=1e-12)
    assert -s * dx + c * dy == pytest.approx(-x_icr * w, abs=1e-12)
    assert dth == w


@given(theta=angles, v=speeds, w=speeds, x_icr=x_icrs)
def test_icr_point_moves_like_a_unicycle(theta, v, w, x_icr):
    """P = COG + x_ICR (cos, sin) has P' = v (cos, sin): no lateral slip at P."""
    dx, dy, dth = derivative(0.0, 0.0, theta, v, w, x_icr)
    dpx = dx - x_icr * math.sin(theta) * dth
    dpy = dy + x_icr * math.cos(theta) * dth
    assert dpx == pytest.approx(v * math.cos(theta), abs=1e-12)
    assert dpy == pytest.approx(v * math.sin(theta), abs=1e-12)


def _exact(x, y, th, v, w, x_icr, t):
    """Closed form: P follows a circular arc (or a line), the COG is offset from it."""
    px, py = icr_point(x, y, th, x_icr)
    th1 = th + w * t
    if abs(w) < 1e-12:
        px1, py1 = px + v * t * math.cos(th), py + v * t * math.sin(th)
    else:
        r = v / w
        px1 = px + r * (math.sin(th1) - math.sin(th))
        py1 = py - r * (math.cos(th1) - math.cos(th))
    return px1 - x_icr * math.cos(th1), py1 - x_icr * math.sin(th1), th1


@pytest.mark.parametrize("v,w", [(0.2, 0.0), (0.1, 1.0), (-0.15, -0.7), (0.0, 1.39)])
def test_rk4_is_fourth_order_and_euler_first_order(v, w):
    x_icr = 0.045
    t_end = 2.0
    errs = {"rk4": [], "euler": []}
    for n in (100, 200):
        dt = t_end / n
        for name, step in (("rk4", rk4_step), ("euler", euler_step)):
            q = (0.3, -0.2, 0.4)
            for _ in range(n):
                q = step(*q, v, w, x_icr, dt)
            ex = _exact(0.3, -0.2, 0.4, v, w, x_icr, t_end)
            errs[name].append(max(abs(a - b) for a, b in zip(q, ex)))
    if errs["euler"][0] > 1e-12:  # a straight line is exact for both
        assert errs["euler"][0] / errs["euler"][1] == pytest.approx(2.0, rel=0.2)
    assert errs["rk4"][1] < 1e-9


def test_scalar_and_array_paths_agree():
    rng = np.random.default_rng(1)
    q = rng.uniform(-3, 3, size=(3, 50))
    v, w = rng.uniform(-0.2, 0.2, 50), rng.uniform(-1.4, 1.4, 50)
    batch = rk4_step(*q, v, w, 0.045, 1e-3, ARRAY)
    for i in range(50):
        one = rk4_step(q[0, i], q[1, i], q[2, i], v[i], w[i], 0.045, 1e-3)
        assert np.allclose([b[i] for b in batch], one, rtol=0, atol=1e-15)


@given(v=speeds, w=speeds, c=st.floats(0.01, 0.5))
def test_wheel_speeds_eq20(v, w, c):
    vl, vr = wheel_speeds(v, w, c)
    assert vl == pytest.approx(v - c * w)
    assert vr == pytest.approx(v + c * w)
    assert (vl + vr) / 2 == pytest.approx(v, abs=1e-12)
    assert (vr - vl) / (2 * c) == pytest.approx(w, abs=1e-9)
