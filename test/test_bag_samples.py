"""The sample bags of ``bags/``: small, documented, complete, readable by both storages."""

from __future__ import annotations

from pathlib import Path

import yaml

from ssmr_control.io.bag import Bag
from ssmr_control.orchestration.bag_samples import SAMPLES, mission_path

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


def test_metadata_is_what_ros2_bag_info_reads() -> None:
    for name in SAMPLES:
        meta = yaml.safe_load((BAGS / name / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        assert meta["version"] in (8, 9)
        assert meta["storage_identifier"] == SAMPLES[name].storage
        for f in meta["relative_file_paths"]:
            assert (BAGS / name / f).is_file()
        assert meta["message_count"] == sum(t["message_count"] for t in meta["topics_with_message_count"])
        assert meta["duration"]["nanoseconds"] > 0 and meta["starting_time"]["nanoseconds_since_epoch"] > 0
