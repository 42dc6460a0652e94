"""Field files: validation names the file, the field and why; what cannot be covered is refused.

No DDS. The CLI cases run ``ssmr mission coverage`` in-process through ``main`` (exit status,
stderr, nothing written).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from ssmr_control.cli.main import main
from ssmr_control.coverage.field import FieldError, parse_field
from ssmr_control.coverage.plan import plan_coverage
from ssmr_control.io.field import dump_field, field_from_text, load_field
from ssmr_control.io.resources import fields_dir

REPO = Path(__file__).resolve().parents[1]
SQUARE = [[0, 0], [3, 0], [3, 2], [0, 2]]


def _field(**kw):
    data = {"name": "f", "boundary": SQUARE, **kw}
    return parse_field(data, "f.yaml")


def test_the_sample_fields_load_and_round_trip():
    names = sorted(p.name for p in fields_dir().glob("*.yaml"))
    assert "sample_field.yaml" in names and "concave_field.yaml" in names
    for p in fields_dir().glob("*.yaml"):
        f = load_field(p)
        assert field_from_text(dump_field(f), str(p)) == f
    s = load_field(fields_dir() / "sample_field.yaml")
    x0, y0, x1, y1 = s.outer.bounds
    assert x1 - x0 >= 6.0 and y1 - y0 >= 4.0 and len(s.keep_out) == 1
    assert s.area == pytest.approx(6 * 4 - 0.8 * 0.8)


@pytest.mark.parametrize("data, where, why", [
    ({"boundary": [[0, 0], [2, 2], [2, 0], [0, 2]]}, "field 'boundary'", "self-intersection at (1, 1)"),
    ({"boundary": [[0, 0], [1, 0]]}, "field 'boundary'", "at least 3 distinct vertices"),
    ({"boundary": [[0, 0], [1, 0], [2, 0]]}, "field 'boundary'", "not a simple polygon"),
    ({"boundary": [[0, 0], [1, "a"], [1, 1]]}, "vertex 1 y", "expected a number"),
    ({"boundary": [[0, 0], [1, float("nan")], [1, 1]]}, "vertex 1 y", "finite"),
    ({"boundary": [[0, 0], [1e5, 0], [1, 1]]}, "vertex 1", "beyond"),
    ({"boundary": [[0, 0], [1, 0, 3], [1, 1]]}, "vertex 1", "pair"),
    ({"boundary": "square"}, "field 'boundary'", "list of [x, y]"),
    ({}, "'boundary'", "missing"),
    ({"boundary": SQUARE, "colour": 1}, "f.yaml", "unknown key(s) colour"),
    ({"boundary": SQUARE, "keep_out": [[[10, 10], [11, 10], [11, 11]]]}, "keep_out 0", "outside the boundary"),
    ({"boundary": SQUARE, "keep_out": [[[0, 0], [1, 1], [1, 0], [0, 1]]]}, "keep_out 0", "self-intersection"),
    ({"boundary": SQUARE, "keep_out": [[[-1, -1], [4, -1], [4, 3], [-1, 3]]]}, "field 'keep_out'", "whole boundary"),
    ({"boundary": SQUARE, "start": {"x": 5, "y": 1, "theta": 0}}, "field 'start'", "outside the boundary"),
    ({"boundary": SQUARE, "keep_out": [[[1, 0.5], [2, 0.5], [2, 1.5], [1, 1.5]]],
      "start": {"x": 1.5, "y": 1, "theta": 0}}, "field 'start'", "keep_out 0"),
    ({"boundary": SQUARE, "heading": "north"}, "field 'heading'", "expected a number"),
])
def test_a_bad_field_is_refused_naming_the_field_and_why(data, where, why):
    with pytest.raises(FieldError) as e:
        parse_field({"name": "f", **data}, "f.yaml")
    msg = str(e.value)
    assert msg.startswith("f.yaml") and where in msg and why in msg, msg


def test_the_closing_vertex_and_either_orientation_give_the_same_field():
    a = _field()
    b = _field(boundary=[*SQUARE, SQUARE[0]])
    c = _field(boundary=SQUARE[::-1])
    assert a.boundary == b.boundary
    assert a.area == c.area == pytest.approx(6.0)


@pytest.mark.parametrize("data, why", [
    ({"boundary": [[0, 0], [0.25, 0], [0.25, 3], [0, 3]]}, "smaller than the swath"),
    # a keep-out 0.2 m from the boundary across the whole field: two parts the robot cannot join
    ({"boundary": SQUARE, "keep_out": [[[1.4, 0.2], [1.6, 0.2], [1.6, 1.8], [1.4, 1.8]]],
      "start": {"x": 0.5, "y": 1, "theta": 0}}, "falls apart into 2 regions"),
    ({"boundary": [[1, 1], [3, 1], [3, 3], [1, 3]]}, "odometry origin (0, 0)"),
])
def test_a_field_that_cannot_be_covered_is_refused(data, why):
    f = parse_field({"name": "f", **data}, "f.yaml")
    with pytest.raises(FieldError) as e:
        plan_coverage(f, 0.3)
    assert str(e.value).startswith("f.yaml") and why in str(e.value), str(e.value)


def test_a_swath_that_is_not_positive_is_refused():
    for w in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(FieldError, match="swath"):
            plan_coverage(_field(), w)


@pytest.mark.parametrize("boundary, why", [
    ("[[0, 0], [2, 2], [2, 0], [0, 2]]", "self-intersection"),
    ("[[0, 0], [0.2, 0], [0.2, 2], [0, 2]]", "smaller than the swath"),
])
def test_the_command_exits_2_with_the_reason_and_writes_nothing(tmp_path, capsys, boundary, why):
    field = tmp_path / "bad.yaml"
    field.write_text(f"name: bad\nboundary: {boundary}\n")
    out = tmp_path / "m.yaml"
    rc = main(["mission", "coverage", str(field), "--swath", "0.3", "--out", str(out),
               "--params-out", str(tmp_path / "p.yaml"), "--plot", str(tmp_path / "p.png")])
    err = capsys.readouterr().err
    assert rc == 2 and err.startswith("ssmr: error: ") and str(field) in err and why in err, err
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml"]


def test_the_command_refuses_a_missing_file_and_a_bad_swath(tmp_path, capsys):
    rc = main(["mission", "coverage", str(tmp_path / "none.yaml"), "--swath", "0.3", "--out",
               str(tmp_path / "m.yaml")])
    assert rc == 2 and "cannot read" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        main(["mission", "coverage", str(REPO / "config" / "fields" / "sample_field.yaml"),
              "--swath", "-1", "--out", str(tmp_path / "m.yaml")])
    assert e.value.code == 2 and "--swath" in capsys.readouterr().err
