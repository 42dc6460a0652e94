"""Crash and resume over real DDS: a controller SIGKILLed after way-point k of a paper mission
and restarted with the same parameters completes the mission without heading back; one
stopped cleanly (SIGINT, SIGTERM) records that, and the same command then waits until asked
(``~/resume`` continues at the saved way-point); after the mission's end or ``~/stop`` it waits
for ``~/start``. A corrupt, foreign or missing state file gives a fresh start (with a warning
for the first two) and never a crash; two controllers in two namespaces keep two files."""

from __future__ import annotations

import json
import math
from pathlib import Path
import signal
import time
from typing import Any

from conftest import MISSIONS
from nav_msgs.msg import Odometry
import pytest
from std_srvs.srv import Trigger

from ssmr_control.control.progress import (
    Outcome,
    Progress,
    default_state_path,
    load_progress,
    mission_hash,
    write_progress,
)
from ssmr_control.core.transforms import Pose
from ssmr_control.io.mission import load_mission

from rosutil import (
    BEST_EFFORT,
    CmdWatch,
    Harness,
    OdomSource,
    StatusWatch,
    close_and_stop,
    qos,
    start_node,
    stop_node,
    write_mission,
)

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


@pytest.mark.slow
def test_sigint_then_the_same_command_waits_until_resume_is_called(tmp_path):
    """An operator's Ctrl-C two way-points into a 40 m line of way-points (lock-step: the
    mission runs on for some 200 s of simulated time, several seconds of wall time even at 30x
    real time, so the signal comes while it runs; a 12 m line ended first on a quiet machine): the file says so, and the same command line then publishes no motion (the
    robot, carried back to the start, stays there) until ``~/resume``, which continues at the
    saved way-point."""
    mission_file = write_mission(tmp_path / "line.yaml",
                                 [(float(i), 0.0, 0.0) for i in range(1, 41)], name="line")
    m = load_mission(mission_file)
    k = 2
    state = tmp_path / "progress.json"
    s = m.start_pose()
    robot = start_node("fake_robot", [f"initial_pose:=[{s.x!r},{s.y!r},{s.theta!r}]",
                                      "lockstep:=true"], tmp_path / "fake_robot.log")
    params = [f"mission_file:={mission_file}", f"state_file:={state}", "use_sim_time:=true"]
    ctl = start_node("controller", params, tmp_path / "controller1.log")
    ctl2 = None
    h = Harness("test_resume_sigint")
    try:
        st, cmd, odom = StatusWatch(h), CmdWatch(h), OdomLog(h)
        assert h.spin_until(lambda: st.last.get("index", 0) >= k, 90.0), (
            st.last, (tmp_path / "controller1.log").read_text())
        assert stop_node(ctl) == 0   # SIGINT: a clean end
        ctl = None
        saved = json.loads(state.read_text())
        assert (saved["state"], saved["end"]) == ("running", "SIGINT") and saved["index"] >= k
        verdict = load_progress(state, mission_hash(m.waypoints, m.tolerance, m.goal_tolerance),
                                len(m.waypoints))
        assert verdict.outcome is Outcome.HALTED
        # carried back to the start (samples from before the reset may still be in flight)
        assert h.call(Trigger, "/fake_robot/reset", Trigger.Request()).success
        assert h.spin_until(lambda: bool(odom.samples) and abs(odom.samples[-1][1] - s.x) < 1e-9
                            and abs(odom.samples[-1][2] - s.y) < 1e-9, 10.0)
        h.spin_for(0.3)
        t_restart = time.monotonic()
        ctl2 = start_node("controller", params, tmp_path / "controller2.log")
        assert h.spin_until(lambda: any(x.get("state") == "paused" for x in
                                        st.since(t_restart)), 30.0), st.last
        h.spin_for(3.0)
        moving = [c for c in cmd.since(t_restart) if c[1] != 0.0 or c[2] != 0.0]
        assert not moving, moving[:5]
        waiting = st.last
        assert waiting["state"] == "paused" and waiting["index"] == saved["index"], waiting
        assert "stopped cleanly" in waiting["reason"]
        xs = [x for _, x, _ in odom.since(t_restart)]
        assert max(xs) - min(xs) < 1e-6  # the robot did not move
        t_resume = time.monotonic()
        ok = h.call(Trigger, "/controller/resume", Trigger.Request())
        assert ok.success, ok.message
        assert h.spin_until(lambda: any(abs(c[1]) > 0.01 for c in cmd.since(t_resume)), 10.0)
        after = st.since(t_resume)
        assert after and all(x["index"] >= saved["index"] for x in after)
    finally:
        close_and_stop(h, ctl, ctl2, robot)
    log2 = (tmp_path / "controller2.log").read_text()
    assert "stopped cleanly (SIGINT)" in log2, log2


MISSION3 = [(1.0, 0.0, 0.0), (2.0, 0.0, 0.0), (3.0, 0.0, 0.0)]


