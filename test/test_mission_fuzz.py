"""Fuzzed mission loading: always a valid mission or a MissionError, never a crash."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st
import yaml

from ssmr_control.io.mission import (
    MAX_COORD,
    MAX_WAYPOINTS,
    Mission,
    MissionError,
    mission_from_text,
    parse_mission,
)

scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
)
values = st.recursive(scalars, lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=6), c, max_size=4), max_leaves=12)
pose_like = st.fixed_dictionaries({"x": scalars, "y": scalars, "theta": scalars}) | st.dictionaries(
    st.sampled_from(["x", "y", "theta", "z", "yaw"]), scalars, max_size=4
)
mission_like = st.dictionaries(
    st.sampled_from(["name", "tolerance", "goal_tolerance", "start", "waypoints", "extra"]),
    st.one_of(values, pose_like, st.lists(pose_like, max_size=5)),
    max_size=6,
)


#: The rules of a mission file, restated from docs/nodes.md and the module's docstring: the
#: oracle of the fuzz tests below (what must load, and with which values).
TOP_KEYS = {"name", "tolerance", "goal_tolerance", "start", "waypoints", "description"}
MAX_THETA = 100.0   # |theta| beyond this is not a plausible heading [rad]


class Reject(Exception):
    pass


def _num(v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise Reject
    return float(v)


def _expected_pose(obj) -> tuple[float, float, float]:
    if not isinstance(obj, dict) or set(map(str, obj)) != {"x", "y", "theta"}:
        raise Reject
    x, y, th = _num(obj["x"]), _num(obj["y"]), _num(obj["theta"])
    if abs(x) > MAX_COORD or abs(y) > MAX_COORD or abs(th) > MAX_THETA:
        raise Reject
    return (x, y, th)


def expected(data, stem: str = "fuzz"):
    """``None`` if ``data`` must be refused, else the mission's values."""
    try:
        if not isinstance(data, dict) or not set(map(str, data)) <= TOP_KEYS:
            raise Reject
        name = data.get("name", stem)
        if not isinstance(name, str) or not name.strip():
            raise Reject
        tol, gtol = _num(data.get("tolerance", 0.1)), _num(data.get("goal_tolerance", 1e-3))
        if tol <= 0 or gtol <= 0:
            raise Reject
        start = data.get("start")
        start = _expected_pose(start) if start is not None else None
        wps = data.get("waypoints")
        if not isinstance(wps, list) or not 1 <= len(wps) <= MAX_WAYPOINTS:
            raise Reject
        waypoints = tuple(_expected_pose(w) for w in wps)
        desc = data.get("description", "")
        if not isinstance(desc, str):
            raise Reject
    except Reject:
        return None
    return {"name": name.strip(), "tolerance": tol, "goal_tolerance": gtol, "start": start,
            "waypoints": waypoints, "description": desc}


def _agrees(data) -> None:
    want = expected(data)
    try:
        m = parse_mission(data, "fuzz.yaml")
    except MissionError as exc:
        assert str(exc).startswith("fuzz.yaml")
        assert want is None, (data, exc)
        return
    assert want is not None, data
    got = {"name": m.name, "tolerance": m.tolerance, "goal_tolerance": m.goal_tolerance,
           "start": tuple(m.start) if m.start is not None else None,
           "waypoints": tuple(tuple(w) for w in m.waypoints), "description": m.description}
    assert got == want
    _check(m)


edge = st.sampled_from([0.0, -0.0, 1.0, -1.0, 0.5, MAX_COORD, -MAX_COORD,
                        math.nextafter(MAX_COORD, math.inf), MAX_THETA, -MAX_THETA,
                        math.nextafter(MAX_THETA, math.inf), 1e-300, -3, 7, math.inf, math.nan,
                        True, None, "1.0"])
numbers = st.one_of(edge, st.floats(-2e4, 2e4), st.integers(-20000, 20000))
poses = st.fixed_dictionaries({"x": numbers, "y": numbers, "theta": numbers})
near_valid = st.fixed_dictionaries(
    {"waypoints": st.lists(poses, min_size=0, max_size=4)},
    optional={"name": st.sampled_from(["a", " b ", "", "  ", 3, None]),
              "tolerance": numbers, "goal_tolerance": numbers,
              "start": st.one_of(st.none(), poses),
              "description": st.sampled_from(["", "text", 5, None])})


@settings(max_examples=500)
@given(data=near_valid)
def test_what_loads_is_exactly_what_the_rules_allow(data):
    """Nearly valid missions, with values at and just past each limit: loaded exactly when
    the rules allow it, with the values given (the name stripped, the defaults filled in)."""
    _agrees(data)


def _check(m: Mission) -> None:
    assert m.waypoints
    for w in m.waypoints:
        assert all(isinstance(v, float) and math.isfinite(v) for v in w)
        assert abs(w[0]) <= MAX_COORD and abs(w[1]) <= MAX_COORD and abs(w[2]) <= MAX_THETA
    assert m.tolerance > 0 and m.goal_tolerance > 0


@settings(max_examples=400)
@given(data=st.one_of(mission_like, values))
def test_parse_never_crashes_and_never_half_loads(data):
    _agrees(data)


@settings(max_examples=300)
@given(text=st.text(max_size=200))
def test_arbitrary_text_is_a_mission_or_an_error(text):
    try:
        m = mission_from_text(text, "fuzz.yaml")
    except MissionError:
        pass
    else:
        _check(m)


@settings(max_examples=200)
@given(cut=st.integers(0, 400))
def test_truncated_mission_files(cut):
    good = yaml.safe_dump({"name": "a", "waypoints": [{"x": 1.0, "y": 2.0, "theta": 0.1}] * 5})
    try:
        m = mission_from_text(good[:cut], "cut.yaml")
    except MissionError:
        return
    _check(m)
