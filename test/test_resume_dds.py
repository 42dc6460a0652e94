"""Crash and resume over real DDS: a controller SIGKILLed after way-point k of a paper mission
and restarted with the same parameters completes the mission without heading back; a
corrupt, foreign or missing state file gives a fresh start (with a warning for the first two)
and never a crash."""

from __future__ import annotations

import json
import math
import signal
import time
from pathlib import Path
from typing import Any

import pytest
from nav_msgs.msg import Odometry

from conftest import MISSIONS
from rosutil import (
    BEST_EFFORT,
    CmdWatch,
    Harness,
    OdomSource,
    StatusWatch,
    close_and_stop,
    qos,
    start_node,
    write_mission,
)
from ssmr_control.control.progress import Progress, load_progress, mission_hash, write_progress
from ssmr_control.core.transforms import Pose
from ssmr_control.io.mission import load_mission

pytestmark = pytest.mark.dds

C = "/controller"


class OdomLog:
    """The fake robot's odometry positions with receipt times."""

    def __init__(self, h: Harness) -> None:
        self.samples: list[tuple[float, float, float]] = []
        h.node.create_subscription(Odometry, "/odom", self._on, qos(BEST_EFFORT))

    def _on(self, m: Odometry) -> None:
        p = m.pose.pose.position
        self.samples.append((time.monotonic(), p.x, p.y))

    def since(self, t: float) -> list[tuple[float, float, float]]:
        return [s for s in self.samples if s[0] >= t]


@pytest.mark.slow
def test_sigkill_after_waypoint_k_then_restart_completes_without_heading_back(tmp_path):
    mission_file = MISSIONS / "paper_case2.yaml"
    m = load_mission(mission_file)
    k = 5  # kill once way-point k is the target
    state = tmp_path / "progress.json"
    s = m.start
    robot = start_node(
        "fake_robot", [f"initial_pose:=[{s.x!r},{s.y!r},{s.theta!r}]"], tmp_path / "fake_robot.log"
    )
    params = [f"mission_file:={mission_file}", f"state_file:={state}"]
    ctl = start_node("controller", params, tmp_path / "controller1.log")
    ctl2 = None
    h = Harness("test_resume")
    try:
        st, odom = StatusWatch(h), OdomLog(h)
        assert h.spin_until(lambda: st.last.get("index", 0) >= k, 90.0), (
            st.last,
            (tmp_path / "controller1.log").read_text(),
        )
        ctl.send_signal(signal.SIGKILL)
        ctl.wait(10)
        t_kill = time.monotonic()
        saved = load_progress(
            state, mission_hash(m.waypoints, m.tolerance, m.goal_tolerance), len(m.waypoints)
        )
        assert saved.outcome.value == "resume" and saved.index >= k, saved.reason
        h.spin_for(1.5)  # the robot's cmd_timeout stops it
        x_restart = odom.samples[-1][1]
        t_restart = time.monotonic()
        ctl2 = start_node("controller", params, tmp_path / "controller2.log")
        assert h.spin_until(
            lambda: any(x.get("state") == "succeeded" for x in st.since(t_kill)), 120.0
        ), (st.last, (tmp_path / "controller2.log").read_text())
        after = st.since(t_kill)
        # The restarted controller's target never goes back before the saved way-point ...
        assert after and all(x["index"] >= saved.index for x in after), [x["index"] for x in after]
        # ... nor does the robot (the path runs in +x: a fresh start would drive back to x = 0).
        xs = [x for _, x, _ in odom.since(t_restart)]
        assert min(xs) >= x_restart - 0.05, (min(xs), x_restart)
        final = odom.samples[-1]
        goal = m.waypoints[-1]
        assert math.hypot(final[1] - goal.x, final[2] - goal.y) < 0.02
    finally:
        close_and_stop(h, ctl2, robot)
    log2 = (tmp_path / "controller2.log").read_text()
    assert f"resuming mission paper_case2 at way-point {saved.index}" in log2
    assert json.loads(state.read_text())["state"] == "succeeded"


