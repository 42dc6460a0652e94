"""The swept-area metrics on hand-made paths whose sweep is known, and their place in the one
evaluation path (``evaluate(..., sweep=...)``). No DDS.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssmr_control.coverage.field import parse_field
from ssmr_control.coverage.sweep import SweepSpec, keep_out_path, sweep_metrics
from ssmr_control.evaluation.run import COVERAGE_KEYS, JSON_KEYS, RunData, evaluate

W = 0.3
#: a 3 m x 0.3 m strip: one pass along its middle sweeps all of it
STRIP = parse_field({"name": "strip", "boundary": [[0, 0], [3, 0], [3, W], [0, W]]}, "strip")
SQUARE = parse_field({"name": "sq", "boundary": [[-1, -1], [1, -1], [1, 1], [-1, 1]],
                      "keep_out": [[[0.5, -0.5], [0.9, -0.5], [0.9, 0.5], [0.5, 0.5]]]}, "sq")


def _line(x0, x1, y, n=301, theta=0.0):
    x = np.linspace(x0, x1, n)
    return x, np.full(n, y), np.full(n, theta)


def test_one_pass_covers_its_band_once():
    x, y, th = _line(-0.2, 3.2, W / 2)
    s = sweep_metrics(x, y, th, STRIP, W)
    assert s.coverage > 0.999 and s.overlap == 0.0 and s.missed_area_m2 < 1e-3
    assert s.area_m2 == pytest.approx(3 * W, rel=0.02) and s.keep_out_path_m == 0.0


def test_a_pass_covers_exactly_the_length_it_travels():
    x, y, th = _line(0.0, 1.5, W / 2)
    s = sweep_metrics(x, y, th, STRIP, W)
    assert s.coverage == pytest.approx(0.5, abs=0.01)
    assert s.missed_area_m2 == pytest.approx(1.5 * W, rel=0.03)


def test_driving_the_band_twice_is_overlap_whichever_way():
    for back in (True, False):
        x1, y1, t1 = _line(-0.2, 3.2, W / 2)
        x2, y2, t2 = _line(3.2, -0.2, W / 2, theta=0.0 if back else math.pi)  # reversing/turned
        s = sweep_metrics(np.r_[x1, x2], np.r_[y1, y2], np.r_[t1, t2], STRIP, W)
        assert s.coverage > 0.999 and s.overlap > 0.99


def test_a_narrower_sensor_misses_the_rest_and_a_lateral_offset_misses_a_strip():
    x, y, th = _line(-0.2, 3.2, W / 2)
    assert sweep_metrics(x, y, th, STRIP, W / 2).coverage == pytest.approx(0.5, abs=0.02)
    s = sweep_metrics(x, y + 0.03, th, STRIP, W)   # 3 cm off the middle: 3 cm of 30 missed
    assert s.coverage == pytest.approx(0.9, abs=0.02)
    assert s.missed_area_m2 == pytest.approx(3 * 0.03, rel=0.1)


def test_a_turn_on_the_spot_covers_the_disc_but_is_no_overlap():
    """Turning twice round on the spot sweeps the disc of radius W/2 twice over: covered, and
    no overlap (the turn's own sweep); the same disc crossed twice by passes is overlap."""
    fld = parse_field({"boundary": [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]}, "f")
    th = np.linspace(0.0, 4 * math.pi, 800)
    s = sweep_metrics(np.zeros_like(th), np.zeros_like(th), th, fld, W)
    disc = math.pi * (W / 2) ** 2
    assert s.coverage * s.area_m2 == pytest.approx(disc, rel=0.05)
    assert s.overlap == 0.0 and int(s.swept.max()) >= 3
    # the same spin about a point W/4 away (the ICR point of a skid-steer robot, x_ICR < W/2)
    xs, ys = -0.04 * np.cos(th), -0.04 * np.sin(th)
    assert sweep_metrics(xs, ys, th, fld, W).overlap == 0.0
    # an arc of radius larger than W/2 is a pass: two laps of it are overlap
    r = 0.3
    s2 = sweep_metrics(r * np.sin(th), r - r * np.cos(th) - r, th,
                       parse_field({"boundary": [[-1, -1.5], [1, -1.5], [1, 0.5], [-1, 0.5]]},
                                   "f"), W)
    assert s2.overlap > 0.5 * s2.coverage


def test_the_path_inside_a_keep_out_is_measured():
    x, y, th = _line(-0.9, 0.95, 0.0)
    s = sweep_metrics(x, y, th, SQUARE, W)
    assert s.keep_out_path_m == pytest.approx(0.4, abs=1e-9)   # x from 0.5 to 0.9
    assert keep_out_path(x, y, SQUARE) == s.keep_out_path_m
    assert keep_out_path(*_line(-0.9, 0.45, 0.0)[:2], SQUARE) == 0.0
    # the keep-out is not part of the area to cover
    assert s.area_m2 == pytest.approx(4.0 - 0.4, rel=0.01)


def test_the_grid_error_is_under_half_a_cell_along_each_edge():
    """2 cm off the middle: exactly 2 cm x 3 m missed (coverage 0.9333...); on the default grid
    (W/30) and a finer one the cell centres get it within half a cell per edge."""
    x, y, th = _line(-0.2, 3.2, W / 2 + 0.02)
    exact = 1.0 - 0.02 / W
    for res in (None, W / 90):
        s = sweep_metrics(x, y, th, STRIP, W, resolution=res)
        assert abs(s.coverage - exact) <= 0.5 * s.resolution / W + 1e-9
        assert abs(s.missed_area_m2 - 0.06) <= 0.5 * s.resolution * 3.0 + 1e-9


def test_non_finite_samples_are_skipped():
    x, y, th = _line(-0.2, 3.2, W / 2)
    y[100:110] = np.nan
    assert sweep_metrics(x, y, th, STRIP, W).coverage > 0.95


def test_evaluate_adds_the_sweep_to_its_json_only_when_asked():
    x, y, th = _line(-0.2, 3.2, W / 2)
    run = RunData(t=np.linspace(0, 17, x.size), x=x, y=y, theta=th)
    plain = evaluate(run).as_dict()
    assert tuple(plain) == JSON_KEYS
    ev = evaluate(run, sweep=SweepSpec(STRIP, W))
    d = ev.as_dict()
    assert tuple(d) == JSON_KEYS + COVERAGE_KEYS
    assert d["coverage"] > 0.999 and d["overlap"] == 0.0 and d["keep_out_path_m"] == 0.0
    assert ev.sweep is not None and ev.sweep.swath == W
    with pytest.raises(ValueError, match="swath"):
        SweepSpec(STRIP, 0.0)