def _run_three(
    tmp_path: Path, params: list[str], settle: float = 0.3, *, moves: bool = True,
    sig: int = signal.SIGINT,
) -> tuple[dict[str, Any], str]:
    """A controller with a 3-way-point mission and ``params`` (stall and progress checks off:
    the test's odometry stays put), until it runs and commands motion (``moves``; else until
    its status names the mission, and then no command of motion may come); its first status
    and its log after ``settle`` [s] more and a stop by ``sig``."""
    mission = write_mission(tmp_path / "three.yaml", MISSION3, name="three")
    log = tmp_path / "controller.log"
    params = [f"mission_file:={mission}", *params, "stall_timeout:=0.0", "progress_timeout:=0.0"]
    ctl = start_node("controller", params, log)
    h = Harness("test_state_file")
    try:
        st, cmd = StatusWatch(h), CmdWatch(h)
        OdomSource(h, (0.0, 0.0, 0.0))
        if moves:
            assert h.spin_until(
                lambda: (
                    st.last.get("state") == "running"
                    and any(abs(v) > 0.01 for _, v, _ in cmd.samples)
                ),
                20.0,
            ), log.read_text()
        else:
            assert h.spin_until(lambda: st.last.get("mission") == "three", 20.0), log.read_text()
        first = next(s for s in st.history if s.get("mission") == "three")
        h.spin_for(settle)
        if not moves:
            assert not [c for c in cmd.samples if c[1] != 0.0 or c[2] != 0.0], cmd.samples[:5]
    finally:
        h.close()
        assert stop_node(ctl, sig) == 0, log.read_text()  # it never crashed on the file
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


@pytest.mark.parametrize("end", ["SIGINT", "SIGTERM", "shutdown"])
def test_after_a_clean_stop_the_saved_way_point_waits_for_resume(tmp_path, end):
    rec = Progress(_hash3(), 2, 3, "running", "three", end=end)
    state = tmp_path / "progress.json"
    state.write_bytes(rec.to_json().encode())
    first, log = _run_three(tmp_path, [f"state_file:={state}"], settle=1.0, moves=False)
    assert (first["state"], first["index"]) == ("paused", 2), first
    assert f"was stopped cleanly ({end}) at way-point 2 of 3" in log


@pytest.mark.parametrize("state_name", ["succeeded", "failed", "stopped"])
def test_after_the_mission_ended_or_a_stop_the_same_mission_waits_for_start(tmp_path,
                                                                            state_name):
    rec = Progress(_hash3(), 0 if state_name == "stopped" else 2, 3, state_name, "three",
                   end="stop" if state_name == "stopped" else "")
    state = tmp_path / "progress.json"
    state.write_bytes(rec.to_json().encode())
    first, log = _run_three(tmp_path, [f"state_file:={state}"], settle=1.0, moves=False)
    assert (first["state"], first["index"]) == ("idle", 0), first
    assert "waiting for ~/start" in first["reason"] and "had ended" in log


def test_sigterm_and_stop_are_recorded_as_clean_ends(tmp_path):
    state = tmp_path / "progress.json"
    _run_three(tmp_path, [f"state_file:={state}"], sig=signal.SIGTERM)
    rec = json.loads(state.read_text())
    assert (rec["state"], rec["end"], rec["mission"]) == ("running", "SIGTERM", "three")
    # ~/stop: recorded as stopped (a restart waits for ~/start)
    mission = write_mission(tmp_path / "three.yaml", MISSION3, name="three")
    log = tmp_path / "controller_stop.log"
    ctl = start_node("controller", [f"mission_file:={mission}", f"state_file:={state}",
                                    "stall_timeout:=0.0"], log)
    h = Harness("test_state_stop")
    try:
        st = StatusWatch(h)
        OdomSource(h, (0.0, 0.0, 0.0))
        assert h.spin_until(lambda: st.last.get("state") == "paused", 20.0), log.read_text()
        assert h.call(Trigger, "/controller/stop", Trigger.Request()).success
        assert h.spin_until(lambda: st.last.get("state") == "idle", 5.0)
    finally:
        assert close_and_stop(h, ctl) == [0], log.read_text()
    rec = json.loads(state.read_text())
    assert (rec["state"], rec["end"]) == ("stopped", "stop"), rec


def test_two_controllers_in_two_namespaces_keep_two_state_files(tmp_path, monkeypatch):
    """The default state file names the namespace and the node (and the domain)."""
    import os

    home = tmp_path / "ros_home"
    monkeypatch.setenv("ROS_HOME", str(home))
    mission = write_mission(tmp_path / "three.yaml", MISSION3, name="three")
    procs = []
    h = Harness("test_two_state_files")
    try:
        watches = {}
        for ns in ("/tb3_0", "/tb3_1"):
            procs.append(start_node("controller", [f"mission_file:={mission}",
                                                   "stall_timeout:=0.0"],
                                    tmp_path / f"controller{ns.replace('/', '_')}.log",
                                    ros_args=["-r", f"__ns:={ns}"]))
            watches[ns] = StatusWatch(h, f"{ns}/controller/status")
            OdomSource(h, (0.0, 0.0, 0.0), topic=f"{ns}/odom")
        assert h.spin_until(lambda: all(w.last.get("state") == "running"
                                        for w in watches.values()), 30.0)
    finally:
        assert close_and_stop(h, *procs) == [0, 0]
    domain = int(os.environ.get("ROS_DOMAIN_ID", "0"))
    files = {ns: default_state_path(f"{ns}/controller", {"ROS_HOME": str(home)}, domain)
             for ns in ("/tb3_0", "/tb3_1")}
    assert files["/tb3_0"] != files["/tb3_1"]
    for f in files.values():
        rec = json.loads(f.read_text())
        assert (rec["mission"], rec["end"]) == ("three", "SIGINT"), rec
    assert sorted(p.name for p in files["/tb3_0"].parent.iterdir()) == [
        "tb3_0.controller.progress.json", "tb3_1.controller.progress.json"]
