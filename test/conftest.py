"""Test-wide setup.

DDS must stay on loopback on this machine: every process that may touch rclpy runs with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and its own ``ROS_DOMAIN_ID``. We set both here,
before anything imports rclpy, and child processes inherit them.
"""

from __future__ import annotations

import atexit
import os
import shutil
import sys
import tempfile
from pathlib import Path

import pytest

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
# The suite picks its own domain (61-101, a range kept free of manual runs; 101 is the top safe
# id on Linux), whatever the caller exported, unless SSMR_TEST_DOMAIN_ID says otherwise.
os.environ["ROS_DOMAIN_ID"] = os.environ.get("SSMR_TEST_DOMAIN_ID", str(61 + os.getpid() % 41))
os.environ.setdefault("MPLBACKEND", "Agg")
# The controller keeps its mission progress under ROS_HOME: the suite never reads or leaves one
# in the user's ~/.ros, and each test gets its own (the autouse fixture below), so a mission
# interrupted in one test is never resumed in another.
os.environ["ROS_HOME"] = tempfile.mkdtemp(prefix="ssmr_test_ros_home_")
atexit.register(shutil.rmtree, os.environ["ROS_HOME"], True)

REPO = Path(__file__).resolve().parents[1]
MISSIONS = REPO / "config" / "missions"

if str(REPO) not in sys.path:  # the package is installed editable; this is only a fallback
    sys.path.insert(0, str(REPO))


@pytest.fixture(autouse=True)
def _own_ros_home(tmp_path_factory: pytest.TempPathFactory,
                  monkeypatch: pytest.MonkeyPatch) -> None:
    """Each test's node children get a ROS_HOME of their own (mission progress files)."""
    monkeypatch.setenv("ROS_HOME", str(tmp_path_factory.mktemp("ros_home")))
