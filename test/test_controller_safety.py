"""Safety paths of the controller node over real DDS, on a clock the test publishes.

The controller runs with ``use_sim_time:=true``; the test is the robot and the clock
(:class:`simclock.SimDriver`): each tick it sends the samples of that tick, then
``/clock``, and reads the command for the tick from its stamp. So every timing assertion
is about ticks, never wall time.

The mission is one way-point at (3, 0, 0) and the odometry sits at the origin facing it:
the robust law then commands the speed limit straight ahead, ``(v_max, 0)`` (the target
is dead ahead: no bearing error, the rhombus lets the full v_max through at w = 0). Any
other command has a reason, which the tests name.

Staleness is measured by receipt on the controller's clock. The tests that time it send
odometry stamped far in the past (a robot whose clock is behind): such a sample is not
ahead of the clock, so every command is the control timer's, at its tick, and the command
of tick k shows that the controller's clock has reached k. A sample sent after it and
before ``/clock`` of tick k + 1 is taken at the clock of k or of k + 1 (two topics, either
order): the tests allow exactly those two ticks.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import pytest
from simclock import DT_NS, NAN_POSE, SimDriver
from std_msgs.msg import String

from ssmr_control.control.config import NODE_V_MAX
from ssmr_control.io.mission import load_mission, mission_from_text

from rosutil import (
    LATCHED,
    Harness,
    StatusWatch,
    close_and_stop,
    qos,
    start_node,
    stop_node,
    write_mission,
)

pytestmark = pytest.mark.dds

C = "/controller"
V_MAX = NODE_V_MAX  # the node's default wheel speed limit [m/s]
FAR = (3.0, 0.0, 0.0)
#: Odometry timeout of these tests: not a multiple of the tick, so no tick lies on it [s].
ODOM_TIMEOUT = 0.52
#: Stamps this far in the past: a robot whose clock is not synchronised [ns].
OLD = -100_000_000_000


@pytest.fixture(autouse=True)
def _single_threaded_executor(monkeypatch: pytest.MonkeyPatch) -> None:
    """The controllers here run the single-threaded executor. With rclpy's EventsExecutor (the
    nodes' default) a sim-time timer tick is sometimes never run: about one controller in
    ten, two or three ticks after the first /clock, misses the command of that tick (the
    next tick comes). The tests count commands per tick, so they would fail on it.
    """
    monkeypatch.setenv("SSMR_EXECUTOR", "single")


class Node:
    """One controller process with its driver, status watch and /diagnostics."""

    def __init__(
        self,
        tmp: Path,
        params: list[str],
        mission: list[tuple[float, float, float]] | None = None,
        name: str = "far",
    ) -> None:
        self.log = tmp / "controller.log"
        self.mission = write_mission(tmp / f"{name}.yaml", mission or [FAR], name=name)
        args = [
            f"mission_file:={self.mission}",
            "use_sim_time:=true",
            "stall_timeout:=0.0",
            f"odom_timeout:={ODOM_TIMEOUT}",
            *params,
        ]
        self.proc = start_node("controller", args, self.log)
        self.h = Harness("test_controller_safety")
        self.st = StatusWatch(self.h)
        self.diag: list[DiagnosticStatus] = []
        self.h.node.create_subscription(
            DiagnosticArray,
            "/diagnostics",
            lambda a: self.diag.extend(s for s in a.status if s.hardware_id == C),
            10,
        )
        self.sim = SimDriver(self.h, self.log)
        self.sim.wait_connected()
        assert self.h.spin_until(lambda: bool(self.st.history), 20.0), self.sim.tail()

    def close(self) -> int:
        self.h.close()
        return stop_node(self.proc)

    def status_where(self, pred: Any, timeout: float = 5.0) -> dict[str, Any]:
        """Wait (bounded) for a status that satisfies ``pred``; the first such."""

        def hit() -> dict[str, Any] | None:
            return next((s for s in self.st.history if pred(s)), None)

        assert self.h.spin_until(lambda: hit() is not None, timeout), (
            self.st.last,
            self.sim.tail(),
        )
        found = hit()
        assert found is not None
        return found


@pytest.fixture
def node_factory(tmp_path: Path):
    made: list[Node] = []

    def make(params: list[str] = (), **kw: Any) -> Node:
        n = Node(tmp_path, list(params), **kw)
        made.append(n)
        return n

    yield make
    for n in made:
        assert n.close() == 0, n.sim.tail()


def _ahead(v: float, w: float) -> bool:
    """The command toward the far way-point dead ahead: (v_max, 0)."""
    return v == pytest.approx(V_MAX, abs=1e-9) and w == 0.0


def _zero(v: float, w: float) -> bool:
    return v == 0.0 and w == 0.0


def _ahead_after_first(sim: SimDriver) -> bool:
    """The command of the second tick at the origin is ``(v_max, 0)``. The first tick's is not
    checked: its odometry sample may reach the controller before the controller has matched
    this driver's publisher (discovery is not symmetric), and is then lost; the tick is a zero.
    """
    sim.tick((0.0, 0.0, 0.0))
    return _ahead(*sim.tick((0.0, 0.0, 0.0)))


def _one_command_per_tick(sim: SimDriver) -> None:
    stamps = [s for s, _, _ in sim.cmds]
    assert len(stamps) == len(set(stamps)), "a tick was answered twice"
    assert all((s - sim.t0_ns) % DT_NS == 0 for s in stamps), "a command stamped off the ticks"


# -- inputs that never come, or come wrong -------------------------------------------------


def test_odometry_that_never_arrives_gives_zero_and_the_status_says_why(node_factory) -> None:
    n = node_factory()
    cmds = n.sim.run(30, pose=None)
    assert all(_zero(v, w) for v, w in cmds), cmds
    _one_command_per_tick(n.sim)
    st = n.st.last
    assert (st["state"], st["reason"]) == ("running", "waiting for odometry")
    # The same node moves as soon as odometry comes: the zero was for the missing odometry.
    assert _ahead(*n.sim.tick((0.0, 0.0, 0.0)))


def test_an_all_nan_stream_gives_exactly_zero_commands(node_factory) -> None:
    n = node_factory()
    cmds = n.sim.run(30, pose=NAN_POSE)
    assert all(_zero(v, w) for v, w in cmds), cmds
    # every sample was seen and dropped, none used
    n.h.spin_until(lambda: n.st.last["counters"]["odom_nonfinite"] >= 20, 5.0)
    n.sim.run(25, pose=NAN_POSE)  # the 1 s status refresh (simulated time) carries the counters
    assert n.st.last["counters"]["odom_nonfinite"] >= 30
    assert n.st.last["reason"] == "waiting for odometry"


def test_nan_after_valid_odometry_gives_zero_from_the_timeout_on(node_factory) -> None:
    n = node_factory()
    kw = dict(stamp_offset_ns=OLD)  # timer-answered: see the module docstring
    n.sim.tick((0.0, 0.0, 0.0), **kw)
    valid = n.sim.run(10, pose=(0.0, 0.0, 0.0), **kw)
    assert all(_ahead(v, w) for v, w in valid), valid
    k_last = n.sim.k  # the last valid sample, sent for this tick
    cmds = n.sim.run(30, pose=NAN_POSE)
    first_zero = next(i for i, c in enumerate(cmds) if _zero(*c)) + 1  # ticks after k_last
    # taken at the clock of its tick or of the one before; ODOM_TIMEOUT is 10.4 ticks
    assert first_zero in (10, 11), first_zero
    assert all(_ahead(*c) for c in cmds[: first_zero - 1]), cmds
    assert all(_zero(*c) for c in cmds[first_zero - 1 :]), "a non-zero command from NaN odometry"
    assert n.st.last["stale"] is True and n.st.last["state"] == "running"
    _one_command_per_tick(n.sim)
    assert k_last == 10


def test_odometry_with_old_stamps_is_used_staleness_is_by_receipt(node_factory) -> None:
    """A robot whose clock is 100 s behind: its odometry steers, and the stale rule uses the
    receipt time (the stamps alone would call every sample stale).
    """
    n = node_factory()
    # Not ahead of the clock, a sample is answered by the timer of the tick, which may run
    # before the sample is taken: the first tick may still be "waiting for odometry".
    n.sim.tick((0.0, 0.0, 0.0), stamp_offset_ns=OLD)
    cmds = n.sim.run(30, pose=(0.0, 0.0, 0.0), stamp_offset_ns=OLD)
    assert all(_ahead(v, w) for v, w in cmds), cmds
    assert n.st.last["stale"] is False and n.st.last["counters"]["time_backwards"] == 0
    k_last = n.sim.k
    gap = n.sim.run(15, pose=None)  # the stream stops: zero after the timeout, by receipt
    first_zero = next(i for i, c in enumerate(gap) if _zero(*c)) + 1
    # an old-stamped sample is not ahead of the clock: answered by the timer, received at its
    # own tick or the one after
    assert first_zero in (10, 11), first_zero
    assert all(_zero(*c) for c in gap[first_zero - 1 :])
    assert k_last == 30


# -- mission timeout ----------------------------------------------------------------------


def test_mission_timeout_fails_with_a_zero_and_an_error_on_diagnostics(node_factory) -> None:
    timeout = 0.52
    n = node_factory(["autostart:=false", f"mission_timeout:={timeout}"])
    for _ in range(2):  # the clock starts and odometry comes; idle: no command
        n.sim.tick((0.0, 0.0, 0.0), stamp_offset_ns=OLD, expect=False)
    r = n.h.trigger(f"{C}/start")
    assert r.success, r.message
    started = n.status_where(lambda s: s["reason"] == "started")
    t_start = started["t"]
    assert t_start == pytest.approx(n.sim.now_ns * 1e-9, abs=1e-6)  # the clock had reached it
    # Old stamps: every command is the timer's at its tick, so "now" is exactly the tick.
    # The timeout runs from the first control step, and the mission fails at the first tick
    # beyond it. That step is the timer's at the start's own tick when the clock's tick
    # reached the controller with the start request and the timer ran after it, or else at
    # the next tick: either way the first command stamped from the start on.
    ticks = []
    for _ in range(math.floor(timeout / (DT_NS * 1e-9)) + 3):
        c = n.sim.tick((0.0, 0.0, 0.0), stamp_offset_ns=OLD)
        ticks.append((n.sim.now_ns, c))
        if _zero(*c):
            break
    first = min(st for st, _, _ in n.sim.cmds if st >= round(t_start * 1e9) - 1000)
    assert first - round(t_start * 1e9) in (0, DT_NS), (first, t_start)
    fail_at = next(t for t in (n.sim.t_ns(k) for k in range(n.sim.k + 2)) if t - first > timeout * 1e9)
    assert [t for t, c in ticks if _zero(*c)] == [fail_at], (ticks, first)
    assert all(_ahead(*c) for _, c in ticks[:-1]), ticks
    failed = n.status_where(lambda s: s["state"] == "failed")
    assert failed["reason"] == f"mission_timeout {timeout:g} s exceeded"
    t_fail = n.sim.now_ns
    # /diagnostics comes once a second of simulated time: go on ticking until it does.
    for _ in range(30):
        n.sim.tick((0.0, 0.0, 0.0), stamp_offset_ns=OLD, expect=False)
        if n.h.spin_until(lambda: any(d.level == DiagnosticStatus.ERROR for d in n.diag), 0.2):
            break
    err = [d for d in n.diag if d.level == DiagnosticStatus.ERROR]
    assert err and "mission_timeout" in err[-1].message, [(d.level, d.message) for d in n.diag]
    assert {kv.key: kv.value for kv in err[-1].values}["state"] == "failed"
    assert [c for c in n.sim.cmds if c[0] > t_fail] == [], "a command after the mission failed"


# -- the control timer alone --------------------------------------------------------------


def test_control_on_odom_false_completes_a_mission_in_lock_step(tmp_path: Path) -> None:
    """Lock-step with the fake robot: every command is the timer's, one per tick."""
    from geometry_msgs.msg import TwistStamped
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from simclock import stamp_ns

    mission = load_mission(
        Path(__file__).resolve().parents[1] / "config" / "missions" / "table2_case3.yaml"
    )
    start = mission.start_pose()
    # In lock-step the robot waits for the controller only, and a mission can be over within
    # a second: the observer matches the controller's cmd_vel before the mission starts, and
    # the robot (and with it the clock) comes last.
    h = Harness("test_timer_only")
    st = StatusWatch(h)
    stamps: list[int] = []
    keep_all = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
    sub = h.node.create_subscription(
        TwistStamped, "cmd_vel", lambda m: stamps.append(stamp_ns(m.header.stamp)), keep_all
    )
    ctl = start_node(
        "controller",
        [f"mission_file:={mission.source}", "use_sim_time:=true", "control_on_odom:=false",
         "autostart:=false"],
        tmp_path / "controller.log",
    )
    robot = None
    try:
        assert h.spin_until(lambda: sub.get_publisher_count() > 0 and st.last.get("state") == "idle", 20.0), \
            (st.last, (tmp_path / "controller.log").read_text())
        assert h.trigger(f"{C}/start").success
        robot = start_node(
            "fake_robot",
            [
                "lockstep:=true",
                "lockstep_wait:=1.0",  # the first command may be lost to discovery: step on
                f"initial_pose:=[{start.x},{start.y},{start.theta}]",
            ],
            tmp_path / "robot.log",
        )
        done = h.spin_until(lambda: st.last.get("state") in ("succeeded", "failed"), 120.0)
        assert done, (st.last, (tmp_path / "controller.log").read_text()[-2000:])
        assert st.last["state"] == "succeeded" and st.last["reached"] == st.last["total"] == 1
        # one command per tick of the robot's clock, none twice (the timer, not odometry)
        assert len(stamps) > 100 and len(stamps) == len(set(stamps))
        assert all((s - 1_000_000_000) % DT_NS == 0 for s in stamps)
    finally:
        assert all(code == 0 for code in close_and_stop(h, ctl, robot))


