"""Smoke: the core imports without ROS and runs one paper case."""

import sys

from ssmr_control.core import Pose, PostureSummary, make_law, simulate_posture


def test_core_has_no_ros_imports():
    import ssmr_control.core  # noqa: F401

    assert not any(m == "rclpy" or m.startswith("rclpy.") for m in sys.modules)


def test_robust_reaches_origin_from_table2_case4():
    s = PostureSummary.of(simulate_posture(make_law("robust"), Pose(2.0, 1.0, 0.0)))
    assert s.converged and s.sigma_ss < 1e-3
