"""Fleet files and the grid layout (no DDS): validation names the file, the robot and the
field; robots never start inside each other's footprint; the latency join.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from ssmr_control.cli.main import main
from ssmr_control.io.mission import load_mission
from ssmr_lab.fleet.config import (
    FOOTPRINT_RADIUS,
    FleetError,
    grid_fleet,
    load_fleet,
    parse_fleet,
    shift_mission,
)
from ssmr_lab.fleet.run import MAX_HOSTS, auto_hosts, command_latencies, tap_record

from rosutil import MISSIONS

CASE2 = MISSIONS / "paper_case2.yaml"


def _write(tmp_path: Path, data: object, name: str = "fleet.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data) if not isinstance(data, str) else data)
    return p


def _inline(x: float, y: float, theta: float = 0.0) -> dict:
    return {
        "start": {"x": x, "y": y, "theta": theta},
        "waypoints": [{"x": x + 0.5, "y": y, "theta": theta}],
    }


@pytest.mark.parametrize("n", [1, 2, 10, 50])
def test_grid_copies_are_translations_that_keep_footprints_apart(n):
    m = load_mission(CASE2)
    fl = grid_fleet(m, n)
    assert len(fl.robots) == n
    assert len({r.namespace for r in fl.robots}) == n
    base = fl.robots[0]
    for r in fl.robots:
        dx, dy = r.start.x - base.start.x, r.start.y - base.start.y
        assert r.start.theta == base.start.theta
        for a, b in zip(r.mission.waypoints, m.waypoints):
            assert a.x == pytest.approx(b.x + dx) and a.y == pytest.approx(b.y + dy)
            assert a.theta == b.theta
        assert r.mission.start == r.start
    # no two missions' bounding boxes overlap: robots keep to their own cells
    boxes = []
    for r in fl.robots:
        pts = [r.start, *r.mission.waypoints]
        boxes.append(
            (
                min(p.x for p in pts),
                max(p.x for p in pts),
                min(p.y for p in pts),
                max(p.y for p in pts),
            )
        )
    for i in range(n):
        for j in range(i + 1, n):
            a, b = boxes[i], boxes[j]
            gap = max(b[0] - a[1], a[0] - b[1], b[2] - a[3], a[2] - b[3])
            assert gap >= 2 * FOOTPRINT_RADIUS - 1e-9


def test_grid_spacing_below_the_footprint_and_bad_counts_are_refused():
    m = load_mission(CASE2)
    with pytest.raises(FleetError, match="spacing: 0.1 m is less than twice the footprint"):
        grid_fleet(m, 4, spacing=0.1)
    for n in (0, -3, 10_000):
        with pytest.raises(FleetError, match="robots: expected an integer"):
            grid_fleet(m, n)


def test_a_fleet_file_with_files_inline_missions_offsets_and_starts(tmp_path):
    (tmp_path / "here.yaml").write_text(yaml.safe_dump(_inline(0.0, 0.0)))
    p = _write(
        tmp_path,
        {
            "name": "mixed",
            "robots": [
                {"namespace": "tb3_0", "mission": "here.yaml"},  # next to the fleet file
                {
                    "namespace": "/tb3_1",
                    "mission": "paper_case2.yaml",  # the package's missions
                    "offset": {"x": 0.0, "y": 3.0},
                },
                {
                    "namespace": "a/b",
                    "mission": _inline(10.0, 0.0),
                    "start": {"x": 9.0, "y": 0.0, "theta": 1.0},
                },
            ],
        },
    )
    fl = load_fleet(p)
    assert fl.name == "mixed"
    r0, r1, r2 = fl.robots
    assert (r0.namespace, r1.namespace, r2.namespace) == ("/tb3_0", "/tb3_1", "/a/b")
    case2 = load_mission(CASE2)
    assert r1.mission.waypoints[-1].y == pytest.approx(case2.waypoints[-1].y + 3.0)
    assert r1.start.y == pytest.approx(case2.start.y + 3.0)
    assert tuple(r2.start) == (9.0, 0.0, 1.0)  # start given: it wins over the mission's


@pytest.mark.parametrize(
    "robots, expected",
    [
        ([{"mission": "paper_case2.yaml"}], "robot 0: missing field 'namespace'"),
        (
            [{"namespace": "1abc", "mission": "paper_case2.yaml"}],
            "robot 0: field 'namespace' '1abc' is not a valid",
        ),
        ([{"namespace": "tb3_0"}], r"robot 0 \(/tb3_0\): missing field 'mission'"),
        (
            [{"namespace": "tb3_0", "mission": "paper_case2.yaml", "colour": "red"}],
            r"robot 0 \(/tb3_0\): unknown key\(s\) colour",
        ),
        (
            [{"namespace": "tb3_0", "mission": "nowhere.yaml"}],
            r"robot 0 \(/tb3_0\): field 'mission': .*nowhere.yaml: cannot read",
        ),
        (
            [{"namespace": "tb3_0", "mission": {"waypoints": []}}],
            r"robot 0 \(/tb3_0\): field 'mission': .*'waypoints' is empty",
        ),
        (
            [
                {
                    "namespace": "tb3_0",
                    "mission": "paper_case2.yaml",
                    "start": {"x": 0, "y": "a", "theta": 0},
                }
            ],
            r"robot 0 \(/tb3_0\): field 'start': field 'y': expected a finite number",
        ),
        (
            [{"namespace": "tb3_0", "mission": "paper_case2.yaml", "offset": {"x": 1.0}}],
            r"robot 0 \(/tb3_0\): field 'offset': missing field 'y'",
        ),
        (
            [
                {"namespace": "tb3_0", "mission": _inline(0, 0)},
                {"namespace": "/tb3_0", "mission": _inline(5, 0)},
            ],
            r"robot 1 \(/tb3_0\): field 'namespace' repeats robot 0's",
        ),
        (
            [
                {"namespace": "tb3_0", "mission": _inline(0, 0)},
                {"namespace": "tb3_1", "mission": _inline(5, 5)},
                {"namespace": "tb3_2", "mission": _inline(0.3, 0.1)},
            ],
            r"robot 2 \(/tb3_2\): field 'start' is 0.316 m from robot 0 \(/tb3_0\); "
            r"robots closer than 0.38 m",
        ),
    ],
)
def test_fleet_file_errors_name_the_file_the_robot_and_the_field(tmp_path, robots, expected):
    p = _write(tmp_path, {"robots": robots})
    with pytest.raises(FleetError, match=f"^{p}: {expected}"):
        load_fleet(p)


def test_fleet_file_top_level_errors(tmp_path):
    for data, expected in (
        ("[1, 2]", "a fleet must be a mapping"),
        ({"robots": []}, "field 'robots' must be a non-empty list"),
        (
            {"robots": [{"namespace": "a", "mission": _inline(0, 0)}], "law": "x"},
            r"unknown key\(s\) law",
        ),
        ("robots: [", "not valid YAML"),
    ):
        p = _write(tmp_path, data)
        with pytest.raises(FleetError, match=f"^{p}: {expected}"):
            load_fleet(p)
    with pytest.raises(FleetError, match=r"^<memory>: robot 0: expected a mapping"):
        parse_fleet({"robots": ["tb3_0"]})


def test_two_robots_just_outside_each_others_footprint_are_accepted():
    d = 2 * FOOTPRINT_RADIUS + 1e-6
    fl = parse_fleet(
        {
            "robots": [
                {"namespace": "a", "mission": _inline(0, 0)},
                {"namespace": "b", "mission": _inline(d * math.cos(1), d * math.sin(1))},
            ]
        }
    )
    assert len(fl.robots) == 2


def test_shift_keeps_headings_and_a_mission_without_start():
    m = load_mission(MISSIONS / "table2_case3.yaml")
    s = shift_mission(m, 1.0, -2.0)
    assert s.start is not None and (s.start.x, s.start.y) == (2.0, -2.0)
    assert [w.theta for w in s.waypoints] == [w.theta for w in m.waypoints]


def test_cli_refuses_a_bad_fleet_and_mixed_arguments_before_any_dds(tmp_path, capsys):
    p = _write(tmp_path, {"robots": [{"namespace": "tb3_0"}]})
    assert main(["fleet", str(p)]) == 2
    assert f"{p}: robot 0 (/tb3_0): missing field 'mission'" in capsys.readouterr().err
    assert main(["fleet", str(p), "--robots", "3"]) == 2
    assert "not both" in capsys.readouterr().err
    assert main(["fleet", "--robots", "3"]) == 2
    assert "--robots N and --mission FILE" in capsys.readouterr().err
    assert main(["fleet", "--robots", "3", "--mission", str(CASE2), "--spacing", "0.2"]) == 2
    assert "--spacing: 0.2 m is less than twice the footprint" in capsys.readouterr().err
    assert main(["fleet", "--robots", "0", "--mission", str(CASE2)]) == 2
    assert "--robots: expected an integer in 1..200" in capsys.readouterr().err


def test_command_latency_joins_each_command_to_the_sample_it_answers():
    robot = [[10.00, 100.000, 0, 0, 0], [10.05, 100.050, 0, 0, 0], [10.10, 100.101, 0, 0, 0]]
    ctrl = [
        [10.00, 100.002, 1, 10.0, 0.1, 0.0],  # 2 ms after its sample
        [10.05, 100.060, 1, 10.05, 0.1, 0.0],  # 10 ms
        [10.05, 100.130, 1, 10.13, 0.1, 0.0],  # the watchdog on a stale sample: 80 ms
        [10.10, 100.102, 0, 10.1, 0.0, 0.0],  # not running: not a mission command
        [float("-inf"), 99.0, 1, 9.9, 0.0, 0.0],  # before any odometry
        [10.20, 100.3, 1, 10.2, 0.0, 0.0],
    ]  # answers a sample never published
    lat = command_latencies(ctrl, robot)
    assert lat == pytest.approx([0.002, 0.010, 0.080], abs=1e-9)
    rec = tap_record([{"state": "running", "t": 10.0}], ctrl, robot)
    assert rec.odom[1] == (10.05, 0, 0, 0) and rec.cmd[0] == (10.0, 0.1, 0.0)


def test_the_number_of_host_processes_is_bounded():
    assert auto_hosts(1) == 1
    assert all(1 <= auto_hosts(n) <= MAX_HOSTS for n in range(1, 201))