def test_a_control_rate_change_at_run_time_changes_the_timer_period(node_factory) -> None:
    """20 Hz, then 10 Hz: every second tick gets a command, one tick apart no more (by stamps).

    Timer only (``control_on_odom:=false``) and old stamps, so each command is the timer's.
    The commands come in one ordered stream: once the command of a later tick is in, one
    for a tick in between would already have come.
    """
    n = node_factory(["control_on_odom:=false"])
    kw = dict(stamp_offset_ns=OLD)
    n.sim.tick((0.0, 0.0, 0.0), **kw)
    assert all(_ahead(*c) for c in n.sim.run(5, pose=(0.0, 0.0, 0.0), **kw))
    (res,) = n.h.set_params(C, control_rate=10.0)
    assert res.successful, res.reason
    t_change = n.sim.now_ns  # the clock stood here while the timer was made again
    for _ in range(5):
        n.sim.tick((0.0, 0.0, 0.0), expect=False, **kw)  # t_change + 50 ms: no command
        assert _ahead(*n.sim.tick((0.0, 0.0, 0.0), **kw))  # t_change + 100 ms: one
    after = [s for s, _, _ in n.sim.cmds if s > t_change]
    assert after == [t_change + k * 2 * DT_NS for k in range(1, 6)]
    assert n.h.get_params(C, "control_rate") == [10.0]


