"""docs/real-robot.md: the floor table is recomputed from config/missions/*.yaml (so it cannot go
stale), and the turtlebot3_node settings are the robot's numbers."""

from __future__ import annotations

import re

from conftest import MISSIONS, REPO
import yaml

from ssmr_control.core.model import HALF_TRACK, WHEEL_RADIUS

DOC = (REPO / "docs" / "real-robot.md").read_text()
MARGIN = 0.5     # [m] each side, as the page says


def _expected_rows() -> dict[str, tuple[str, ...]]:
    rows = {}
    for path in sorted(MISSIONS.glob("*.yaml")):
        data = yaml.safe_load(path.read_text())           # read straight from the file
        pts = [(float(w["x"]), float(w["y"])) for w in data["waypoints"]]
        s = data.get("start")
        pts.append((float(s["x"]), float(s["y"])) if s else (0.0, 0.0))
        xs, ys = [p[0] for p in pts], [p[1] for p in pts]
        rows[path.name] = (str(len(data["waypoints"])), f"{min(xs):.2f} to {max(xs):.2f}",
                           f"{min(ys):.2f} to {max(ys):.2f}",
                           f"{max(xs) - min(xs) + 2 * MARGIN:.1f} × "
                           f"{max(ys) - min(ys) + 2 * MARGIN:.1f}")
    return rows


def _doc_rows() -> dict[str, tuple[str, ...]]:
    part = DOC[DOC.index("<!-- floor-table"):]
    rows = {}
    for line in part.splitlines()[3:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[cells[0].strip("`")] = tuple(cells[1:])
    return rows


def test_the_floor_table_is_the_missions_bounding_boxes_plus_the_margin():
    assert "a margin of 0.5 m on every side" in DOC
    assert _doc_rows() == _expected_rows()


def test_paper_case3_spans_about_seven_by_two_point_seven():
    _, x, y, _ = _expected_rows()["paper_case3.yaml"]
    assert (x, y) == ("0.00 to 7.00", "0.00 to 2.70")


def test_the_turtlebot3_node_settings_are_the_robots_numbers():
    row = next(line for line in DOC.splitlines() if line.startswith("| `wheels.separation`"))
    assert re.search(rf"\*\*{2 * HALF_TRACK:.3f}\*\*", row)
    assert f"c = {HALF_TRACK} m" in row
    row = next(line for line in DOC.splitlines() if line.startswith("| `wheels.radius`"))
    assert row.count(f"{WHEEL_RADIUS}") == 2
