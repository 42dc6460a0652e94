"""The sample bags of ``bags/``: small, documented, complete, readable by both storages."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from ssmr_control.core import ControlParams
from ssmr_control.io.bag import Bag, check_monotonic
from ssmr_control.io.mission import load_mission, mission_from_text
from ssmr_control.sim.fault_config import fault_profile
from ssmr_control.sim.faults import parse_faults
from ssmr_lab.bag_samples import SAMPLES, WIFI, mission_path

REPO = Path(__file__).resolve().parents[1]
BAGS = REPO / "bags"
NEEDED = {"/odom", "/imu", "/cmd_vel", "/controller/status", "/controller/mission"}


def test_every_sample_exists_and_all_are_under_5_mb() -> None:
    total = sum(f.stat().st_size for f in BAGS.rglob("*") if f.is_file())
    assert total < 5 * 1024 * 1024, f"bags/ holds {total / 1e6:.2f} MB"
    for name in SAMPLES:
        assert (BAGS / name / "metadata.yaml").is_file(), name


def test_every_sample_is_documented_with_its_command() -> None:
    readme = (BAGS / "README.md").read_text()
    docs = (REPO / "docs" / "bags.md").read_text()
    for name, s in SAMPLES.items():
        assert f"`{name}`" in readme, name
        assert mission_path(s.mission).is_file(), s.mission
    assert "ssmr bag samples bags" in readme and "ssmr bringup --mission" in readme
    assert "figures/bag_" in docs and (REPO / "docs" / "figures" / "bag_paper_case2_noisy_run.png").is_file()


def test_samples_evaluate_on_their_own() -> None:
    for name in SAMPLES:
        with Bag(BAGS / name) as b:
            assert NEEDED <= set(b.topics), (name, b.topics_text())
            assert b.topics["/controller/mission"].count >= 1
            assert b.topics["/odom"].count > 150
            assert b.storage == SAMPLES[name].storage


#: The position noise of each sample's odometry [m] (its fault settings; 0 for the others).
POSE_NOISE = {"paper_case2_noisy": fault_profile("", WIFI, quantize=True).pose_noise,
              "paper_case2_experiment": parse_faults("experiment").pose_noise}


def _goal_tolerance(name: str) -> float:
    """The goal tolerance the sample ran with: ``--goal-tolerance`` if given, else its mission's."""
    args = list(SAMPLES[name].bringup_args)
    if "--goal-tolerance" in args:
        return float(args[args.index("--goal-tolerance") + 1])
    return load_mission(mission_path(SAMPLES[name].mission)).goal_tolerance


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_each_sample_is_its_mission_from_start_to_goal(name: str) -> None:
    """Values, against the mission file (not against anything the run wrote): the recorded
    mission is the file's, odometry starts at the mission's start and ends within the goal
    tolerance of the last way-point (Sigma < tolerance bounds the position error; plus the
    noise of two samples, the one that ended the mission and the last one, 3 sigma each),
    the last status is a success over every way-point, and every command is finite and
    inside Algorithm 2's rhombus."""
    m = load_mission(mission_path(SAMPLES[name].mission))
    noise = POSE_NOISE.get(name, 0.0)
    with Bag(BAGS / name) as b:
        odom, status, cmd = b.series("/odom"), b.series("/controller/status"), b.series("/cmd_vel")
        recorded = mission_from_text(b.series("/controller/mission").texts[-1])
    assert recorded.name == m.name
    assert np.allclose(np.array(recorded.waypoints), np.array(m.waypoints), rtol=0, atol=1e-12)
    start = m.start_pose()
    assert math.hypot(odom.x[0] - start.x, odom.y[0] - start.y) <= 1e-9 + 4 * noise
    goal = m.waypoints[-1]
    assert math.hypot(odom.x[-1] - goal.x, odom.y[-1] - goal.y) < _goal_tolerance(name) + 6 * noise
    check_monotonic(odom.times_ns(), f"{name} /odom")
    last = json.loads(status.texts[-1])
    assert last["state"] == "succeeded" and last["reached"] == last["total"] == len(m.waypoints)
    p = ControlParams()
    assert np.all(np.isfinite(cmd.vx)) and np.all(np.isfinite(cmd.wz))
    assert np.all(np.abs(cmd.vx) + p.c * np.abs(cmd.wz) <= p.v_max + 1e-12)
    assert np.max(np.abs(cmd.vx)) > 0.5 * p.v_max         # it drove


def test_metadata_is_what_ros2_bag_info_reads() -> None:
    for name in SAMPLES:
        meta = yaml.safe_load((BAGS / name / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        assert meta["version"] in (8, 9)
        assert meta["storage_identifier"] == SAMPLES[name].storage
        for f in meta["relative_file_paths"]:
            assert (BAGS / name / f).is_file()
        assert meta["message_count"] == sum(t["message_count"] for t in meta["topics_with_message_count"])
        assert meta["duration"]["nanoseconds"] > 0 and meta["starting_time"]["nanoseconds_since_epoch"] > 0
