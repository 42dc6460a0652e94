"""``ssmr replay BAG``: the recorded commands are recomputed from the recorded odometry.

Tolerance: |recomputed - recorded| <= 1e-6 on v [m/s] and w [rad/s] for every command
(bag_replay.DEFAULT_TOLERANCE). The controller and the replay run the same float64 core,
so the differences seen are rounding, ~1e-14; a wrong law, gain or mission misses by
1e-3 or more, which the negative tests check.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ssmr_control.cli.main import main

REPO = Path(__file__).resolve().parents[1]
BAGS = REPO / "bags"
MISSIONS = REPO / "config" / "missions"
SAMPLES = sorted(p.parent.name for p in BAGS.glob("*/metadata.yaml"))


def _replay(capsys: pytest.CaptureFixture[str], *args: object) -> tuple[int, dict]:
    rc = main(["replay", *map(str, args), "--json"])
    out = capsys.readouterr()
    return rc, (json.loads(out.out) if out.out else {"err": out.err})


def test_there_are_samples() -> None:
    assert {"paper_case1", "paper_case2", "paper_case3", "paper_case2_noisy", "table2_case3"} <= set(SAMPLES)


@pytest.mark.parametrize("name", SAMPLES)
def test_every_sample_reproduces_its_commands(capsys: pytest.CaptureFixture[str], name: str) -> None:
    rc, d = _replay(capsys, BAGS / name)
    assert rc == 0, d
    assert d["passed"] and d["mismatches"] == 0 and d["max_diff"] <= 1e-6
    assert d["compared"] >= 0.95 * d["commands"] > 100


def test_noisy_sample_needs_the_imu_heading(capsys: pytest.CaptureFixture[str]) -> None:
    """The controller steered on the IMU yaw, which differs from the (noisy) odometry yaw."""
    rc, d = _replay(capsys, BAGS / "paper_case2_noisy", "--use-imu-yaw", "on")
    assert rc == 0 and d["use_imu_yaw"] is True
    rc, d = _replay(capsys, BAGS / "paper_case2_noisy", "--use-imu-yaw", "off")
    assert rc == 1 and d["max_diff"] > 1e-3


@pytest.mark.parametrize("change", [("--law", "graceful"), ("-p", "k_alpha=2.5"), ("-p", "v_max=0.18"),
                                    ("--mission", str(MISSIONS / "paper_case3.yaml"))])
def test_a_different_controller_does_not_pass(capsys: pytest.CaptureFixture[str], change: tuple) -> None:
    rc, d = _replay(capsys, BAGS / "paper_case2", *change)  # (astolfi = robust when always forward)
    assert rc == 1 and not d["passed"] and d["max_diff"] > 1e-3
    assert d["first_mismatch"] is not None


def test_simulated_bag_replays_exactly(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    sim = tmp_path / "sim"
    assert main(["bag", "simulate", str(MISSIONS / "table2_case1.yaml"), str(sim), "--law", "robust",
                 "--storage", "sqlite3"]) == 0
    capsys.readouterr()
    rc, d = _replay(capsys, sim)
    assert rc == 0 and d["max_diff"] < 1e-12 and d["law"] == "robust"


def test_text_report(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["replay", str(BAGS / "table2_case3")]) == 0
    out = capsys.readouterr().out
    assert "largest difference" in out and "PASS" in out and "tolerance 1e-06" in out


def test_a_bag_without_mission_or_law_is_an_error(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    import numpy as np

    from ssmr_control.io.bag_write import write_run_bag

    t = np.arange(20) * 0.05
    write_run_bag(tmp_path / "b", t, t, 0 * t, 0 * t)
    rc, d = _replay(capsys, tmp_path / "b")
    assert rc == 2 and "no mission recorded" in d["err"]
    rc, d = _replay(capsys, tmp_path / "b", "--mission", MISSIONS / "table2_case3.yaml")
    assert rc == 2 and "no law recorded" in d["err"]


def test_recorded_parameters_are_used(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """The status carries the controller's settings: a run with k_alpha = 2.5 replays as is,
    and fails when the command line forces the default gain back."""
    sim = tmp_path / "gains"
    assert main(["bag", "simulate", str(MISSIONS / "table2_case4.yaml"), str(sim), "-p", "k_alpha=2.5"]) == 0
    capsys.readouterr()
    rc, d = _replay(capsys, sim)
    assert rc == 0 and d["max_diff"] < 1e-12
    rc, d = _replay(capsys, sim, "-p", "k_alpha=3.0")
    assert rc == 1 and d["max_diff"] > 1e-3
