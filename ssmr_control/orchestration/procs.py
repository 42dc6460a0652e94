"""Child processes and spinning: the one helper of ``ssmr bringup``, soak, benchmarks and tests.

- :func:`start_node` runs ``python -m ssmr_control.ros.NAME --ros-args ...`` (or another
  module) with the caller's environment, its output in a log file, and a parent-death
  signal: on Linux the child gets SIGTERM when its parent dies, even by SIGKILL, so no node
  outlives a killed driver.
- :func:`stop` ends a child by its own pid only: SIGINT (the controller sends its final
  zero), :data:`EXIT_GRACE`, then SIGTERM, :data:`EXIT_GRACE`, then SIGKILL.
- :func:`spin_until` spins an executor (or a node) until a condition holds, a timeout
  passes or a watched child exits (:class:`ChildExited`, with the tail of its log).
- :class:`Session` owns what a driver needs: an rclpy context, a node, an executor, and
  service clients.

rclpy is imported only when spinning starts, so the child helpers serve ROS-free callers.
(The CPU time of a child, for the benchmarks and the fleet, is the lab's: ``ssmr_lab.cputime``.)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import signal
import subprocess
import sys
import time
from typing import Any, Callable, Iterable, Mapping, Sequence

__all__ = ["EXIT_GRACE", "Child", "ChildExited", "start_child", "start_node", "node_argv",
           "check_node_params", "stop",
           "stop_all", "spin_until", "Session"]

#: Seconds a child gets after SIGINT before SIGTERM, and after SIGTERM before SIGKILL.
EXIT_GRACE = 10.0


class ChildExited(RuntimeError):
    """A watched child process ended while the driver was waiting for it."""


@dataclass
class Child:
    """A started child process with its log file."""

    name: str
    proc: subprocess.Popen[bytes]
    log: Path

    @property
    def pid(self) -> int:
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None

    def tail(self, lines: int = 15) -> str:
        """The last lines of the log (for error messages)."""
        try:
            return "\n".join(self.log.read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return ""

    def exited(self, what: str = "") -> str | None:
        """None while the child runs; once it has ended, how (its code and its log's end)."""
        if self.proc.poll() is None:
            return None
        during = f" while {what}" if what else ""
        return (f"{self.name} exited with code {self.proc.returncode}{during} (log {self.log}):"
                f"\n{self.tail()}")

    def check(self, what: str = "") -> None:
        """Raise :class:`ChildExited` if the child has ended."""
        why = self.exited(what)
        if why is not None:
            raise ChildExited(why)

    def stop(self, sig: int = signal.SIGINT, grace: float = EXIT_GRACE) -> int:
        """:func:`stop` this child; its exit code."""
        return stop(self.proc, sig, grace)


def _parent_death_signal() -> None:  # pragma: no cover - runs in the child
    """Linux: SIGTERM to this process when its parent dies (``PR_SET_PDEATHSIG``)."""
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)
    except (OSError, AttributeError):
        pass


def start_child(name: str, argv: Sequence[str], log: Path,
                env: Mapping[str, str] | None = None) -> Child:
    """Run ``argv`` with its output in ``log`` and a parent-death signal (Linux).

    ``env``: the child's environment (default: the caller's).
    """
    log.parent.mkdir(parents=True, exist_ok=True)
    linux = sys.platform.startswith("linux")
    with open(log, "wb") as out:
        proc = subprocess.Popen(list(argv), stdout=out, stderr=subprocess.STDOUT,
                                env=dict(env) if env is not None else None,
                                preexec_fn=_parent_death_signal if linux else None)
    return Child(name, proc, log)


def check_node_params(option: str, specs: Iterable[str]) -> list[str]:
    """``specs`` as given, each checked to be a node parameter ``NAME:=VALUE``.

    Raises:
        ValueError: names ``option`` (``--robot-param``) and the first spec that is not one.
    """
    out = list(specs)
    for spec in out:
        if ":=" not in spec or not spec.split(":=", 1)[0].strip():
            raise ValueError(f"{option} {spec!r}: expected NAME:=VALUE")
    return out


def node_argv(name: str, params: Sequence[str] = (), ros_args: Sequence[str] = (), *,
              module: str | None = None, args: Sequence[str] = ()) -> list[str]:
    """``python -m MODULE ARGS --ros-args ROS_ARGS -p P ...``; MODULE ``ssmr_control.ros.NAME``."""
    module = module or f"ssmr_control.ros.{name}"
    cmd = [sys.executable, "-m", module, *args, "--ros-args", *ros_args]
    for p in params:
        cmd += ["-p", p]
    return cmd


def start_node(name: str, params: Sequence[str], log: Path, ros_args: Sequence[str] = (), *,
               module: str | None = None, args: Sequence[str] = ()) -> Child:
    """Start node ``name`` (parameters ``NAME:=VALUE``, extra ROS arguments such as ``-r``)
    as a child, its output in ``log``; see :func:`node_argv`.
    """
    return start_child(name, node_argv(name, params, ros_args, module=module, args=args), log)