# -- parameters ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, value",
    [("use_stamped_cmd_vel", False), ("resume", False), ("state_file", "/tmp/elsewhere.json")],
)
def test_read_only_parameters_are_refused_and_nothing_changes(node_factory, name, value) -> None:
    n = node_factory()
    before = n.h.get_params(C, name)[0]
    (res,) = n.h.set_params(C, **{name: value})
    assert not res.successful and "read-only" in res.reason.lower(), res.reason
    assert n.h.get_params(C, name) == [before]
    # still the same node: TwistStamped commands toward the same way-point
    assert _ahead_after_first(n.sim)


def test_a_valid_mission_file_replaces_the_running_mission(node_factory, tmp_path: Path) -> None:
    n = node_factory()
    assert _ahead_after_first(n.sim)
    left = write_mission(tmp_path / "left.yaml", [(3.0, 1.0, 0.0), (4.0, 1.0, 0.0)], name="left")
    (res,) = n.h.set_params(C, mission_file=str(left))
    assert res.successful, res.reason
    st = n.status_where(lambda s: s["mission"] == "left")
    assert (st["state"], st["index"], st["total"]) == ("running", 0, 2)
    # the latched ~/mission is the new file's mission
    texts: list[str] = []
    n.h.node.create_subscription(
        String, f"{C}/mission", lambda m: texts.append(m.data), qos(LATCHED)
    )
    assert n.h.spin_until(lambda: bool(texts), 5.0)
    assert mission_from_text(texts[-1]).waypoints == load_mission(left).waypoints
    # and the commands follow it: the target is now ahead and to the left, the robot turns left
    v, w = n.sim.tick((0.0, 0.0, 0.0))
    assert w > 0.05 and 0.0 < v < V_MAX, (v, w)


