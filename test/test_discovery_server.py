"""``ssmr bringup`` with a Fast DDS discovery server (``ssmr discovery-server``) on loopback.

A discovery-server client learns only about the endpoints it matches, so readiness must not
need the full graph. ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and the suite's own domain
stay set (conftest.py). Without a server there, bringup fails loudly, naming what is missing.
"""

from __future__ import annotations

import json
from pathlib import Path
import socket
import subprocess
import sys
import time

import pytest

from ssmr_control.orchestration.procs import start_child

from rosutil import MISSIONS, REPO

pytestmark = pytest.mark.dds

SSMR = [sys.executable, "-c",
        "import sys; from ssmr_control.cli.main import main; sys.exit(main())"]


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_bringup_completes_with_a_discovery_server(tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    port = _free_udp_port()
    server = start_child("discovery-server", [*SSMR, "discovery-server", "--port", str(port)],
                         tmp_path / "server.log")
    try:
        end = time.monotonic() + 20.0
        while "Server is running" not in server.log.read_text() and time.monotonic() < end:
            server.check("starting")
            time.sleep(0.1)
        assert f"127.0.0.1]:{port}" in server.log.read_text(), server.tail()
        monkeypatch.setenv("ROS_DISCOVERY_SERVER", f"127.0.0.1:{port}")
        p = subprocess.run([*SSMR, "bringup", "--mission", str(MISSIONS / "table2_case3.yaml"),
                            "--lockstep", "--json", "--timeout", "60"],
                           capture_output=True, text=True, timeout=120, cwd=REPO)
        assert p.returncode == 0, p.stderr
        m = json.loads(p.stdout)
        assert m["completed"] and m["reached"] == m["total"] == 1
    finally:
        server.stop()


_NOT_DISCOVERED = """
import sys
from pathlib import Path
from ssmr_control.io.mission import load_mission
from ssmr_control.orchestration.bringup import BringupError, BringupOptions, run_bringup
f = Path(sys.argv[1])
try:
    run_bringup(BringupOptions(f, load_mission(f), ready_timeout=3.0, log_dir=Path(sys.argv[2])))
except BringupError as exc:
    print(exc)
    sys.exit(0)
sys.exit(1)
"""


def test_a_node_not_discovered_is_named_with_the_likely_cause(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """No server at ROS_DISCOVERY_SERVER: nobody discovers anybody, and the error says so.

    In a child interpreter: Fast DDS reads ROS_DISCOVERY_SERVER once per process, so a
    participant made here with it set would make every later one in this process a client of
    that (absent) server.
    """
    monkeypatch.setenv("ROS_DISCOVERY_SERVER", f"127.0.0.1:{_free_udp_port()}")
    p = subprocess.run([sys.executable, "-c", _NOT_DISCOVERED,
                        str(MISSIONS / "table2_case3.yaml"), str(tmp_path)],
                       capture_output=True, text=True, timeout=120, cwd=REPO)
    assert p.returncode == 0, p.stdout + p.stderr
    msg = p.stdout
    assert "fake_robot (/fake_robot): no odometry on /odom" in msg
    assert "controller (/controller): no status on /controller/status" in msg
    assert "service /controller/start not available" in msg
    assert "ROS_DISCOVERY_SERVER=127.0.0.1:" in msg and "domain mismatch" in msg
