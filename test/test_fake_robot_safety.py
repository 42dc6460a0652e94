"""The fake robot's command timeout, at its edges, and its exit on SIGTERM.

In lock-step (``lockstep:=true``) the fake robot owns the clock and stamps each sample with
its plant time, so the stop is checked by stamps: a command taken at plant time ``t_c``
moves the robot in the steps up to ``t_c + cmd_timeout`` and in none after. With a short
``lockstep_wait`` the robot steps on its own when nobody answers, so simulated time goes on
after the one command the test sends.

The plant alone (no DDS) is checked for ``cmd_timeout <= 0`` too: the parameter's range
refuses a negative value, the plant treats it as "never".
"""

from __future__ import annotations

import math
from pathlib import Path
import re
import signal
import time
from typing import Any

import pytest

from ssmr_control.sim.plant import SkidSteerPlant

V = 0.1  # the one command [m/s]
DT_NS = 50_000_000  # lockstep_dt [ns]


def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


class LockstepRobot:
    """A lock-step fake robot and what it publishes, every sample kept."""

    def __init__(self, tmp: Path, cmd_timeout: float, wait: float = 0.02) -> None:
        from geometry_msgs.msg import TwistStamped
        from nav_msgs.msg import Odometry
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        from rosutil import RELIABLE, Harness, qos, start_node

        self.log = tmp / "fake_robot.log"
        self.proc = start_node(
            "fake_robot",
            [
                "lockstep:=true",
                "lockstep_dt:=0.05",
                f"lockstep_wait:={wait}",
                f"cmd_timeout:={cmd_timeout}",
            ],
            self.log,
        )
        self.h = Harness("test_fake_robot_timeout")
        self.odom: list[tuple[int, float, float]] = []  # (stamp [ns], x [m], v [m/s])
        self.arrived: list[float] = []  # wall time each of them arrived [s]
        keep_all = QoSProfile(
            history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE
        )
        self.h.node.create_subscription(Odometry, "odom", self._on_odom, keep_all)
        self.pub = self.h.node.create_publisher(TwistStamped, "cmd_vel", qos(RELIABLE))
        self._msg = TwistStamped
        ok = self.h.spin_until(
            lambda: bool(self.odom) and self.pub.get_subscription_count() > 0, 20.0
        )
        assert ok, self.log.read_text()

    def _on_odom(self, m: Any) -> None:
        self.odom.append((_stamp_ns(m.header.stamp), m.pose.pose.position.x, m.twist.twist.linear.x))
        self.arrived.append(time.monotonic())

    def command(self, v: float, steps_behind: int = 0) -> None:
        """Answer the last sample (or one ``steps_behind`` steps before it) with speed ``v``."""
        m = self._msg()
        stamp = self.odom[-1][0] - steps_behind * DT_NS
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        m.twist.linear.x = v
        self.pub.publish(m)

    def run_until(self, t_ns: int) -> None:
        assert self.h.spin_until(lambda: bool(self.odom) and self.odom[-1][0] >= t_ns, 30.0), (
            self.log.read_text()
        )

    def close(self) -> int:
        from rosutil import stop_node

        self.h.close()
        return stop_node(self.proc)


def _moving(odom: list[tuple[int, float, float]]) -> list[tuple[int, float, float]]:
    return [o for o in odom if o[2] != 0.0]


@pytest.mark.dds
def test_lockstep_stop_is_at_the_last_command_plus_the_timeout_by_stamps(tmp_path: Path) -> None:
    timeout = 0.5
    r = LockstepRobot(tmp_path, timeout)
    try:
        r.command(V)
        assert r.h.spin_until(lambda: bool(_moving(r.odom)), 10.0), r.log.read_text()
        first = _moving(r.odom)[0][0]  # the step after the command: t_c + one step
        t_c = first - DT_NS
        r.run_until(t_c + 2_000_000_000)
        moving = _moving(r.odom)
        # moving in every step up to t_c + timeout, in none after
        assert [o[0] for o in moving] == list(range(first, t_c + int(timeout * 1e9) + 1, DT_NS))
        assert all(o[2] == pytest.approx(V) for o in moving)
        x0 = next(o[1] for o in r.odom if o[0] == t_c)
        stopped = [o for o in r.odom if o[0] > t_c + int(timeout * 1e9)]
        assert len(stopped) >= 20 and all(o[2] == 0.0 for o in stopped)
        # travel: V for the timeout (to one integration step of 1 ms), then nothing
        assert stopped[0][1] - x0 == pytest.approx(V * timeout, abs=V * 1e-3 + 1e-9)
        assert all(o[1] == stopped[0][1] for o in stopped)
    finally:
        assert r.close() == 0


