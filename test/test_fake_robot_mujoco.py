"""fake_robot plant:=mujoco over DDS in lock-step: what turtlebot3_node publishes, plus mocap."""

from __future__ import annotations

import math

import pytest

pytest.importorskip("mujoco")

from geometry_msgs.msg import PoseStamped, TwistStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402

from ssmr_control.core.transforms import yaw_from_quaternion  # noqa: E402

from rosutil import BEST_EFFORT, RELIABLE, Harness, qos, start_node, stop_node  # noqa: E402

pytestmark = pytest.mark.dds


def _sec(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def _yaw(q) -> float:
    return yaw_from_quaternion(q.x, q.y, q.z, q.w)


def test_mujoco_robot_in_lockstep(tmp_path):
    from rosgraph_msgs.msg import Clock

    log = tmp_path / "fr.log"
    floor = tmp_path / "floor.yaml"     # a patch far away: the node reads the file
    floor.write_text("patches:\n  - {x: [5, 6], y: [5, 6], mu_lateral: 1.0, "
                     "mu_longitudinal: 1.0}\n")
    proc = start_node("fake_robot", ["plant:=mujoco", "lockstep:=true", "lockstep_dt:=0.05",
                                     "lockstep_wait:=2.5", "quantize:=true",
                                     f"mujoco.friction_file:={floor}"], log)
    h = Harness("test_fake_robot_mujoco")
    try:
        clock: list[float] = []
        od: list[Odometry] = []
        imu: list[Imu] = []
        js: list[JointState] = []
        gt: list[PoseStamped] = []
        n = h.node
        n.create_subscription(Clock, "/clock", lambda m: clock.append(_sec(m.clock)), qos(BEST_EFFORT))
        n.create_subscription(Odometry, "odom", od.append, qos(BEST_EFFORT))
        n.create_subscription(Imu, "imu", imu.append, qos(BEST_EFFORT))
        n.create_subscription(JointState, "joint_states", js.append, qos(BEST_EFFORT))
        n.create_subscription(PoseStamped, "ground_truth/pose", gt.append, qos(BEST_EFFORT))
        pub = n.create_publisher(TwistStamped, "cmd_vel", qos(RELIABLE))
        assert h.spin_until(lambda: clock and pub.get_subscription_count() > 0, 30.0), log.read_text()
        t0 = clock[-1]
        steps = 60
        for k in range(steps):
            m = TwistStamped()
            sec = clock[-1]
            m.header.stamp.sec, m.header.stamp.nanosec = int(sec), int(round((sec - int(sec)) * 1e9))
            # truncated by the bridge emulation to (0.1, 0.5)
            m.twist.linear.x, m.twist.angular.z = 0.1099, 0.5099
            before = len(clock)
            pub.publish(m)
            assert h.spin_until(lambda: len(clock) > before, 3.0), f"no step after answer {k}"
        assert clock[-1] - t0 == pytest.approx(steps * 0.05, abs=1e-6)
        last = clock[-1]
        assert h.spin_until(lambda: od and gt and js and abs(_sec(od[-1].header.stamp) - last) < 1e-6
                            and abs(_sec(gt[-1].header.stamp) - last) < 1e-6
                            and any(abs(_sec(i.header.stamp) - last) < 1e-6 for i in imu), 3.0)
        o, g, j = od[-1], gt[-1], js[-1]
        assert list(j.name) == ["wheel_left_joint", "wheel_right_joint"]
        assert len(j.position) == 2 and len(j.velocity) == 2
        # commanded wheel speeds (0.1 -+ 0.1435 * 0.5) / 0.033 rad/s
        assert j.velocity[0] == pytest.approx((0.1 - 0.1435 * 0.5) / 0.033, rel=0.1)
        assert j.velocity[1] == pytest.approx((0.1 + 0.1435 * 0.5) / 0.033, rel=0.1)
        assert j.position[1] > j.position[0] > 0.0
        # the XL430's encoders: whole ticks of 2 pi / 4096 (a side's mean: half ticks)
        for angle in j.position:
            assert 2.0 * angle * 4096 / (2.0 * math.pi) == pytest.approx(
                round(2.0 * angle * 4096 / (2.0 * math.pi)), abs=1e-6)
        assert g.header.frame_id == "world"
        # it drove about 0.1 m/s for ~3 s, turning left; odometry is a unicycle (v_y = 0)
        assert o.twist.twist.linear.y == 0.0
        assert o.twist.twist.linear.x == pytest.approx(0.1, abs=0.01)
        assert 0.1 < o.twist.twist.angular.z < 0.5       # slip: slower than commanded
        assert math.hypot(g.pose.position.x, g.pose.position.y) > 0.2
        assert _yaw(o.pose.pose.orientation) == pytest.approx(_yaw(g.pose.orientation), abs=1e-3)
        same = [i for i in imu if abs(_sec(i.header.stamp) - last) < 1e-6]
        assert same and same[-1].angular_velocity.z == pytest.approx(o.twist.twist.angular.z, abs=1e-9)
        drift = math.hypot(o.pose.pose.position.x - g.pose.position.x,
                           o.pose.pose.position.y - g.pose.position.y)
        assert drift > 0.005, "odometry should not see the lateral slide"
    finally:
        h.close()
        assert stop_node(proc) == 0, log.read_text()
