"""Headings that agree, over real DDS: an IMU offset from the odometry, or drifting from it.

``ssmr bringup --lockstep`` on paper_case2 with the fake robot's IMU heading off by a constant
(``fault.imu_bias``: 0.2, 1.0 and pi rad; odometry keeps the encoder heading) or drifting
(``fault.imu_drift``) completes as it does without the fault (the nodes' closed loop with no
fault is the reference), because the controller aligns the IMU heading to the odometry's.
The drift, 0.33 rad over the mission, is reported as a ``heading_mismatch`` WARN naming both
headings; a constant offset is not.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from ssmr_control.control.closedloop import node_configs, run_configs
from ssmr_control.io.mission import load_mission

from rosutil import MISSIONS, REPO

pytestmark = pytest.mark.dds

SSMR = "import sys; from ssmr_control.cli.main import main; sys.exit(main())"
MISSION = MISSIONS / "paper_case2.yaml"


@pytest.fixture(scope="module")
def reference() -> float:
    """t_end of paper_case2 in the nodes' closed loop, defaults, no fault [s]."""
    m = load_mission(MISSION)
    ctl, robot = node_configs({}, {"initial_pose": list(m.start_pose())})
    r = run_configs(ctl, robot, m)
    assert r.true.completed
    return float(r.true.t_end)


@pytest.mark.slow
@pytest.mark.parametrize("fault, value", [("imu_bias", 0.2), ("imu_bias", 1.0),
                                          ("imu_bias", math.pi - 1e-6), ("imu_drift", 0.01)],
                         ids=["bias0.2", "bias1", "bias_pi", "drift0.01"])
def test_paper_case2_completes_with_an_imu_offset_or_drift(tmp_path, reference, fault, value):
    p = subprocess.run(
        [sys.executable, "-c", SSMR, "bringup", "--json", "--lockstep", "--mission", str(MISSION),
         "--robot-param", f"fault.{fault}:={value!r}", "--timeout", "120",
         "--log-dir", str(tmp_path)],
        capture_output=True, text=True, timeout=180, cwd=REPO)
    log = (tmp_path / "controller.log").read_text()
    assert p.returncode == 0, (p.stderr, log)
    m = json.loads(p.stdout)
    assert m["completed"] and m["reached"] == m["total"] == 10, m
    assert m["t_end"] == pytest.approx(reference, abs=2.0)
    assert "IMU heading aligned to the odometry's" in log
    warned = [line for line in log.splitlines() if "[heading_mismatch]" in line]
    if fault == "imu_drift":
        assert warned and warned[0].startswith("[WARN]"), log
        assert "odometry" in warned[0] and "IMU" in warned[0]
    else:
        assert not warned, warned
