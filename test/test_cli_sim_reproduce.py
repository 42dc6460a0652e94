"""``ssmr sim reproduce`` and the pieces it is built from (hypotheses, gamma readings)."""

from __future__ import annotations

import json
import math
import re

from conftest import MISSIONS
import numpy as np
import pytest

from ssmr_control.cli.main import main
from ssmr_control.core import ControlParams, make_law, simulate, simulate_posture
from ssmr_control.io.mission import load_mission
from ssmr_control.sim.runs import ORIGIN, TABLE2_STARTS
from ssmr_lab.paper.hypotheses import VARIANTS, polar_identity_residuals, run_variant
from ssmr_lab.paper.reproduction import gamma_switch

V = {v.key: v for v in VARIANTS}


def test_literal_variant_is_the_core_simulator():
    a = run_variant(V["literal"], TABLE2_STARTS[0], [ORIGIN], tolerance=1e-3, goal_tolerance=1e-3, dt=1e-2)
    b = simulate_posture(make_law("paper"), TABLE2_STARTS[0], dt=1e-2)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.theta, b.theta)
    np.testing.assert_array_equal(a.sigma, b.sigma)
    m = load_mission(MISSIONS / "paper_case3.yaml")
    a = run_variant(V["literal"], m.start_pose(), m.waypoints, dt=1e-2, t_max=20.0)
    b = simulate(make_law("paper"), m.start_pose(), m.waypoints, dt=1e-2, t_max=20.0)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.reached == b.reached


def test_xicr_neg_variant_is_the_core_law_with_negative_icr():
    a = run_variant(V["xicr_neg"], TABLE2_STARTS[1], [ORIGIN], tolerance=1e-3, goal_tolerance=1e-3, dt=1e-2)
    b = simulate_posture(make_law("paper", ControlParams(x_icr=-0.045)), TABLE2_STARTS[1], dt=1e-2)
    np.testing.assert_array_equal(a.x, b.x)


@pytest.mark.parametrize("x_icr", [0.045, -0.045])
def test_eq13_15_identities_hold_to_rounding(x_icr):
    r = polar_identity_residuals(5000, seed=3, x_icr=x_icr)
    assert r.rho_rel < 1e-12 and r.phi_abs < 1e-12
    assert 0 < r.w_over_rho_max <= r.w_over_rho_bound


def test_stopping_on_position_completes_a_mission_the_literal_law_cannot():
    m = load_mission(MISSIONS / "paper_case2.yaml")
    kw = dict(tolerance=m.tolerance, goal_tolerance=m.goal_tolerance, dt=1e-2, t_max=120.0)
    lit = run_variant(V["literal"], m.start_pose(), m.waypoints, **kw)
    pos = run_variant(V["stop_position"], m.start_pose(), m.waypoints, **kw)
    assert not lit.completed and pos.completed and pos.reached == len(m.waypoints)


def test_polar_plant_is_refused_for_missions():
    m = load_mission(MISSIONS / "paper_case2.yaml")
    with pytest.raises(ValueError, match="origin"):
        run_variant(V["polar_plant"], m.start_pose(), m.waypoints)


def test_gamma_switch_is_a_time_step_quantity():
    m = load_mission(MISSIONS / "paper_case2.yaml")
    out = {}
    for dt in (1e-3, 1e-2):
        tr = simulate(make_law("robust"), m.start_pose(), m.waypoints, tolerance=m.tolerance,
                      goal_tolerance=m.goal_tolerance, dt=dt, t_max=100.0)
        g = gamma_switch(tr, m)
        assert g[0] is None  # way-point 1 is the start: within epsilon at t = 0
        assert all(x is not None and 0.0 <= x <= m.tolerance for x in g[1:])
        out[dt] = max(g[1:])
    assert out[1e-2] > 3 * out[1e-3]


def test_reproduce_quick_writes_report_figures_and_json(tmp_path, capsys):
    figs = tmp_path / "docs" / "figures"
    rc = main(["sim", "reproduce", "--quick", "--out-dir", str(figs), "--json", "--no-progress",
               "--workers", "1"])
    assert rc == 0
    res = json.loads(capsys.readouterr().out)
    report = tmp_path / "docs" / "reproduction.md"
    assert res["report"] == str(report) and report.exists()
    text = report.read_text()
    assert "quick settings" in text and "ssmr sim reproduce" in text
    linked = re.findall(r"\]\(figures/(repro_[a-z0-9_]+\.png)\)", text)
    assert sorted(set(linked)) == sorted(res["figures"])
    for name in res["figures"]:
        assert (figs / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert list(res) == ["settings", "paper", "paper_consistency", "table2", "heading_freeze",
                         "mission_names", "mission_tolerance", "mission_starts", "missions",
                         "gamma_switch_dt", "identity", "hypotheses", "regions", "dt_check",
                         "robust_targets", "figures", "runtime_s", "report"]
    assert set(res["missions"]["robust"][0]) >= {"gamma_pos", "gamma_pose_max", "gamma_switch_max"}
    assert set(res["hypotheses"]["literal"]["match"]) == {
        "sigma_ss_cases", "tau_cases", "tau_rel_err", "missions_completed"}
    assert set(res["table2"]) == {"paper", "robust", "astolfi", "graceful", "pure_pursuit",
                                   "rotation_shim"}
    assert set(res["hypotheses"]) == set(V)
    # values, not only keys: Sigma_i of each Table 2 start is sqrt(X^2 + Y^2 + theta^2) (the
    # goal is the origin), the same for every law; the robust law converges on all five
    for law, rows in res["table2"].items():
        assert [r["sigma_i"] for r in rows] == pytest.approx(
            [math.sqrt(x * x + y * y + th * th) for x, y, th in TABLE2_STARTS], abs=1e-9), law
    robust = res["table2"]["robust"]
    assert all(r["converged"] and r["sigma_ss"] < 1e-3 and r["tau"] > 0 for r in robust)
    # the paper law fails Table 2 case 2 and the robust law does not, at any resolution
    assert res["table2"]["paper"][1]["tau"] is None and res["table2"]["robust"][1]["converged"]
    # numbers in the report are the JSON's
    assert f"{res['table2']['robust'][0]['sigma_i']:.4f}" in text
    assert f"{res['regions']['robust']['n']} start poses" in text
