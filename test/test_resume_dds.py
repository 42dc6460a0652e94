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
from std_msgs.msg import String

from conftest import MISSIONS
from rosutil import (
    BEST_EFFORT,
    LATCHED,
    CmdWatch,
    Harness,
    OdomSource,
    qos,
    start_node,
    stop_node,
    write_mission,
)
from ssmr_control.control.progress import Progress, load_progress, mission_hash, write_progress
from ssmr_control.core.transforms import Pose
from ssmr_control.io.mission import load_mission

pytestmark = pytest.mark.dds

C = "/controller"


class Status:
    """Every status (JSON) with the receipt time, per controller incarnation."""

    def __init__(self, h: Harness) -> None:
        self.history: list[tuple[float, dict[str, Any]]] = []
        h.node.create_subscription(
            String,
            f"{C}/status",
            lambda m: self.history.append((time.monotonic(), json.loads(m.data))),
            qos(LATCHED),
        )

    @property
    def last(self) -> dict[str, Any]:
        return self.history[-1][1] if self.history else {}

    def since(self, t: float) -> list[dict[str, Any]]:
        return [s for tt, s in self.history if tt >= t]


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
        st, odom = Status(h), OdomLog(h)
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
        h.close()
        for p in (ctl2, robot):
            if p is not None:
                stop_node(p)
    log2 = (tmp_path / "controller2.log").read_text()
    assert f"resuming mission paper_case2 at way-point {saved.index}" in log2
    assert json.loads(state.read_text())["state"] == "succeeded"


MISSION3 = [(1.0, 0.0, 0.0), (2.0, 0.0, 0.0), (3.0, 0.0, 0.0)]


def _run_with_state_file(tmp_path: Path, content: bytes | None) -> tuple[dict[str, Any], str]:
    """A controller with a 3-way-point mission and the given state file; the first status
    after start and the log. The test's odometry stays put (stall check off)."""
    mission = write_mission(tmp_path / "three.yaml", MISSION3, name="three")
    state = tmp_path / "progress.json"
    if content is not None:
        state.write_bytes(content)
    log = tmp_path / "controller.log"
    ctl = start_node(
        "controller",
        [f"mission_file:={mission}", f"state_file:={state}", "stall_timeout:=0.0"],
        log,
    )
    h = Harness("test_state_file")
    try:
        st = Status(h)
        cmd = CmdWatch(h)
        OdomSource(h, (0.0, 0.0, 0.0))
        assert h.spin_until(
            lambda: (
                st.last.get("state") == "running" and any(abs(v) > 0.01 for _, v, _ in cmd.samples)
            ),
            20.0,
        ), log.read_text()
        first = next(s for _, s in st.history if s.get("mission") == "three")
        h.spin_for(0.3)
    finally:
        h.close()
        assert stop_node(ctl) == 0, log.read_text()  # it never crashed on the file
    return first, log.read_text()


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
    mission = write_mission(tmp_path / "three.yaml", MISSION3, name="three")
    log = tmp_path / "controller.log"
    ctl = start_node(
        "controller",
        [f"mission_file:={mission}", f"state_file:={blocker / 'p.json'}", "stall_timeout:=0.0"],
        log,
    )
    h = Harness("test_state_unwritable")
    try:
        st, cmd = Status(h), CmdWatch(h)
        OdomSource(h, (0.0, 0.0, 0.0))
        assert h.spin_until(
            lambda: (
                st.last.get("state") == "running" and any(abs(v) > 0.01 for _, v, _ in cmd.samples)
            ),
            20.0,
        ), log.read_text()
    finally:
        h.close()
        assert stop_node(ctl) == 0
    assert "[ERROR]" in log.read_text() and "cannot write the state file" in log.read_text()


def test_resume_false_neither_reads_nor_writes(tmp_path):
    state = tmp_path / "progress.json"
    write_progress(state, Progress(_hash3(), 2, 3, "running", "three"))
    before = state.read_bytes()
    mission = write_mission(tmp_path / "three.yaml", MISSION3, name="three")
    log = tmp_path / "controller.log"
    ctl = start_node(
        "controller",
        [
            f"mission_file:={mission}",
            f"state_file:={state}",
            "resume:=false",
            "stall_timeout:=0.0",
        ],
        log,
    )
    h = Harness("test_resume_off")
    try:
        st = Status(h)
        OdomSource(h, (0.0, 0.0, 0.0))
        assert h.spin_until(lambda: st.last.get("state") == "running", 20.0), log.read_text()
        assert st.last["index"] == 0
        h.spin_for(0.5)
    finally:
        h.close()
        assert stop_node(ctl) == 0
    assert state.read_bytes() == before
