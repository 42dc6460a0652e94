"""Many nodes of one class in one process: the host of ``ssmr fleet``.

``python -m ssmr_lab.fleet.host KIND --spec SPEC.json [--results OUT.json]`` builds
one node per robot of the spec, ``KIND`` being ``controller``
(:class:`~ssmr_control.ros.controller.ControllerNode`) or ``fake_robot``
(:class:`~ssmr_control.ros.fake_robot.FakeRobotNode`): the same classes that ``ros2 run``
starts, each constructed with its namespace and its own ``--ros-args`` (parameters
``-p NAME:=VALUE``, remaps such as ``-r /clock:=/tb3_0/clock``), exactly as a separate
process would receive them. All of them share one rclpy context, so the process is one DDS
participant whatever the number of robots (the localhost peer list covers only about 32),
and one executor (:func:`~ssmr_control.ros.spin.make_executor`: ``SSMR_EXECUTOR``, events by
default, also on simulated time, see :func:`main`).

The spec file::

    {"robots": [{"namespace": "/tb3_0", "ros_args": ["-p", "law:=robust", ...]}, ...]}

Taps (``--results``): the host wraps each node's publisher (not its class) and writes at
exit, per namespace, what it published, with the wall time of publication (``time.time()``,
CLOCK_REALTIME, the same in every process of the machine):

- ``controller``: each ``cmd_vel`` as ``[odom_stamp, wall, running, stamp, v, w]``: the
  header stamp of the odometry sample it answers, whether the mission was running (1/0),
  the command's stamp and its ``v`` [m/s], ``w`` [rad/s];
- ``fake_robot``: each ``odom`` as ``[stamp, wall, x, y, theta]`` (usable samples).

Joined on the odometry stamp, they give the command latency, odometry publication to
command publication (:func:`ssmr_lab.fleet.run.command_latencies`); the
samples are the run's record, as an observer subscribed to every robot would receive them,
without the cost of one.

SIGINT/SIGTERM end the spin loop; the controllers then each send their final zero command
(acknowledged, within :data:`ZERO_BUDGET` for all), and the nodes are destroyed.
A parameter set that a node refuses exits with status 2, naming the robot.
"""

from __future__ import annotations

import argparse
import gc
import json
from pathlib import Path
import sys
import time
from typing import Any, Callable, Sequence

__all__ = ["KINDS", "ZERO_BUDGET", "load_spec", "build_nodes", "main"]

KINDS = ("controller", "fake_robot")
#: Wall time for every controller's final zero to be acknowledged, together [s].
ZERO_BUDGET = 3.0
#: Tap rows kept per node at most (a long run keeps its first hour at 20 Hz).
TAP_MAX = 72000


