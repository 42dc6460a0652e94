"""Mission validation at its limits, in files and on ``~/waypoints`` alike.

Each limit is checked on both sides of its edge: the largest accepted value loads, the next
one is refused with the file, the way-point and the field named. The way-point count cap is
the same number for a file and for a nav_msgs/Path.
"""

from __future__ import annotations

import math
from pathlib import Path

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
import pytest
import yaml

from ssmr_control.core.mission import MAX_COORD, MAX_WAYPOINTS
from ssmr_control.io.mission import MissionError, load_mission, mission_from_text
from ssmr_control.ros.conversions import mission_from_path, quaternion_from_yaw

#: The heading limit of a way-point [rad]: beyond it a value is taken for degrees or garbage.
MAX_THETA = 100.0


def _file(tmp_path: Path, data: dict, name: str = "m.yaml") -> Path:
    f = tmp_path / name
    f.write_text(yaml.safe_dump(data))
    return f


def _mission(waypoints: list[dict], **top: object) -> dict:
    return {"name": "limits", "waypoints": waypoints, **top}


def _wp(x: float = 1.0, y: float = 0.0, theta: float = 0.0) -> dict:
    return {"x": x, "y": y, "theta": theta}


def _refused(path: Path, *needles: str) -> str:
    with pytest.raises(MissionError) as err:
        load_mission(path)
    msg = str(err.value)
    assert str(path) in msg, msg
    for n in needles:
        assert n in msg, msg
    return msg


def test_the_limits_are_the_documented_numbers() -> None:
    assert (MAX_COORD, MAX_WAYPOINTS) == (1e4, 10000)


@pytest.mark.parametrize("field", ["x", "y"])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_coordinates_up_to_max_coord_load_and_beyond_are_refused(
    tmp_path: Path, field: str, sign: float
) -> None:
    edge = _wp(**{field: sign * 1e4})
    assert (
        getattr(load_mission(_file(tmp_path, _mission([_wp(), edge]))).waypoints[1], field)
        == sign * 1e4
    )
    beyond = _wp(**{field: sign * math.nextafter(1e4, math.inf)})
    _refused(
        _file(tmp_path, _mission([_wp(), beyond]), "far.yaml"),
        "waypoint 1",
        f"field '{field}'",
        "beyond",
    )


def test_the_start_pose_has_the_same_coordinate_limit(tmp_path: Path) -> None:
    ok = _mission([_wp()], start=_wp(x=-1e4))
    assert load_mission(_file(tmp_path, ok)).start.x == -1e4
    _refused(
        _file(tmp_path, _mission([_wp()], start=_wp(y=1e4 + 1.0)), "s.yaml"),
        "start",
        "field 'y'",
        "beyond",
    )


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_theta_up_to_100_rad_loads_and_beyond_is_not_a_plausible_heading(
    tmp_path: Path, sign: float
) -> None:
    m = load_mission(_file(tmp_path, _mission([_wp(theta=sign * MAX_THETA)])))
    assert m.waypoints[0].theta == sign * MAX_THETA
    _refused(
        _file(tmp_path, _mission([_wp(), _wp(theta=sign * 100.5)]), "t.yaml"),
        "waypoint 1",
        "field 'theta'",
        "not a plausible heading",
    )


def test_theta_in_degrees_is_caught(tmp_path: Path) -> None:
    _refused(_file(tmp_path, _mission([_wp(theta=180.0)])), "waypoint 0", "field 'theta'", "180")


@pytest.mark.parametrize("name", ["", "   ", "\t\n"])
def test_an_empty_name_is_refused(tmp_path: Path, name: str) -> None:
    _refused(_file(tmp_path, _mission([_wp()], name=name)), "field 'name'", "non-empty string")


@pytest.mark.parametrize("name", [3, None, ["a"], {"a": 1}, True])
def test_a_name_that_is_not_a_string_is_refused(tmp_path: Path, name: object) -> None:
    _refused(_file(tmp_path, _mission([_wp()], name=name)), "field 'name'")


def test_a_name_is_stripped_and_a_missing_one_is_the_file_stem(tmp_path: Path) -> None:
    assert load_mission(_file(tmp_path, _mission([_wp()], name="  route 7 "))).name == "route 7"
    f = tmp_path / "north_loop.yaml"
    f.write_text(yaml.safe_dump({"waypoints": [_wp()]}))
    assert load_mission(f).name == "north_loop"


@pytest.mark.parametrize("desc", [3, 1.5, ["a"], {"a": 1}, True])
def test_a_description_that_is_not_a_string_is_refused(tmp_path: Path, desc: object) -> None:
    _refused(_file(tmp_path, _mission([_wp()], description=desc)), "field 'description'", "string")


def test_a_string_description_is_kept(tmp_path: Path) -> None:
    m = load_mission(_file(tmp_path, _mission([_wp()], description="along the hall")))
    assert m.description == "along the hall"


def _yaml_waypoints(n: int) -> str:
    """``n`` way-points as YAML aliases of one (the pure-Python YAML parser takes about 0.5 ms
    per written-out way-point; an alias costs a few microseconds).
    """
    return "name: many\nwaypoints:\n  - &w {x: 1.0, y: 0.5, theta: 0.25}\n" + "  - *w\n" * (n - 1)


def _path(n: int) -> PathMsg:
    msg = PathMsg()
    msg.header.frame_id = "odom"
    q = quaternion_from_yaw(0.0)
    for i in range(n):
        ps = PoseStamped()
        ps.pose.position.x = 0.001 * i
        ps.pose.orientation = q
        msg.poses.append(ps)
    return msg


def test_the_waypoint_cap_is_the_same_for_files_and_paths(tmp_path: Path) -> None:
    f = tmp_path / "cap.yaml"
    f.write_text(_yaml_waypoints(MAX_WAYPOINTS))
    assert len(load_mission(f).waypoints) == MAX_WAYPOINTS
    assert (
        len(
            mission_from_path(
                _path(MAX_WAYPOINTS), frame_id="odom", tolerance=0.1, goal_tolerance=1e-3
            ).waypoints
        )
        == MAX_WAYPOINTS
    )
    f.write_text(_yaml_waypoints(MAX_WAYPOINTS + 1))
    _refused(f, f"{MAX_WAYPOINTS + 1} entries", f"at most {MAX_WAYPOINTS}")
    with pytest.raises(MissionError, match=f"at most {MAX_WAYPOINTS} way-points"):
        mission_from_path(
            _path(MAX_WAYPOINTS + 1), frame_id="odom", tolerance=0.1, goal_tolerance=1e-3
        )


def test_the_cap_is_checked_before_the_waypoints_are_parsed() -> None:
    """A huge list is refused for its length, whatever its entries hold."""
    text = "waypoints:\n" + "  - 0\n" * (MAX_WAYPOINTS + 1)
    with pytest.raises(MissionError, match="at most"):
        mission_from_text(text, "huge.yaml")


def test_a_path_waypoint_beyond_max_coord_is_refused_like_a_file() -> None:
    msg = _path(2)
    msg.poses[1].pose.position.y = -2e4
    with pytest.raises(MissionError, match=r"waypoint 1: field 'y' = -20000.0 is beyond"):
        mission_from_path(msg, frame_id="odom", tolerance=0.1, goal_tolerance=1e-3)
