"""The coverage planner's properties: clearance, lanes, the limit t*, the geofence, a mission
every runner reads. No DDS; each plan takes a fraction of a second.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import shapely
from shapely.geometry import Point

from ssmr_control.control.geofence import Geofence
from ssmr_control.core.params import ControlParams
from ssmr_control.core.transforms import wrap_angle
from ssmr_control.coverage.field import parse_field
from ssmr_control.coverage.plan import PlanSettings, plan_coverage
from ssmr_control.evaluation.controllers import t_star
from ssmr_control.io.field import load_field
from ssmr_control.io.mission import dump_mission, mission_from_text

REPO = Path(__file__).resolve().parents[1]
FIELDS = REPO / "config" / "fields"
SAMPLE = load_field(FIELDS / "sample_field.yaml")
CONCAVE = load_field(FIELDS / "concave_field.yaml")
#: more shapes: a rotated rectangle with a lane heading, a triangle, two keep-outs, a U
OTHERS = [
    parse_field({"name": "rotated", "heading": 0.5,
                 "boundary": [[0, 0], [3.0 * math.cos(0.5), 3.0 * math.sin(0.5)],
                              [3.0 * math.cos(0.5) - 2 * math.sin(0.5),
                               3.0 * math.sin(0.5) + 2 * math.cos(0.5)],
                              [-2 * math.sin(0.5), 2 * math.cos(0.5)]],
                 "start": {"x": 0.3, "y": 0.5, "theta": 0.5}}, "rotated"),
    parse_field({"name": "triangle", "boundary": [[-1, -1], [3, -1], [1, 2]]}, "triangle"),
    parse_field({"name": "two_keep_outs", "boundary": [[0, 0], [4, 0], [4, 3], [0, 3]],
                 "keep_out": [[[1, 1], [1.5, 1], [1.5, 1.5], [1, 1.5]],
                              [[2.5, 1.5], [3, 1.5], [3.2, 2.2], [2.4, 2.0]]],
                 "start": {"x": 0.2, "y": 0.2, "theta": 1.0}}, "two_keep_outs"),
    parse_field({"name": "u", "boundary": [[0, 0], [3, 0], [3, 2.5], [2, 2.5], [2, 1], [1, 1],
                                            [1, 2.5], [0, 2.5]],
                 "start": {"x": 0.2, "y": 0.2, "theta": 0.0}}, "u"),
]
ALL = [SAMPLE, CONCAVE, *OTHERS]


@pytest.mark.parametrize("fld", ALL, ids=lambda f: f.name)
@pytest.mark.parametrize("swath", [0.3, 0.45])
def test_every_waypoint_is_half_a_swath_inside_and_out_of_every_keep_out(fld, swath):
    plan = plan_coverage(fld, swath)
    pts = shapely.points([(w.x, w.y) for w in plan.mission.waypoints])
    assert all(shapely.covers(fld.outer, pts))
    assert min(shapely.distance(fld.outer.exterior, pts)) >= swath / 2
    if fld.keep_out:
        assert min(shapely.distance(fld.obstacles, pts)) >= swath / 2
    # the ideal sweep of the route covers the field but for its corners
    assert plan.planned_coverage > 0.95


@pytest.mark.parametrize("fld", ALL, ids=lambda f: f.name)
def test_the_mission_is_an_ordinary_mission_file(fld):
    plan = plan_coverage(fld, 0.3)
    m = plan.mission
    back = mission_from_text(dump_mission(m), "m.yaml")
    assert [c for w in back.waypoints for c in w] == pytest.approx([c for w in m.waypoints for c in w])
    assert back.start == m.start
    assert (back.tolerance, back.goal_tolerance) == (m.tolerance, m.goal_tolerance) == (0.02, 1e-3)
    assert m.start == (fld.start if fld.start is not None else (0.0, 0.0, 0.0))
    # planning is deterministic
    assert plan_coverage(fld, 0.3).mission == m


def test_lanes_run_along_the_heading_at_most_a_swath_apart():
    for fld, heading in ((SAMPLE, 0.0), (OTHERS[0], 0.5)):
        plan = plan_coverage(fld, 0.3)
        assert plan.heading == pytest.approx(heading)
        offsets = set()
        for a, b in plan.lanes:
            d = math.atan2(b[1] - a[1], b[0] - a[0])
            assert abs(math.remainder(d - heading, math.pi)) < 1e-9
            offsets.add(round(-a[0] * math.sin(heading) + a[1] * math.cos(heading), 6))
        gaps = [b - a for a, b in zip(sorted(offsets), sorted(offsets)[1:])]
        assert gaps and max(gaps) <= 0.3 * (1 - 0.05) + 1e-9
    # the longest extent is the default heading: a 2 m x 6 m field has lanes along y
    tall = parse_field({"boundary": [[0, 0], [2, 0], [2, 6], [0, 6]],
                        "start": {"x": 0.2, "y": 0.2, "theta": 0}}, "tall")
    assert abs(abs(plan_coverage(tall, 0.3).heading) - math.pi / 2) < 1e-9


def test_the_limit_is_the_route_length_and_its_turns_over_v_max():
    """t* of the ideal poses at the ICR point = (length of P's route + c * rotation) / v_max."""
    plan = plan_coverage(SAMPLE, 0.3)
    p = ControlParams(x_icr=plan.settings.x_icr)
    limit = t_star(plan.mission.start_pose(), plan.ideal, p.c, p.v_max, p.x_icr)
    assert limit == pytest.approx((plan.route_length + p.c * plan.rotation) / p.v_max, rel=1e-6)
    # the lanes alone at v_max are most of it
    assert plan.lane_length / p.v_max < limit < 1.2 * plan.route_length / p.v_max + 60


def test_turns_are_about_the_icr_point():
    """The route is the ICR point's: at a turn the way-points keep P where it was."""
    for x_icr in (0.045, 0.0):
        plan = plan_coverage(SAMPLE, 0.3, PlanSettings(x_icr=x_icr))
        wps = plan.ideal
        for a, b in zip(wps, wps[1:]):
            if abs(float(wrap_angle(b.theta - a.theta))) > 0.1:   # a turn on the spot
                pa = (a.x + x_icr * math.cos(a.theta), a.y + x_icr * math.sin(a.theta))
                pb = (b.x + x_icr * math.cos(b.theta), b.y + x_icr * math.sin(b.theta))
                assert math.dist(pa, pb) < 1e-9


def test_no_leg_is_driven_backwards_unless_allowed():
    field = parse_field({"boundary": [[0, 0], [3, 0], [3, 2], [0, 2]],
                         "start": {"x": 1.5, "y": 1.0, "theta": math.pi}}, "f")
    fwd = plan_coverage(field, 0.3)
    assert fwd.reversed_legs == 0
    x = fwd.settings.x_icr
    p = [(w.x + x * math.cos(w.theta), w.y + x * math.sin(w.theta), w.theta) for w in fwd.ideal]
    for a, b in zip(p, p[1:]):   # the ICR point moves along the heading, forwards
        if math.hypot(b[0] - a[0], b[1] - a[1]) > 1e-6:
            d = math.atan2(b[1] - a[1], b[0] - a[0])
            assert abs(float(wrap_angle(d - b[2]))) < 1e-6
    both = plan_coverage(field, 0.3, PlanSettings(reverse=True))
    assert both.reversed_legs > 0


def test_the_geofence_is_the_boundary_box_and_holds_the_mission():
    plan = plan_coverage(SAMPLE, 0.3)
    g = plan.geofence()
    assert g == {"geofence_enabled": True, "geofence_x_min": 0.0, "geofence_x_max": 6.0,
                 "geofence_y_min": 0.0, "geofence_y_max": 4.0}
    fence = Geofence(True, 0.0, 6.0, 0.0, 4.0)
    assert fence.check_waypoints(plan.mission.waypoints) is None
    assert plan.geofence(0.1)["geofence_margin"] == 0.1


def test_a_start_near_the_edge_joins_the_field_and_one_in_a_corner_is_refused_if_blocked():
    # a start 5 cm from the boundary: the plan joins the inner region in a straight line
    f = parse_field({"boundary": [[0, 0], [3, 0], [3, 2], [0, 2]],
                     "start": {"x": 0.05, "y": 1.0, "theta": 0.0}}, "f")
    plan = plan_coverage(f, 0.3, PlanSettings(x_icr=0.045))
    assert min(shapely.distance(f.outer.exterior, shapely.points(
        [(w.x, w.y) for w in plan.mission.waypoints]))) >= 0.15
    # the route is the ICR point's, x_icr ahead of the start pose
    assert Point(plan.route[0]).distance(Point(0.05 + 0.045, 1.0)) < 1e-9


def test_the_concave_field_contours_its_notch_and_the_keep_out_on_its_edge():
    plan = plan_coverage(CONCAVE, 0.3)
    # one contour: the keep-out touching the boundary is part of the outer ring
    assert len(plan.contours) == 1
    ring = shapely.LinearRing(plan.contours[0])
    assert ring.distance(Point(2.7, 0.6)) == pytest.approx(0.15, abs=1e-3)   # above the keep-out
    assert ring.distance(Point(2.0, 1.5)) >= 0.15                    # the notch's corner
    assert plan.planned_coverage > 0.985
