"""The fake robot node over real DDS: eq. 2 motion, lateral v_y, IMU, wheels, timeout, reset."""

from __future__ import annotations

import math

from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
import pytest
from sensor_msgs.msg import Imu, JointState
from simclock import stamp_ns

from ssmr_control.core.model import WHEEL_RADIUS

from rosutil import BEST_EFFORT, RELIABLE, Harness, qos, start_node, stop_node

pytestmark = pytest.mark.dds

X_ICR = 0.06        # differs from the controller's 0.045 on purpose
C = 0.1435
START = (1.0, -0.5, 0.3)


@pytest.fixture(scope="module", params=[False, True], ids=["Twist", "TwistStamped"])
def robot(request, tmp_path_factory):
    stamped = request.param
    d = tmp_path_factory.mktemp("fake_robot")
    # odom_point cog: the odometry of eq. 2's reference point, whose closed form is checked
    proc = start_node("fake_robot", ["odom_point:=cog", f"x_icr:={X_ICR}", "cmd_timeout:=0.5", f"use_stamped_cmd_vel:={str(stamped).lower()}",
                                     f"initial_pose:=[{START[0]},{START[1]},{START[2]}]"], d / "fake_robot.log")
    h = Harness("test_fake_robot")
    rec = {"odom": [], "imu": [], "js": []}
    h.node.create_subscription(Odometry, "odom", rec["odom"].append, qos(BEST_EFFORT))
    h.node.create_subscription(Imu, "imu", rec["imu"].append, qos(BEST_EFFORT))
    h.node.create_subscription(JointState, "joint_states", rec["js"].append, qos(RELIABLE))
    pub = h.node.create_publisher(TwistStamped if stamped else Twist, "cmd_vel", qos(RELIABLE))
    assert h.spin_until(lambda: rec["odom"] and rec["imu"] and rec["js"] and pub.get_subscription_count() > 0, 20.0), \
        (d / "fake_robot.log").read_text()
    yield {"h": h, "rec": rec, "pub": pub, "stamped": stamped}
    h.close()
    assert stop_node(proc) == 0


def _send(robot, v, w, seconds):
    h, pub = robot["h"], robot["pub"]
    t = h.node.create_timer(0.05, lambda: pub.publish(_cmd(robot, v, w)))
    h.spin_for(seconds)
    h.node.destroy_timer(t)


def _cmd(robot, v, w):
    m = TwistStamped() if robot["stamped"] else Twist()
    tw = m.twist if robot["stamped"] else m
    tw.linear.x, tw.angular.z = v, w
    return m


def _pose(o):
    q = o.pose.pose.orientation
    return o.pose.pose.position.x, o.pose.pose.position.y, 2.0 * math.atan2(q.z, q.w)


def test_reset_returns_to_initial_pose_and_the_frames_are_turtlebot3s(robot):
    h, rec = robot["h"], robot["rec"]
    _send(robot, 0.15, 0.4, 0.5)
    r = h.trigger("/fake_robot/reset")
    assert r.success
    n = len(rec["odom"])
    assert h.spin_until(lambda: len(rec["odom"]) > n + 2, 3.0)
    o = rec["odom"][-1]
    assert _pose(o) == pytest.approx(START, abs=1e-9)
    assert (o.header.frame_id, o.child_frame_id) == ("odom", "base_footprint")
    assert rec["imu"][-1].header.frame_id == "imu_link"
    assert len(rec["js"][-1].name) == 4


def test_motion_follows_eq2_with_lateral_speed_and_wheel_speeds(robot):
    h, rec = robot["h"], robot["rec"]
    h.trigger("/fake_robot/reset")
    v, w = 0.1, 0.5
    _send(robot, v, w, 1.5)
    # The IMU of the same tick as the odometry compared (the last of each may be a tick apart:
    # the robot publishes both at one stamp, and the spin can stop between their arrivals).
    imus = {stamp_ns(m.header.stamp): m for m in rec["imu"]}
    o = next(m for m in reversed(rec["odom"]) if stamp_ns(m.header.stamp) in imus)
    imu = imus[stamp_ns(o.header.stamp)]
    tw = o.twist.twist
    assert (tw.linear.x, tw.linear.y, tw.angular.z) == pytest.approx((v, -X_ICR * w, w), abs=1e-12)
    # Eq. 2 with constant (v, w) has the closed form: the ICR point moves on a circle.
    x, y, th = _pose(o)
    elapsed = (th - START[2]) / w
    assert 1.0 < elapsed < 2.0
    th0 = START[2]
    r = v / w
    px0, py0 = START[0] + X_ICR * math.cos(th0), START[1] + X_ICR * math.sin(th0)
    px = px0 + r * (math.sin(th) - math.sin(th0))
    py = py0 - r * (math.cos(th) - math.cos(th0))
    assert (x, y) == pytest.approx((px - X_ICR * math.cos(th), py - X_ICR * math.sin(th)), abs=1e-6)
    assert imu.angular_velocity.z == pytest.approx(w)
    assert 2.0 * math.atan2(imu.orientation.z, imu.orientation.w) == pytest.approx(th)
    js = rec["js"][-1]
    wl, wr = (v - C * w) / WHEEL_RADIUS, (v + C * w) / WHEEL_RADIUS   # eq. 20
    assert list(js.velocity) == pytest.approx([wl, wl, wr, wr])


