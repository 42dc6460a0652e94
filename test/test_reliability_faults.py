"""Faults over real DDS: the fake robot injects them, and the paper missions still complete.

1. One fake robot process (wall clock): each fault, set at run time through the parameter
   service, changes what it publishes as the profile says (drop rate, stamp age, noise,
   lateral speed, IMU heading), and a bad fault setting is refused with its reason.
2. ``ssmr bringup --faults X --lockstep --json`` on paper_case2 at goal tolerance 0.01
   (docs/reliability.md: the dead band and the noise floor are about 0.01) completes for
   every fault profile, close to the DDS-free closed loop of the same faults.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import time

from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
import pytest
from sensor_msgs.msg import Imu

from ssmr_control.control.closedloop import run_mission
from ssmr_control.control.config import NODE_TERMINAL_RADIUS
from ssmr_control.core.laws import make_law
from ssmr_control.core.params import ControlParams
from ssmr_control.evaluation.report import METRIC_KEYS
from ssmr_control.io.mission import load_mission
from ssmr_control.ros.conversions import stamp_to_sec, yaw_from_quaternion
from ssmr_control.sim.faults import parse_faults

from rosutil import MISSIONS, RELIABLE, REPO, Harness, qos, start_node, stop_node

pytestmark = pytest.mark.dds

#: The robot of part 1 runs in its own namespace, so it never meets the bringups of part 2.
NS = "/faulty"
FR = f"{NS}/fake_robot"
X_ICR = 0.045


@pytest.fixture(scope="module")
def robot(tmp_path_factory):
    d = tmp_path_factory.mktemp("faulty_robot")
    log = d / "fake_robot.log"
    # odom_point cog: the x_ICR mismatch shows in v_y only for eq. 2's reference point
    proc = start_node("fake_robot", ["fault_seed:=7", "cmd_timeout:=0.0", "odom_point:=cog"], log,
                      ros_args=["-r", f"__ns:={NS}"])
    h = Harness("test_faults")
    rx: dict[str, list] = {"odom": [], "imu": []}
    h.node.create_subscription(Odometry, f"{NS}/odom", lambda m: rx["odom"].append((time.time(), m)), qos(RELIABLE))
    h.node.create_subscription(Imu, f"{NS}/imu", lambda m: rx["imu"].append((time.time(), m)), qos(RELIABLE))
    pub = h.node.create_publisher(TwistStamped, f"{NS}/cmd_vel", qos(RELIABLE))
    assert h.spin_until(lambda: rx["odom"] and pub.get_subscription_count() > 0, 20.0), log.read_text()
    yield {"h": h, "rx": rx, "pub": pub, "log": log}
    h.close()
    assert stop_node(proc) == 0


def _set_faults(robot, faults: str) -> None:
    (res,) = robot["h"].set_params(FR, faults=faults)
    assert res.successful, res.reason
    # The robot answered after it applied the change: every sample stamped from now on (its
    # clock is this machine's) was made with the new faults. Older ones may still be in flight.
    robot["since"] = time.time()


def _new(robot, samples: list) -> list:
    """The samples made after the last fault change (by their stamps)."""
    return [s for s in samples if stamp_to_sec(s[1].header.stamp) >= robot["since"]]


def _collect(robot, topic: str, seconds: float) -> list:
    """What arrives in the next ``seconds`` (a measuring window) of the samples made after
    the last fault change."""
    rx = robot["rx"][topic]
    n = len(rx)
    robot["h"].spin_for(seconds)
    return _new(robot, rx[n:])


def _stamps(samples) -> list[float]:
    return [stamp_to_sec(m.header.stamp) for _, m in samples]


def _median_age(samples) -> float:
    """Receipt time minus header stamp [s] (one machine, one clock)."""
    return statistics.median(t_rx - stamp_to_sec(m.header.stamp) for t_rx, m in samples)


def _kept_fraction(samples) -> float:
    """Received samples over the 20 Hz slots their stamps span."""
    t = _stamps(samples)
    return len(t) / (round((t[-1] - t[0]) / 0.05) + 1)


def test_drop30_loses_about_30_percent_of_odometry(robot):
    _set_faults(robot, faults="")
    assert _kept_fraction(_collect(robot, "odom", 1.5)) > 0.95
    _set_faults(robot, faults="drop30")
    odom = _collect(robot, "odom", 3.0)
    assert 0.55 < _kept_fraction(odom) < 0.85
    assert 0.55 < _kept_fraction(robot["rx"]["imu"][-len(odom):]) < 0.85


def test_delay100ms_publishes_old_samples_with_their_own_stamps(robot):
    _set_faults(robot, faults="")
    fresh = _median_age(_collect(robot, "odom", 1.5))
    _set_faults(robot, faults="delay100ms")
    late = _collect(robot, "odom", 2.0)
    # Compared with the same transport without the fault (a loaded machine delays both alike):
    # the samples arrive about 0.1 s older than they did.
    assert 0.07 < _median_age(late) - fresh < 0.3
    assert _stamps(late) == sorted(_stamps(late))          # in order: never time going backwards


def test_noise_is_5mm_and_10mrad_at_rest(robot):
    _set_faults(robot, faults="noise")
    odom = _collect(robot, "odom", 2.5)
    xs = [m.pose.pose.position.x for _, m in odom]
    yaws = [yaw_from_quaternion(m.pose.pose.orientation.x, m.pose.pose.orientation.y, m.pose.pose.orientation.z,
                                m.pose.pose.orientation.w) for _, m in odom]
    assert len(xs) > 30
    assert 0.003 < statistics.stdev(xs) < 0.008
    assert 0.006 < statistics.stdev(yaws) < 0.015


def _drive(robot, v: float, w: float, seconds: float) -> list:
    h, pub = robot["h"], robot["pub"]

    def cmd(v: float, w: float) -> TwistStamped:
        m = TwistStamped()
        m.twist.linear.x, m.twist.angular.z = v, w
        return m

    timer = h.node.create_timer(0.05, lambda: pub.publish(cmd(v, w)))
    try:
        return _collect(robot, "odom", seconds)
    finally:
        h.node.destroy_timer(timer)
        pub.publish(cmd(0.0, 0.0))


@pytest.mark.parametrize("faults, scale", [("", 1.0), ("xicr+30", 1.3), ("xicr-30", 0.7)])
def test_xicr_mismatch_scales_the_plants_lateral_speed(robot, faults, scale):
    _set_faults(robot, faults=faults)
    odom = _drive(robot, 0.05, 0.5, 1.0)
    tw = odom[-1][1].twist.twist
    assert tw.angular.z == pytest.approx(0.5)
    assert tw.linear.y == pytest.approx(-X_ICR * scale * 0.5, rel=1e-6)


def test_imu_bias_and_drift_show_on_the_imu_heading_only(robot):
    _set_faults(robot, faults="imu")
    h, rx = robot["h"], robot["rx"]

    def pair():   # the latest odometry sample with the IMU sample of the same stamp, both new
        imu = {(m.header.stamp.sec, m.header.stamp.nanosec): m for _, m in _new(robot, rx["imu"])}
        both = [(o, imu[k]) for _, o in _new(robot, rx["odom"])
                if (k := (o.header.stamp.sec, o.header.stamp.nanosec)) in imu]
        return both[-1] if both else None

    assert h.spin_until(lambda: pair() is not None, 3.0), "no odom/imu pair with one stamp"
    o, i = pair()
    q, p = o.pose.pose.orientation, i.orientation
    diff = yaw_from_quaternion(p.x, p.y, p.z, p.w) - yaw_from_quaternion(q.x, q.y, q.z, q.w)
    assert 0.01 < diff < 0.01 + 0.0005 * 5.0          # bias plus a drift counted from the change


@pytest.mark.parametrize("values, words", [
    ({"faults": "drop30,bogus"}, "unknown fault profile 'bogus'"),
    ({"fault.odom_drop": 1.0}, "fault.odom_drop must be in [0, 1)"),
    ({"fault.x_icr_scale": 0.0}, "out of range"),     # below the declared range: rclpy's own refusal
])
def test_bad_fault_settings_are_refused_with_a_reason_and_the_old_ones_stay(robot, values, words):
    h = robot["h"]
    _set_faults(robot, faults="drop30")
    (name,) = values
    (old,) = h.get_params(FR, name)
    (res,) = h.set_params(FR, **values)
    assert not res.successful and words in res.reason
    assert h.get_params(FR, name) == [old]
    assert h.get_params(FR, "faults") == ["drop30"]
    assert 0.5 < _kept_fraction(_collect(robot, "odom", 1.5)) < 0.9      # still dropping


# -- missions under faults, over DDS in lock-step ------------------------------------------------
SSMR = "import sys; from ssmr_control.cli.main import main; sys.exit(main())"
GOAL = 0.01


def _bringup(*args: str) -> tuple[int, dict | None, str]:
    p = subprocess.run([sys.executable, "-c", SSMR, "bringup", "--json", "--lockstep", *args],
                       capture_output=True, text=True, timeout=150, cwd=REPO)
    return p.returncode, (json.loads(p.stdout) if p.stdout.strip() else None), p.stderr


@pytest.mark.slow
@pytest.mark.parametrize("faults, goal, lift", [
    ("drop30", GOAL, False), ("delay100ms", GOAL, False), ("noise", GOAL, False), ("quantize", GOAL, False),
    ("quantize", 1e-3, True), ("xicr+30", GOAL, False), ("xicr-30", GOAL, False), ("experiment", GOAL, False),
    ("drop30,delay100ms,noise", GOAL, False),
])
def test_paper_case2_completes_under_faults_over_dds_like_the_closed_loop(faults, goal, lift):
    mission = load_mission(MISSIONS / "paper_case2.yaml")
    extra = ["--controller-param", "deadband_v:=0.01", "--controller-param", "deadband_w:=0.01"] if lift else []
    # eq. 2's reference point as odometry, as the closed loop's run_mission: x_ICR faults show
    cog = ["--robot-param", "odom_point:=cog", "--controller-param", "x_icr:=0.045"]
    rc, m, err = _bringup("--mission", str(MISSIONS / "paper_case2.yaml"), "--faults", faults,
                          "--goal-tolerance", str(goal), "--timeout", "120", *cog, *extra)
    assert rc == 0, err
    assert tuple(m) == METRIC_KEYS
    assert m["completed"] and m["reached"] == m["total"] == 10
    profile = parse_faults(faults)
    # gamma is measured on the odometry received: a sample dropped next to a way-point is
    # missing from that path (docs/reliability.md: up to 2.5 cm under drop30, else under 1.7 cm).
    assert m["gamma_pos_max"] < (0.05 if profile.odom_drop > 0.0 else 0.02)   # epsilon is 0.1
    assert m["max_wheel_speed"] <= 0.2 + 1e-9
    p = ControlParams(terminal_radius=NODE_TERMINAL_RADIUS, deadband_v=0.01 if lift else 0.0,
                      deadband_w=0.01 if lift else 0.0)
    ref = run_mission(make_law("robust", p), mission, faults=profile, goal_tolerance=goal).summary()
    assert ref.completed
    if profile.pose_noise > 0.0 or profile.yaw_noise > 0.0:
        # The end comes when the *noisy* Sigma dips under the tolerance: a few seconds either way.
        # The path length over DDS is that of the noisy odometry (longer), so it is not compared.
        assert m["t_end"] == pytest.approx(ref.t_end, abs=8.0)
    else:
        assert m["t_end"] == pytest.approx(ref.t_end, abs=3.0)
        assert m["path_length"] == pytest.approx(ref.path_length, rel=0.02)
