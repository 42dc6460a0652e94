"""The one way both nodes run: init, spin, stop on SIGINT/SIGTERM, clean up (ros2/demos pattern).

Executor: ``rclpy.experimental.EventsExecutor`` by default (lowest latency and about half the
CPU of the single-threaded executor at 200 Hz in ``ssmr bench latency``/``cpu``, see
docs/benchmarks.md), ``SingleThreadedExecutor`` if it is not available, if
``SSMR_EXECUTOR=single`` is set, or if the node runs on simulated time (``use_sim_time``):
rclpy 7.1's EventsExecutor skips a sim-time timer tick in about one run in ten (2-3 ticks
after the first ``/clock``; measured 4 of 40 runs, 0 of 40 with the single-threaded one), and
in simulated time that timer is the stale-odometry watchdog.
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


def make_executor(sim_time: bool = False) -> Any:
    """The executor named by ``SSMR_EXECUTOR`` (``events``, the default, or ``single``);
    always the single-threaded one on simulated time (see the module docstring).
    """
    if os.environ.get("SSMR_EXECUTOR", "events") == "events" and not sim_time:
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
        executor = make_executor(bool(node.get_parameter("use_sim_time").value))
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
