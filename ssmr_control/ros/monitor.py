"""An in-process observer for ``ssmr bringup``: records what travels over DDS.

It subscribes ``odom``, ``cmd_vel`` and the controller's latched ``~/status`` into a
:class:`~ssmr_control.evaluation.report.RunRecord`;
:func:`~ssmr_control.evaluation.report.run_metrics` turns it into the numbers of
``ssmr sim mission``.
"""

from __future__ import annotations

import json
from typing import Any

from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from std_msgs.msg import String
from std_srvs.srv import Trigger

from ssmr_control.evaluation.report import (
    METRIC_KEYS,
    TERMINAL,
    RunRecord,
    run_metrics,
    run_series,
)
from ssmr_control.ros.conversions import odom_sample, stamp_to_sec, twist_values
from ssmr_control.ros.qos import OBS_CMD_QOS, OBS_SENSOR_QOS, OBS_STATUS_QOS

__all__ = ["Monitor", "RunRecord", "run_metrics", "run_series", "METRIC_KEYS", "TERMINAL"]


class Monitor(Node):
    """Records ``odom``, ``cmd_vel`` and ``<controller>/status``; calls ``<controller>/start``."""

    def __init__(self, *, stamped: bool = True, controller: str = "/controller",
                 name: str = "ssmr_monitor", **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.record = RunRecord()
        self.create_subscription(Odometry, "odom", self._on_odom, OBS_SENSOR_QOS)
        self.create_subscription(TwistStamped if stamped else Twist, "cmd_vel", self._on_cmd,
                                 OBS_CMD_QOS)
        self.create_subscription(String, f"{controller}/status", self._on_status, OBS_STATUS_QOS)
        self.start_client = self.create_client(Trigger, f"{controller}/start")

    def _on_odom(self, msg: Odometry) -> None:
        s = odom_sample(msg)
        if not s.problem:
            self.record.odom.append((s.stamp, s.pose.x, s.pose.y, s.pose.theta))

    def _on_cmd(self, msg: Twist | TwistStamped) -> None:
        v, w = twist_values(msg)
        if isinstance(msg, TwistStamped):
            t = stamp_to_sec(msg.header.stamp)
        else:
            t = self.get_clock().now().nanoseconds * 1e-9
        self.record.cmd.append((t, v, w))

    def _on_status(self, msg: String) -> None:
        try:
            self.record.status.append(json.loads(msg.data))
        except ValueError:
            self.get_logger().warning(f"unreadable status: {msg.data[:80]!r}")
