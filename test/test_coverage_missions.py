"""Coverage missions driven by the controller: what was swept, in how long against t*.

The runs go through the nodes' own loop without DDS (:func:`~ssmr_control.control.closedloop.
run_configs`: the controller core, the fake robot's plant and their lock-step timing, the
same trajectory as over DDS in lock-step) on the kinematic plant, with the controller's
defaults. The MuJoCo robot sweeps the sample field over real DDS in test_coverage_dds.py.
The commands (``ssmr mission coverage``, ``sim mission``, ``bag simulate``, ``eval
--coverage``) run on a small field.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from ssmr_control.cli.main import main
from ssmr_control.control.closedloop import node_configs, run_configs
from ssmr_control.core.params import NODE_X_ICR, ControlParams
from ssmr_control.coverage.plan import PlanSettings, plan_coverage
from ssmr_control.coverage.sweep import sweep_metrics
from ssmr_control.evaluation.controllers import t_star
from ssmr_control.io.field import load_field

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "config" / "fields" / "sample_field.yaml"
CONCAVE = REPO / "config" / "fields" / "concave_field.yaml"
W = 0.3


def _run(field: Path, plant: str = "kinematic", controller: dict | None = None) -> dict:
    fld = load_field(field)
    ctl_values = dict(controller or {})
    x_icr = float(ctl_values.get("x_icr", NODE_X_ICR))
    plan = plan_coverage(fld, W, PlanSettings(x_icr=x_icr))
    m = plan.mission
    ctl, robot = node_configs(ctl_values, {"initial_pose": list(m.start_pose()), "plant": plant})
    res = run_configs(ctl, robot, m, t_max=1500.0)
    tr = res.true                      # the plant's true pose (MuJoCo: its ground truth)
    p = ControlParams(x_icr=x_icr)
    limit = t_star(m.start_pose(), plan.ideal, p.c, p.v_max, p.x_icr)
    seen = sweep_metrics(res.seen_x, res.seen_y, res.seen_theta, fld, W)   # the odometry
    truth = sweep_metrics(tr.x, tr.y, tr.theta, fld, W)
    return {"completed": tr.completed, "t_end": tr.t_end, "limit": limit, "odom": seen,
            "truth": truth, "plan": plan}


def test_the_sample_field_on_the_kinematic_plant():
    r = _run(SAMPLE)
    assert r["completed"]
    s = r["truth"]               # the kinematic plant's odometry is its true pose
    assert s.coverage >= 0.99 and s.overlap <= 0.15 and s.keep_out_path_m == 0.0
    assert r["t_end"] <= 1.3 * r["limit"]
    assert r["odom"].coverage == pytest.approx(s.coverage, abs=1e-9)


def test_a_concave_field_with_a_keep_out_on_its_edge():
    r = _run(CONCAVE)
    assert r["completed"]
    assert r["truth"].coverage >= 0.98 and r["truth"].keep_out_path_m == 0.0


def test_reversing_legs_runs_on_the_kinematic_plant():
    """--reverse: legs driven backwards where that needs less rotation (x_icr matches)."""
    fld = load_field(CONCAVE)
    plan = plan_coverage(fld, W, PlanSettings(reverse=True))
    assert plan.reversed_legs > 0
    ctl, robot = node_configs({}, {"initial_pose": list(plan.mission.start_pose())})
    res = run_configs(ctl, robot, plan.mission, t_max=1500.0)
    assert res.true.completed
    s = sweep_metrics(res.true.x, res.true.y, res.true.theta, fld, W)
    assert s.coverage >= 0.97 and s.keep_out_path_m == 0.0


SMALL = """name: small
boundary: [[0, 0], [2.0, 0], [2.0, 1.5], [0, 1.5]]
keep_out: [[[0.9, 0.6], [1.2, 0.6], [1.2, 0.9], [0.9, 0.9]]]
start: {x: 0.15, y: 0.15, theta: 0.0}
"""


def _ssmr(capsys, *args: str) -> tuple[int, str, str]:
    rc = main(list(args))
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_the_mission_runs_in_sim_mission_and_bag_simulate_and_eval_measures_it(tmp_path, capsys):
    field = tmp_path / "small.yaml"
    field.write_text(SMALL)
    mission, params = tmp_path / "small_cov.yaml", tmp_path / "params.yaml"
    rc, out, err = _ssmr(capsys, "mission", "coverage", str(field), "--swath", str(W), "--out",
                         str(mission), "--params-out", str(params), "--json")
    assert rc == 0, err
    plan = json.loads(out)
    assert plan["waypoints"] > 10 and plan["t_star"] > plan["route_length_m"] / 0.2
    assert plan["geofence"]["geofence_x_max"] == 2.0
    ros = yaml.safe_load(params.read_text())["controller"]["ros__parameters"]
    assert ros["mission_file"] == str(mission.resolve()) and ros["geofence_enabled"] is True
    assert ros["x_icr"] == NODE_X_ICR and ros["geofence_y_max"] == 1.5
    # the controller's own configuration accepts them, and its geofence holds the mission
    from ssmr_control.control.closedloop import node_configs as cfgs
    from ssmr_control.io.mission import load_mission

    ctl, _ = cfgs({k: v for k, v in ros.items() if k != "mission_file"}, {})
    assert ctl.geofence.enabled and ctl.geofence.check_waypoints(
        load_mission(mission).waypoints) is None

    rc, out, err = _ssmr(capsys, "sim", "mission", str(mission), "--t-max", "400", "--json")
    assert rc == 0, err
    assert json.loads(out)["completed"]

    bag = tmp_path / "bag"
    rc, out, err = _ssmr(capsys, "bag", "simulate", str(mission), str(bag), "--t-max", "400")
    assert rc == 0 and "completed" in out, err
    rc, out, err = _ssmr(capsys, "eval", str(bag), "--coverage", str(field), "--swath", str(W),
                         "--json", "--plot-dir", str(tmp_path / "figs"))
    assert rc == 0, err
    d = json.loads(out)
    assert d["reached"] == d["total"] == plan["waypoints"]
    assert d["coverage"] > 0.97 and d["keep_out_path_m"] == 0.0 and 0.0 <= d["overlap"] < 0.5
    assert d["missed_area_m2"] == pytest.approx((1 - d["coverage"]) * (3.0 - 0.09), abs=0.01)
    assert (tmp_path / "figs" / "bag_bag_coverage.png").stat().st_size > 10_000
    # without --coverage the JSON is as before
    rc, out, _ = _ssmr(capsys, "eval", str(bag), "--json")
    assert rc == 0 and "coverage" not in json.loads(out)
    # the text report has the sweep line
    rc, out, _ = _ssmr(capsys, "eval", str(bag), "--coverage", str(field), "--swath", str(W))
    assert rc == 0 and "sweep at swath 0.3 m: coverage" in out


def test_eval_coverage_needs_a_swath_and_a_valid_field(tmp_path, capsys):
    bag = REPO / "bags" / "paper_case2_sim"
    rc, _, err = _ssmr(capsys, "eval", str(bag), "--coverage", str(SAMPLE))
    assert rc == 2 and "--swath" in err
    rc, _, err = _ssmr(capsys, "eval", str(bag), "--swath", "0.3")
    assert rc == 2 and "--coverage" in err
    bad = tmp_path / "bad.yaml"
    bad.write_text("boundary: [[0, 0], [2, 2], [2, 0], [0, 2]]\n")
    rc, _, err = _ssmr(capsys, "eval", str(bag), "--coverage", str(bad), "--swath", "0.3")
    assert rc == 2 and str(bad) in err and "self-intersection" in err
    # a run outside the field: nothing covered, and that is a number, not an error
    rc, out, err = _ssmr(capsys, "eval", str(bag), "--coverage", str(SAMPLE), "--swath", "0.3",
                         "--json")
    assert rc == 0, err
    assert 0.0 <= json.loads(out)["coverage"] < 0.2
