"""A mission over DDS with the fake robot and the controller as children, timed in wall time.

Shared by ``ssmr bench lockstep`` and ``ssmr bench cpu``. It is ``ssmr bringup`` reduced to
what a benchmark needs: the children, the :class:`~ssmr_control.ros.monitor.Monitor`,
readiness, ``/controller/start``, and two clocks: the wall time from the start answer to the
terminal status, and the controller's own time (simulation time with ``use_sim_time``).
"""

from __future__ import annotations

import math
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

from ssmr_control.orchestration.procs import Child, CpuMeter, ros_args, start_child

__all__ = ["DdsRunOptions", "DdsRun", "run_dds_mission"]

#: Bound on the graph coming up [s] (wall).
READY_TIMEOUT = 30.0
#: History depth of the benchmark's own odometry and command subscriptions [samples].
OBSERVER_DEPTH = 5000


@dataclass
class DdsRunOptions:
    """What to run.

    Attributes:
        mission_file: the mission YAML.
        law: the controller's law.
        timeout: wall-time bound on the mission once started [s].
        controller_params, robot_params: extra ``NAME:=VALUE`` for each child.
        executor: ``default`` (the nodes' own ``main``) or an executor of :mod:`.host`.
        cpu_window: if set, measure the children's CPU over this many seconds after the
            start instead of waiting for the end [s].
        log_dir: where the children's logs go.
    """

    mission_file: Path
    law: str = "robust"
    timeout: float = 120.0
    controller_params: Sequence[str] = ()
    robot_params: Sequence[str] = ()
    executor: str = "default"
    cpu_window: float | None = None
    log_dir: Path | None = None


@dataclass
class DdsRun:
    """The outcome: the final state, the two clocks, the metrics and the CPU figures."""

    state: str
    wall_s: float
    sim_time_s: float
    metrics: dict[str, Any]
    cpu_percent: dict[str, float] = field(default_factory=dict)
    log_dir: Path | None = None
    odom_samples: int = 0   # odometry the monitor received between start and end


def _start(name: str, params: list[str], opts: DdsRunOptions, log_dir: Path) -> Child:
    if opts.executor == "default":
        return start_child(name, f"ssmr_control.ros.{name}", ros_args(params), log_dir)
    return start_child(name, "ssmr_control.bench.host", [name, "--executor", opts.executor, *ros_args(params)],
                       log_dir)


def run_dds_mission(opts: DdsRunOptions) -> DdsRun:
    """Run the mission over DDS (see the module docstring)."""
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from std_srvs.srv import Trigger

    from ssmr_control.ros.conversions import odom_sample, stamp_to_sec, twist_values

    from ssmr_control.core.params import ControlParams
    from ssmr_control.core.transforms import Pose
    from ssmr_control.io.mission import load_mission
    from ssmr_control.ros.monitor import TERMINAL, Monitor, run_metrics

    mission = load_mission(opts.mission_file)
    start = mission.start_pose()
    own_dir = opts.log_dir is None   # a temporary directory, removed after a clean run
    log_dir = opts.log_dir or Path(tempfile.mkdtemp(prefix="ssmr_bench_dds_"))
    log_dir.mkdir(parents=True, exist_ok=True)
    ok = False
    robot = [f"initial_pose:=[{float(start.x)!r},{float(start.y)!r},{float(start.theta)!r}]", *opts.robot_params]
    ctrl = [f"mission_file:={Path(opts.mission_file).resolve()}", f"law:={opts.law}", "autostart:=false",
            *opts.controller_params]
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    children: list[Child] = []
    try:
        monitor = Monitor(stamped=True, context=context, name="ssmr_bench_monitor")
        # The Monitor's own odometry subscription is sensor QoS (best effort, depth 5): in
        # lock-step the stream runs at RTF x 20 Hz and a lagging observer loses samples, which
        # inflates gamma. Record odometry and commands again, reliable and deep, and use these.
        odom_rows: list[tuple[float, float, float, float]] = []
        cmd_rows: list[tuple[float, float, float]] = []
        deep = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=OBSERVER_DEPTH,
                          reliability=ReliabilityPolicy.RELIABLE)

        def on_odom(msg: Odometry) -> None:
            smp = odom_sample(msg)
            if not smp.problem:
                odom_rows.append((smp.stamp, smp.pose.x, smp.pose.y, smp.pose.theta))

        def on_cmd(msg: TwistStamped) -> None:
            v, w = twist_values(msg)
            cmd_rows.append((stamp_to_sec(msg.header.stamp), v, w))

        monitor.create_subscription(Odometry, "odom", on_odom, deep)
        monitor.create_subscription(TwistStamped, "cmd_vel", on_cmd, deep)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(monitor)
        children.append(_start("fake_robot", robot, opts, log_dir))
        children.append(_start("controller", ctrl, opts, log_dir))
        rec = monitor.record

        def spin_until(cond: Callable[[], bool], seconds: float) -> bool:
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                if cond():
                    return True
                for ch in children:
                    if not ch.alive():
                        raise RuntimeError(f"{ch.name} exited with code {ch.proc.returncode} (log in {ch.log}):\n{ch.tail()}")
                executor.spin_once(timeout_sec=0.02)
            return cond()

        def ready() -> bool:
            st = rec.last_status
            return (bool(rec.odom) and st is not None and int(st.get("total", 0)) > 0
                    and monitor.count_subscribers("cmd_vel") >= 3 and monitor.start_client.service_is_ready())

        if not spin_until(ready, READY_TIMEOUT):
            raise RuntimeError(f"the nodes did not come up within {READY_TIMEOUT:g} s (logs in {log_dir})")
        fut = monitor.start_client.call_async(Trigger.Request())
        if not spin_until(fut.done, 10.0) or fut.result() is None or not fut.result().success:
            raise RuntimeError(f"/controller/start failed (logs in {log_dir})")
        t0 = time.monotonic()
        cpu: dict[str, float] = {}
        if opts.cpu_window is not None:
            meters = {ch.name: CpuMeter(ch.pid) for ch in children}
            for m in meters.values():
                m.start()
            spin_until(lambda: False, opts.cpu_window)
            cpu = {name: m.stop() for name, m in meters.items()}
            state = str((rec.last_status or {}).get("state", "unknown"))
        else:
            spin_until(lambda: (rec.last_status or {}).get("state") in TERMINAL, opts.timeout)
            state = str((rec.last_status or {}).get("state", "unknown"))
            if state not in TERMINAL:
                state = "timeout"
        wall = time.monotonic() - t0
        spin_until(lambda: False, 0.1)
        rec.odom, rec.cmd = odom_rows, cmd_rows
        c = ControlParams().c
        metrics = run_metrics(rec, law=opts.law, mission=mission.name, waypoints=mission.waypoints, c=c)
        t_run = rec.t_running()
        t_end = rec.t_terminal()
        if t_run is not None and t_end is not None:
            sim = t_end - t_run
        elif t_run is not None and rec.status:
            sim = float(rec.status[-1].get("t", t_run)) - t_run
        else:
            sim = math.nan
        lo = t_run if t_run is not None else -math.inf
        hi = t_end if t_end is not None else math.inf
        n_odom = sum(1 for o in rec.odom if lo <= o[0] <= hi)
        ok = True
    finally:
        for ch in reversed(children):
            ch.stop()
        rclpy.try_shutdown(context=context)
        if ok and own_dir:
            shutil.rmtree(log_dir, ignore_errors=True)
    return DdsRun(state=state, wall_s=wall, sim_time_s=float(sim), metrics=metrics, cpu_percent=cpu,
                  log_dir=None if own_dir else log_dir, odom_samples=n_odom)
