"""``ssmr bringup``: the fake robot and the controller as child processes on DDS, observed.

The children get the caller's environment unchanged (``ROS_DOMAIN_ID``,
``ROS_AUTOMATIC_DISCOVERY_RANGE`` are the caller's business: the Makefile and the tests set
them). The controller starts with ``autostart:=false``; once the :class:`~.monitor.Monitor`
sees odometry, the controller's status and the matched ``cmd_vel``, it calls
``/controller/start``, so the whole run is recorded from its first sample.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from ssmr_control.core.transforms import Pose
from ssmr_control.io.mission import Mission
from ssmr_control.ros.monitor import TERMINAL, Monitor, RunRecord

__all__ = ["BringupOptions", "BringupError", "BringupResult", "run_bringup", "node_command", "popen_node", "ros_remaps",
           "check_namespace"]

#: How long to wait for the graph to come up before giving up [s] (wall time).
READY_TIMEOUT = 30.0
#: How long a child gets to exit after SIGINT before SIGTERM, then SIGKILL [s].
EXIT_GRACE = 10.0


_NS_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def check_namespace(ns: str) -> str:
    """``tb3_0`` or ``/tb3_0`` -> ``/tb3_0``; ``""`` stays ``""``. ValueError with a reason if invalid."""
    ns = ns.strip()
    if ns in ("", "/"):
        return ""
    tokens = ns.strip("/").split("/")
    bad = [t for t in tokens if not _NS_TOKEN.match(t)]
    if bad or ns.endswith("/"):
        raise ValueError(f"namespace {ns!r} is not a valid ROS name: tokens are letters, digits and _, "
                         "not starting with a digit, separated by single '/'")
    return "/" + "/".join(tokens)


class BringupError(RuntimeError):
    """The run could not be set up (a child died, the graph never came up)."""


@dataclass
class BringupOptions:
    """What to run.

    Attributes:
        mission_file: the mission YAML (already validated into ``mission``).
        mission: the validated mission.
        law: the controller's law.
        start: the fake robot's initial pose.
        timeout: wall-time bound for the mission [s].
        stamped: TwistStamped (True) or Twist on cmd_vel, for both nodes.
        controller_params: extra ``NAME:=VALUE`` for the controller.
        robot_params: extra ``NAME:=VALUE`` for the fake robot.
        record: a bag directory to record into, or None.
        lockstep: the fake robot owns /clock and steps as fast as the controller answers;
            the controller and the monitor use simulated time.
        log_dir: where the children's output goes (default: a temporary directory).
        namespace: the robot's namespace (``/tb3_0``), or ``""``. Both nodes and the monitor
            run in it (``/tb3_0/odom``, ``/tb3_0/controller/status``); in lock-step the clock
            is ``<namespace>/clock``, so robots in different namespaces each have their own.
        faults: fault profiles for the fake robot (``drop30,noise``), or ``""``.
        fault_seed: seed of the random faults.
        fault_file: a YAML file of named fault profiles, or None.
    """

    mission_file: Path
    mission: Mission
    law: str
    start: Pose
    timeout: float = 180.0
    stamped: bool = True
    controller_params: Sequence[str] = ()
    robot_params: Sequence[str] = ()
    record: Path | None = None
    lockstep: bool = False
    log_dir: Path | None = None
    namespace: str = ""
    faults: str = ""
    fault_seed: int = 0
    fault_file: Path | None = None


@dataclass
class BringupResult:
    """What happened: the record, the final state, the wall time and where the logs are."""

    record: RunRecord
    state: str
    wall_s: float
    log_dir: Path
    mission_wall_s: float = 0.0
    exit_codes: dict[str, int | None] = field(default_factory=dict)


def _set_parent_death_signal() -> None:  # pragma: no cover - runs in the child
    """Linux: the child gets SIGTERM (its nodes publish zero and exit) if the parent dies,
    even by SIGKILL, so that no node outlives a killed ``ssmr bringup`` or soak."""
    try:
        import ctypes

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        pass


def popen_node(cmd: Sequence[str], log: Path) -> subprocess.Popen[bytes]:
    """Start a node child with its output in ``log``, the caller's environment, and a
    parent-death signal (Linux), so that it never outlives its parent."""
    with open(log, "wb") as out:
        return subprocess.Popen(list(cmd), stdout=out, stderr=subprocess.STDOUT, env=os.environ.copy(),
                                preexec_fn=_set_parent_death_signal if sys.platform.startswith("linux") else None)


def ros_remaps(namespace: str, lockstep: bool) -> list[str]:
    """``-r`` arguments for a namespace: ``__ns``, and in lock-step the clock into it."""
    if not namespace:
        return []
    out = ["-r", f"__ns:={namespace}"]
    if lockstep:
        out += ["-r", f"/clock:={namespace}/clock"]
    return out


def node_command(name: str, params: Sequence[str], ros_args: Sequence[str] = ()) -> list[str]:
    """The command line of a node child: this Python, the node module, ``--ros-args [-r ...] -p``."""
    cmd = [sys.executable, "-m", f"ssmr_control.ros.{name}", "--ros-args", *ros_args]
    for p in params:
        cmd += ["-p", p]
    return cmd


def _float(x: float) -> str:
    return repr(float(x))


def _children(opts: BringupOptions) -> dict[str, list[str]]:
    stamped = "true" if opts.stamped else "false"
    s = opts.start
    robot = [f"initial_pose:=[{_float(s.x)},{_float(s.y)},{_float(s.theta)}]",
             f"use_stamped_cmd_vel:={stamped}"]
    controller = [f"mission_file:={opts.mission_file.resolve()}", f"law:={opts.law}",
                  "autostart:=false", f"use_stamped_cmd_vel:={stamped}"]
    if opts.lockstep:
        robot.append("lockstep:=true")
        controller.append("use_sim_time:=true")
    if opts.faults:
        robot.append(f"faults:='{opts.faults}'")
    if opts.fault_seed:
        robot.append(f"fault_seed:={int(opts.fault_seed)}")
    if opts.fault_file is not None:
        robot.append(f"fault_file:={opts.fault_file.resolve()}")
    robot += opts.robot_params
    controller += opts.controller_params
    remaps = ros_remaps(opts.namespace, opts.lockstep)
    return {"fake_robot": node_command("fake_robot", robot, remaps),
            "controller": node_command("controller", controller, remaps)}


def _stop(procs: dict[str, subprocess.Popen[bytes]]) -> dict[str, int | None]:
    """SIGINT the controller first (its final zero reaches the robot), then the others;
    escalate to SIGTERM and SIGKILL if one hangs."""
    codes: dict[str, int | None] = {}
    order = sorted(procs, key=lambda n: n != "controller")
    for name in order:
        p = procs[name]
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
        try:
            codes[name] = p.wait(EXIT_GRACE)
        except subprocess.TimeoutExpired:
            p.terminate()
            try:
                codes[name] = p.wait(3.0)
            except subprocess.TimeoutExpired:
                p.kill()
                codes[name] = p.wait()
    return codes


def tail(path: Path, lines: int = 15) -> str:
    """The last lines of a log file (for error messages)."""
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
    except OSError:
        return ""


def run_bringup(opts: BringupOptions, progress: Callable[[str], None] | None = None) -> BringupResult:
    """Run the mission over DDS and return what the monitor saw (see the module docstring)."""
    say = progress or (lambda msg: None)
    log_dir = opts.log_dir or Path(tempfile.mkdtemp(prefix="ssmr_bringup_"))
    log_dir.mkdir(parents=True, exist_ok=True)
    context = rclpy.Context()
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)  # not sys.argv
    monitor: Monitor | None = None
    procs: dict[str, subprocess.Popen[bytes]] = {}
    recorder: Any = None
    t_wall0 = time.monotonic()
    try:
        overrides = [Parameter("use_sim_time", value=True)] if opts.lockstep else []
        monitor = Monitor(stamped=opts.stamped, context=context, parameter_overrides=overrides,
                          namespace=opts.namespace or None, controller=f"{opts.namespace}/controller",
                          cli_args=["--ros-args", *ros_remaps(opts.namespace, opts.lockstep)] if opts.namespace else None)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(monitor)
        if opts.record is not None:
            from ssmr_control.ros.recorder import BagRecorder  # lazily: rosbags is only needed here

            # Types given, so nothing waits on discovery (a short mission could end before a
            # late-discovered cmd_vel was subscribed); names in the robot's namespace.
            ns = opts.namespace
            twist = "geometry_msgs/msg/TwistStamped" if opts.stamped else "geometry_msgs/msg/Twist"
            recorder = BagRecorder(monitor, opts.record, topics=[
                (f"{ns}/odom", "nav_msgs/msg/Odometry"), (f"{ns}/imu", "sensor_msgs/msg/Imu"),
                (f"{ns}/cmd_vel", twist), (f"{ns}/controller/status", "std_msgs/msg/String"),
                (f"{ns}/controller/mission", "std_msgs/msg/String"),
            ])
        for name, cmd in _children(opts).items():
            procs[name] = popen_node(cmd, log_dir / f"{name}.log")
        say(f"started fake_robot and controller (logs in {log_dir})")

        def spin_until(cond: Callable[[], bool], deadline: float, what: str) -> bool:
            while time.monotonic() < deadline:
                if cond():
                    return True
                for name, p in procs.items():
                    if p.poll() is not None:
                        raise BringupError(f"{name} exited with code {p.returncode} while {what}:\n"
                                           f"{tail(log_dir / f'{name}.log')}")
                executor.spin_once(timeout_sec=0.05)
            return cond()

        rec = monitor.record

        def ready() -> bool:
            st = rec.last_status
            return (bool(rec.odom) and st is not None and int(st.get("total", 0)) > 0
                    and monitor.count_publishers("cmd_vel") >= 1 and monitor.count_subscribers("cmd_vel") >= 2
                    and monitor.count_subscribers("odom") >= 2 and monitor.start_client.service_is_ready())

        if not spin_until(ready, time.monotonic() + READY_TIMEOUT, "coming up"):
            st = rec.last_status
            raise BringupError(
                f"the nodes did not come up within {READY_TIMEOUT:g} s (odometry: {len(rec.odom)} msgs, "
                f"controller status: {st.get('reason') if st else 'none'})"
            )
        from std_srvs.srv import Trigger

        future = monitor.start_client.call_async(Trigger.Request())
        if not spin_until(future.done, time.monotonic() + 10.0, "starting the mission"):
            raise BringupError("/controller/start did not answer within 10 s")
        answer = future.result()
        if answer is None or not answer.success:
            raise BringupError(f"/controller/start refused: {answer.message if answer else 'no answer'}")
        say(answer.message)
        t_run = time.monotonic()
        spin_until(lambda: (rec.last_status or {}).get("state") in TERMINAL, t_run + opts.timeout, "running")
        mission_wall = time.monotonic() - t_run
        # A little more spinning collects the last samples in flight.
        spin_until(lambda: False, time.monotonic() + 0.2, "finishing")
        state = str((rec.last_status or {}).get("state", "unknown"))
        if state not in TERMINAL:
            state = "timeout"
    finally:
        codes = _stop(procs) if procs else {}
        if recorder is not None:
            recorder.close()
        if monitor is not None:
            monitor.destroy_node()
        rclpy.try_shutdown(context=context)
    return BringupResult(record=monitor.record, state=state, wall_s=time.monotonic() - t_wall0,
                         log_dir=log_dir, exit_codes=codes, mission_wall_s=mission_wall)