MISSION3 = [(1.0, 0.0, 0.0), (2.0, 0.0, 0.0), (3.0, 0.0, 0.0)]


def _run_three(
    tmp_path: Path, params: list[str], settle: float = 0.3
) -> tuple[dict[str, Any], str]:
    """A controller with a 3-way-point mission and ``params`` (stall check off: the test's
    odometry stays put), until it runs and commands motion; its first status and its log
    after ``settle`` [s] more and a clean stop."""
    mission = write_mission(tmp_path / "three.yaml", MISSION3, name="three")
    log = tmp_path / "controller.log"
    params = [f"mission_file:={mission}", *params, "stall_timeout:=0.0"]
    ctl = start_node("controller", params, log)
    h = Harness("test_state_file")
    try:
        st, cmd = StatusWatch(h), CmdWatch(h)
        OdomSource(h, (0.0, 0.0, 0.0))
        assert h.spin_until(
            lambda: (
                st.last.get("state") == "running" and any(abs(v) > 0.01 for _, v, _ in cmd.samples)
            ),
            20.0,
        ), log.read_text()
        first = next(s for s in st.history if s.get("mission") == "three")
        h.spin_for(settle)
    finally:
        assert close_and_stop(h, ctl) == [0], log.read_text()  # it never crashed on the file
    return first, log.read_text()


def _run_with_state_file(tmp_path: Path, content: bytes | None) -> tuple[dict[str, Any], str]:
    """:func:`_run_three` with the given state file (none if ``content`` is None)."""
    state = tmp_path / "progress.json"
    if content is not None:
        state.write_bytes(content)
    return _run_three(tmp_path, [f"state_file:={state}"])


def _hash3() -> str:
    return mission_hash([Pose(*w) for w in MISSION3], 0.1, 1e-3)


def test_a_saved_index_of_the_same_mission_is_resumed(tmp_path):
    rec = Progress(_hash3(), 2, 3, "running", "three")
    first, log = _run_with_state_file(tmp_path, rec.to_json().encode())
    assert first["index"] == 2
    assert "resuming mission three at way-point 2 of 3 (running)" in log


@pytest.mark.parametrize(
    "kind, needle, warn",
    [
        ("corrupt", "is corrupt", True),
        ("foreign", "belongs to another mission", True),
        ("missing", "no state file", False),
    ],
)
def test_a_bad_state_file_gives_a_fresh_start(tmp_path, kind, needle, warn):
    if kind == "corrupt":
        content: bytes | None = (
            b'{"format": "ssmr_control.progress", "version": 1, "index": 2, "tot'
        )
    elif kind == "foreign":
        content = (
            Progress(mission_hash([], 0.1, 1e-3), 2, 3, "running", "other").to_json().encode()
        )
    else:
        content = None
    first, log = _run_with_state_file(tmp_path, content)
    assert first["index"] == 0 and first["state"] == "running"
    line = next((ln for ln in log.splitlines() if needle in ln), None)
    assert line is not None, log
    assert line.startswith("[WARN]") == warn, line
    # the next write replaces the bad file with this mission's progress
    rec = json.loads((tmp_path / "progress.json").read_text())
    assert rec["mission_hash"] == _hash3() and rec["index"] == 0


def test_an_unwritable_state_file_is_an_error_and_the_mission_goes_on(tmp_path):
    blocker = tmp_path / "not_a_dir"
    blocker.write_text("x")
    _, log = _run_three(tmp_path, [f"state_file:={blocker / 'p.json'}"], settle=0.0)
    assert "[ERROR]" in log and "cannot write the state file" in log


def test_resume_false_neither_reads_nor_writes(tmp_path):
    state = tmp_path / "progress.json"
    write_progress(state, Progress(_hash3(), 2, 3, "running", "three"))
    before = state.read_bytes()
    first, _ = _run_three(tmp_path, [f"state_file:={state}", "resume:=false"], settle=0.5)
    assert first["index"] == 0
    assert state.read_bytes() == before