@pytest.mark.parametrize(
    "content, needle",
    [
        (None, "cannot read"),
        ("name: bad\nwaypoints:\n  - {x: 1.0, y: 0.0}\n", "waypoint 0: missing field 'theta'"),
        ("name: bad\nwaypoints:\n  - {x: 20000.0, y: 0.0, theta: 0.0}\n", "beyond"),
    ],
)
def test_a_bad_mission_file_at_start_up_is_rejected_and_the_node_waits(
    tmp_path: Path, content, needle
) -> None:
    bad = tmp_path / "bad.yaml"
    if content is not None:
        bad.write_text(content)
    log = tmp_path / "controller.log"
    proc = start_node(
        "controller", [f"mission_file:={bad}", "use_sim_time:=true", "stall_timeout:=0.0"], log
    )
    h = Harness("test_bad_start")
    try:
        st = StatusWatch(h)
        sim = SimDriver(h, log)
        sim.wait_connected()
        assert h.spin_until(lambda: bool(st.history), 20.0), log.read_text()
        first = st.history[0]
        assert first["state"] == "idle" and first["mission"] is None
        assert first["reason"].startswith("mission_file rejected:") and str(bad) in first["reason"]
        assert needle in first["reason"], first["reason"]
        assert first["counters"]["missions_rejected"] == 1
        assert proc.poll() is None and needle in log.read_text()
        # the node is usable: a good file then runs
        good = write_mission(tmp_path / "good.yaml", [FAR], name="good")
        (res,) = h.set_params(C, mission_file=str(good))
        assert res.successful, res.reason
        assert _ahead_after_first(sim)
    finally:
        h.close()
        assert stop_node(proc) == 0


