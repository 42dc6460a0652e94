"""Fuzzed mission loading: always a valid mission or a MissionError, never a crash."""

import math

import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from ssmr_control.io.mission import Mission, MissionError, mission_from_text, parse_mission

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


def _check(m: Mission) -> None:
    assert m.waypoints
    for w in m.waypoints:
        assert all(isinstance(v, float) and math.isfinite(v) for v in w)
    assert m.tolerance > 0 and m.goal_tolerance > 0


@settings(max_examples=400)
@given(data=st.one_of(mission_like, values))
def test_parse_never_crashes_and_never_half_loads(data):
    try:
        m = parse_mission(data, "fuzz.yaml")
    except MissionError as exc:
        assert str(exc).startswith("fuzz.yaml")
    else:
        _check(m)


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
