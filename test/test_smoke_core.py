"""Smoke: the core imports without ROS and runs one paper case."""

import subprocess
import sys

from ssmr_control.core import Pose, PostureSummary, make_law, simulate_posture


def test_core_has_no_ros_imports():
    """In a fresh interpreter: importing the core, the I/O of missions and the closed loop
    must not pull in rclpy (other tests in this process may have imported it)."""
    code = (
        "import sys, ssmr_control.core, ssmr_control.io.mission, ssmr_control.control.closedloop, "
        "ssmr_control.sim.faults, ssmr_lab.paper.reliability\n"
        "bad = [m for m in sys.modules if m == 'rclpy' or m.startswith(('rclpy.', 'rosidl'))]\n"
        "print(bad); sys.exit(1 if bad else 0)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr


def test_the_command_line_needs_no_ros_until_a_ros_command_runs():
    """`ssmr sim ...` must work where rclpy is not installed: building the parser and running
    an offline command import no rclpy."""
    code = (
        "import sys\n"
        "from ssmr_control.cli.main import build_parser, main\n"
        "build_parser()\n"
        "rc = main(['sim', 'posture', '--start', '1', '0', '0', '--t-max', '1', '--json'])\n"
        "bad = [m for m in sys.modules if m == 'rclpy' or m.startswith('rclpy.')]\n"
        "print(bad, file=sys.stderr); sys.exit(1 if bad or rc else 0)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr[-2000:]


def test_core_modules_do_not_mention_rclpy():
    from pathlib import Path

    import ssmr_control.core as core

    for f in Path(core.__file__).parent.glob("*.py"):
        assert "rclpy" not in f.read_text().replace("no rclpy", ""), f


def test_robust_reaches_origin_from_table2_case4():
    s = PostureSummary.of(simulate_posture(make_law("robust"), Pose(2.0, 1.0, 0.0)))
    assert s.converged and s.sigma_ss < 1e-3
