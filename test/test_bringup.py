"""``ssmr bringup`` end to end: fake robot + controller as processes over real DDS."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import pytest

from ssmr_control.control.closedloop import node_configs, run_configs
from ssmr_control.core.transforms import Pose
from ssmr_control.evaluation.report import METRIC_KEYS
from ssmr_control.io.mission import load_mission

from rosutil import MISSIONS, REPO, write_mission

pytestmark = [pytest.mark.dds, pytest.mark.slow]

#: Way-point 1 -> 0.6 m away, a 25 degree turn: about 7 s of robot time.
SHORT = [(0.6, 0.3, 0.4)]


SSMR = "import sys; from ssmr_control.cli.main import main; sys.exit(main())"


def bringup(*args: str, timeout: float = 150.0) -> tuple[int, dict | None, str]:
    # As the `ssmr` console script does (``-m ssmr_control.cli.main`` would duplicate CliError).
    p = subprocess.run([sys.executable, "-c", SSMR, "bringup", "--json", *args],
                       capture_output=True, text=True, timeout=timeout, cwd=REPO)
    out = json.loads(p.stdout) if p.stdout.strip() else None
    return p.returncode, out, p.stderr


def _reference(mission, law: str = "robust"):
    """The nodes' own loop without DDS (control/closedloop), with the nodes' default parameters."""
    ctl, robot = node_configs({"law": law}, {"initial_pose": list(mission.start_pose())})
    return run_configs(ctl, robot, mission).summary()


def test_paper_case2_completes_over_dds_in_lockstep_like_the_simulation():
    """Lock-step (simulated time, as fast as the controller answers) over real DDS.

    docs/nodes.md states the tolerance against the core simulation: path length 0.5 %,
    gamma 1 mm, t_end 2 s (a step whose answer is late is taken without it).
    """
    mission = load_mission(MISSIONS / "paper_case2.yaml")
    rc, m, err = bringup("--mission", str(MISSIONS / "paper_case2.yaml"), "--law", "robust", "--lockstep",
                         "--timeout", "120")
    assert rc == 0, err
    assert tuple(m) == METRIC_KEYS
    assert m["completed"] and m["reached"] == m["total"] == len(mission.waypoints) == 10
    assert m["max_wheel_speed"] <= 0.2 + 1e-9
    ref = _reference(mission)
    assert m["path_length"] == pytest.approx(ref.path_length, rel=0.005)
    assert m["gamma_pos_max"] == pytest.approx(ref.gamma_pos_max, abs=1e-3)
    assert m["t_end"] == pytest.approx(ref.t_end, abs=2.0)


@pytest.mark.parametrize("case", [1, 2, 3])
def test_mppi_completes_each_paper_mission_in_the_node_over_dds(case):
    """``law:=mppi`` in the shipped controller node, against the fake robot over real DDS in
    lock-step: every way-point of the paper's missions, inside the rhombus, and about as fast as
    the same law in the nodes' DDS-free loop. MPPI draws its samples from a seeded generator;
    a step whose answer is late over DDS shifts the draws, so the runs agree in outcome and
    duration, not sample for sample."""
    path = MISSIONS / f"paper_case{case}.yaml"
    mission = load_mission(path)
    rc, m, err = bringup("--mission", str(path), "--law", "mppi", "--lockstep", "--timeout", "150",
                         timeout=240.0)
    assert rc == 0, err
    assert m["law"] == "mppi"
    assert m["completed"] and m["reached"] == m["total"] == len(mission.waypoints)
    assert m["max_wheel_speed"] <= 0.2 + 1e-9
    ref = _reference(mission, "mppi")
    assert ref.completed
    assert m["t_end"] == pytest.approx(ref.t_end, rel=0.15)
    assert m["gamma_pos_max"] < 2.0 * ref.gamma_pos_max


def test_twist_end_to_end_in_real_time_with_plot_and_record(tmp_path):
    """Real time (wall clock), Twist on cmd_vel: agrees with the simulation within 2 % / 10 %."""
    f = write_mission(tmp_path / "short.yaml", SHORT, name="short")
    png, bag = tmp_path / "run.png", tmp_path / "bag"
    rc, m, err = bringup("--mission", str(f), "--twist", "--start", "0", "0", "0",
                         "--plot", str(png), "--record", str(bag), "--timeout", "60")
    assert rc == 0, err
    assert m["completed"] and m["reached"] == 1 and m["gamma_pos_max"] < 0.002
    ref = _reference(dataclasses.replace(load_mission(f), start=Pose(0.0, 0.0, 0.0)))
    assert m["path_length"] == pytest.approx(ref.path_length, rel=0.02)
    assert m["t_end"] == pytest.approx(ref.t_end, rel=0.1)
    assert png.stat().st_size > 10_000
    assert (bag / "metadata.yaml").exists()
    assert "/cmd_vel" in (bag / "metadata.yaml").read_text()


_NO_LIFT = ("--controller-param", "deadband_v:=0.0", "--controller-param", "deadband_w:=0.0")


def test_without_the_deadband_lift_the_quantized_robot_stalls_short_of_1e3(tmp_path):
    """Under int32(x*100) the robust law without the lift stops at Sigma ~ 0.009: a goal of
    0.02 holds, 0.001 is never reached (the mission times out)."""
    f = write_mission(tmp_path / "short.yaml", SHORT, name="short")
    rc, m, err = bringup("--mission", str(f), "--quantize", "--goal-tolerance", "0.02",
                         "--lockstep", "--twist", "--timeout", "60", *_NO_LIFT)
    assert rc == 0, err
    assert m["completed"] and m["gamma_pose"][0] < 0.02
    rc, m, err = bringup("--mission", str(f), "--quantize", "--lockstep", "--timeout", "60",
                         *_NO_LIFT, "--controller-param", "mission_timeout:=40.0")
    assert rc == 1 and not m["completed"], err


def test_with_the_node_defaults_paper_case2_completes_through_the_bridge_truncation():
    """The defaults are the robot's: ``--faults quantize`` (the OpenCR bridge) and no extra
    parameter complete paper_case2 at the file's goal tolerance, 0.001."""
    mission = load_mission(MISSIONS / "paper_case2.yaml")
    assert mission.goal_tolerance == 1e-3
    rc, m, err = bringup("--mission", str(MISSIONS / "paper_case2.yaml"), "--law", "robust",
                         "--faults", "quantize", "--lockstep", "--timeout", "120")
    assert rc == 0, err
    assert m["completed"] and m["reached"] == m["total"] == 10


def test_bad_input_is_a_clear_error_without_traceback(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("waypoints:\n  - {x: 1.0, y: nope, theta: 0}\n")
    rc, m, err = bringup("--mission", str(bad))
    assert rc == 2 and m is None
    assert "waypoint 0" in err and "Traceback" not in err
    rc, _, err = bringup("--mission", str(MISSIONS / "paper_case2.yaml"), "--controller-param", "k1")
    assert rc == 2 and "NAME:=VALUE" in err


def test_metric_keys_are_those_of_ssmr_sim_mission():
    p = subprocess.run([sys.executable, "-c", SSMR, "sim", "mission", str(MISSIONS / "table2_case3.yaml"), "--json"],
                       capture_output=True, text=True, timeout=120, cwd=REPO)
    assert p.returncode == 0, p.stderr          # robust (the default) completes table2 case 3
    m = json.loads(p.stdout)
    assert tuple(m) == METRIC_KEYS
    assert m["completed"] and m["reached"] == m["total"] == 1 and m["law"] == "robust"
