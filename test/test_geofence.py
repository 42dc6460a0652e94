"""Geofence: a mission is accepted or rejected whole, the rejection names the way-point, and
odometry beyond the margin is an excursion."""

from __future__ import annotations

import math

from conftest import MISSIONS
from hypothesis import given
from hypothesis import strategies as st
import pytest

from ssmr_control.control.geofence import OFF, Geofence, GeofenceError
from ssmr_control.core.transforms import Pose
from ssmr_control.io.mission import load_mission

BOX = Geofence(True, -1.0, 3.0, -2.0, 2.0, margin=0.2)


def test_off_by_default_accepts_everything() -> None:
    assert Geofence() == OFF and not OFF.enabled
    far = [Pose(1e4, -1e4, 0.0), Pose(math.inf, 0.0, 0.0)]
    assert OFF.check_waypoints(far) is None
    assert OFF.excursion(1e4, 1e4) is None
    assert OFF.describe() == "off"


def test_one_waypoint_outside_rejects_the_mission_naming_it() -> None:
    wps = [Pose(0.0, 0.0, 0.0), Pose(2.0, 1.0, 0.5), Pose(3.5, 1.0, 0.0), Pose(1.0, 1.0, 0.0)]
    why = BOX.check_waypoints(wps, "plan.yaml")
    assert why is not None
    assert why.startswith("plan.yaml: waypoint 2 at (x=3.5, y=1) m")
    assert "0.5 m outside" in why and "x in [-1, 3] m, y in [-2, 2] m" in why


def test_the_first_offending_waypoint_is_named() -> None:
    wps = [Pose(0.0, 0.0, 0.0), Pose(0.0, -2.5, 0.0), Pose(9.0, 9.0, 0.0)]
    why = BOX.check_waypoints(wps)
    assert why is not None and "waypoint 1 at (x=0, y=-2.5)" in why


def test_boundary_and_corners_are_inside() -> None:
    corners = [Pose(x, y, 0.0) for x in (-1.0, 3.0) for y in (-2.0, 2.0)]
    assert BOX.check_waypoints(corners) is None
    nudged = [Pose(math.nextafter(3.0, 4.0), 0.0, 0.0)]
    assert BOX.check_waypoints(nudged) is not None


@pytest.mark.parametrize("name", ["paper_case1", "paper_case2", "paper_case3"])
def test_paper_missions_fit_their_bounding_box_and_not_a_smaller_one(name: str) -> None:
    m = load_mission(MISSIONS / f"{name}.yaml")
    xs, ys = [w.x for w in m.waypoints], [w.y for w in m.waypoints]
    fence = Geofence(True, min(xs), max(xs) + 1e-9, min(ys) - 1e-9, max(ys) + 1e-9)
    assert fence.check_waypoints(m.waypoints) is None
    tight = Geofence(True, min(xs), max(xs) - 0.01, min(ys) - 1e-9, max(ys) + 1e-9)
    why = tight.check_waypoints(m.waypoints, m.name)
    first = next(i for i, w in enumerate(m.waypoints) if w.x > max(xs) - 0.01)
    assert why is not None and f"waypoint {first} at" in why


def test_excursion_only_beyond_the_margin() -> None:
    assert BOX.excursion(1.0, 0.0) is None
    assert BOX.excursion(3.19, 0.0) is None          # within the 0.2 m margin
    why = BOX.excursion(3.25, 0.0)
    assert why is not None and "0.250 m outside" in why and "margin 0.2 m" in why


def test_corner_distance_is_euclidean() -> None:
    assert BOX.outside_by(3.3, 2.4) == pytest.approx(0.5)
    assert BOX.excursion(3.0 + 0.15, 2.0 + 0.15) is not None   # hypot(0.15, 0.15) = 0.212 > 0.2


def test_non_finite_odometry_is_an_excursion() -> None:
    assert BOX.excursion(math.nan, 0.0) is not None
    assert BOX.outside_by(0.0, math.inf) == math.inf


@pytest.mark.parametrize("bounds, needle", [
    ((1.0, 1.0, -1.0, 1.0), "geofence_x_min (1) must be < geofence_x_max (1)"),
    ((0.0, 1.0, 2.0, -1.0), "geofence_y_min (2) must be < geofence_y_max (-1)"),
    ((0.0, math.nan, 0.0, 1.0), "finite"),
])
def test_an_empty_box_is_refused(bounds: tuple[float, float, float, float], needle: str) -> None:
    with pytest.raises(GeofenceError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        Geofence(True, *bounds)
    Geofence(False, *bounds)                          # off: the bounds are not used


def test_negative_margin_is_refused() -> None:
    with pytest.raises(GeofenceError, match="geofence_margin"):
        Geofence(True, 0.0, 1.0, 0.0, 1.0, margin=-0.1)


coord = st.floats(-50.0, 50.0, allow_nan=False)


@given(st.lists(st.tuples(coord, coord), min_size=1, max_size=12))
def test_accepted_iff_every_waypoint_is_in_the_box(points: list[tuple[float, float]]) -> None:
    wps = [Pose(x, y, 0.0) for x, y in points]
    inside = [-1.0 <= x <= 3.0 and -2.0 <= y <= 2.0 for x, y in points]
    why = BOX.check_waypoints(wps)
    assert (why is None) == all(inside)
    if why is not None:
        assert f"waypoint {inside.index(False)} at" in why