def stop(proc: subprocess.Popen[Any], sig: int = signal.SIGINT, grace: float = EXIT_GRACE) -> int:
    """Send ``sig``, wait ``grace`` [s]; then SIGTERM, wait ``grace``; then SIGKILL.

    Returns the exit code (negative: ended by that signal).
    """
    if proc.poll() is None:
        proc.send_signal(sig)
    for escalate in (proc.terminate, proc.kill):
        try:
            return proc.wait(grace)
        except subprocess.TimeoutExpired:
            escalate()
    return proc.wait()


def stop_all(children: Iterable[Child], grace: float = EXIT_GRACE) -> dict[str, int]:
    """:func:`stop` each child in turn (the given order: the controller first, so that its
    final zero reaches the robot); their exit codes by name.
    """
    return {c.name: c.stop(grace=grace) for c in children}


def spin_until(spinner: Any, cond: Callable[[], bool], timeout: float, *, step: float = 0.02,
               children: Sequence[Child] = (), what: str = "") -> bool:
    """Spin ``spinner`` (an executor, or a node) until ``cond()`` holds or ``timeout`` [s]
    passes; returns the final ``cond()``. Raises :class:`ChildExited` if one of
    ``children`` ends first (``what``: what was being waited for, for the message).
    """
    executor = spinner
    if not hasattr(spinner, "spin_once"):      # a node: an executor of its context
        from rclpy.executors import SingleThreadedExecutor

        executor = SingleThreadedExecutor(context=spinner.context)
        executor.add_node(spinner)
    try:
        end = time.monotonic() + timeout
        while True:
            if cond():
                return True
            for c in children:
                c.check(what)
            left = end - time.monotonic()
            if left <= 0:
                return cond()
            executor.spin_once(timeout_sec=min(step, left))
    finally:
        if executor is not spinner:
            executor.remove_node(spinner)
            executor.shutdown()


class Session:
    """An rclpy context, a node and an executor for a driver process.

    ``node``: the node's name, or a factory ``context -> node`` (a
    :class:`~ssmr_control.ros.monitor.Monitor`).
    The context does not install signal handlers and does not read ``sys.argv``.
    ``children`` are watched by :meth:`spin_until`. ``executor``: called with ``context=``
    to make the executor (default ``SingleThreadedExecutor``). A context manager;
    :meth:`close` is idempotent.
    """

    def __init__(self, node: str | Callable[[Any], Any] = "ssmr_driver",
                 children: Sequence[Child] = (),
                 executor: Callable[..., Any] | None = None) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.nodes: list[Any] = []
        self.children = list(children)
        self._clients: dict[tuple[Any, str], Any] = {}
        try:
            self.executor = (executor or SingleThreadedExecutor)(context=self.context)
            self.node = self.add_node(node)
        except BaseException:
            self.close()
            raise

    def add_node(self, node: str | Callable[[Any], Any]) -> Any:
        """Another node in this context, spun by the same executor."""
        from rclpy.node import Node

        n = Node(node, context=self.context) if isinstance(node, str) else node(self.context)
        self.nodes.append(n)
        self.executor.add_node(n)
        return n

    def spin_until(self, cond: Callable[[], bool], timeout: float, what: str = "",
                   step: float = 0.02) -> bool:
        """:func:`spin_until` on this session's executor, watching its children."""
        return spin_until(self.executor, cond, timeout, step=step, children=self.children,
                          what=what)

    def spin_for(self, seconds: float) -> None:
        self.spin_until(lambda: False, seconds)

    def client(self, srv_type: Any, name: str) -> Any:
        """A service client of the session's node, made once per type and name."""
        key = (srv_type, name)
        if key not in self._clients:
            self._clients[key] = self.node.create_client(srv_type, name)
        return self._clients[key]

    def call(self, srv_type: Any, name: str, request: Any, timeout: float = 10.0) -> Any:
        """Call service ``name`` and return its response; TimeoutError naming the service
        when it is not available or does not answer within ``timeout`` [s].
        """
        client = self.client(srv_type, name)
        if not self.spin_until(client.service_is_ready, timeout, f"waiting for service {name}"):
            raise TimeoutError(f"service {name} is not available after {timeout:g} s")
        future = client.call_async(request)
        if not self.spin_until(future.done, timeout, f"calling {name}"):
            raise TimeoutError(f"service {name} did not answer within {timeout:g} s")
        return future.result()

    def trigger(self, name: str, timeout: float = 10.0) -> Any:
        """Call a ``std_srvs/Trigger`` service; its response (``success``, ``message``)."""
        from std_srvs.srv import Trigger

        return self.call(Trigger, name, Trigger.Request(), timeout)

    def set_params(self, node: str, timeout: float = 10.0, **values: Any) -> list[Any]:
        """Set parameters of ``node`` through its ``set_parameters`` service; the results."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        req = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg()
                                                for k, v in values.items()])
        return list(self.call(SetParameters, f"{node}/set_parameters", req, timeout).results)

    def close(self) -> None:
        executor = getattr(self, "executor", None)
        for n in self.nodes:
            if executor is not None:
                executor.remove_node(n)
            n.destroy_node()
        self.nodes.clear()
        self._clients.clear()
        if executor is not None:
            executor.shutdown()
        self._rclpy.try_shutdown(context=self.context)

    def __enter__(self) -> Session:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
