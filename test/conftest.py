"""Test-wide setup.

DDS must stay on loopback on this machine: every process that may touch rclpy runs with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and its own ``ROS_DOMAIN_ID``. We set both here,
before anything imports rclpy, and child processes inherit them.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
# The suite picks its own domain (61-101, a range kept free of manual runs; 101 is the top safe
# id on Linux), whatever the caller exported, unless SSMR_TEST_DOMAIN_ID says otherwise.
os.environ["ROS_DOMAIN_ID"] = os.environ.get("SSMR_TEST_DOMAIN_ID", str(61 + os.getpid() % 41))
os.environ.setdefault("MPLBACKEND", "Agg")

REPO = Path(__file__).resolve().parents[1]
MISSIONS = REPO / "config" / "missions"

if str(REPO) not in sys.path:  # the package is installed editable; this is only a fallback
    sys.path.insert(0, str(REPO))