def load_spec(path: Path) -> list[dict[str, Any]]:
    """The robots of a spec file; ValueError naming the file and the entry when malformed."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: cannot read the spec: {exc}") from None
    robots = data.get("robots") if isinstance(data, dict) else None
    if not isinstance(robots, list) or not robots:
        raise ValueError(f"{path}: expected {{'robots': [...]}} with at least one robot")
    for i, r in enumerate(robots):
        if not (
            isinstance(r, dict)
            and isinstance(r.get("namespace"), str)
            and isinstance(r.get("ros_args", []), list)
        ):
            raise ValueError(
                f"{path}: robot {i}: expected {{'namespace': str, 'ros_args': [str]}}"
            )
    return robots


def _node_class(kind: str) -> Callable[..., Any]:
    if kind == "controller":
        from ssmr_control.ros.controller import ControllerNode

        return ControllerNode
    if kind == "fake_robot":
        from ssmr_control.ros.fake_robot import FakeRobotNode

        return FakeRobotNode
    raise ValueError(f"unknown node kind {kind!r}; choose one of {', '.join(KINDS)}")


def _tap_controller(node: Any, rows: list[tuple[float, ...]]) -> None:
    """Record ``[odom_stamp, wall, running, stamp, v, w]`` for each command published."""
    from geometry_msgs.msg import TwistStamped

    from ssmr_control.control.runner import State
    from ssmr_control.ros.conversions import stamp_to_sec, twist_values

    pub, core, runner = node._cmd_pub, node._core, node._runner
    publish = pub.publish

    def tapped(msg: Any) -> None:
        publish(msg)
        if len(rows) < TAP_MAX:
            wall = time.time()
            v, w = twist_values(msg)
            stamp = (
                stamp_to_sec(msg.header.stamp) if isinstance(msg, TwistStamped) else node._now()
            )
            rows.append((core.odom_stamp, wall, float(runner.state is State.RUNNING), stamp, v, w))

    pub.publish = tapped


def _tap_fake_robot(node: Any, rows: list[tuple[float, ...]]) -> None:
    """Record ``[stamp, wall, x, y, theta]`` for each usable odometry sample published."""
    from ssmr_control.ros.conversions import odom_sample

    pub = node._odom_pub
    publish = pub.publish

    def tapped(msg: Any) -> None:
        publish(msg)
        if len(rows) < TAP_MAX:
            wall = time.time()
            s = odom_sample(msg)
            if not s.problem:
                rows.append((s.stamp, wall, s.pose.x, s.pose.y, s.pose.theta))

    pub.publish = tapped


def build_nodes(
    kind: str,
    robots: Sequence[dict[str, Any]],
    context: Any = None,
    taps: dict[str, list[tuple[float, ...]]] | None = None,
) -> list[Any]:
    """One node of ``kind`` per robot, in its namespace with its ROS arguments.

    ``taps``: filled with the timing rows by namespace (see the module docstring).
    ConfigError (the node refused its parameters) names the robot's namespace.
    """
    from ssmr_control.control.config import ConfigError

    cls = _node_class(kind)
    tap = _tap_controller if kind == "controller" else _tap_fake_robot
    nodes: list[Any] = []
    try:
        for r in robots:
            ns = r["namespace"]
            try:
                node = cls(
                    context=context,
                    namespace=ns or None,
                    cli_args=["--ros-args", *map(str, r.get("ros_args", []))],
                )
            except ConfigError as exc:
                raise ConfigError(f"{ns or '/'}/{kind}: {exc}") from None
            nodes.append(node)
            if taps is not None:
                tap(node, taps.setdefault(ns, []))
    except BaseException:
        for n in nodes:
            n.destroy_node()
        raise
    return nodes


def _send_zeros(nodes: Sequence[Any], budget: float) -> int:
    """Every controller's final zero; how many were acknowledged within ``budget`` [s]."""
    end = time.monotonic() + budget
    acked = 0
    for n in nodes:
        if hasattr(n, "publish_zero_and_wait"):
            acked += bool(n.publish_zero_and_wait(max(0.02, end - time.monotonic())))
    return acked


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point (see the module docstring)."""
    import rclpy

    from ssmr_control.ros.spin import make_executor, spin_nodes

    ap = argparse.ArgumentParser(
        prog="python -m ssmr_lab.fleet.host", description=__doc__.splitlines()[0]
    )
    ap.add_argument("kind", choices=KINDS)
    ap.add_argument(
        "--spec", type=Path, required=True, help="JSON: the robots and their ROS arguments"
    )
    ap.add_argument("--results", type=Path, help="write the timing taps and CPU here at exit")
    a = ap.parse_args(list(sys.argv[1:] if argv is None else argv))
    try:
        robots = load_spec(a.spec)
    except ValueError as exc:
        print(f"fleet_host: {exc}", file=sys.stderr)
        return 2
    taps: dict[str, list[tuple[float, ...]]] = {}
    t0 = 0.0

    def build() -> list[Any]:
        nonlocal t0
        t0 = time.monotonic()
        return build_nodes(a.kind, robots, taps=taps if a.results else None)

    def executor_for(nodes: Sequence[Any]) -> Any:
        # The events executor on simulated time too, unlike one node alone (ros/spin.py): the
        # tick it may skip comes 2-3 ticks after the first /clock, before a fleet's missions
        # start; fifty controllers on the single-threaded one ran lock-step slower than real
        # time (docs/fleet.md).
        executor = make_executor()
        # The nodes live as long as the process: keep their objects out of the collector's
        # full passes (a gen-2 collection of fifty nodes took ~80 ms, a latency spike).
        gc.freeze()
        return executor

    def started(nodes: Sequence[Any], executor: Any) -> None:
        print(
            f"fleet_host: {len(nodes)} {a.kind} node(s) on {type(executor).__name__}, built in "
            f"{time.monotonic() - t0:.2f} s",
            flush=True,
        )

    def send_zeros(nodes: Sequence[Any], end: str) -> None:
        acked = _send_zeros(nodes, ZERO_BUDGET) if rclpy.ok() else 0
        for n in nodes:
            if end and hasattr(n, "record_clean_end"):
                n.record_clean_end(end)
        if a.kind == "controller" and nodes:
            print(
                f"fleet_host: final zero acknowledged by {acked}/{len(nodes)} robot(s)", flush=True
            )

    try:
        return spin_nodes(
            "fleet_host", build, [], executor_for, started=started, before_destroy=send_zeros,
        )
    finally:
        if a.results is not None:
            a.results.write_text(
                json.dumps({"kind": a.kind, "taps": taps, "cpu_s": time.process_time()})
            )


if __name__ == "__main__":
    sys.exit(main())
