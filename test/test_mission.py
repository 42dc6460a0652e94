"""Mission files: everything shipped loads; malformed input is rejected with a precise error."""

import math

from conftest import MISSIONS
import pytest
import yaml

from ssmr_control.io.mission import (
    Mission,
    MissionError,
    dump_mission,
    load_mission,
    mission_from_text,
)

GOOD = {
    "name": "t",
    "tolerance": 0.1,
    "goal_tolerance": 0.001,
    "start": {"x": 0.0, "y": 0.0, "theta": 0.5},
    "waypoints": [{"x": 1.0, "y": 0.73, "theta": 0.44}, {"x": 2.0, "y": 1.0, "theta": 0.0}],
}


def _text(d):
    return yaml.safe_dump(d)


@pytest.mark.parametrize("path", sorted(MISSIONS.glob("*.yaml")), ids=lambda p: p.stem)
def test_shipped_missions_load_and_round_trip(path):
    m = load_mission(path)
    assert m.waypoints and m.start is not None
    again = mission_from_text(dump_mission(m), "again.yaml")
    assert again == m


def test_paper_missions_match_table4():
    assert len(load_mission(MISSIONS / "paper_case1.yaml").waypoints) == 10
    assert len(load_mission(MISSIONS / "paper_case3.yaml").waypoints) == 14
    m2 = load_mission(MISSIONS / "paper_case2.yaml")
    assert m2.waypoints[3] == (2.0, 0.88, 0.021) and m2.tolerance == 0.1
    assert len([p for p in MISSIONS.glob("table2_case*.yaml")]) == 5


def _bad(mutate):
    d = yaml.safe_load(_text(GOOD))
    mutate(d)
    return d


@pytest.mark.parametrize(
    "mutate,needles",
    [
        (lambda d: d["waypoints"][1].pop("theta"), ["waypoint 1", "missing field 'theta'"]),
        (lambda d: d["waypoints"][0].update(x="one"), ["waypoint 0", "'x'", "expected a number"]),
        (lambda d: d["waypoints"][1].update(y=float("nan")), ["waypoint 1", "'y'", "finite"]),
        (lambda d: d["waypoints"][1].update(y=True), ["waypoint 1", "'y'", "number"]),
        (lambda d: d.update(waypoints=[]), ["'waypoints' is empty"]),
        (lambda d: d.pop("waypoints"), ["missing field 'waypoints'"]),
        (lambda d: d.update(speed=3), ["unknown key(s) speed"]),
        (lambda d: d["waypoints"][0].update(z=0), ["waypoint 0", "unknown key(s) z"]),
        (lambda d: d.update(tolerance=-1), ["'tolerance' must be > 0"]),
        (lambda d: d.update(waypoints={"x": 1}), ["'waypoints' must be a list"]),
        (lambda d: d["waypoints"].__setitem__(1, [1, 2, 3]), ["waypoint 1", "mapping"]),
        (lambda d: d["start"].pop("x"), ["start", "missing field 'x'"]),
    ],
)
def test_malformed_missions_name_file_waypoint_and_field(tmp_path, mutate, needles):
    f = tmp_path / "bad_mission.yaml"
    f.write_text(_text(_bad(mutate)))
    with pytest.raises(MissionError) as err:
        load_mission(f)
    msg = str(err.value)
    assert str(f) in msg
    for n in needles:
        assert n in msg, msg


def test_nan_written_in_yaml_is_rejected(tmp_path):
    f = tmp_path / "nan.yaml"
    f.write_text("waypoints:\n  - {x: .nan, y: 0, theta: 0}\n")
    with pytest.raises(MissionError, match="waypoint 0: field 'x': must be finite"):
        load_mission(f)


@pytest.mark.parametrize("text", ["", "[1, 2]", "a: [", "- x: 1", "!!python/object:os.system {}"])
def test_not_a_mission_is_rejected(text):
    with pytest.raises(MissionError):
        mission_from_text(text, "m.yaml")


def test_missing_file_is_a_mission_error(tmp_path):
    with pytest.raises(MissionError, match="cannot read"):
        load_mission(tmp_path / "nope.yaml")


def test_defaults_and_name_from_file(tmp_path):
    f = tmp_path / "my_route.yaml"
    f.write_text("waypoints:\n  - {x: 1, y: 2, theta: 0}\n")
    m = load_mission(f)
    assert isinstance(m, Mission) and m.name == "my_route"
    assert (m.tolerance, m.goal_tolerance, m.start) == (0.1, 1e-3, None)
    assert not math.isnan(m.waypoints[0].x)
