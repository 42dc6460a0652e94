"""The reference for ``ssmr bench latency``: a bare rclpy node that echoes odometry.

It subscribes ``odom`` and, for each message, publishes a fixed command on ``cmd_vel`` with
the same QoS and message type as the controller (:data:`~ssmr_control.ros.qos.SENSOR_QOS`
in, :data:`~ssmr_control.ros.qos.CMD_QOS` out, TwistStamped). The only thing it
copies is the odometry header stamp into the command's header, so the driver can pair each
command with the odometry that caused it. No control, no checks: this is the floor that
rclpy and DDS set on loopback.
"""

from __future__ import annotations

from typing import Any

from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node

from ssmr_control.ros.qos import CMD_QOS, SENSOR_QOS

__all__ = ["EchoNode", "ECHO_V", "ECHO_W"]

#: The fixed command [m/s], [rad/s].
ECHO_V = 0.05
ECHO_W = 0.1


class EchoNode(Node):
    """Odometry in, a fixed TwistStamped out, stamped with the odometry's stamp."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("echo", **kwargs)
        self._pub = self.create_publisher(TwistStamped, "cmd_vel", CMD_QOS)
        self.create_subscription(Odometry, "odom", self._on_odom, SENSOR_QOS)
        self._msg = TwistStamped()
        self._msg.twist.linear.x = ECHO_V
        self._msg.twist.angular.z = ECHO_W

    def _on_odom(self, msg: Odometry) -> None:
        self._msg.header.stamp = msg.header.stamp
        self._pub.publish(self._msg)
