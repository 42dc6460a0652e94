"""The one way the nodes run: init, spin, stop on SIGINT/SIGTERM, clean up (ros2/demos pattern).

:func:`spin_nodes` runs any number of nodes on one executor (the fleet host);
:func:`spin_node` one node (``ros2 run`` of the controller or the fake robot).

Executor: ``rclpy.experimental.EventsExecutor`` by default (lowest latency and about half the
CPU of the single-threaded executor at 200 Hz in ``ssmr bench latency``/``cpu``, see
docs/benchmarks.md), ``SingleThreadedExecutor`` if it is not available, if
``SSMR_EXECUTOR=single`` is set, or if the node runs on simulated time (``use_sim_time``):
rclpy 7.1's EventsExecutor skips a sim-time timer tick in about one run in ten (2-3 ticks
after the first ``/clock``; measured 4 of 40 runs, 0 of 40 with the single-threaded one), and
in simulated time that timer is the stale-odometry watchdog. (The controller with
``control_on_odom`` answers odometry on arrival, not on that tick, and keeps the EventsExecutor
on simulated time too: ``ssmr_control.ros.controller.executor_for``.)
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

__all__ = ["make_executor", "spin_node", "spin_nodes"]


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


def spin_nodes(
    name: str, make_nodes: Callable[[], Sequence[Node]], args: Sequence[str] | None,
    executor_for: Callable[[Sequence[Node]], Any],
    started: Callable[[Sequence[Node], Any], None] | None = None,
    before_destroy: Callable[[Sequence[Node], str], None] | None = None,
) -> int:
    """Run nodes on one executor until SIGINT/SIGTERM; exit status 2 on invalid parameters.

    ``make_nodes`` builds the nodes, ``executor_for`` makes their executor (given the nodes),
    ``started`` is called once they are all on it. Signals only set a flag, so the spin loop
    ends first; ``before_destroy(nodes, end)`` (the controllers' last zero command) is then
    called, also when rclpy is already down (it checks ``rclpy.ok()``), and before the nodes
    are removed and destroyed; only after that is rclpy shut down. ``end`` says how the loop
    ended: ``"SIGINT"``, ``"SIGTERM"`` or ``"shutdown"`` (rclpy shut down from elsewhere) for a
    clean end, ``""`` when an exception ends it (a crash: the controller then resumes).
    """
    rclpy.init(args=list(args) if args is not None else None,
               signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    signalled: list[str] = []

    def on_signal(signum: int, frame: Any) -> None:
        signalled.append(signal.Signals(signum).name)
        stop.set()

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)
    nodes: list[Node] = []
    executor: Any = None
    rc = 0
    end = ""
    try:
        nodes = list(make_nodes())
        executor = executor_for(nodes)
        for node in nodes:
            executor.add_node(node)
        if started is not None:
            started(nodes, executor)
        while rclpy.ok() and not stop.is_set():
            executor.spin_once(timeout_sec=0.1)
        end = signalled[0] if signalled else "shutdown"
    except KeyboardInterrupt:
        end = "SIGINT"
    except ExternalShutdownException:
        end = "shutdown"
    except ConfigError as exc:
        print(f"{name}: invalid parameters: {exc}", file=sys.stderr)
        rc = 2
    finally:
        if before_destroy is not None:
            before_destroy(nodes, end)
        for node in nodes:
            if executor is not None:
                executor.remove_node(node)
            node.destroy_node()
        rclpy.try_shutdown()
    return rc


def spin_node(
    name: str, make_node: Callable[[], Node], args: Sequence[str] | None,
    before_destroy: Callable[[Node, str], None] | None = None,
    executor_for: Callable[[Sequence[Node]], Any] | None = None,
) -> int:
    """Run one node until SIGINT/SIGTERM (:func:`spin_nodes`); exit status 2 on invalid
    parameters. The executor is ``executor_for([node])``, by default :func:`make_executor`
    for the node's ``use_sim_time``; ``before_destroy(node, end)`` runs only while rclpy is up.
    """

    def last(nodes: Sequence[Node], end: str) -> None:
        if before_destroy is not None and nodes and rclpy.ok():
            before_destroy(nodes[0], end)

    return spin_nodes(
        name, lambda: [make_node()], args,
        executor_for or (
            lambda nodes: make_executor(bool(nodes[0].get_parameter("use_sim_time").value))),
        before_destroy=last,
    )
