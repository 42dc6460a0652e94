"""Figures are written as valid PNGs, and they draw what they are given.

Each figure is also inspected before it is written (``plotting.save`` is wrapped): the data of
the drawn lines are the run's, a missing value is marked, a panel exists when asked for.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
import subprocess
import sys

import matplotlib.image as mpimg
import numpy as np
import pytest

from ssmr_control import plotting
from ssmr_control.core import Pose, make_law, simulate_posture
from ssmr_lab import figures

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run():
    return simulate_posture(make_law("robust"), Pose(1.0, 0.5, 0.3), t_max=10.0, dt=1e-2)


def _shape(path):
    assert path.read_bytes()[:8] == PNG_MAGIC
    return mpimg.imread(path).shape


@pytest.fixture
def figs(monkeypatch):
    """The figures the plotting functions write, kept for inspection (``save`` is wrapped in
    the package, in each of its modules that calls it and in the lab's figures)."""
    kept = []
    real = plotting.save

    def keep(fig, path, **kw):
        kept.append(fig)
        return real(fig, path, **kw)

    for name, mod in list(sys.modules.items()):
        if (name.split(".")[:2] == ["ssmr_control", "plotting"] or name == figures.__name__) \
                and getattr(mod, "save", None) is real:
            monkeypatch.setattr(mod, "save", keep)
    return kept


def _lines_with(fig, x, y):
    """Lines of ``fig`` whose data is exactly (x, y) (NaN where the input has NaN)."""
    out = []
    for ax in fig.axes:
        for ln in ax.get_lines():
            xd, yd = np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(), float)
            if xd.shape == np.shape(x) and np.array_equal(xd, x, equal_nan=True) and \
                    np.array_equal(yd, y, equal_nan=True):
                out.append(ln)
    return out


