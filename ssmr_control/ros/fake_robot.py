"""``fake_robot``: a kinematic skid-steering TurtleBot3 stand-in (eq. 2) on ROS 2.

It subscribes ``cmd_vel`` (Twist or TwistStamped), integrates eq. 2 with its own ``x_icr`` at
``integration_dt`` (:class:`~ssmr_control.sim.plant.SkidSteerPlant`) and publishes, at
``publish_rate``, what ``turtlebot3_node`` publishes: ``odom`` (``odom`` -> ``base_footprint``,
twist in the child frame with the lateral ``v_y = -x_ICR w``), ``imu`` (``imu_link``) and
``joint_states`` (four wheels from the eq. 20 track speeds). Optionally ``/tf``. As a
motion-capture system would, it also publishes the true pose, before any sensor fault
(``faults``), as ``ground_truth/pose`` (PoseStamped in ``world``, which is ``odom`` at start
and after a reset).

Run it as ``ros2 run ssmr_control fake_robot`` or ``ssmr node fake_robot --ros-args ...``.

**Physics** (``plant:=mujoco``): the TurtleBot3-SSMR in MuJoCo
(:class:`~ssmr_control.sim.mujoco_plant.MujocoPlant`, parameters ``mujoco.*``, friction patches
from ``mujoco.friction_file``): slip emerges from contact, XL430 servos drive the wheels. It
then publishes what ``turtlebot3_node`` publishes: ``odom`` (the encoders' wheel travel along
the IMU heading, ``v_y = 0``), ``imu`` and ``joint_states`` with ``wheel_left_joint`` and
``wheel_right_joint`` (encoder ticks, velocities in the servos' units); ``ground_truth/pose``
is then the true pose of ``base_footprint``. ``mujoco`` is imported only then.

**Lock-step** (``lockstep:=true``): the fake robot owns simulated time. It publishes its
state stamped ``t`` and then ``/clock = t``, waits until the controller (running with
``use_sim_time:=true``) answers with a command for ``t`` (a TwistStamped stamped ``>= t``,
or any Twist), integrates eq. 2 to ``t + lockstep_dt`` and repeats. Without an answer
within ``lockstep_wait`` of wall time it steps anyway, so time never runs slower than real
time (an idle controller sends nothing). While the last answer commanded motion (or a late
answer did, one for a step already taken without it) it waits up to ``lockstep_patience``
instead (with a warning when that runs out): a controller slowed down by a loaded machine is
waited for, so a mission's simulated course does not depend on the machine's load. A sample
that the sensor faults dropped (``drop30``) is not waited for beyond ``lockstep_wait``: a
controller that steps on odometry has nothing to answer, and the last command holds. A mission
then runs as fast as the round trip allows.

**Cost per tick**: a topic with no matched subscriber is not built or serialised (all of them
are volatile, so nobody could have received it), and the messages are reused rather than
allocated per tick; the fault stages and noise streams still run for every sample, so what a
subscriber sees does not depend on who else listens.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any, Sequence

from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger

from ssmr_control.control.config import ConfigError
from ssmr_control.control.robot_config import (
    FAKE_ROBOT_PARAMS,
    FakeRobotConfig,
    build_plant,
    fake_robot_config,
)
from ssmr_control.core.model import WHEEL_RADIUS
from ssmr_control.ros.conversions import set_stamp, stamp_to_sec, twist_values
from ssmr_control.ros.parameters import declare_all, merged_values, values_of
from ssmr_control.ros.qos import CLOCK_QOS, CMD_QOS, SENSOR_PUB_QOS
from ssmr_control.ros.spin import spin_node
from ssmr_control.sim.fault_config import Sensors, describe
from ssmr_control.sim.faults import build_stages
from ssmr_control.sim.plant import Measurement

__all__ = ["FakeRobotNode", "main", "WHEEL_JOINTS", "TB3_JOINTS"]

#: turtlebot3_node's joint names (plant:=mujoco), left then right.
TB3_JOINTS = ("wheel_left_joint", "wheel_right_joint")
#: Frame of ground_truth/pose (the motion-capture world; odom's origin at start and reset).
MOCAP_FRAME = "world"
#: Joint names, left wheels then right wheels.
WHEEL_JOINTS = ("wheel_front_left_joint", "wheel_rear_left_joint",
                "wheel_front_right_joint", "wheel_rear_right_joint")
#: Standard gravity for the IMU's linear acceleration [m/s^2].
GRAVITY = 9.80665
#: Lock-step simulated time starts here [ns]: ROS clocks read 0 as "no time received yet".
LOCKSTEP_T0_NS = 1_000_000_000


class FakeRobotNode(Node):
    """The fake robot node (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("fake_robot", **kwargs)
        try:
            declare_all(self, FAKE_ROBOT_PARAMS)
            self._cfg = cfg = fake_robot_config(values_of(self, FAKE_ROBOT_PARAMS))
            if cfg.lockstep and self.get_parameter("use_sim_time").value:
                raise ConfigError("lockstep: the fake robot publishes /clock itself; do not set "
                                  "use_sim_time")
        except ConfigError:      # bad start-up values: one line, exit status 2 (ros/spin.py)
            self.destroy_node()
            raise
        self._t_ns = LOCKSTEP_T0_NS
        self._step_ns = int(round(cfg.lockstep_dt * 1e9))
        self._awaiting = time.monotonic()
        self._moving = False  # the last lock-step answer commanded motion
        self._lost = False    # the sensor faults dropped the sample of this lock-step tick
        self.steps = 0
        self.plant, self.sensors = build_plant(cfg, self._now())
        self._pending: FakeRobotConfig | None = None
        cmd_type = TwistStamped if cfg.use_stamped_cmd_vel else Twist
        self.create_subscription(cmd_type, "cmd_vel", self._on_cmd, CMD_QOS)
        self._odom_pub = self.create_publisher(Odometry, "odom", SENSOR_PUB_QOS)
        self._imu_pub = self.create_publisher(Imu, "imu", SENSOR_PUB_QOS)
        self._joint_pub = self.create_publisher(JointState, "joint_states", SENSOR_PUB_QOS)
        self._truth_pub = self.create_publisher(PoseStamped, "ground_truth/pose", SENSOR_PUB_QOS)
        self._tf_pub = None
        if cfg.publish_tf:
            try:
                from tf2_msgs.msg import TFMessage
                self._tf_pub = self.create_publisher(TFMessage, "/tf", 10)
                self._tf_type = TFMessage
            except ImportError:
                self.get_logger().warning("publish_tf: tf2_msgs is not installed; no /tf")
        self.create_service(Trigger, "~/reset", self._on_reset)
        self._make_messages()
        if cfg.lockstep:
            self._clock_pub = self.create_publisher(Clock, "/clock", CLOCK_QOS)
            # wall clock
            self.create_timer(min(0.01, 0.5 * cfg.lockstep_wait), self._on_lock_wait)
            self._lock_publish(self.plant.measure())
            self._publish_timer = None
        else:
            self._publish_timer = self.create_timer(1.0 / cfg.publish_rate, self._on_publish)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self.get_logger().info(
            (f"odometry of the {cfg.odom_point.upper()} point (x_icr={cfg.x_icr:g} m, plant "
             f"x_icr={self.plant.x_icr:g} m)" if cfg.plant == "kinematic" else
             f"plant=mujoco ({cfg.mujoco})")
            + f", cmd_vel={cmd_type.__name__}, faults: {describe(cfg.faults)}, "
            f"start=({cfg.initial_pose.x:g}, {cfg.initial_pose.y:g}, {cfg.initial_pose.theta:g})"
            + (f", lock-step {cfg.lockstep_dt:g} s" if cfg.lockstep else "")
        )

    def _now(self) -> float:
        """Plant time [s]: simulated in lock-step, else the node clock."""
        if self._cfg.lockstep:
            return self._t_ns * 1e-9
        return self.get_clock().now().nanoseconds * 1e-9

    # -- lock-step -----------------------------------------------------------------------
    def _lock_publish(self, m: Measurement) -> None:
        """State at t first, then /clock = t: the controller's step at t sees this state."""
        self._lost = not self._publish(m)
        clock = self._clock_msg
        set_stamp(clock.clock, self._t_ns * 1e-9)
        self._clock_pub.publish(clock)
        self._awaiting = time.monotonic()

    def _lock_step(self) -> None:
        self._t_ns += self._step_ns
        self.steps += 1
        self._lock_publish(self.plant.advance(self._t_ns * 1e-9))

    def _on_lock_wait(self) -> None:
        cfg = self._cfg
        waited = time.monotonic() - self._awaiting
        # A sample the sensor faults dropped gets no answer from a controller that steps on
        # odometry: it costs at most lockstep_wait, and the last command holds, as on a robot.
        patient = self._moving and not self._lost
        if waited < (cfg.lockstep_patience if patient else cfg.lockstep_wait):
            return
        if patient:
            self.get_logger().warning(
                f"lock-step: no command for t = {self._t_ns * 1e-9:.3f} s within "
                f"lockstep_patience ({cfg.lockstep_patience:g} s of wall time); stepping on "
                "with the last one", throttle_duration_sec=5.0)
            self._moving = False
        self._lock_step()

    def _on_cmd(self, msg: Twist | TwistStamped) -> None:
        now = self._now()
        if self._cfg.lockstep:
            v, w = twist_values(msg)
            self.plant.command(v, w, now)
            if not isinstance(msg, TwistStamped) or stamp_to_sec(msg.header.stamp) >= now - 1e-6:
                self._moving = v != 0.0 or w != 0.0
                self._lock_step()       # the controller answered for t: go on
            elif v != 0.0 or w != 0.0:
                # A late answer (for a step already taken without it) that commands motion:
                # the controller is running, only slower than lockstep_wait. Wait for it from
                # now on (lockstep_patience), or a loaded machine would keep every answer one
                # step late and the course would depend on the load.
                self._moving = True
            return
        self.plant.advance(now)  # the previous command holds until now
        v, w = twist_values(msg)
        self.plant.command(v, w, now)

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self._rebuild_faults()          # fresh lag, delay queues and random streams
        self.plant.reset(self._cfg.initial_pose)
        self.plant.t = self._now()
        p = self.plant.pose
        response.success, response.message = True, f"reset to ({p.x:g}, {p.y:g}, {p.theta:g})"
        self._publish(self.plant.measure())
        return response

    def _on_publish(self) -> None:
        self._publish(self.plant.advance(self._now()))

    # -- parameters ----------------------------------------------------------------------
    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Validate the whole would-be configuration (fault names too); keep the old one if bad."""
        try:
            cfg = fake_robot_config(merged_values(self, FAKE_ROBOT_PARAMS, params))
        except ConfigError as exc:
            self.get_logger().warning(f"parameter change rejected: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        self._pending = cfg
        return SetParametersResult(successful=True)

    def _on_parameters_set(self, params: list[Parameter]) -> None:
        """Apply an accepted change: plant constants, faults; the robot stays where it is."""
        if self._pending is None:
            return
        cfg, old = self._pending, self._cfg
        self._pending = None
        self._cfg = cfg
        p = self.plant
        p.advance(self._now())            # the old settings hold until now
        p.c, p.cmd_timeout = cfg.c, cfg.cmd_timeout
        if cfg.plant == "kinematic":
            p.dt = cfg.integration_dt
        p.initial_pose = cfg.initial_pose
        self._rebuild_faults()
        if self._publish_timer is not None and cfg.publish_rate != old.publish_rate:
            self.destroy_timer(self._publish_timer)
            self._publish_timer = self.create_timer(1.0 / cfg.publish_rate, self._on_publish)
        if cfg.faults != old.faults:
            self.get_logger().info(f"faults: {describe(cfg.faults)}")

    def _rebuild_faults(self) -> None:
        """New fault stages from the current configuration (state and random streams restart)."""
        if self._cfg.plant == "mujoco":       # keep the compiled model, renew the stages
            cmd_stages, meas_stages = build_stages(self._cfg.faults, self._cfg.fault_seed)
            self.plant.stages = list(cmd_stages)
            self.sensors = Sensors(meas_stages, self.plant.t)
            return
        fresh, self.sensors = build_plant(self._cfg, self.plant.t)
        self.plant.stages = fresh.stages
        self.plant.x_icr = fresh.x_icr

    # -- output --------------------------------------------------------------------------
    def _make_messages(self) -> None:
        """The messages reused on every tick (rclpy serialises on publish)."""
        self._clock_msg = Clock()
        self._truth_msg = PoseStamped()
        self._truth_msg.header.frame_id = MOCAP_FRAME
        self._odom_msg = odom = Odometry()
        for i in (0, 7, 14, 21, 28, 35):
            odom.pose.covariance[i] = 1e-4
            odom.twist.covariance[i] = 1e-4
        self._imu_msg = imu = Imu()
        imu.linear_acceleration.z = GRAVITY
        self._joint_msg = js = JointState()
        # turtlebot3_node (plant:=mujoco): one joint per side
        js.name = list(TB3_JOINTS if self._cfg.plant == "mujoco" else WHEEL_JOINTS)
        self._tf_msg: Any = None
        if self._tf_pub is not None:
            from geometry_msgs.msg import TransformStamped
            self._tf_msg = self._tf_type(transforms=[TransformStamped()])

    def _publish(self, m: Measurement) -> bool:
        """Publish ``m`` as the sensors report it: nothing when dropped; a delayed sample with
        its own (older) stamp; the IMU heading with the IMU's bias and drift. A topic with no
        matched subscriber is skipped (the sensor stages run all the same).

        Returns whether a sample went out (False when the faults dropped it).
        """
        if self._truth_pub.get_subscription_count():
            self._publish_truth(m)     # motion capture: a separate system, no sensor faults
        sensed = self.sensors(m)
        if sensed is None:
            return False
        m, imu_theta = sensed
        cfg = self._cfg
        qz, qw = math.sin(0.5 * m.pose.theta), math.cos(0.5 * m.pose.theta)  # yaw about z
        # The IMU first: a controller that steps on odometry (control_on_odom) and takes its
        # heading from the IMU then has the IMU sample of the same instant.
        if self._imu_pub.get_subscription_count():
            imu = self._imu_msg
            set_stamp(imu.header.stamp, m.t)
            imu.header.frame_id = cfg.imu_frame
            imu.orientation.z = math.sin(0.5 * imu_theta)
            imu.orientation.w = math.cos(0.5 * imu_theta)
            imu.angular_velocity.z = float(m.w)
            imu.linear_acceleration.y = float(m.v * m.w)   # centripetal, body frame
            self._imu_pub.publish(imu)

        if self._odom_pub.get_subscription_count():
            odom = self._odom_msg
            set_stamp(odom.header.stamp, m.t)
            odom.header.frame_id = cfg.odom_frame
            odom.child_frame_id = cfg.base_frame
            pose, twist = odom.pose.pose, odom.twist.twist
            pose.position.x, pose.position.y = float(m.pose.x), float(m.pose.y)
            pose.orientation.z, pose.orientation.w = qz, qw
            twist.linear.x, twist.linear.y = float(m.v), float(m.v_y)
            twist.angular.z = float(m.w)
            self._odom_pub.publish(odom)

        if self._joint_pub.get_subscription_count():
            js = self._joint_msg
            set_stamp(js.header.stamp, m.t)
            wl, wr = m.v_left / WHEEL_RADIUS, m.v_right / WHEEL_RADIUS
            if cfg.plant == "mujoco":
                js.position = [m.wheel_angle_left, m.wheel_angle_right]
                js.velocity = [wl, wr]
            else:
                js.position = [m.wheel_angle_left, m.wheel_angle_left, m.wheel_angle_right,
                               m.wheel_angle_right]
                js.velocity = [wl, wl, wr, wr]
            self._joint_pub.publish(js)

        if self._tf_pub is not None and self._tf_pub.get_subscription_count():
            tf = self._tf_msg.transforms[0]
            set_stamp(tf.header.stamp, m.t)
            tf.header.frame_id, tf.child_frame_id = cfg.odom_frame, cfg.base_frame
            tf.transform.translation.x = float(m.pose.x)
            tf.transform.translation.y = float(m.pose.y)
            tf.transform.rotation.z, tf.transform.rotation.w = qz, qw
            self._tf_pub.publish(self._tf_msg)
        return True

    def _publish_truth(self, m: Measurement) -> None:
        """``ground_truth/pose``: the true pose of base_footprint (MuJoCo) or of the tracked
        point (the kinematic plant's state), before any sensor fault.
        """
        gt, truth = self._truth_msg, m.ground_truth if m.ground_truth is not None else m.pose
        set_stamp(gt.header.stamp, m.t)
        gt.pose.position.x, gt.pose.position.y = float(truth.x), float(truth.y)
        gt.pose.orientation.z = math.sin(0.5 * truth.theta)
        gt.pose.orientation.w = math.cos(0.5 * truth.theta)
        self._truth_pub.publish(gt)


def main(args: Sequence[str] | None = None) -> int:
    """Entry point (``ros2 run ssmr_control fake_robot``); exits cleanly on SIGINT/SIGTERM."""
    return spin_node("fake_robot", FakeRobotNode, args)


if __name__ == "__main__":
    sys.exit(main())
