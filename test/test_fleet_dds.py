"""``ssmr fleet`` over DDS: ten robots in a bounded number of processes, no crosstalk, and the
discovery server.

Each robot of the ten drives its own short mission to a goal at its own bearing, so its
commands differ from every other robot's, and a command that reached another namespace's
fake robot would show in that robot's path. The paths are the odometry each fake robot
published (the hosts' taps), checked against each robot's expected path (the nodes' own
loop without DDS, :mod:`ssmr_control.control.closedloop`) and its own goal.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from ssmr_control.control.closedloop import node_configs, run_configs
from ssmr_control.orchestration.procs import start_child
from ssmr_lab.fleet.config import parse_fleet
from ssmr_lab.fleet.run import INTEGRATION_DT, FleetOptions, run_fleet

from rosutil import MISSIONS, REPO

pytestmark = pytest.mark.dds

SSMR = [
    sys.executable,
    "-c",
    "import sys; from ssmr_control.cli.main import main; sys.exit(main())",
]
N = 10
LEG = 0.4  # [m]


def _fan_fleet():
    """Robot k starts at (1.5 k, 0) heading 0 and drives to a goal LEG metres away at its own
    bearing b_k (-1 .. 1 rad, also the goal heading): every robot's commands differ.
    """
    robots = []
    for k in range(N):
        b = -1.0 + 2.0 * k / (N - 1)
        x0 = 1.5 * k
        robots.append(
            {
                "namespace": f"tb3_{k}",
                "mission": {
                    "name": f"fan_{k}",
                    "goal_tolerance": 0.01,
                    "start": {"x": x0, "y": 0.0, "theta": 0.0},
                    "waypoints": [
                        {"x": x0 + LEG * math.cos(b), "y": LEG * math.sin(b), "theta": b}
                    ],
                },
            }
        )
    return parse_fleet({"name": "fan", "robots": robots})


def _expected_path(robot) -> np.ndarray:
    """The robot's path in the nodes' own loop without DDS, with the fleet's parameters."""
    ctl, cfg = node_configs(
        {"law": "robust", "resume": False},
        {"initial_pose": list(robot.start), "integration_dt": INTEGRATION_DT},
    )
    true = run_configs(ctl, cfg, robot.mission).true
    return np.column_stack([true.x, true.y])


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.slow
def test_ten_robots_each_drive_their_own_mission_and_nothing_else(tmp_path: Path) -> None:
    fleet = _fan_fleet()
    res = run_fleet(FleetOptions(fleet, timeout=90.0, log_dir=tmp_path))
    assert len(res.cpu_s) == 3, res.cpu_s  # one controller host, one robot host, the observer
    summary = res.summary()
    assert summary["completed"] == N, summary["states"]
    goals = np.array(
        [[r.mission.waypoints[-1].x, r.mission.waypoints[-1].y] for r in fleet.robots]
    )
    for k, (robot, rr) in enumerate(zip(fleet.robots, res.robots)):
        assert rr.state == "succeeded", (rr.namespace, rr.metrics)
        odom = np.array([o[1:3] for o in rr.record.odom if o[0] >= rr.record.t_running()])
        assert len(odom) > 20, rr.namespace
        # each published position lies on this robot's own expected path ...
        ref = _expected_path(robot)
        off = np.min(np.linalg.norm(odom[:, None, :] - ref[None, :, :], axis=2), axis=1)
        assert off.max() < 0.02, (rr.namespace, float(off.max()))
        # ... and ends at its own goal, nearer to it than to any other robot's goal
        d = np.linalg.norm(goals - odom[-1], axis=1)
        assert d[k] < 0.02 and int(np.argmin(d)) == k, (rr.namespace, d)
        # its controller commanded it while it ran, answering its own odometry
        assert rr.record.cmd and rr.latency.size > 10
        assert rr.metrics["completed"] and rr.metrics["gamma_pos_max"] < 0.02


def test_a_fleet_completes_with_a_discovery_server(tmp_path: Path, monkeypatch) -> None:
    port = _free_udp_port()
    server = start_child(
        "discovery-server",
        [*SSMR, "discovery-server", "--port", str(port)],
        tmp_path / "server.log",
    )
    try:
        end = time.monotonic() + 20.0
        while "Server is running" not in server.log.read_text() and time.monotonic() < end:
            server.check("starting")
            time.sleep(0.1)
        monkeypatch.setenv("ROS_DISCOVERY_SERVER", f"127.0.0.1:{port}")
        p = subprocess.run(
            [
                *SSMR,
                "fleet",
                "--robots",
                "3",
                "--mission",
                str(MISSIONS / "table2_case3.yaml"),
                "--lockstep",
                "--json",
                "--timeout",
                "60",
                "--log-dir",
                str(tmp_path / "fleet"),
            ],
            capture_output=True,
            text=True,
            timeout=150,
            cwd=REPO,
        )
        assert p.returncode == 0, p.stderr[-3000:]
        s = json.loads(p.stdout)
        assert s["robots"] == s["completed"] == 3
        assert all(g is not None and g < 0.01 for g in s["gamma_pos_max"])
    finally:
        server.stop()


_NOT_DISCOVERED = """
import sys
from pathlib import Path
from ssmr_lab.fleet.config import parse_fleet
from ssmr_lab.fleet.run import FleetError, FleetOptions, run_fleet
fleet = parse_fleet({"robots": [{"namespace": f"tb3_{k}", "mission": sys.argv[1],
                                 "offset": {"x": 0.0, "y": 2.0 * k}} for k in range(2)]})
try:
    run_fleet(FleetOptions(fleet, ready_timeout=4.0, log_dir=Path(sys.argv[2])))
except FleetError as exc:
    print(exc)
    sys.exit(0)
sys.exit(1)
"""


def test_robots_not_discovered_are_named_with_the_likely_cause(
    tmp_path: Path, monkeypatch
) -> None:
    """No server at ROS_DISCOVERY_SERVER: nobody finds anybody, and the error says who and why.

    In a child interpreter: Fast DDS reads ROS_DISCOVERY_SERVER once per process, so a
    participant made here with it set would make every later one a client of that server.
    """
    monkeypatch.setenv("ROS_DISCOVERY_SERVER", f"127.0.0.1:{_free_udp_port()}")
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, "-c", _NOT_DISCOVERED,
                        str(MISSIONS / "table2_case3.yaml"), str(tmp_path)],
                       capture_output=True, text=True, timeout=120, cwd=REPO)
    assert p.returncode == 0, p.stdout + p.stderr
    msg = p.stdout
    assert time.monotonic() - t0 < 60.0
    assert "2 of 2 robot(s) not ready within 4 s" in msg
    assert "/tb3_0: fake_robot: no odometry on /tb3_0/odom" in msg
    assert "controller: service /tb3_1/controller/start not available" in msg
    assert "ROS_DISCOVERY_SERVER=127.0.0.1:" in msg and "domain mismatch" in msg