def test_lockstep_publishes_clock_and_steps_only_when_answered(tmp_path):
    """Lock-step: /clock advances by lockstep_dt per answered step, and not without answers."""
    from rosgraph_msgs.msg import Clock

    proc = start_node("fake_robot", ["lockstep:=true", "lockstep_dt:=0.05", "lockstep_wait:=2.5"], tmp_path / "fr.log")
    h = Harness("test_lockstep")
    try:
        clock, od = [], []
        h.node.create_subscription(Clock, "/clock", lambda m: clock.append(m.clock.sec + 1e-9 * m.clock.nanosec),
                                   qos(BEST_EFFORT))
        h.node.create_subscription(Odometry, "odom", od.append, qos(BEST_EFFORT))
        pub = h.node.create_publisher(TwistStamped, "cmd_vel", qos(RELIABLE))
        # The first step only goes out after lockstep_wait (nobody answered the start state).
        assert h.spin_until(lambda: clock and pub.get_subscription_count() > 0, 20.0), (tmp_path / "fr.log").read_text()
        h.spin_for(0.5)
        t0, n0 = clock[-1], len(clock)
        h.spin_for(1.0)
        assert len(clock) == n0, "stepped without an answer before lockstep_wait"
        for k in range(20):
            m = TwistStamped()
            sec = clock[-1]
            m.header.stamp.sec, m.header.stamp.nanosec = int(sec), int(round((sec - int(sec)) * 1e9))
            m.twist.linear.x = 0.1
            n = len(clock)
            pub.publish(m)
            assert h.spin_until(lambda: len(clock) > n, 2.0), f"no step after answer {k}"
        assert clock[-1] - t0 == pytest.approx(20 * 0.05, abs=1e-6)
        # The state of the last step is published before its /clock, but two topics may be
        # delivered in either order: wait (bounded) for the odometry of that step.
        def last_odom_s():
            return 1e-9 * stamp_ns(od[-1].header.stamp)

        assert h.spin_until(lambda: abs(last_odom_s() - clock[-1]) < 1e-6, 2.0), (last_odom_s(), clock[-1])
        # 0.1 m/s for 20 steps of 0.05 s of simulated time (the first command is applied from step 1).
        assert od[-1].pose.pose.position.x == pytest.approx(0.1 * 19 * 0.05, abs=0.1 * 0.05 + 1e-9)
    finally:
        h.close()
        assert stop_node(proc) == 0


def test_lockstep_waits_for_a_slow_controller_while_the_robot_moves(tmp_path):
    """While the last answer commanded motion, a late answer is waited for (up to
    lockstep_patience, not lockstep_wait), so load cannot change the simulated course; after
    a zero answer (an idle controller) the robot steps at the lockstep_wait pace."""
    from rosgraph_msgs.msg import Clock

    proc = start_node("fake_robot", ["lockstep:=true", "lockstep_dt:=0.05", "lockstep_wait:=0.05",
                                     "lockstep_patience:=30.0"], tmp_path / "fr.log")
    h = Harness("test_lockstep_patience")
    try:
        clock = []
        h.node.create_subscription(Clock, "/clock", lambda m: clock.append(m.clock.sec + 1e-9 * m.clock.nanosec),
                                   qos(BEST_EFFORT))
        pub = h.node.create_publisher(TwistStamped, "cmd_vel", qos(RELIABLE))
        assert h.spin_until(lambda: clock and pub.get_subscription_count() > 0, 20.0), (tmp_path / "fr.log").read_text()

        def answer(v):
            m = TwistStamped()
            sec = clock[-1]
            m.header.stamp.sec, m.header.stamp.nanosec = int(sec), int(round((sec - int(sec)) * 1e9))
            m.twist.linear.x = v
            n = len(clock)
            pub.publish(m)
            assert h.spin_until(lambda: len(clock) > n, 5.0), "no step after the answer"

        answer(0.1)
        h.spin_for(0.2)                      # the step's /clock may still be on its way
        n = len(clock)
        h.spin_for(1.5)                      # 30 times lockstep_wait, far under the patience
        assert len(clock) == n, f"stepped {len(clock) - n} times without the moving robot's answer"
        answer(0.1)
        assert len(clock) == n + 1
        answer(0.0)                          # idle: the short wait again
        n = len(clock)
        h.spin_for(1.5)
        assert len(clock) - n >= 5, "an idle controller must not hold simulated time"
    finally:
        h.close()
        assert stop_node(proc) == 0
