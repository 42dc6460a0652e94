"""The progress check over real DDS: a robot that moves but never gets closer fails its mission.

The controller runs with ``use_sim_time:=true`` and its defaults (the progress check is on);
the test is the robot and the clock (:class:`simclock.SimDriver`). The robot ignores the
commands: it turns on the spot, or drives in a circle, so it moves (the no-motion check stays
quiet) but never comes closer to the way-point 3 m ahead. Within 30 s of simulated time the
mission must fail with a zero command, an ERROR on /diagnostics, the ``no_progress`` finding
(naming what did not improve) in ``~/status`` and in the log, and no command after it.
"""

from __future__ import annotations

import math
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import pytest
from simclock import DT_NS, SimDriver

from rosutil import Harness, StatusWatch, start_node, stop_node, write_mission

pytestmark = pytest.mark.dds

C = "/controller"
DT = DT_NS * 1e-9
#: The done-when bound: the mission fails within this much simulated time [s].
WITHIN = 30.0


@pytest.fixture(autouse=True)
def _single_threaded_executor(monkeypatch: pytest.MonkeyPatch) -> None:
    """One command per tick (the EventsExecutor may skip a sim-time timer tick; see
    test_controller_safety.py)."""
    monkeypatch.setenv("SSMR_EXECUTOR", "single")


def _run_robot(tmp_path: Path, v: float, w: float) -> None:
    """A robot that moves at ``(v, w)`` whatever it is told, from the origin facing +x, toward a
    way-point at (3, 0, 0); check the failure."""
    log = tmp_path / "controller.log"
    mission = write_mission(tmp_path / "far.yaml", [(3.0, 0.0, 0.0)], name="far")
    proc = start_node("controller", [f"mission_file:={mission}", "use_sim_time:=true"], log)
    h = Harness("test_progress_dds")
    try:
        st = StatusWatch(h)
        diag: list[DiagnosticStatus] = []
        h.node.create_subscription(
            DiagnosticArray, "/diagnostics",
            lambda a: diag.extend(s for s in a.status if s.hardware_id == C), 10)
        sim = SimDriver(h, log)
        sim.wait_connected()
        x = y = th = 0.0
        moving_from: float | None = None
        failed_at: float | None = None
        for _ in range(int((WITHIN + 5.0) / DT)):
            cmd = sim.tick((x, y, th))
            assert cmd is not None
            t = sim.now_ns * 1e-9
            if moving_from is None and (abs(cmd[0]) > 0.01 or abs(cmd[1]) > 0.05):
                moving_from = t
            x, y, th = x + v * math.cos(th) * DT, y + v * math.sin(th) * DT, th + w * DT
            if cmd == (0.0, 0.0) and moving_from is not None:
                if h.spin_until(lambda: st.last.get("state") == "failed", 2.0):
                    failed_at = t
                    break
        assert moving_from is not None and failed_at is not None, (st.last, sim.tail())
        assert failed_at - moving_from <= WITHIN, (failed_at - moving_from, st.last)
        # The command of the failing tick is the zero; nothing is commanded after it.
        n_cmds = len(sim.cmds)
        for _ in range(10):
            sim.tick((x, y, th), expect=False)
        h.spin_for(0.5)
        assert all(c[1:] == (0.0, 0.0) for c in sim.cmds[n_cmds - 1:]), sim.cmds[n_cmds - 1:]
        last = st.last
        found = {f["name"]: f for f in last["health"]}
        assert found["no_progress"]["level"] == "ERROR", last
        why = found["no_progress"]["reason"]
        assert "no progress" in why and "position error" in why and "heading error" in why
        assert "way-point 0 of 1 (3.000, 0.000, 0.000)" in why
        assert last["reason"] == why
        assert h.spin_until(lambda: any(d.level == DiagnosticStatus.ERROR and "no progress"
                                        in d.message for d in diag), 5.0), diag[-1:]
    finally:
        h.close()
        code = stop_node(proc)
    text = log.read_text()
    assert code == 0, text
    assert any(line.startswith("[ERROR]") and "[no_progress]" in line
               for line in text.splitlines()), text


def test_a_robot_that_turns_on_the_spot_instead_of_driving_fails_the_mission(tmp_path):
    _run_robot(tmp_path, 0.0, 1.0)


def test_a_robot_that_drives_in_circles_fails_the_mission(tmp_path):
    _run_robot(tmp_path, 0.1, 0.5)
