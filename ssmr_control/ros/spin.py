"""The one way both nodes run: init, spin, stop on SIGINT/SIGTERM, clean up (ros2/demos pattern).

Executor: ``rclpy.experimental.EventsExecutor`` by default (lowest latency and about half the
CPU of the single-threaded executor at 200 Hz in ``ssmr bench latency``/``cpu``, see
docs/benchmarks.md), ``SingleThreadedExecutor`` if it is not available or if
``SSMR_EXECUTOR=single`` is set.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from typing import Any, Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from ssmr_control.control.config import ConfigError

__all__ = ["make_executor", "spin_node"]


def make_executor() -> Any:
    """The executor named by ``SSMR_EXECUTOR`` (``events``, the default, or ``single``)."""
    if os.environ.get("SSMR_EXECUTOR", "events") == "events":
        try:
            from rclpy.experimental import EventsExecutor

            return EventsExecutor()
        except (ImportError, RuntimeError):  # pragma: no cover - older rclpy
            pass
    return SingleThreadedExecutor()


def spin_node(
    name: str, make_node: Callable[[], Node], args: Sequence[str] | None,
    before_destroy: Callable[[Node], None] | None = None,
) -> int:
    """Run one node until SIGINT/SIGTERM; exit status 2 on invalid parameters.

    Signals only set a flag, so the spin loop ends first; ``before_destroy`` (the controller's
    last zero command) then still has a working rclpy, and only after it is rclpy shut down.
    """
    rclpy.init(args=list(args) if args is not None else None,
               signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stop.set())
    node: Node | None = None
    rc = 0
    try:
        node = make_node()
        executor = make_executor()
        executor.add_node(node)
        while rclpy.ok() and not stop.is_set():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ConfigError as exc:
        print(f"{name}: invalid parameters: {exc}", file=sys.stderr)
        rc = 2
    finally:
        if node is not None:
            if before_destroy is not None and rclpy.ok():
                before_destroy(node)
            node.destroy_node()
        rclpy.try_shutdown()
    return rc
