"""Safety behaviours of the controller over real DDS, each with a test that can fail.

- Time going backwards: odometry stamps that loop (a bag played with ``--loop``) and a
  simulation clock (``/clock``) that jumps back: no crash, the follower restarts from
  way-point 0, the event is in the status and on /diagnostics, and finite commands go on.
- Bad values: non-finite odometry, a non-normalised quaternion, a position jump far beyond
  ``v_max``, bad IMU: rejected (the command is exactly that of the last good pose), counted,
  and visible on /diagnostics (WARN, what and how many); a real relocation is accepted.
- Parameters outside their declared range or of the wrong type: refused with a reason, the
  old value stays, the mission goes on.

The test plays the robot. Mission: way-point 0 at (0.5, 0, 0), way-point 1 at (3, 0, 0); the
odometry pose sits on way-point 0, so the follower is at way-point 1 with a constant command.
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry
import pytest
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu

from ssmr_control.ros.conversions import sec_to_stamp

from rosutil import (
    RELIABLE,
    CmdWatch,
    Harness,
    StatusWatch,
    odom,
    qos,
    start_node,
    stop_node,
    write_mission,
)

pytestmark = pytest.mark.dds

C = "/controller"
WP0, WP1 = (0.5, 0.0, 0.0), (3.0, 0.0, 0.0)
BAG_T0 = 1000.0      # the looping bag's first stamp [s]


class Robot:
    """Odometry at 20 Hz with stamps from a 'bag clock' (or the harness clock) and a hook."""

    def __init__(self, h: Harness, ns: str = "", rate: float = 20.0) -> None:
        self.h = h
        self.pose = WP0
        self.bag_k: int | None = None            # None: stamp with the harness clock
        self.stamp_fn: Callable[[], Any] | None = None
        self.override: Callable[[Odometry, int], None] | None = None
        self.sent = 0
        self.pub = h.node.create_publisher(Odometry, f"{ns}/odom", qos(RELIABLE))
        self.imu_pub = h.node.create_publisher(Imu, f"{ns}/imu", qos(RELIABLE))
        h.node.create_timer(1.0 / rate, self._tick)

    def _tick(self) -> None:
        if self.stamp_fn is not None:
            stamp = self.stamp_fn()
        elif self.bag_k is not None:
            stamp = sec_to_stamp(BAG_T0 + 0.05 * self.bag_k)
            self.bag_k += 1
        else:
            stamp = self.h.now()
        m = odom(*self.pose, stamp)
        self.sent += 1
        if self.override is not None:
            self.override(m, self.sent)
        self.pub.publish(m)


class Diagnostics:
    """The last /diagnostics status of one controller (by hardware_id)."""

    def __init__(self, h: Harness, hardware_id: str) -> None:
        self.history: list[DiagnosticStatus] = []
        self.hardware_id = hardware_id
        h.node.create_subscription(DiagnosticArray, "/diagnostics", self._on, 10)

    def _on(self, arr: DiagnosticArray) -> None:
        self.history += [s for s in arr.status if s.hardware_id == self.hardware_id]

    @staticmethod
    def values(st: DiagnosticStatus) -> dict[str, str]:
        return {kv.key: kv.value for kv in st.values}

    def since(self, n: int) -> list[DiagnosticStatus]:
        return self.history[n:]


@pytest.fixture(scope="module")
def ctl(tmp_path_factory):
    d = tmp_path_factory.mktemp("safety")
    mission = write_mission(d / "two.yaml", [WP0, WP1], name="two")
    log = d / "controller.log"
    # The test's odometry never moves: the no-motion stop is off here (test_health_dds.py).
    proc = start_node("controller", [f"mission_file:={mission}", "odom_timeout:=0.5", "stall_timeout:=0.0"], log)
    h = Harness("test_safety")
    st, cmd, robot = StatusWatch(h), CmdWatch(h), Robot(h)
    diag = Diagnostics(h, C)
    assert h.spin_until(lambda: st.last.get("index") == 1 and st.last.get("state") == "running", 20.0), log.read_text()
    yield {"h": h, "st": st, "cmd": cmd, "robot": robot, "diag": diag, "proc": proc, "log": log, "dir": d}
    h.close()
    assert stop_node(proc) == 0


def _nominal(ctl, timeout: float = 3.0) -> tuple[float, float]:
    """Wait for two equal non-zero commands in a row (the command of the fixed pose)."""
    h, cmd = ctl["h"], ctl["cmd"]
    t0 = time.monotonic()

    def steady() -> bool:
        s = cmd.since(t0)
        return len(s) >= 2 and s[-1][1:] == s[-2][1:] and abs(s[-1][1]) > 1e-3

    assert h.spin_until(steady, timeout), cmd.since(t0)[-5:]
    return cmd.samples[-1][1:]


def _counters(ctl) -> dict[str, int]:
    return dict(ctl["st"].last["counters"])


def _alive(ctl) -> None:
    assert ctl["proc"].poll() is None, ctl["log"].read_text()


def _play_bag(ctl) -> None:
    """Switch the robot to the 'bag' stamps 1000.00, 1000.05, ...: for the controller, whose
    odometry carried the system clock's stamps, time went back. Wait until it has counted
    that and the mission is at way-point 1 again (the robot sits on way-point 0), and the bag
    has played half a second (so that a loop to its start goes back by that much at least),
    and /diagnostics has reported it (so that what it reports next is new)."""
    h, st, robot, diag = ctl["h"], ctl["st"], ctl["robot"], ctl["diag"]
    before, n, n_diag = _counters(ctl)["time_backwards"], len(st.history), len(diag.history)

    def done() -> bool:
        return (any(s["counters"]["time_backwards"] > before for s in st.history[n:])
                and st.last.get("index") == 1 and robot.bag_k >= 10
                and any(Diagnostics.values(s).get("time_backwards") == str(before + 1)
                        for s in diag.since(n_diag)))

    robot.bag_k = 0
    assert h.spin_until(done, 5.0), st.last


def test_odometry_stamps_looping_back_reset_the_follower_and_are_reported(ctl):
    h, st, cmd, robot, diag = ctl["h"], ctl["st"], ctl["cmd"], ctl["robot"], ctl["diag"]
    try:
        _play_bag(ctl)
        before, n_st, n_diag = _counters(ctl), len(st.history), len(diag.history)
        t_loop = time.monotonic()
        robot.bag_k = 0                       # the bag loops: the stamps go back by 1 s
        assert h.spin_until(lambda: any(s["counters"]["time_backwards"] > before["time_backwards"]
                                        for s in st.history[n_st:]), 3.0), "time going backwards not counted"
        # The first status that counts this loop is the restart's. (The reason alone does not
        # tell: the switch to bag stamps above was a loop too, and the 1 Hz refresh repeats its
        # reason at way-point 1 until this loop is handled.)
        reset = [s for s in st.history[n_st:] if s["counters"]["time_backwards"] > before["time_backwards"]]
        assert reset[0]["reason"] == "time went backwards: follower reset", reset[0]
        assert (reset[0]["index"], reset[0]["reached"]) == (0, 0), "follower not reset"
        assert h.spin_until(lambda: st.last.get("index") == 1, 3.0), "mission did not go on"
        assert st.last["state"] == "running"

        def reported() -> bool:
            return any(Diagnostics.values(s).get("time_backwards") == str(before["time_backwards"] + 1)
                       and s.level == DiagnosticStatus.WARN and "time_backwards +1" in s.message
                       for s in diag.since(n_diag))

        assert h.spin_until(reported, 3.0), [(s.level, s.message) for s in diag.since(n_diag)]
        assert h.spin_until(lambda: len(cmd.since(t_loop)) > 5 and abs(cmd.since(t_loop)[-1][1]) > 1e-3, 3.0)
        samples = cmd.since(t_loop)
        assert all(math.isfinite(v) and math.isfinite(w) for _, v, w in samples)
        assert abs(samples[-1][1]) > 1e-3, "no command after the loop"
        assert _counters(ctl)["odom_jump"] == before["odom_jump"]
        _alive(ctl)
    finally:
        robot.bag_k = None


def test_a_loop_that_also_jumps_the_pose_back_is_accepted_at_once_not_as_a_jump(ctl):
    h, st, robot = ctl["h"], ctl["st"], ctl["robot"]
    try:
        _play_bag(ctl)
        c_wp0 = _nominal(ctl)
        before = _counters(ctl)
        robot.bag_k, robot.pose = 0, (-0.5, 0.3, 0.2)     # back to the bag's start, 1 m away
        c_start = _nominal(ctl)
        assert c_start != pytest.approx(c_wp0, abs=1e-4), "the looped pose was not used"
        now = _counters(ctl)
        assert now["time_backwards"] == before["time_backwards"] + 1
        assert (now["odom_jump"], now["odom_relocated"]) == (before["odom_jump"], before["odom_relocated"])
        assert st.last["index"] == 0                      # way-point 0 lies ahead again
    finally:
        robot.bag_k, robot.pose = None, WP0
    assert h.spin_until(lambda: st.last.get("index") == 1, 5.0)
    _alive(ctl)


def test_bad_values_are_rejected_counted_and_on_diagnostics(ctl):
    h, cmd, robot, diag = ctl["h"], ctl["cmd"], ctl["robot"], ctl["diag"]
    nominal = _nominal(ctl)
    imu = Imu()

    def corrupt(m: Odometry, k: int) -> None:
        kind = k % 5
        if kind == 1:
            m.pose.pose.position.x = math.nan
        elif kind == 2:
            m.pose.pose.orientation.z = 0.5            # norm 1.118: not a rotation (its yaw would be 0.93)
        elif kind == 3:
            m.pose.pose.position.x += 5.0               # 5 m in 50 ms; v_max is 0.2 m/s
        elif kind == 4:
            imu.orientation.w = math.inf if k % 2 else 0.5
            robot.imu_pub.publish(imu)

    before, n_diag = _counters(ctl), len(diag.history)
    t0 = time.monotonic()
    robot.override = corrupt
    try:
        h.spin_for(2.5)
    finally:
        robot.override = None
    samples = cmd.since(t0)
    assert len(samples) > 20
    for _, v, w in samples:          # no bad sample was ever used: the command never moved
        assert (v, w) == pytest.approx(nominal, abs=1e-12)
    keys = ("odom_nonfinite", "odom_bad_quaternion", "odom_jump", "imu_nonfinite", "imu_bad_quaternion")
    assert h.spin_until(lambda: all(_counters(ctl)[k] > before[k] for k in keys), 2.0), (before, _counters(ctl))
    now = _counters(ctl)
    assert now["odom_jump"] - before["odom_jump"] >= 5 and now["odom_relocated"] == before["odom_relocated"]

    def reported() -> bool:
        return any(s.level == DiagnosticStatus.WARN and "odom_jump +" in s.message and "odom_nonfinite +" in s.message
                   and all(int(Diagnostics.values(s)[k]) > before[k] for k in keys) for s in diag.since(n_diag))

    assert h.spin_until(reported, 3.0), [(s.level, s.message) for s in diag.since(n_diag)]
    # Once the input is clean again, the next report is OK.
    n_clean = len(diag.history)
    assert h.spin_until(lambda: any(s.level == DiagnosticStatus.OK for s in diag.since(n_clean)), 3.5)
    _alive(ctl)


def test_a_real_relocation_is_accepted_after_it_is_confirmed(ctl):
    h, robot = ctl["h"], ctl["robot"]
    nominal = _nominal(ctl)
    before = _counters(ctl)
    robot.pose = (1.5, 0.6, 2.0)                 # moved by hand: 1.1 m at once, and it stays there
    try:
        assert h.spin_until(lambda: _counters(ctl)["odom_relocated"] > before["odom_relocated"], 3.0)
        h.spin_for(0.2)
        moved = _nominal(ctl)
        assert moved != pytest.approx(nominal, abs=1e-4)
        now = _counters(ctl)
        assert now["odom_relocated"] == before["odom_relocated"] + 1
        assert now["odom_jump"] - before["odom_jump"] in range(1, 4)     # dropped until confirmed
    finally:
        robot.pose = WP0
    _nominal(ctl, timeout=5.0)
    _alive(ctl)


@pytest.mark.parametrize("name, value, words", [
    ("control_rate", 5000.0, "out of range"),          # declared range [1, 1000]
    ("odom_timeout", 0.0, "out of range"),             # [0.01, 60]
    ("terminal_radius", -0.1, "out of range"),         # [0, 1]
    ("goal_tolerance", 11.0, "out of range"),          # [0, 10]
    ("k1", "fast", "type"),                            # a double
    ("deadband_v", 0.2, "deadband_v + c * deadband_w must be below v_max"),   # in range, invalid together
])
def test_out_of_range_parameters_are_refused_and_the_old_value_stays(ctl, name, value, words):
    h = ctl["h"]
    (old,) = h.get_params(C, name)
    (res,) = h.set_params(C, **{name: value})
    assert not res.successful
    assert words in res.reason, res.reason
    assert h.get_params(C, name) == [old]
    _nominal(ctl)
    _alive(ctl)


def test_simulation_clock_jumping_back_resets_and_the_loop_goes_on(tmp_path):
    """A sim-time controller whose /clock jumps back 2 s (a simulator reset, a looping bag)."""
    ns = "/simclock"
    mission = write_mission(tmp_path / "two.yaml", [WP0, WP1], name="two")
    log = tmp_path / "controller.log"
    proc = start_node("controller", [f"mission_file:={mission}", "use_sim_time:=true", "stall_timeout:=0.0"], log,
                      ros_args=["-r", f"__ns:={ns}", "-r", f"/clock:={ns}/clock"])
    h = Harness("test_simclock")
    try:
        st = StatusWatch(h, f"{ns}/controller/status")
        cmd = CmdWatch(h, topic=f"{ns}/cmd_vel")
        diag = Diagnostics(h, f"{ns}/controller")
        clock_pub = h.node.create_publisher(Clock, f"{ns}/clock", qos(RELIABLE))
        sim = {"t": 100.0, "hold": False}

        def tick() -> None:
            if not sim["hold"]:
                sim["t"] += 0.05
            clock_pub.publish(Clock(clock=sec_to_stamp(sim["t"])))

        h.node.create_timer(0.05, tick)
        robot = Robot(h, ns)
        robot.stamp_fn = lambda: sec_to_stamp(sim["t"])
        assert h.spin_until(lambda: st.last.get("index") == 1 and cmd.samples, 20.0), log.read_text()
        h.spin_for(0.5)
        n_st, n_diag = len(st.history), len(diag.history)
        before = dict(st.last["counters"])
        # The clock stands still at the earlier time until the controller has reported it, so
        # that what the status says does not depend on how fast this machine is. (Odometry
        # stamped after the jump may reach the controller before the clock does: the guard
        # then restarts first, at the old clock time, and the clock's own restart follows.)
        t_jump, t_before = time.monotonic(), sim["t"]
        sim["t"] -= 2.0
        sim["hold"] = True

        def reset_at_new_time() -> list[dict[str, Any]]:
            return [s for s in st.history[n_st:] if s["reason"] == "time went backwards: follower reset"
                    and s["counters"]["time_backwards"] > before["time_backwards"]
                    and s["t"] == pytest.approx(t_before - 2.0, abs=1e-6)]

        # The status reports the restart at the new, earlier time (the clock's, to its
        # nanosecond stamp), from way-point 0.
        assert h.spin_until(reset_at_new_time, 3.0), \
            ([(s["t"], s["reason"]) for s in st.history[n_st:]], log.read_text())
        sim["hold"] = False
        assert reset_at_new_time()[0]["index"] == 0
        # The control timer runs on after the jump: fresh, finite, non-zero commands.
        assert h.spin_until(lambda: len([s for s in cmd.since(t_jump + 0.5) if abs(s[1]) > 1e-3]) > 5, 5.0), \
            log.read_text()
        assert all(math.isfinite(v) and math.isfinite(w) for _, v, w in cmd.since(t_jump))
        assert st.last["index"] == 1 and st.last["state"] == "running"
        assert h.spin_until(lambda: any("time_backwards +" in s.message for s in diag.since(n_diag)), 4.0)
        assert diag.history[-1].name == "ssmr_control: simclock/controller"      # the namespace in the name
        assert proc.poll() is None
    finally:
        h.close()
        assert stop_node(proc) == 0, log.read_text()
