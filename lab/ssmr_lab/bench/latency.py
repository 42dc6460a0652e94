"""``ssmr bench latency``: odometry stamp -> receipt of the resulting cmd_vel, over DDS.

A driver node in this process publishes ``nav_msgs/Odometry`` at ``rate`` [Hz] (stamped
with the system clock just before publishing, reliable QoS like the fake robot and
``turtlebot3_node``) and subscribes ``cmd_vel``. The node under test runs as a child
process on the same ``ROS_DOMAIN_ID``. The latency of odometry sample ``k`` is
``t_receipt(cmd) - stamp_k`` for the *first* command that was computed from sample ``k``.

Pairing a command with its odometry:

- **echo** (:mod:`.echo`): the echo copies the odometry stamp into the command's header.
- **controller**: its command's stamp is its own publish time, so the pairing is by value.
  Sample ``k`` carries the pose ``(X0 + k DX, Y0, 0)``: the robot creeps along x towards a
  single far way-point, so Algorithm 1 never switches and the odometry guard never fires.
  The driver computes the command the controller must send for each pose with the same core
  functions (eq. 10, the law, Algorithm 2 as in ``MissionRunner.tick`` and
  ``ControllerNode.publish_cmd``), which is bit-identical, and looks each received command
  up in that table. A command repeating an already answered sample (a timer tick with no new
  odometry) is a duplicate and not counted; a sample that no command ever answers (two
  samples within one control period) is *skipped*; both are reported.

The shipped controller computes on a timer at ``control_rate`` (set equal to ``rate``
here), so its latency includes the wait for the next tick: on average half a period, with a
phase that is fixed for a run and random between runs.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from pathlib import Path
import shutil
import tempfile
import time
from typing import Any

from ssmr_control.orchestration.procs import Child, start_node
from ssmr_lab.bench.stats import latency_summary
from ssmr_lab.cputime import CpuMeter

__all__ = ["LatencyOptions", "TargetResult", "run_target", "run_latency", "TARGETS",
           "EXECUTOR_CHOICES"]

#: Nodes the driver can measure: name -> how their commands are paired with odometry.
TARGETS = ("controller", "echo")
#: ``default``: the node's own ``main`` (the shipped spin loop); the others: :mod:`.host`.
EXECUTOR_CHOICES = ("default", "single", "events", "multi")

#: Creeping pose of the odometry [m]: start, step per sample, fixed y.
X0, DX, Y0 = 0.0, 1e-5, 0.0
#: The single way-point, far enough that Sigma stays >> epsilon for the whole run.
TARGET_POSE = (2.0, 1.0, 0.5)
#: Give up if the node under test has not answered within this long [s].
READY_TIMEOUT = 30.0


@dataclass
class LatencyOptions:
    """One latency run.

    Attributes:
        rate: odometry rate [Hz].
        duration: measured window [s] (after ``warmup``).
        executor: the node's executor (see :data:`EXECUTOR_CHOICES`).
        law: the controller's law.
        control_rate: the controller's ``control_rate`` [Hz]; default ``rate``.
        warmup: seconds after the first answer that are not measured [s].
        driver_executor: the driver's own executor (``single`` or ``events``).
        log_dir: where the child's log goes (default a temporary directory).
    """

    rate: float
    duration: float = 10.0
    executor: str = "default"
    law: str = "robust"
    control_rate: float | None = None
    warmup: float = 1.0
    driver_executor: str = "single"
    log_dir: Path | None = None


@dataclass
class TargetResult:
    """What the driver saw for one node under test."""

    target: str
    executor: str
    latencies: list[float] = field(default_factory=list)   # [s]
    sent: int = 0
    duplicates: int = 0
    unmatched: int = 0
    cpu_percent: float = math.nan

    def summary(self) -> dict[str, Any]:
        s: dict[str, Any] = dict(latency_summary(self.latencies))
        s.update({
            "executor": self.executor, "sent": self.sent,
            "answered_fraction": (len(self.latencies) / self.sent) if self.sent else 0.0,
            "duplicates": self.duplicates, "unmatched": self.unmatched,
            "cpu_percent": self.cpu_percent,
        })
        return s


def _mission_file(directory: Path) -> Path:
    from ssmr_control.core.transforms import Pose
    from ssmr_control.io.mission import Mission, dump_mission

    x, y, th = TARGET_POSE
    m = Mission("bench_latency", (Pose(x, y, th),), tolerance=0.1, goal_tolerance=1e-3,
                start=Pose(X0, Y0, 0.0))
    path = directory / "bench_latency.yaml"
    path.write_text(dump_mission(m), encoding="utf-8")
    return path


def expected_command(law: Any, k: int) -> tuple[float, float]:
    """The command the controller publishes for odometry sample ``k`` (bit-identical)."""
    from ssmr_control.core.follower import posture_command
    from ssmr_control.core.saturation import saturate
    from ssmr_control.core.transforms import Pose

    p = law.params
    cmd = posture_command(law, Pose(X0 + k * DX, Y0, 0.0), Pose(*TARGET_POSE))
    v, w, _ = saturate(cmd.v, cmd.w, p.c, p.v_max)   # as the node's last_line_guard does
    return float(v), float(w)


def _child(target: str, opts: LatencyOptions, log_dir: Path) -> Child:
    ex = "single" if opts.executor == "default" else opts.executor
    module: str | None = "ssmr_lab.bench.host"
    args = [target, "--executor", ex]
    if target == "controller" and opts.executor == "default":
        module, args = None, []          # the node's own main
    # The controller computes with the driver's law (the core's parameters, x_icr and v_max); the
    # odometry is the driver's script, not a robot's response: no progress check.
    from ssmr_control.core.params import ControlParams

    params = [] if target == "echo" else [
        f"mission_file:={_mission_file(log_dir)}", f"law:={opts.law}",
        f"control_rate:={float(opts.control_rate or opts.rate)!r}", "autostart:=true",
        "use_imu_yaw:=false", "use_stamped_cmd_vel:=true",
        f"x_icr:={ControlParams().x_icr!r}", f"v_max:={ControlParams().v_max!r}",
        "progress_timeout:=0.0"]
    return start_node(target, params, log_dir / f"{target}.log", module=module, args=args)


def _drive(node: Any, rate: float) -> tuple[list[int], list[tuple[int, int, float, float]],
                                           list[bool]]:
    """On the driver ``node``: odometry at ``rate`` [Hz] along x from (X0, Y0), each stamped
    with its wall time of publication, and a record of every command received.

    Returns the stamps [ns] of the samples sent (sample k at index k), the commands received
    as (receipt [ns], stamp [ns], v, w), and the flag that stops the sending when set False.
    """
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry

    from ssmr_control.ros.qos import CMD_QOS, SENSOR_PUB_QOS

    pub = node.create_publisher(Odometry, "odom", SENSOR_PUB_QOS)
    sent_stamp: list[int] = []          # stamp [ns] of sample k
    rx: list[tuple[int, int, float, float]] = []   # (receipt [ns], stamp [ns], v, w)
    sending = [True]

    def on_cmd(msg: TwistStamped) -> None:
        t = time.time_ns()
        st = msg.header.stamp
        stamp = st.sec * 1_000_000_000 + st.nanosec
        rx.append((t, stamp, msg.twist.linear.x, msg.twist.angular.z))

    node.create_subscription(TwistStamped, "cmd_vel", on_cmd, CMD_QOS)
    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = "odom", "base_footprint"
    msg.pose.pose.orientation.w = 1.0
    msg.pose.pose.position.y = Y0

    def on_timer() -> None:
        if not sending[0]:
            return
        k = len(sent_stamp)
        msg.pose.pose.position.x = X0 + k * DX
        t = time.time_ns()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t, 1_000_000_000)
        pub.publish(msg)
        sent_stamp.append(t)

    node.create_timer(1.0 / rate, on_timer)
    return sent_stamp, rx, sending


def run_target(target: str, opts: LatencyOptions) -> TargetResult:
    """Start ``target`` as a child, drive it, and pair commands with odometry."""
    from ssmr_control.core.laws import make_law
    from ssmr_control.orchestration.procs import Session
    from ssmr_lab.bench.host import make_executor

    if target not in TARGETS:
        raise ValueError(f"unknown target {target!r}")
    if not (opts.rate > 0 and math.isfinite(opts.rate)):
        raise ValueError(f"rate must be > 0, got {opts.rate}")
    own_dir = opts.log_dir is None   # a temporary directory, removed after a clean run
    log_dir = opts.log_dir or Path(tempfile.mkdtemp(prefix="ssmr_bench_latency_"))
    log_dir.mkdir(parents=True, exist_ok=True)
    law = make_law(opts.law)
    res = TargetResult(target, opts.executor)
    def executor(context: Any) -> Any:
        return make_executor(opts.driver_executor, context)

    with Session("ssmr_bench_driver", executor=executor) as s:
        sent_stamp, rx, sending = _drive(s.node, opts.rate)
        child = _child(target, opts, log_dir)
        s.children.append(child)
        try:
            def answered() -> bool:
                if target == "echo":
                    return bool(rx)
                return any(v != 0.0 or w != 0.0 for _, _, v, w in rx[-5:])

            if not s.spin_until(answered, READY_TIMEOUT, "answering"):
                raise RuntimeError(f"{target} did not answer within {READY_TIMEOUT:g} s "
                                   f"(log in {child.log}):\n{child.tail()}")
            s.spin_for(opts.warmup)
            k0 = len(sent_stamp)
            meter = CpuMeter(child.pid)
            meter.start()
            s.spin_for(opts.duration)
            k1 = len(sent_stamp)
            res.cpu_percent = meter.stop()
            sending[0] = False
            t_stop = time.time_ns()
            s.spin_for(0.3)   # the last answers in flight
        finally:
            child.stop()
    res.sent = k1 - k0
    _pair(target, law, sent_stamp, rx, k0, k1, t_stop, res)
    if own_dir:
        shutil.rmtree(log_dir, ignore_errors=True)
    return res


def _pair(target: str, law: Any, sent_stamp: list[int], rx: list[tuple[int, int, float, float]],
          k0: int, k1: int, t_stop: int, res: TargetResult) -> None:
    """Pair received commands with samples ``k0 <= k < k1`` (see the module docstring).

    Duplicates are counted while odometry was flowing (before ``t_stop`` [ns]); after it
    stops, the controller repeats its last command until odometry goes stale, by design.
    """
    echo = target == "echo"
    index: dict[Any, int] = {}
    for i in range(len(sent_stamp)):
        index.setdefault(sent_stamp[i] if echo else expected_command(law, i), i)
    done: set[int] = set()
    for r in rx:
        k = index.get(r[1] if echo else (r[2], r[3]))
        if k is None:
            res.unmatched += 1      # the zeros before the first odometry, the final zero
            continue
        if k in done:
            if k0 <= k < k1 and r[0] < t_stop:
                res.duplicates += 1
            continue
        done.add(k)
        if k0 <= k < k1:
            res.latencies.append((r[0] - sent_stamp[k]) * 1e-9)


def _ratio(a: float, b: float) -> float:
    return a / b if b > 0 and math.isfinite(a) else math.nan


def run_latency(opts: LatencyOptions, raw: dict[str, list[float]] | None = None) -> dict[str, Any]:
    """Echo first, then the controller, same rate and executor: the JSON of ``ssmr bench latency``.

    ``raw``, if given, receives the latencies [s] of both nodes.
    """
    e = run_target("echo", opts)
    c = run_target("controller", opts)
    if raw is not None:
        raw["echo"], raw["controller"] = e.latencies, c.latencies
    echo, ctrl = e.summary(), c.summary()
    return {
        "rate": float(opts.rate),
        "duration_s": float(opts.duration),
        "executor": opts.executor,
        "controller_node": "controller",
        "control_rate": float(opts.control_rate or opts.rate),
        "controller": ctrl,
        "echo": echo,
        "ratio_p50": _ratio(ctrl["p50_ms"], echo["p50_ms"]),
        "ratio_p99": _ratio(ctrl["p99_ms"], echo["p99_ms"]),
    }
