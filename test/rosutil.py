"""Helpers for tests over real DDS (loopback; conftest.py sets the domain and the range).

Every wait is bounded. Node processes are children of the test, started and stopped by the
package's one child helper (:mod:`ssmr_control.orchestration.procs`): SIGINT and, if they
hang, SIGTERM and SIGKILL, by their own pid only; a parent-death signal ends them with a
killed test run.

rclpy is imported only when a :class:`Harness` is made, not when a test module is
collected (test_smoke_core checks that importing the core alone does not load rclpy).
QoS profiles are named here (``RELIABLE``, ...) and built by :func:`qos`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import signal
import subprocess
import time
from typing import Any, Callable, Iterable, Sequence

from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.srv import GetParameters
from std_msgs.msg import String

from ssmr_control.orchestration import procs
from ssmr_control.orchestration.procs import EXIT_GRACE, Session, spin_until

__all__ = ["spin_until", "start_node", "stop_node", "close_and_stop", "Harness"]

REPO = Path(__file__).resolve().parents[1]
MISSIONS = REPO / "config" / "missions"

RELIABLE, BEST_EFFORT, LATCHED = "reliable", "best_effort", "latched"


def qos(name: str) -> Any:
    """The QoS profile called ``name``: reliable or best effort (depth 10), or latched."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    if name == LATCHED:
        # Keep every sample an observer receives: a status replaced a millisecond later must
        # still be seen (depth 1 would let the executor read only the newest).
        from rclpy.qos import HistoryPolicy

        return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
    rel = ReliabilityPolicy.RELIABLE if name == RELIABLE else ReliabilityPolicy.BEST_EFFORT
    return QoSProfile(depth=10, reliability=rel)


def start_node(name: str, params: Sequence[str], log: Path,
               ros_args: Sequence[str] = ()) -> subprocess.Popen[bytes]:
    """Start ``ssmr_control.ros.<name>`` as a child (``--ros-args [ros_args] -p params``)."""
    return procs.start_node(name, params, log, ros_args).proc


def stop_node(p: subprocess.Popen[bytes], sig: int = signal.SIGINT,
              timeout: float = EXIT_GRACE) -> int:
    """Send ``sig`` and wait; the exit code. AssertionError if it had to be escalated
    (the node did not exit within ``timeout`` [s] after ``sig``)."""
    t0 = time.monotonic()
    code = procs.stop(p, sig, timeout)
    if time.monotonic() - t0 >= timeout:
        raise AssertionError(f"process {p.args[2]} did not exit within {timeout} s "
                             f"after signal {sig}")
    return code


def close_and_stop(h: Harness, *nodes: subprocess.Popen[bytes] | None) -> list[int]:
    """Close the harness, then :func:`stop_node` every node that was started (not None);
    their exit codes."""
    h.close()
    return [stop_node(p) for p in nodes if p is not None]


def write_mission(path: Path, waypoints: Iterable[tuple[float, float, float]], *, tolerance: float = 0.1,
                  goal_tolerance: float = 1e-3, name: str = "test") -> Path:
    """A mission YAML file."""
    lines = [f"name: {name}", f"tolerance: {tolerance}", f"goal_tolerance: {goal_tolerance}", "waypoints:"]
    lines += [f"  - {{x: {x}, y: {y}, theta: {t}}}" for x, y, t in waypoints]
    path.write_text("\n".join(lines) + "\n")
    return path


def odom(x: float, y: float, theta: float, stamp: Any) -> Odometry:
    """An Odometry message at a planar pose."""
    m = Odometry()
    m.header.stamp = stamp
    m.header.frame_id = "odom"
    m.child_frame_id = "base_footprint"
    m.pose.pose.position.x = x
    m.pose.pose.position.y = y
    m.pose.pose.orientation.z = math.sin(theta / 2.0)
    m.pose.pose.orientation.w = math.cos(theta / 2.0)
    return m


def cmd_values(msg: Twist | TwistStamped) -> tuple[float, float]:
    t = msg.twist if isinstance(msg, TwistStamped) else msg
    return t.linear.x, t.angular.z


class Harness(Session):
    """A test-side rclpy node in its own context, with bounded spinning (:class:`Session`);
    a service that is missing or silent fails the test."""

    def __init__(self, name: str = "test_harness") -> None:
        super().__init__(name)

    def now(self) -> Any:
        return self.node.get_clock().now().to_msg()

    def call(self, srv_type: Any, name: str, request: Any, timeout: float = 10.0) -> Any:
        try:
            return super().call(srv_type, name, request, timeout)
        except TimeoutError as exc:
            raise AssertionError(str(exc)) from None

    def get_params(self, node: str, *names: str) -> list[Any]:
        from rclpy.parameter import Parameter

        req = GetParameters.Request(names=list(names))
        res = self.call(GetParameters, f"{node}/get_parameters", req)
        return [Parameter.from_parameter_msg(ParameterMsg(name=n, value=v)).value for n, v in zip(names, res.values)]


class StatusWatch:
    """Keeps the controller's latched status (JSON) as it arrives, with the receipt time
    (monotonic) of each in ``times``."""

    def __init__(self, h: Harness, topic: str = "/controller/status") -> None:
        self.history: list[dict[str, Any]] = []
        self.times: list[float] = []
        h.node.create_subscription(String, topic, self._on, qos(LATCHED))

    def _on(self, m: String) -> None:
        self.times.append(time.monotonic())
        self.history.append(json.loads(m.data))

    @property
    def last(self) -> dict[str, Any]:
        return self.history[-1] if self.history else {}

    def timed(self) -> list[tuple[float, dict[str, Any]]]:
        """``(receipt time, status)`` of every status so far."""
        return list(zip(self.times, self.history))

    def since(self, t: float) -> list[dict[str, Any]]:
        """The statuses received at or after ``t`` (monotonic)."""
        return [s for tt, s in self.timed() if tt >= t]


class CmdWatch:
    """Records cmd_vel with the receipt time (monotonic)."""

    def __init__(self, h: Harness, stamped: bool = True, topic: str = "cmd_vel") -> None:
        self.samples: list[tuple[float, float, float]] = []
        h.node.create_subscription(TwistStamped if stamped else Twist, topic, self._on, qos(RELIABLE))

    def _on(self, msg: Any) -> None:
        v, w = cmd_values(msg)
        self.samples.append((time.monotonic(), v, w))

    def since(self, t: float) -> list[tuple[float, float, float]]:
        return [s for s in self.samples if s[0] >= t]


class OdomSource:
    """Publishes a fixed (or changing) odometry at ``rate`` [Hz] while ``enabled``."""

    def __init__(self, h: Harness, pose: tuple[float, float, float] = (0.0, 0.0, 0.0), *,
                 rate: float = 20.0, profile: str = RELIABLE, topic: str = "odom") -> None:
        self.h = h
        self.pose = pose
        self.enabled = True
        self.override: Callable[[Odometry], None] | None = None
        self.pub = h.node.create_publisher(Odometry, topic, qos(profile))
        self.last_sent = -math.inf
        h.node.create_timer(1.0 / rate, self._tick)

    def _tick(self) -> None:
        if not self.enabled:
            return
        m = odom(*self.pose, self.h.now())
        if self.override is not None:
            self.override(m)
        self.pub.publish(m)
        self.last_sent = time.monotonic()
