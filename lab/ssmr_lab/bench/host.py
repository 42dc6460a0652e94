"""Run one node under a chosen executor.

    python -m ssmr_lab.bench.host NODE --executor E --ros-args ...

Nodes:

``controller``
    :class:`ssmr_control.ros.controller.ControllerNode`, unchanged.
``echo``
    :class:`~.echo.EchoNode`, the bare rclpy reference.
``fake_robot``
    :class:`ssmr_control.ros.fake_robot.FakeRobotNode`, unchanged.

Executors: ``single`` (``SingleThreadedExecutor``), ``events``
(``rclpy.experimental.EventsExecutor``), ``multi`` (``MultiThreadedExecutor``, 2 threads).
rclpy is imported only when a node or an executor is made, so the names above can be read
without ROS (the ``ssmr`` parser does). Each is spun with ``spin_once(timeout_sec=0.1)`` in a
loop, as the nodes' own ``main`` does, so SIGINT/SIGTERM only set a flag and the node shuts
down cleanly (the controller sends its final zero first).
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from typing import Any, Sequence

__all__ = ["EXECUTORS", "NODE_NAMES", "make_executor", "make_node", "main"]

EXECUTORS = ("single", "events", "multi")
NODE_NAMES = ("controller", "echo", "fake_robot")


def make_executor(name: str, context: Any = None) -> Any:
    """An rclpy executor by name (see the module docstring)."""
    from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor

    if name == "single":
        return SingleThreadedExecutor(context=context)
    if name == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    if name == "multi":
        return MultiThreadedExecutor(num_threads=2, context=context)
    raise ValueError(f"unknown executor {name!r}; choose one of {', '.join(EXECUTORS)}")


def make_node(name: str, context: Any = None) -> Any:
    """Construct node ``name`` (see the module docstring)."""
    if name == "controller":
        from ssmr_control.ros.controller import ControllerNode

        return ControllerNode(context=context)
    if name == "echo":
        from ssmr_lab.bench.echo import EchoNode

        return EchoNode(context=context)
    if name == "fake_robot":
        from ssmr_control.ros.fake_robot import FakeRobotNode

        return FakeRobotNode(context=context)
    raise ValueError(f"unknown node {name!r}; choose one of {', '.join(NODE_NAMES)}")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point (see the module docstring)."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    argv = list(sys.argv[1:] if argv is None else argv)
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        own, ros = argv[:i], argv[i:]
    else:
        own, ros = argv, []
    ap = argparse.ArgumentParser(prog="python -m ssmr_lab.bench.host",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("node", choices=NODE_NAMES)
    ap.add_argument("--executor", choices=EXECUTORS, default="single")
    a = ap.parse_args(own)
    rclpy.init(args=[f"bench-{a.node}", *ros], signal_handler_options=SignalHandlerOptions.NO)
    flag = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: flag.set())
    node: Any = None
    try:
        node = make_node(a.node)
        executor = make_executor(a.executor)
        executor.add_node(node)
        while rclpy.ok() and not flag.is_set():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            if rclpy.ok() and hasattr(node, "publish_zero_and_wait"):
                node.publish_zero_and_wait()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