@pytest.mark.dds
def test_a_late_answer_that_commands_motion_makes_the_lockstep_robot_wait(tmp_path: Path) -> None:
    """A command stamped for a step already taken without it (a controller slower than
    ``lockstep_wait``) still shows a running controller: the robot then waits up to
    ``lockstep_patience`` (2 s) for the answer to its current step instead of stepping on
    every ``lockstep_wait`` (20 ms here), so a loaded machine cannot keep every answer one
    step late."""
    r = LockstepRobot(tmp_path, 10.0)
    try:
        assert r.h.spin_until(lambda: len(r.odom) >= 10, 10.0), r.log.read_text()
        r.command(V, steps_behind=1)  # one step behind the robot's plant time
        assert r.h.spin_until(lambda: bool(_moving(r.odom)), 10.0), r.log.read_text()
        k = next(i for i, o in enumerate(r.odom) if o[2] != 0.0)
        # it waited for an answer (about 2 s), not 20 ms as for an idle controller
        assert r.arrived[k] - r.arrived[k - 1] > 1.0, r.arrived[k - 3:k + 1]
        # and it stepped on with the late command once the patience ran out
        assert r.odom[k][2] == pytest.approx(V)
    finally:
        assert r.close() == 0


@pytest.mark.dds
def test_lockstep_cmd_timeout_zero_never_stops(tmp_path: Path) -> None:
    r = LockstepRobot(tmp_path, 0.0)
    try:
        r.command(V)
        assert r.h.spin_until(lambda: bool(_moving(r.odom)), 10.0), r.log.read_text()
        t_c = _moving(r.odom)[0][0] - DT_NS
        r.run_until(t_c + 3_000_000_000)  # six times the default timeout
        x0 = next(o[1] for o in r.odom if o[0] == t_c)
        after = [o for o in r.odom if o[0] > t_c]
        assert len(after) >= 60 and all(o[2] == pytest.approx(V) for o in after)
        for s, x, _ in after:  # straight line at V: x = x0 + V (t - t_c)
            assert x - x0 == pytest.approx(V * (s - t_c) * 1e-9, abs=1e-9)
    finally:
        assert r.close() == 0


@pytest.mark.dds
def test_a_negative_cmd_timeout_is_refused_at_start_up(tmp_path: Path) -> None:
    from rosutil import start_node

    log = tmp_path / "fake_robot.log"
    proc = start_node("fake_robot", ["cmd_timeout:=-1.0"], log)
    assert proc.wait(30.0) != 0
    assert "cmd_timeout" in log.read_text()


@pytest.mark.parametrize("timeout", [0.0, -1.0])
def test_plant_with_timeout_at_or_below_zero_holds_the_command_forever(timeout: float) -> None:
    p = SkidSteerPlant(cmd_timeout=timeout, dt=1e-3)
    p.command(V, 0.0, 0.0)
    for t in (1.0, 10.0, 100.0):
        m = p.advance(t)
        assert (m.v, m.pose.x) == (pytest.approx(V), pytest.approx(V * t, abs=1e-9))


def test_plant_timeout_edge_is_inclusive() -> None:
    """A command is applied while ``t - t_cmd <= cmd_timeout``: the stop is after the edge."""
    p = SkidSteerPlant(cmd_timeout=0.5, dt=0.1)
    p.command(V, 0.0, 0.0)
    assert p.advance(0.5).pose.x == pytest.approx(V * 0.5, abs=1e-12)
    assert p.advance(0.6).pose.x == pytest.approx(
        V * 0.6, abs=1e-12
    )  # step from t = 0.5 still driven
    assert p.advance(2.0).pose.x == pytest.approx(V * 0.6, abs=1e-12)


