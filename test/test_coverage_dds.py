"""Coverage missions over real DDS in lock-step: ``ssmr mission coverage``, ``ssmr bringup
--lockstep --record`` on both plants, then ``ssmr eval --coverage``.

- the kinematic fake robot on a small field (about 150 s simulated, 10-30 s of wall);
- the MuJoCo robot on the sample field (6 m x 4 m, one keep-out, swath 0.3 m; about 630 s
  simulated, 9 min of wall for this module at load 15-24) with the controller's defaults
  (chi 1, x_icr 0, v_max 0.19, below what the drive delivers): the criteria on the odometry
  the controller runs on (coverage >= 0.99, overlap <= 0.15, no path in the keep-out, t_end
  <= 1.3 t*), and the ground truth's sweep, which the wheel odometry's drift lowers
  (docs/coverage.md: 0.9988, 0.123, 0 and 1.28 t*; the ground truth 0.975).
"""

from __future__ import annotations

import json
from pathlib import Path
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.dds, pytest.mark.slow]

REPO = Path(__file__).resolve().parents[1]
SSMR = [sys.executable, "-c", "import sys; from ssmr_control.cli.main import main; sys.exit(main())"]
SAMPLE = REPO / "config" / "fields" / "sample_field.yaml"
SMALL = """name: small
boundary: [[0, 0], [2.0, 0], [2.0, 1.5], [0, 1.5]]
keep_out: [[[0.9, 0.6], [1.2, 0.6], [1.2, 0.9], [0.9, 0.9]]]
start: {x: 0.15, y: 0.15, theta: 0.0}
"""


def _ssmr(*args: str, timeout: float = 240) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*SSMR, *args], capture_output=True, text=True, timeout=timeout)


def _plan(field: Path, out: Path, *extra: str) -> dict:
    p = _ssmr("mission", "coverage", str(field), "--swath", "0.3", "--out", str(out), "--json",
              *extra)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def _eval(bag: Path, field: Path, *extra: str) -> dict:
    p = _ssmr("eval", str(bag), "--coverage", str(field), "--swath", "0.3", "--json", *extra)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def test_a_small_field_on_the_kinematic_robot(tmp_path: Path) -> None:
    field = tmp_path / "small.yaml"
    field.write_text(SMALL)
    plan = _plan(field, tmp_path / "m.yaml")
    bag = tmp_path / "run"
    fence = [f"--controller-param={k}:=" + ("true" if v is True else repr(float(v)))
             for k, v in plan["geofence"].items()]
    live = _ssmr("bringup", "--mission", str(tmp_path / "m.yaml"), "--lockstep", "--record",
                 str(bag), "--json", "--timeout", "180", *fence)
    assert live.returncode == 0, live.stderr[-3000:]
    m = json.loads(live.stdout.strip().splitlines()[-1])
    assert m["completed"] and m["total"] == plan["waypoints"]
    d = _eval(bag, field)
    assert d["reached"] == d["total"] == plan["waypoints"]
    # a small field is mostly its turns: more overlap and more time per metre than the sample
    assert d["coverage"] >= 0.98 and d["overlap"] <= 0.5 and d["keep_out_path_m"] == 0.0
    assert m["t_end"] <= 1.8 * plan["t_star"]


def test_the_sample_field_on_the_mujoco_robot(tmp_path: Path) -> None:
    plan = _plan(SAMPLE, tmp_path / "m.yaml")
    assert plan["x_icr"] == 0.0
    bag = tmp_path / "run"
    live = _ssmr("bringup", "--mission", str(tmp_path / "m.yaml"), "--lockstep", "--plant",
                 "mujoco", "--record", str(bag), "--json", "--timeout", "1500", timeout=1600)
    assert live.returncode == 0, live.stderr[-3000:]
    m = json.loads(live.stdout.strip().splitlines()[-1])
    assert m["completed"] and m["t_end"] <= 1.3 * plan["t_star"]
    odom = _eval(bag, SAMPLE)
    assert odom["topics"]["odom"] == "/odom" and odom["reached"] == odom["total"]
    assert odom["coverage"] >= 0.99 and odom["overlap"] <= 0.15
    assert odom["keep_out_path_m"] == 0.0
    truth = _eval(bag, SAMPLE, "--odom-topic", "/ground_truth/pose")
    assert truth["topics"]["odom"] == "/ground_truth/pose"
    assert truth["keep_out_path_m"] == 0.0 and truth["coverage"] >= 0.93
