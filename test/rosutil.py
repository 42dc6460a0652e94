"""Helpers for tests over real DDS (loopback; conftest.py sets the domain and the range).

Every wait is bounded. Node processes are children of the test; they are stopped with
SIGINT and, if they hang, SIGKILL, by their own pid only.

rclpy is imported only when a :class:`Harness` is made, not when a test module is
collected (test_smoke_core checks that importing the core alone does not load rclpy).
QoS profiles are named here (``RELIABLE``, ...) and built by :func:`qos`.
"""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.srv import GetParameters, SetParameters
from std_msgs.msg import String
from std_srvs.srv import Trigger

REPO = Path(__file__).resolve().parents[1]
MISSIONS = REPO / "config" / "missions"

RELIABLE, BEST_EFFORT, LATCHED = "reliable", "best_effort", "latched"


def spin_until(executor: Any, cond: Callable[[], bool], timeout: float, step: float = 0.02) -> bool:
    """Spin ``executor`` until ``cond()`` holds or ``timeout`` [s] passes; the final ``cond()``."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        executor.spin_once(timeout_sec=step)
    return cond()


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


def start_node(name: str, params: Sequence[str], log: Path, ros_args: Sequence[str] = ()) -> subprocess.Popen[bytes]:
    """Start ``ssmr_control.nodes.<name>`` as a child with ``--ros-args [ros_args] -p`` parameters."""
    cmd = [sys.executable, "-m", f"ssmr_control.ros.{name}", "--ros-args", *ros_args]
    for p in params:
        cmd += ["-p", p]
    out = open(log, "wb")
    try:
        return subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, preexec_fn=_die_with_parent)
    finally:
        out.close()


def _die_with_parent() -> None:  # runs in the child
    """Linux: SIGTERM to the node if the test process dies (no node outlives a killed run)."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def stop_node(p: subprocess.Popen[bytes], sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
    """Send ``sig`` and wait; SIGKILL after ``timeout`` [s]. Returns the exit code."""
    if p.poll() is None:
        p.send_signal(sig)
    try:
        return p.wait(timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()
        raise AssertionError(f"process {p.args[2]} did not exit within {timeout} s after signal {sig}")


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


class Harness:
    """A test-side rclpy node in its own context, with bounded spinning."""

    def __init__(self, name: str = "test_harness") -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions

        self.context = rclpy.Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def close(self) -> None:
        import rclpy

        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def now(self) -> Any:
        return self.node.get_clock().now().to_msg()

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.02, max(0.0, end - time.monotonic())))

    def spin_until(self, cond: Callable[[], bool], timeout: float) -> bool:
        return spin_until(self.executor, cond, timeout)

    def call(self, srv_type: Any, name: str, request: Any, timeout: float = 10.0) -> Any:
        client = self.node.create_client(srv_type, name)
        try:
            assert self.spin_until(client.service_is_ready, timeout), f"service {name} not available"
            fut = client.call_async(request)
            assert self.spin_until(fut.done, timeout), f"service {name} did not answer"
            return fut.result()
        finally:
            self.node.destroy_client(client)

    def trigger(self, name: str) -> Trigger.Response:
        return self.call(Trigger, name, Trigger.Request())

    def set_params(self, node: str, **values: Any) -> list[Any]:
        """Set parameters one by one through the node's service; returns the results."""
        from rclpy.parameter import Parameter

        req = SetParameters.Request()
        req.parameters = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
        return list(self.call(SetParameters, f"{node}/set_parameters", req).results)

    def get_params(self, node: str, *names: str) -> list[Any]:
        from rclpy.parameter import Parameter

        req = GetParameters.Request(names=list(names))
        res = self.call(GetParameters, f"{node}/get_parameters", req)
        return [Parameter.from_parameter_msg(ParameterMsg(name=n, value=v)).value for n, v in zip(names, res.values)]


class StatusWatch:
    """Keeps the controller's latched status (JSON) as it arrives."""

    def __init__(self, h: Harness, topic: str = "/controller/status") -> None:
        self.history: list[dict[str, Any]] = []
        h.node.create_subscription(String, topic, lambda m: self.history.append(json.loads(m.data)), qos(LATCHED))

    @property
    def last(self) -> dict[str, Any]:
        return self.history[-1] if self.history else {}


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
