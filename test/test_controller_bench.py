"""Controller benchmark: its metrics on hand-made runs with known answers, and a smoke matrix."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ssmr_control.core.transforms import Pose
from ssmr_control.evaluation.controllers import regulated_x_icr, t_star
from ssmr_lab.bench.controllers_report import pareto_points
from ssmr_lab.bench.metrics import cell_metrics, hunting, mean_abs_dw_dt, rhombus_violations

C, VMAX, XI = 0.1435, 0.2, 0.045


def _straight(n: int = 101, dt: float = 0.05) -> dict[str, np.ndarray]:
    t = np.arange(n) * dt
    return {
        "t": t,
        "x": VMAX * t,
        "y": np.zeros(n),
        "theta": np.zeros(n),
        "v": np.full(n, VMAX),
        "w": np.zeros(n),
    }


@pytest.mark.parametrize("law", ["paper", "robust"])
def test_a_straight_line_at_full_speed_is_at_the_limit(law):
    """1 m straight ahead at v_max takes 5 s, and t* is 5 s at either regulated point."""
    r = _straight()
    m = cell_metrics(
        law=law,
        **r,
        start=Pose(0.0, 0.0, 0.0),
        waypoints=[Pose(1.0, 0.0, 0.0)],
        completed=True,
        x_icr=XI,
        c=C,
        v_max=VMAX,
        step_us=[10.0, 20.0, 30.0],
    )
    assert m.t_star == pytest.approx(5.0)
    assert m.t_ratio == pytest.approx(1.0)
    assert m.path_ratio == pytest.approx(1.0)
    assert m.final_sigma == pytest.approx(0.0, abs=1e-12)
    assert m.hunting == 0 and m.mean_abs_dw_dt == 0.0 and m.rhombus_violations == 0
    assert m.saturated_fraction == pytest.approx(1.0)
    assert m.step_p50_us == pytest.approx(20.0)


def test_a_slow_run_and_a_detour_show_in_the_ratios():
    r = _straight()
    r["t"] = r["t"] * 2.0  # the same path at half speed
    r["v"] = r["v"] / 2.0
    m = cell_metrics(
        law="robust",
        **r,
        start=Pose(0.0, 0.0, 0.0),
        waypoints=[Pose(2.0, 0.0, 0.0)],
        completed=False,
        x_icr=XI,
        c=C,
        v_max=VMAX,
    )
    assert m.t_ratio == pytest.approx(1.0)  # 10 s for 2 m: t* is 10 s ...
    assert m.path_ratio == pytest.approx(0.5)  # ... but only half of the way was covered
    assert m.final_sigma == pytest.approx(1.0)
    assert not m.completed and m.saturated_fraction == 0.0
    assert math.isnan(m.step_p99_us)


def test_t_star_of_a_turn_on_the_spot_and_of_a_mission():
    # the COG does not move: t* is the rotation alone for the COG-regulating paper law
    assert t_star(Pose(0, 0, 0), [Pose(0, 0, math.pi / 2)], C, VMAX, 0.0) == pytest.approx(
        C * math.pi / 2 / VMAX
    )
    # ... while the ICR point P moves by x_ICR * sqrt(2)
    assert t_star(Pose(0, 0, 0), [Pose(0, 0, math.pi / 2)], C, VMAX, XI) == pytest.approx(
        (XI * math.sqrt(2) + C * math.pi / 2) / VMAX
    )
    # a mission sums its legs; headings wrap (from 3 to -3 rad is 0.28 rad)
    legs = [Pose(1, 0, 3.0), Pose(1, 2, -3.0)]
    assert t_star(Pose(0, 0, 3.0), legs, C, VMAX, 0.0) == pytest.approx(
        (1.0 + 2.0 + C * (2 * math.pi - 6.0)) / VMAX
    )
    assert regulated_x_icr("paper", XI) == 0.0 and regulated_x_icr("mppi", XI) == XI


def test_hunting_counts_the_sign_changes_of_a_known_oscillation_near_the_goal():
    goal = Pose(1.0, 1.0, 0.0)
    # 10 samples at the goal with w alternating: 9 changes
    w = np.array([0.5, -0.5] * 5)
    x = np.full(10, 1.0)
    y = np.full(10, 1.05)
    assert hunting(x, y, w, goal) == 9
    # zeros in between are skipped: + 0 - 0 + is still two changes
    assert hunting(np.full(5, 1.0), np.full(5, 1.0), [1.0, 0.0, -1.0, 0.0, 1.0], goal) == 2
    # a 1 Hz sinusoid at 20 Hz for 2 s (phase 0.3 rad) crosses zero at t = 0.45, 0.95, 1.45 s
    t = np.arange(40) * 0.05
    assert (
        hunting(np.full(40, 1.0), np.full(40, 1.0), np.sin(2 * math.pi * 1.0 * t + 0.3), goal) == 3
    )
    # the same oscillation 0.2 m away does not count, and leaving the disc breaks the chain
    assert hunting(x + 0.2, y, w, goal) == 0
    xs = np.array([1.0, 1.5, 1.0])
    assert hunting(xs, np.full(3, 1.0), [1.0, -1.0, -1.0], goal) == 0


def test_smoothness_and_rhombus_violations():
    t = np.arange(11) * 0.1
    assert mean_abs_dw_dt(t, 0.3 * t) == pytest.approx(0.3)
    assert mean_abs_dw_dt(t, np.where(np.arange(11) % 2, 1.0, -1.0)) == pytest.approx(20.0)
    v = np.array([0.2, 0.1, 0.0])
    w = np.array([0.0, 0.1 / C, 0.2 / C + 1e-3])
    assert rhombus_violations(v, w, C, VMAX) == 1


def test_a_cell_runs_the_nodes_loop_and_reports_every_metric():
    from ssmr_lab.bench.controllers import run_cell, scenarios

    sc = {s.name: s for s in scenarios("smoke")}["table2_case3"]
    for law in ("robust", "mppi"):
        c = run_cell(law, sc, "kinematic")
        assert c["completed"] and c["final_sigma"] < 1e-3
        assert c["t_ratio"] >= 1.0  # nothing beats the physical limit
        assert c["rhombus_violations"] == 0
        assert c["step_p50_us"] > 0 and c["step_p99_us"] >= c["step_p50_us"]
    assert c["step_p50_us"] > 100.0  # mppi costs more than a closed-form law


def test_smoke_matrix_writes_json_and_the_page(tmp_path):
    from ssmr_lab.bench.controllers import run_matrix, summarise, write_json
    from ssmr_lab.bench.controllers_report import pareto_figure, write_doc

    only = ("table2_case2", "table2_case3", "reverse1")
    r = run_matrix(("paper", "robust"), ("kinematic",), "smoke", workers=1, only=only)
    assert len(r["cells"]) == 2 * 3 and [s["name"] for s in r["scenarios"]] == list(only)
    s = summarise(r)["kinematic"]
    assert s["robust"]["completed"] == s["robust"]["cells"] == 3
    # a failing cell keeps its numbers: the paper law leaves the heading free (Table 2 case 2)
    bad = [c for c in r["cells"] if c["law"] == "paper" and not c["completed"]]
    assert bad and all(
        math.isfinite(c["t_ratio"]) and math.isfinite(c["final_sigma"]) for c in bad
    )
    doc = write_doc(r, tmp_path / "controllers.md", command="test")
    text = doc.read_text()
    assert "## Verdict" in text and "| robust |" in text and "reverse1" in text
    assert (tmp_path / "figures" / "controllers_pareto.png").stat().st_size > 1000
    data = json.loads(write_json(r, tmp_path / "r.json").read_text())
    assert "path" not in data["cells"][0] and data["summary"]["kinematic"]["robust"]["cells"] == 3
    # the Pareto figure is drawn again from the JSON alone
    assert pareto_figure(data["summary"], tmp_path / "again.png").stat().st_size > 1000


def test_pareto_points_leave_out_a_law_without_a_completed_cell_and_keep_ratio_order():
    """JSON writes a non-finite mean as null: that law has no point; the rest come in t/t* order
    with their completion counts."""
    def law(ratio, dw_dt, done, cells):
        return {"t_ratio_mean": ratio, "dw_dt_mean": dw_dt, "completed": done, "cells": cells}

    summary = {"kinematic": {"paper": law(None, 0.3, 0, 5), "robust": law(1.4, 0.2, 5, 5),
                             "mppi": law(1.2, 1.1, 4, 5)},
               "mujoco": {"robust": law(float("nan"), 0.1, 0, 5)}}
    assert pareto_points(summary) == {
        "kinematic": [(1.2, 1.1, "mppi", "4/5"), (1.4, 0.2, "robust", "5/5")], "mujoco": []}


def test_a_noisy_plant_runs_each_cell_with_every_noise_seed():
    """On the experiment plant each law and scenario is a sample per noise seed, in seed order;
    the noise-free plant runs once. The seeds are really different runs (the noise differs),
    and the page lists every seed's cell."""
    from ssmr_lab.bench.controllers import count_cells, run_matrix, summarise
    from ssmr_lab.bench.controllers_report import render_markdown

    r = run_matrix(("robust",), ("kinematic", "experiment"), "smoke", seed=5, workers=1,
                   only=("table2_case3",), fault_seeds=2)
    assert count_cells(("robust",), ("kinematic", "experiment"), "smoke", seed=5,
                       only=("table2_case3",), fault_seeds=2) == len(r["cells"]) == 3
    assert r["fault_seeds"] == 2 and r["noisy_plants"] == ["experiment"]
    noisy = [c for c in r["cells"] if c["plant"] == "experiment"]
    assert [c["seed"] for c in noisy] == [5, 6]
    assert [c["plant"] for c in r["cells"]].count("kinematic") == 1
    assert noisy[0]["path"] != noisy[1]["path"]
    s = summarise(r)
    assert s["experiment"]["robust"]["cells"] == 2 and s["kinematic"]["robust"]["cells"] == 1
    text = render_markdown(r, {})
    row = next(ln for ln in text.splitlines() if ln.startswith("| table2_case3 |")
               and " / " in ln)
    assert row.count(" / ") == 1 and "2 noise seed(s) (5-6)" in text
    with pytest.raises(ValueError, match="fault_seeds"):
        run_matrix(("robust",), ("kinematic",), "smoke", only=("table2_case3",), fault_seeds=0)