# -- heading source -----------------------------------------------------------------------


def test_the_imu_heading_is_aligned_to_the_odometry_heading_and_steers_its_changes(
    node_factory,
) -> None:
    """An IMU 0.5 rad off the odometry is aligned to it: the commands are the odometry
    heading's. With the offset held (``imu_yaw_time_constant:=0``), a change of the IMU heading
    that the odometry does not show steers: the heading is the IMU's; and when the IMU goes
    stale the odometry heading takes over. Old-stamped odometry (and IMU, stamped alike): every
    step is the timer's at its tick. A tick's command may use the sample of that tick or of
    the one before: the first command after each change of input is not checked.
    """
    n = node_factory(["imu_yaw_time_constant:=0.0"])
    kw = dict(stamp_offset_ns=OLD)
    # the reference: the command of the odometry heading 0.05, before any IMU sample
    ref = n.sim.run(3, pose=(0.0, 0.0, 0.05), **kw)[-1]
    assert ref[1] < -0.01, ref  # turn right, toward the target
    aligned = n.sim.run(6, pose=(0.0, 0.0, 0.0), imu_yaw=0.5, **kw)[1:]
    # the controller may match the IMU publisher after this driver did (discovery is not
    # symmetric) and lose the first IMU samples: tick on until it has aligned to one
    said = "IMU heading aligned to the odometry's: offset -0.5000 rad"
    for _ in range(100):
        if n.sim.h.spin_until(lambda: said in n.sim.tail(400), 0.05):
            break
        aligned += n.sim.run(1, pose=(0.0, 0.0, 0.0), imu_yaw=0.5, **kw)
    assert said in n.sim.tail(400), n.sim.tail()
    assert all(_ahead(*c) for c in aligned), aligned   # heading 0, as the odometry's
    # the IMU turns by 0.05 rad (below imu_yaw_tolerance: no jump), the odometry does not
    with_imu = n.sim.run(8, pose=(0.0, 0.0, 0.0), imu_yaw=0.55, **kw)[1:]
    assert all(c == pytest.approx(ref, abs=1e-9) for c in with_imu), (with_imu, ref)
    after = n.sim.run(15, pose=(0.0, 0.0, 0.0), **kw)  # the IMU stops
    first = next(i for i, c in enumerate(after) if _ahead(*c)) + 1
    # the last IMU sample is taken at its own tick or the one before; stale after 10.4 ticks
    assert first in (10, 11), (first, after)
    assert all(c == pytest.approx(ref, abs=1e-9) for c in after[: first - 1])
    assert all(_ahead(*c) for c in after[first - 1 :])


