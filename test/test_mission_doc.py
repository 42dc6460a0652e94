"""docs/missions.md documents exactly the fields the mission loader accepts, with its defaults."""

from __future__ import annotations

import re

from conftest import REPO
import pytest

from ssmr_control.core import mission as core_mission
from ssmr_control.io.mission import MissionError, mission_from_text

DOC = (REPO / "docs" / "missions.md").read_text()


def _table_fields(heading: str) -> dict[str, str]:
    """field -> default cell of the first table after ``heading``."""
    part = DOC[DOC.index(heading):]
    rows = {}
    for line in part.splitlines()[1:]:
        if line.startswith("#"):
            break
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line)]   # \| is a literal bar
        m = re.fullmatch(r"`([a-z_]+)`", cells[1]) if len(cells) > 4 else None
        if m:
            rows[m.group(1)] = cells[3]
        elif rows and not line.startswith("|"):
            break
    return rows


def test_the_top_level_fields_are_exactly_the_loaders():
    assert set(_table_fields("## Fields")) == core_mission._TOP_KEYS


def test_the_pose_fields_are_exactly_the_loaders():
    assert set(_table_fields("A **pose**")) == set(core_mission._POSE_KEYS)


def test_the_documented_defaults_are_the_loaders():
    rows = _table_fields("## Fields")
    m = mission_from_text("waypoints: [{x: 1, y: 0, theta: 0}]", "dir/some_file.yaml")
    assert float(rows["tolerance"]) == m.tolerance
    assert float(rows["goal_tolerance"]) == m.goal_tolerance
    assert rows["description"] == '`""`' and m.description == ""
    assert "file name" in rows["name"] and m.name == "some_file"
    assert "(0, 0, 0)" in rows["start"] and m.start is None and tuple(m.start_pose()) == (0, 0, 0)
    assert rows["waypoints"] == "required"
    with pytest.raises(MissionError, match="missing field 'waypoints'"):
        mission_from_text("name: x", "f.yaml")
    for k in core_mission._POSE_KEYS:
        assert _table_fields("A **pose**")[k] == "required"
        with pytest.raises(MissionError, match=f"missing field '{k}'"):
            pose = {"x": 1, "y": 0, "theta": 0}
            del pose[k]
            mission_from_text(f"waypoints: [{pose}]", "f.yaml")


def test_the_documented_limits_are_the_loaders():
    assert f"1 to {core_mission.MAX_WAYPOINTS}" in DOC
    assert f"≤ {int(core_mission.MAX_COORD)}" in DOC
