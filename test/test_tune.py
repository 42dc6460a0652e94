"""ssmr tune: per-robot gains in the batch simulator, the search, and its outputs (smoke sizes)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from ssmr_control.core.laws import make_law
from ssmr_control.core.params import ControlParams
from ssmr_control.core.sim import simulate_posture
from ssmr_control.core.transforms import Pose
from ssmr_control.evaluation.controllers import t_star
from ssmr_lab.batch import simulate_batch
from ssmr_lab.bench.metrics import hunting

STARTS = np.array([[1.0, 0.5, 0.3], [-1.0, -1.0, 2.0], [0.5, -1.0, -2.5]])


def test_per_robot_gains_give_the_runs_of_separate_laws_and_their_hunting():
    k_rho = np.array([1.0, 3.0, 8.0])
    k_alpha = np.array([2.0, 6.0, 12.0])
    r = simulate_batch(
        make_law("robust"),
        STARTS,
        dt=0.01,
        control_dt=0.05,
        t_max=40.0,
        gains={"k_rho": k_rho, "k_alpha": k_alpha},
        hunting_radius=0.1,
    )
    assert r.hunting is not None
    for i in range(3):
        law = make_law("robust", ControlParams(k_rho=k_rho[i], k_alpha=k_alpha[i]))
        tr = simulate_posture(law, Pose(*STARTS[i]), dt=0.01, control_dt=0.05, t_max=40.0)
        assert r.converged[i] == tr.completed and r.t_end[i] == pytest.approx(tr.t_end)
        assert r.x[i] == pytest.approx(tr.x[-1], abs=1e-9) and r.theta[i] == pytest.approx(
            tr.theta[-1], abs=1e-9
        )
        assert r.hunting[i] == hunting(tr.x, tr.y, tr.w, Pose(0.0, 0.0, 0.0))


def test_gains_are_checked():
    with pytest.raises(ValueError, match="not one of"):
        simulate_batch(make_law("robust"), STARTS, gains={"v_max": 1.0})
    with pytest.raises(ValueError, match="> 0"):
        simulate_batch(make_law("robust"), STARTS, gains={"k_rho": [1.0, -1.0, 1.0]})


def test_t_star_of_the_poses_is_the_evaluation_layers():
    from ssmr_lab.bench.tune import t_star_poses

    p = ControlParams()
    for law, off in (("robust", p.x_icr), ("paper", 0.0)):
        ts = t_star_poses(STARTS, law, p)
        for i, s in enumerate(STARTS):
            assert ts[i] == pytest.approx(
                t_star(Pose(*s), [Pose(0.0, 0.0, 0.0)], p.c, p.v_max, off)
            )


def test_search_never_ends_worse_than_the_table1_gains_it_starts_from():
    from ssmr_lab.bench.tune import evaluate, search, start_poses

    train = start_poses(6, 3)
    s = search("robust", train, rounds=2, per_round=8, seed=1)
    p = ControlParams()
    ev = evaluate(
        "robust", {k: np.array([getattr(p, k)]) for k in ("k_rho", "k_alpha", "k_beta")}, train
    )
    default = ev["mean_ratio"][0] if ev["feasible"][0] else math.inf
    assert s["best_score"] <= default
    assert len(s["scores"]) == 16


def test_tune_smoke_writes_a_yaml_the_controller_accepts(tmp_path):
    from ssmr_control.control.config import CONTROLLER_PARAMS, controller_config
    from ssmr_lab.bench.tune import tune, write_outputs

    r = tune(("robust",), n_train=4, n_test=3, rounds=1, per_round=6, n_check=2, n_node=2)
    x = r["laws"]["robust"]
    assert set(x["gains"]) == {"k_rho", "k_alpha", "k_beta"}
    assert len(x["held_out"]["tuned"]["ratios"]) == 3 and len(x["table2_node"]["tuned"]) == 5
    files = write_outputs(r, tmp_path, command="test")
    data = yaml.safe_load(files["robust"].read_text())["controller"]["ros__parameters"]
    values = {s.name: s.default for s in CONTROLLER_PARAMS}
    values.update(data)
    cfg = controller_config(values)
    assert cfg.law == "robust" and cfg.control.k_rho == pytest.approx(x["gains"]["k_rho"])
    text = files["report"].read_text()
    assert (
        "Table 2 cases" in text and (tmp_path / "figures" / "tuning_robust_held_out.png").exists()
    )