def test_without_use_imu_yaw_the_imu_is_ignored(node_factory) -> None:
    n = node_factory(["use_imu_yaw:=false"])
    cmds = n.sim.run(10, pose=(0.0, 0.0, 0.0), imu_yaw=0.5)[1:]
    assert all(_ahead(*c) for c in cmds), cmds


# -- an exception inside a callback --------------------------------------------------------

#: The controller with one fault injected into its core (the node and DDS are the real ones):
#: a callback raises on a marked input.
_FAULTY = """
import sys
from ssmr_control.control.step import ControllerCore

_on_odom, _on_timer = ControllerCore.on_odom, ControllerCore.on_timer

def on_odom(self, now, stamp, pose, problem=""):
    if pose.x == 777.0:
        raise RuntimeError("injected fault in the odometry callback")
    return _on_odom(self, now, stamp, pose, problem)

def on_timer(self, now):
    if self.imu_yaw is not None and abs(self.imu_yaw - 2.0) < 1e-9:
        raise RuntimeError("injected fault in the control timer")
    return _on_timer(self, now)

ControllerCore.on_odom, ControllerCore.on_timer = on_odom, on_timer
from ssmr_control.ros.controller import main
sys.exit(main())
"""


@pytest.mark.parametrize("where", ["odometry callback", "control timer"])
def test_an_exception_in_a_callback_ends_the_node_with_a_zero_command(
    tmp_path: Path, where: str
) -> None:
    """Nothing catches it (ros/spin.py): the node stops, and on its way out it sends a zero
    that the robot acknowledges, so the robot does not keep the last motion command.
    """
    import sys

    from ssmr_control.orchestration import procs

    mission = write_mission(tmp_path / "far.yaml", [FAR], name="far")
    log = tmp_path / "controller.log"
    argv = [
        sys.executable,
        "-c",
        _FAULTY,
        "--ros-args",
        "-p",
        f"mission_file:={mission}",
        "-p",
        "use_sim_time:=true",
        "-p",
        "stall_timeout:=0.0",
        "-p",
        "use_imu_yaw:=true",
    ]
    child = procs.start_child("controller", argv, log)
    h = Harness("test_callback_exception")
    try:
        sim = SimDriver(h, log)
        st = StatusWatch(h)
        sim.wait_connected()
        # As Node does: the controller is up (its latched status came), so its end of the
        # cmd_vel match, which this process cannot see, has had the time ours took.
        assert h.spin_until(lambda: bool(st.history), 20.0), sim.tail()
        # Moving before the fault. (Tick 0 may be the timer's zero for missing odometry when
        # its clock came before the first sample, and tick 1 as well if that sample was lost.)
        cmds = sim.run(5)
        assert _ahead(*cmds[-1]) and _ahead(*cmds[-2]), cmds
        if where == "odometry callback":
            sim.tick((777.0, 0.0, 0.0), expect=False)
        else:
            sim.tick((0.0, 0.0, 0.0), imu_yaw=2.0, expect=False)
            sim.tick((0.0, 0.0, 0.0), imu_yaw=2.0, stamp_offset_ns=OLD, expect=False)
        assert h.spin_until(
            lambda: child.proc.poll() is not None and _zero(*sim.cmds[-1][1:]), 15.0
        ), (child.proc.poll(), sim.cmds[-3:], child.tail())
        assert child.proc.returncode == 1  # a crash, not a clean exit
        assert f"injected fault in the {where}" in log.read_text()
        # the zero came after the last motion command, on the clock of the crash
        last_motion = max(s for s, v, w in sim.cmds if not _zero(v, w))
        assert sim.cmds[-1][0] >= last_motion
    finally:
        h.close()
        child.stop()
