"""A test-owned simulation clock for a controller started with ``use_sim_time:=true``.

The test is the robot and the clock. Each :meth:`SimDriver.tick` publishes the sensor
samples of tick ``t`` (stamped ``t``, ahead of the clock, as the fake robot does in
lock-step), then ``/clock = t``, and waits for the controller's command for ``t``: a
TwistStamped whose header stamp is ``t``. The controller answers a sample ahead of its
clock at once, or its control timer answers at ``t``; either way there is one command per
tick, and the test reads the tick it belongs to from the stamp, never from wall time.

The controller subscribes odometry, IMU and /clock best effort: a lost sample or clock
message is sent again (same stamp, same content) until the answer comes or the bounded
wait ends. Timing assertions compare stamps with ticks; the only wall-clock quantity is
the bound on a wait.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu

from ssmr_control.ros.conversions import quaternion_from_yaw

from rosutil import RELIABLE, Harness, odom, qos

__all__ = ["SimDriver", "T0_NS", "DT_NS", "ns_to_stamp", "stamp_ns", "NAN_POSE"]

#: The first tick [ns]: ROS clocks read 0 as "no time received yet".
T0_NS = 1_000_000_000
#: One tick: the controller's default control period, 20 Hz [ns].
DT_NS = 50_000_000
#: An odometry sample whose every field is NaN.
NAN_POSE = (math.nan, math.nan, math.nan)
#: How often a tick's samples and clock are sent again while no answer came [s].
RESEND = 0.5


def ns_to_stamp(t_ns: int) -> Any:
    from builtin_interfaces.msg import Time

    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


class SimDriver:
    """Drives one sim-time controller (see the module docstring).

    Attributes:
        cmds: every command received, ``(stamp [ns], v [m/s], w [rad/s])``, in order.
        k: the index of the last tick published (``-1`` before the first).
    """

    def __init__(self, h: Harness, log: Path, *, t0_ns: int = T0_NS, dt_ns: int = DT_NS) -> None:
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

        self.h, self.log = h, log
        self.t0_ns, self.dt_ns = t0_ns, dt_ns
        self.k = -1
        self.cmds: list[tuple[int, float, float]] = []
        self.clock_pub = h.node.create_publisher(Clock, "/clock", qos(RELIABLE))
        self.odom_pub = h.node.create_publisher(Odometry, "odom", qos(RELIABLE))
        self.imu_pub = h.node.create_publisher(Imu, "imu", qos(RELIABLE))
        keep_all = QoSProfile(
            history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE
        )
        self.cmd_sub = h.node.create_subscription(TwistStamped, "cmd_vel", self._on_cmd, keep_all)

    def _on_cmd(self, m: TwistStamped) -> None:
        self.cmds.append((stamp_ns(m.header.stamp), m.twist.linear.x, m.twist.angular.z))

    def t_ns(self, k: int) -> int:
        """The time of tick ``k`` [ns]."""
        return self.t0_ns + k * self.dt_ns

    @property
    def now_ns(self) -> int:
        return self.t_ns(self.k)

    def wait_connected(self, timeout: float = 20.0) -> None:
        """Until the controller subscribes /clock, odom and imu and its cmd_vel publisher is
        matched to this driver's subscription (a command sent before that would be lost: the
        inputs are sent again, a tick's answer is not)."""
        ok = self.h.spin_until(
            lambda: (
                self.clock_pub.get_subscription_count() > 0
                and self.odom_pub.get_subscription_count() > 0
                and self.imu_pub.get_subscription_count() > 0
                and self.cmd_sub.get_publisher_count() > 0
            ),
            timeout,
        )
        assert ok, f"the controller did not connect:\n{self.tail()}"

    def tail(self, n: int = 30) -> str:
        try:
            return "\n".join(self.log.read_text(errors="replace").splitlines()[-n:])
        except OSError:
            return ""

    def command_at(self, t_ns: int) -> tuple[float, float] | None:
        """The first command stamped ``t_ns`` (to the microsecond), if one came."""
        for s, v, w in self.cmds:
            if abs(s - t_ns) < 1000:
                return v, w
        return None

    def tick(
        self,
        pose: Sequence[float] | None = (0.0, 0.0, 0.0),
        *,
        imu_yaw: float | None = None,
        stamp_offset_ns: int = 0,
        expect: bool = True,
        timeout: float = 10.0,
    ) -> tuple[float, float] | None:
        """Tick ``k + 1``: the samples (odometry at ``pose`` unless ``None``; the IMU heading
        ``imu_yaw`` [rad] unless ``None``), stamped ``t + stamp_offset_ns``, then ``/clock = t``.

        With ``expect``, wait (bounded) for the command stamped ``t`` and return it; else
        return ``None`` at once.
        """
        self.k += 1
        t = self.now_ns
        stamp = ns_to_stamp(t + stamp_offset_ns)

        def send() -> None:
            if imu_yaw is not None:
                imu = Imu()
                imu.header.stamp, imu.header.frame_id = stamp, "imu_link"
                imu.orientation = quaternion_from_yaw(imu_yaw)
                self.imu_pub.publish(imu)
            if pose is not None:
                self.odom_pub.publish(odom(*pose, stamp))
            self.clock_pub.publish(Clock(clock=ns_to_stamp(t)))

        send()
        if not expect:
            return None
        waited = 0.0
        while waited < timeout:
            if self.h.spin_until(lambda: self.command_at(t) is not None, RESEND):
                return self.command_at(t)
            waited += RESEND
            send()  # a best-effort sample or clock message was lost: the same again
        raise AssertionError(
            f"no command stamped for tick {self.k} (t = {t * 1e-9:.3f} s) within "
            f"{timeout:g} s:\n{self.tail()}"
        )

    def run(
        self, n: int, pose: Sequence[float] | None = (0.0, 0.0, 0.0), **kw: Any
    ) -> list[tuple[float, float]]:
        """``n`` ticks with the same inputs; their commands."""
        out = []
        for _ in range(n):
            c = self.tick(pose, **kw)
            assert c is not None
            out.append(c)
        return out
