"""Figures are written as valid PNGs, with the panels the arguments ask for."""

from __future__ import annotations

import math

import matplotlib.image as mpimg
import numpy as np
import pytest

from ssmr_control import plotting
from ssmr_control.core import Pose, make_law, simulate_posture

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run():
    return simulate_posture(make_law("robust"), Pose(1.0, 0.5, 0.3), t_max=10.0, dt=1e-2)


def _shape(path):
    assert path.read_bytes()[:8] == PNG_MAGIC
    return mpimg.imread(path).shape


def test_agg_backend_is_used():
    import matplotlib

    assert matplotlib.get_backend().lower() == "agg"


def test_figure_run_optional_panels_make_the_figure_taller(tmp_path, run):
    bare = plotting.figure_run(tmp_path / "a" / "bare.png", run.t, run.x, run.y, run.theta)
    full = plotting.figure_run(
        tmp_path / "full.png", run.t, run.x, run.y, run.theta, waypoints=run.waypoints,
        v=run.v, w=run.w, sigma=run.sigma, title="t",
        reference={"t": run.t, "x": run.x + 0.1, "y": run.y, "theta": run.theta, "sigma": run.sigma},
    )
    assert bare.exists() and full.exists()
    assert _shape(full)[0] > 1.3 * _shape(bare)[0]


def test_figure_run_tolerates_nan_and_zero_sigma(tmp_path, run):
    sig = run.sigma.copy()
    sig[1] = 0.0
    sig[2] = math.nan
    x = run.x.copy()
    x[3] = math.nan
    p = plotting.figure_run(tmp_path / "nan.png", run.t, x, run.y, run.theta, sigma=sig)
    _shape(p)


def test_figure_compare_and_region(tmp_path, run):
    p = plotting.figure_compare(tmp_path / "cmp.png", {"a": run, "b": {"t": run.t, "x": run.x, "y": run.y,
                                "theta": run.theta, "sigma": run.sigma}}, run.waypoints, "cmp")
    _shape(p)
    xs = np.linspace(-1, 1, 5)
    th = np.array([0.0, 1.0, 2.0])
    conv = np.zeros((3, 5, 5), bool)
    tau = np.full((3, 5, 5), np.nan)
    conv[0, 2, 2] = True
    tau[0, 2, 2] = 3.0
    _shape(plotting.figure_region(tmp_path / "reg.png", xs, xs, th, conv, tau, title="r"))
    _shape(plotting.figure_region(tmp_path / "none.png", xs, xs, th, np.zeros_like(conv), tau))


def test_figure_bars_marks_missing_values(tmp_path):
    p = plotting.figure_bars(tmp_path / "b.png", ["1", "2"], {"a": [1.0, math.nan], "b": [1e-3, 2.0]},
                             ylabel="x", log=True, hline=1e-3)
    _shape(p)