@pytest.mark.dds
@pytest.mark.parametrize("lockstep", [False, True], ids=["wall", "lockstep"])
def test_sigterm_ends_the_fake_robot_cleanly(tmp_path: Path, lockstep: bool) -> None:
    from nav_msgs.msg import Odometry

    from rosutil import BEST_EFFORT, Harness, qos, start_node, stop_node

    log = tmp_path / "fake_robot.log"
    proc = start_node("fake_robot", [f"lockstep:={str(lockstep).lower()}"], log)
    h = Harness("test_fake_robot_sigterm")
    try:
        got: list[Any] = []
        h.node.create_subscription(Odometry, "odom", got.append, qos(BEST_EFFORT))
        assert h.spin_until(lambda: len(got) > 2, 20.0), log.read_text()  # it runs
        assert stop_node(proc, signal.SIGTERM) == 0  # within the grace, exit status 0
        assert "Traceback" not in log.read_text()
        assert not math.isnan(got[-1].pose.pose.position.x)
    finally:
        h.close()
        if proc.poll() is None:
            stop_node(proc)


@pytest.mark.dds
def test_a_sigkilled_controller_leaves_the_robot_stopped_one_timeout_after_its_last_command(
    tmp_path: Path,
) -> None:
    """No zero on the way out (SIGKILL): the robot's own command timeout stops it, at the
    last command's time plus cmd_timeout, by the stamps of lock-step. While the controller
    runs the robot waits for every answer (lockstep_patience while it drives), so each
    command is taken at the step it answers; once the controller is frozen, the robot steps
    on its own after that wait, and says at which step.
    """
    from geometry_msgs.msg import TwistStamped
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    from rosutil import StatusWatch, start_node, stop_node, write_mission

    timeout = 0.5
    r = LockstepRobot(tmp_path, timeout, wait=10.0)
    mission = write_mission(tmp_path / "far.yaml", [(5.0, 0.0, 0.0)], name="far")
    ctl = start_node(
        "controller",
        [f"mission_file:={mission}", "use_sim_time:=true", "resume:=false"],
        tmp_path / "controller.log",
    )
    try:
        cmds: list[tuple[int, float]] = []
        keep_all = QoSProfile(
            history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE
        )
        r.h.node.create_subscription(
            TwistStamped,
            "cmd_vel",
            lambda m: cmds.append((_stamp_ns(m.header.stamp), m.twist.linear.x)),
            keep_all,
        )
        st = StatusWatch(r.h)
        assert r.h.spin_until(
            lambda: st.last.get("state") == "running" and len(_moving(r.odom)) > 20, 60.0
        ), (tmp_path / "controller.log").read_text()
        # Frozen first, so that everything it sent is delivered (to the robot and to this
        # observer alike) before it dies; then killed.
        ctl.send_signal(signal.SIGSTOP)
        (res,) = r.h.set_params("/fake_robot", lockstep_wait=0.02)
        assert res.successful, res.reason
        frozen_at = r.odom[-1][0]
        r.run_until(frozen_at + 500_000_000)
        ctl.kill()
        ctl.wait(10.0)
        last_cmd = max(s for s, _ in cmds)
        assert [v for s, v in cmds if s == last_cmd][0] > 0.0  # it was driving: no zero came
        r.run_until(last_cmd + 1_500_000_000)
        # The robot names the first step it took unanswered (after lockstep_patience, since
        # the last answer drove). Its last command is the answer before: this observer's last
        # one, or one step either side when the controller froze between its writes to the
        # two readers (the copy it had not yet written died with the process; either reader
        # may be the one written first).
        found = re.search(r"no command for t = (\d+\.\d+) s", r.log.read_text())
        assert found, r.log.read_text()
        robot_last = round(float(found.group(1)) * 1e3) * 1_000_000 - DT_NS
        assert robot_last in (last_cmd - DT_NS, last_cmd, last_cmd + DT_NS), (robot_last, last_cmd)
        moving = [o for o in r.odom if o[0] > robot_last and o[2] != 0.0]
        stopped = [o for o in r.odom if o[0] > robot_last + int(timeout * 1e9)]
        # moving up to last command + timeout (the command of the last step holds), then not
        assert moving and moving[-1][0] == robot_last + int(timeout * 1e9)
        assert len(stopped) >= 15 and all(o[2] == 0.0 for o in stopped)
        assert all(o[1] == stopped[0][1] for o in stopped)
    finally:
        if ctl.poll() is None:
            stop_node(ctl)
        assert r.close() == 0