def test_figures_leave_the_backend_and_pyplot_alone(tmp_path):
    """A notebook's backend stays (svg here), pyplot is never imported, the PNG is Agg's."""
    code = (
        "import sys, matplotlib; matplotlib.use('svg')\n"
        "from ssmr_control import plotting\n"
        "from ssmr_control.core import Pose, make_law, simulate_posture\n"
        "r = simulate_posture(make_law('robust'), Pose(1.0, 0.5, 0.3), t_max=2.0, dt=1e-2)\n"
        f"p = plotting.figure_run({str(tmp_path / 'run.png')!r}, r.t, r.x, r.y, r.theta)\n"
        "print(matplotlib.get_backend(), 'matplotlib.pyplot' in sys.modules, p)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         timeout=120, check=True).stdout.split()
    assert out[:2] == ["svg", "False"]
    assert _shape(Path(out[2]))[2] in (3, 4)


def test_figure_run_optional_panels_make_the_figure_taller(tmp_path, run, figs):
    bare = plotting.figure_run(tmp_path / "a" / "bare.png", run.t, run.x, run.y, run.theta)
    ref_x = run.x + 0.1
    full = plotting.figure_run(
        tmp_path / "full.png", run.t, run.x, run.y, run.theta, waypoints=run.waypoints,
        v=run.v, w=run.w, sigma=run.sigma, title="t",
        reference={"t": run.t, "x": ref_x, "y": run.y, "theta": run.theta, "sigma": run.sigma},
    )
    assert bare.exists() and full.exists()
    assert _shape(full)[0] > 1.3 * _shape(bare)[0]
    f_bare, f_full = figs
    assert len(f_full.axes) > len(f_bare.axes) == 4             # XY and X, Y, theta
    # the run's XY path and its states over time, solid; the reference dashed
    assert [ln.get_linestyle() for ln in _lines_with(f_full, run.x, run.y)] == ["-"]
    assert [ln.get_linestyle() for ln in _lines_with(f_full, ref_x, run.y)] == ["--"]
    for data in (run.x, run.y, run.theta, run.v, run.w):
        assert _lines_with(f_full, run.t, data), "a state or command over time is not drawn"
    assert _lines_with(f_full, run.t, run.sigma)


def test_figure_run_tolerates_nan_and_zero_sigma(tmp_path, run, figs):
    sig = run.sigma.copy()
    sig[1] = 0.0
    sig[2] = math.nan
    x = run.x.copy()
    x[3] = math.nan
    p = plotting.figure_run(tmp_path / "nan.png", run.t, x, run.y, run.theta, sigma=sig)
    _shape(p)
    (fig,) = figs
    # the NaN is drawn as a gap (kept in the data), not dropped or joined over
    (xy,) = _lines_with(fig, x, run.y)
    assert math.isnan(np.asarray(xy.get_xdata(), float)[3])
    sigma_axes = [ax for ax in fig.axes if ax.get_yscale() == "log"]
    assert len(sigma_axes) == 1
    lo, hi = sigma_axes[0].get_ylim()
    assert lo > 0.0 and math.isfinite(hi)            # Sigma = 0 does not break the log axis


def test_figure_compare_and_region(tmp_path, run, figs):
    other = {"t": run.t, "x": run.x + 0.2, "y": run.y, "theta": run.theta, "sigma": run.sigma}
    p = plotting.figure_compare(tmp_path / "cmp.png", {"a": run, "b": other}, run.waypoints, "cmp")
    _shape(p)
    labels = {ln.get_label() for ax in figs[0].axes for ln in ax.get_lines()}
    assert {"a", "b"} <= labels
    assert _lines_with(figs[0], run.x + 0.2, run.y)
    xs = np.linspace(-1, 1, 5)
    th = np.array([0.0, 1.0, 2.0])
    conv = np.zeros((3, 5, 5), bool)
    tau = np.full((3, 5, 5), np.nan)
    conv[0, 2, 2] = True
    tau[0, 2, 2] = 3.0
    tau[1, 0, 0] = 5.0                          # reached 3 % but did not converge: grey
    _shape(figures.figure_region(tmp_path / "reg.png", xs, xs, th, conv, tau, title="r"))
    fig = figs[-1]
    panels = [ax for ax in fig.axes if ax.get_visible() and ax.images]
    assert len(panels) == 3
    titles = [ax.get_title() for ax in panels]
    assert titles[0].endswith("4 % conv.") and titles[1].endswith("0 % conv.")   # 1 of 25
    tau_img, fail_img = panels[0].images
    shown = np.ma.filled(tau_img.get_array().astype(float), np.nan)
    assert shown[2, 2] == 3.0 and np.isnan(shown).sum() == 24
    fail = np.ma.filled(panels[1].images[1].get_array().astype(float), np.nan)
    assert fail[0, 0] == 0.0 and fail[1, 1] == 1.0               # grey (partial) vs red (failed)
    assert "of 75 starts" in fig._suptitle.get_text()
    _shape(figures.figure_region(tmp_path / "none.png", xs, xs, th, np.zeros_like(conv), tau))


def test_figure_bars_marks_missing_values(tmp_path, figs):
    p = figures.figure_bars(tmp_path / "b.png", ["1", "2"], {"a": [1.0, math.nan], "b": [1e-3, 2.0]},
                            ylabel="x", log=True, hline=1e-3)
    _shape(p)
    (fig,) = figs
    (ax,) = fig.axes
    heights = sorted(r.get_height() for r in ax.patches)
    assert heights == [1e-3, 1.0, 2.0]                            # one bar per finite value
    marks = [t for t in ax.texts if t.get_text() == "n/a"]
    assert len(marks) == 1                                       # the one missing value
    # ... at the missing bar's place: group "2", series "a" (left of the group's centre)
    assert marks[0].get_position()[0] == pytest.approx(1 - 0.4 + 0.4 * 0.5)
    assert ax.get_yscale() == "log"
    assert any(np.allclose(ln.get_ydata(), 1e-3) for ln in ax.get_lines())        # the hline


def test_fleet_scale_figure_draws_each_mode_and_leaves_out_missing_values(tmp_path, figs):
    from ssmr_lab.fleet.figure import plot_scale

    def row(n, mode, lat99):
        return {"n": n, "mode": mode, "completed": n, "t_end_min": 33.0, "t_end_max": 33.3,
                "t_end_ref": 33.0, "cpu_s_per_robot_mission": 0.5, "latency_p50_ms": 2.0,
                "latency_p99_ms": lat99}

    rows = [row(1, "real time", 3.0), row(10, "real time", None), row(1, "lock-step", 4.0)]
    _shape(plot_scale(tmp_path / "scale.png", rows, title="scale"))
    (fig,) = figs
    completion, spread, _, latency = fig.axes[:4]
    assert sorted(len(ln.get_xdata()) for ln in completion.get_lines()
                  if not ln.get_label().startswith("_")) == [1, 2]
    # t_end within 0.3 / 33 of the single robot: about 0.91 % at every point
    drawn = [ln for ln in spread.get_lines() if ln.get_label() in ("real time", "lock-step")]
    assert len(drawn) == 2 and all(np.allclose(ln.get_ydata(), 100 * 0.3 / 33.0) for ln in drawn)
    p99 = [ln for ln in latency.get_lines() if ln.get_label() == "real time p99"]
    assert len(p99) == 1 and list(p99[0].get_xdata()) == [1]     # N = 10 had no p99: left out
