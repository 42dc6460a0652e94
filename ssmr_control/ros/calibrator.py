"""The calibration driver: runs the excitation on ``cmd_vel`` and records a bag.

:func:`run_calibration` starts a ``calibrator`` node in its own rclpy context, a
:class:`~ssmr_control.ros.recorder.BagRecorder` on it (``joint_states``, ``imu``, ``odom``,
``cmd_vel`` and the ground-truth topic when one appears), waits for odometry and a
subscriber on ``cmd_vel``, and drives the :class:`~ssmr_control.control.excitation.Excitation`
from the odometry pose. Whatever answers on ``cmd_vel`` is driven: the fake robot on either
plant, or a real robot.

- **Timing.** In real time a timer at ``rate`` sends the commands (stamped with the node
  clock). In **lock-step** (``lockstep=True``) the node runs with ``use_sim_time`` and
  answers each ``/clock`` tick with one command stamped at that tick, as the controller does
  against ``fake_robot lockstep:=true``: the robot publishes its state at ``t``, then
  ``/clock = t``, and steps as soon as the answer for ``t`` arrives, so the run goes as fast
  as the round trip allows.
- **Stale odometry.** When the last odometry is older than ``odom_timeout`` (since its
  receipt in real time; its stamp against the tick in lock-step) the command is zero and
  the excitation's time stands still; it goes on when odometry returns. After
  ``stale_abort`` seconds of wall time without odometry the run is aborted (zero command,
  the bag is closed with what it holds).
- **The end.** After the schedule, a zero command for ``stop_time`` [s], then the bag is
  closed.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
import math
from pathlib import Path
import sys
import time
from typing import Any, Callable

from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from ssmr_control.control.excitation import Excitation, default_schedule
from ssmr_control.core.model import HALF_TRACK
from ssmr_control.core.transforms import Pose
from ssmr_control.ros.conversions import sec_to_stamp, stamp_to_sec, yaw_from_quaternion
from ssmr_control.ros.qos import CLOCK_QOS, CMD_QOS

__all__ = [
    "CalibrateOptions",
    "CalibrateResult",
    "CalibrationError",
    "CalibratorNode",
    "run_calibration",
    "recorded_topics",
]



class CalibrationError(RuntimeError):
    """The run could not start or was aborted before the excitation began."""


@dataclass
class CalibrateOptions:
    """What to drive and record.

    Attributes:
        out: the bag directory to create (must not exist).
        duration: length of the excitation [s] (the schedule is stretched to it).
        v_max: wheel speed bound of the rhombus ``|v| + c|w| <= v_max`` [m/s].
        c: half the geometric track [m].
        half_width: half the side of the square around the start [m].
        stamped: cmd_vel as TwistStamped (else Twist).
        lockstep: answer each ``/clock`` tick (``use_sim_time``), see the module docstring.
        namespace: the robot's namespace (``/tb3_0``) or ``""``.
        ground_truth: the ground-truth topic to record if it appears (``""``: none).
        odom_timeout: odometry older than this is stale: zero command [s].
        stale_abort: wall time without odometry after which the run is aborted [s].
        rate: command rate in real time [Hz].
        ready_timeout: wall time to wait for odometry and a cmd_vel subscriber [s].
        ground_truth_wait: wall time to wait for the ground-truth topic after odometry [s].
        stop_time: zero command after the schedule [s].
        storage: bag storage, ``mcap`` or ``sqlite3``.
    """

    out: Path
    duration: float = 60.0
    v_max: float = 0.2
    c: float = HALF_TRACK
    half_width: float = 0.75
    stamped: bool = True
    lockstep: bool = False
    namespace: str = ""
    ground_truth: str = "ground_truth/pose"
    odom_timeout: float = 0.5
    stale_abort: float = 5.0
    rate: float = 20.0
    ready_timeout: float = 30.0
    ground_truth_wait: float = 2.0
    stop_time: float = 0.5
    storage: str = "mcap"


@dataclass
class CalibrateResult:
    """What happened.

    Attributes:
        bag: the bag written.
        state: ``completed`` or ``aborted``.
        reason: why it was aborted, or ``""``.
        excitation_time: excitation time driven [s].
        sim_time: node-clock time from the start of the excitation to the end [s].
        wall_time: wall time of the excitation [s].
        max_excursion: largest ``max(|x|, |y|)`` from the start in the start frame
            (odometry) [m].
        max_rhombus: largest ``|v| + c|w|`` commanded [m/s].
        reversals: reversals at the edge of the square.
        stale_ticks: ticks answered with zero because odometry was stale.
        counts: messages recorded per topic.
        ground_truth: the ground-truth topic recorded, or ``""``.
    """

    bag: Path
    state: str
    reason: str = ""
    excitation_time: float = 0.0
    sim_time: float = 0.0
    wall_time: float = 0.0
    max_excursion: float = 0.0
    max_rhombus: float = 0.0
    reversals: int = 0
    stale_ticks: int = 0
    counts: dict[str, int] = field(default_factory=dict)
    ground_truth: str = ""

    def as_dict(self) -> dict[str, Any]:
        """The JSON of ``ssmr calibrate --json`` (the bag as a string)."""
        return {**asdict(self), "bag": str(self.bag)}


def recorded_topics(opts: CalibrateOptions) -> list[str | tuple[str, str]]:
    """The topics recorded (names in the robot's namespace; the ground truth untyped: it may be
    a PoseStamped or an Odometry, and may be absent).
    """
    ns = opts.namespace
    twist = "geometry_msgs/msg/TwistStamped" if opts.stamped else "geometry_msgs/msg/Twist"
    topics: list[str | tuple[str, str]] = [
        (f"{ns}/joint_states", "sensor_msgs/msg/JointState"),
        (f"{ns}/imu", "sensor_msgs/msg/Imu"),
        (f"{ns}/odom", "nav_msgs/msg/Odometry"),
        (f"{ns}/cmd_vel", twist),
    ]
    if opts.ground_truth:
        gt = (
            opts.ground_truth if opts.ground_truth.startswith("/") else f"{ns}/{opts.ground_truth}"
        )
        topics.append(gt)
    return topics


class CalibratorNode(Node):
    """Publishes the excitation on ``cmd_vel`` from the odometry (see the module docstring)."""

    def __init__(self, opts: CalibrateOptions, **kwargs: Any) -> None:
        super().__init__("calibrator", **kwargs)
        self.opts = opts
        self.excitation = Excitation(
            default_schedule(opts.duration, opts.v_max, opts.c),
            v_max=opts.v_max,
            c=opts.c,
            half_width=opts.half_width,
        )
        self._cmd_type = TwistStamped if opts.stamped else Twist
        self._cmd_pub = self.create_publisher(self._cmd_type, "cmd_vel", CMD_QOS)
        self.create_subscription(Odometry, "odom", self._on_odom, qos_profile_sensor_data)
        self.pose: Pose | None = None
        self.odom_rx = -math.inf  # node-clock receipt time of the last odometry [s]
        self.odom_stamp = -math.inf  # its header stamp [s]
        self.odom_wall = -math.inf  # wall receipt time [s]
        self.odom_count = 0
        self.running = False
        self.finished = False
        self.t_exc = 0.0  # excitation time [s]
        self._t_prev: float | None = None
        self._t_start = math.nan
        self._t_last = math.nan
        self._stop_left = opts.stop_time
        self.max_rhombus = 0.0
        self.stale_ticks = 0
        if opts.lockstep:
            self.create_subscription(Clock, "/clock", self._on_clock, CLOCK_QOS)
        else:
            self.create_timer(1.0 / opts.rate, self._on_timer)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_odom(self, msg: Odometry) -> None:
        q = msg.pose.pose.orientation
        self.pose = Pose(
            msg.pose.pose.position.x,
            msg.pose.pose.position.y,
            yaw_from_quaternion(q.x, q.y, q.z, q.w),
        )
        self.odom_rx = self._now()
        self.odom_stamp = stamp_to_sec(msg.header.stamp)
        self.odom_wall = time.monotonic()
        self.odom_count += 1

    def start(self) -> None:
        """Begin the excitation from the current odometry pose."""
        assert self.pose is not None
        self.excitation.start(self.pose)
        self.running = True

    def publish(self, v: float, w: float, t: float) -> None:
        """Send ``(v, w)`` stamped ``t`` [s] (TwistStamped) or as a Twist."""
        msg: Twist | TwistStamped
        if self._cmd_type is TwistStamped:
            msg = TwistStamped()
            msg.header.stamp = sec_to_stamp(t)
            msg.header.frame_id = "base_footprint"
            tw = msg.twist
        else:
            msg = tw = Twist()
        tw.linear.x, tw.angular.z = float(v), float(w)
        self._cmd_pub.publish(msg)

    def _on_clock(self, msg: Clock) -> None:
        if self.running and not self.finished:
            self.tick(stamp_to_sec(msg.clock))

    def _on_timer(self) -> None:
        if self.running and not self.finished:
            self.tick(self._now())

    def tick(self, t: float) -> None:
        """One control step at time ``t`` [s]: the excitation, or zero when stale or done."""
        dt = 0.0 if self._t_prev is None else max(0.0, t - self._t_prev)
        self._t_prev = t
        if math.isnan(self._t_start):
            self._t_start = t
        self._t_last = t
        if self.excitation.done(self.t_exc):
            self.publish(0.0, 0.0, t)
            self._stop_left -= dt
            if self._stop_left <= 0.0:
                self.finished = True
            return
        # Real time: the age since receipt (the robot's clock may differ from ours). Lock-step:
        # the tick against the sample's stamp, both simulated time (the node clock may not
        # have seen /clock yet when the first sample arrives).
        age = t - self.odom_stamp if self.opts.lockstep else self._now() - self.odom_rx
        stale = self.pose is None or age > self.opts.odom_timeout
        if stale:
            self.stale_ticks += 1
            self.publish(0.0, 0.0, t)
            return
        self.t_exc += min(dt, self.opts.odom_timeout)
        assert self.pose is not None
        v, w = self.excitation.command(self.t_exc, self.pose)
        self.max_rhombus = max(self.max_rhombus, abs(v) + self.opts.c * abs(w))
        self.publish(v, w, t)

    def halt(self) -> None:
        """Stop the excitation now: no more ticks, one zero command."""
        self.finished = True
        self.publish(0.0, 0.0, self._t_last if not math.isnan(self._t_last) else self._now())

    @property
    def sim_time(self) -> float:
        return 0.0 if math.isnan(self._t_start) else self._t_last - self._t_start


def _progress_bar(total: float, enabled: bool) -> Any:
    if not enabled:
        return None
    try:
        from tqdm import tqdm

        return tqdm(
            total=round(total, 1),
            unit="s",
            desc="calibrate",
            file=sys.stderr,
            leave=False,
            bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s [{elapsed}]",
        )
    except ImportError:  # pragma: no cover
        return None


def _create_node(opts: CalibrateOptions, context: Any) -> CalibratorNode:
    """The calibrator node in ``context``: in the robot's namespace (its ``/clock`` too in
    lock-step), on ``use_sim_time`` in lock-step.
    """
    overrides = [Parameter("use_sim_time", value=True)] if opts.lockstep else []
    remaps: list[str] = []
    if opts.namespace:
        remaps = ["-r", f"__ns:={opts.namespace}"]
        if opts.lockstep:
            remaps += ["-r", f"/clock:={opts.namespace}/clock"]
    return CalibratorNode(
        opts,
        context=context,
        parameter_overrides=overrides,
        cli_args=["--ros-args", *remaps] if remaps else None,
    )


def _check_alive(alive: Callable[[], str | None] | None, what: str) -> None:
    """Raise :class:`CalibrationError` when ``alive`` reports a reason."""
    why = alive() if alive is not None else None
    if why:
        raise CalibrationError(f"{why} ({what})")


def _spin_for(executor: SingleThreadedExecutor, seconds: float) -> None:
    """Spin ``executor`` for ``seconds`` of wall time."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)


def _wait_for_robot(
    node: CalibratorNode, executor: SingleThreadedExecutor, opts: CalibrateOptions,
    alive: Callable[[], str | None] | None,
) -> None:
    """Spin until odometry has arrived and the robot subscribes to ``cmd_vel``."""
    cmd_topic = node.resolve_topic_name("cmd_vel")
    deadline = time.monotonic() + opts.ready_timeout
    while (
        node.odom_count == 0 or node.count_subscribers(cmd_topic) < 2
    ):  # the robot + the recorder
        _check_alive(alive, "waiting for the robot")
        if time.monotonic() > deadline:
            odom = node.resolve_topic_name("odom")
            raise CalibrationError(
                f"nothing came up within {opts.ready_timeout:g} s: odometry on {odom}: "
                f"{node.odom_count} msgs, subscribers of {cmd_topic}: "
                f"{node.count_subscribers(cmd_topic) - 1}"
                " (is the robot running, in this ROS_DOMAIN_ID and namespace?)"
            )
        executor.spin_once(timeout_sec=0.05)


def _wait_for_ground_truth(
    executor: SingleThreadedExecutor, recorder: Any, gt_name: str, opts: CalibrateOptions,
    say: Callable[[str], None],
) -> str:
    """``gt_name`` once the recorder has it (spinning at most ``ground_truth_wait``), else
    ``""`` (said).
    """
    gt_deadline = time.monotonic() + opts.ground_truth_wait
    while gt_name in recorder.pending and time.monotonic() < gt_deadline:
        executor.spin_once(timeout_sec=0.05)
    if gt_name in recorder.pending:
        say(f"no ground truth on {gt_name}: x_icr will be unobservable from this bag")
        return ""
    return gt_name


def _drive(
    node: CalibratorNode, executor: SingleThreadedExecutor, opts: CalibrateOptions,
    alive: Callable[[], str | None] | None, bar: Any, result: CalibrateResult,
) -> None:
    """Spin through the excitation until it finishes (``completed``) or ``alive`` or stale
    odometry aborts it (``result.reason``); then the zero command out.
    """
    wall0 = time.monotonic()
    shown = 0.0
    while not node.finished:
        why = alive() if alive is not None else None
        if why:
            result.reason = why
            break
        if time.monotonic() - node.odom_wall > opts.stale_abort:
            result.reason = f"no odometry for {opts.stale_abort:g} s (wall time): aborted"
            break
        executor.spin_once(timeout_sec=0.05)
        if bar is not None and node.t_exc - shown >= 0.1:
            bar.update(round(node.t_exc - shown, 1))
            shown = node.t_exc
    else:
        result.state = "completed"
    if not node.finished:
        node.halt()
    # the zero command out, the last samples in flight in
    _spin_for(executor, 0.2 if result.reason else 0.1)
    result.wall_time = time.monotonic() - wall0
    ex = node.excitation
    result.excitation_time = min(node.t_exc, ex.total)
    result.sim_time = node.sim_time
    result.max_excursion = ex.max_excursion
    result.max_rhombus = node.max_rhombus
    result.reversals = ex.reversals
    result.stale_ticks = node.stale_ticks


def run_calibration(
    opts: CalibrateOptions,
    progress: Callable[[str], None] | None = None,
    alive: Callable[[], str | None] | None = None,
    show_bar: bool = False,
) -> CalibrateResult:
    """Drive the excitation and record the bag (see the module docstring).

    Args:
        progress: receives log lines.
        alive: called in the spin loop; a non-empty string (a child that died, say) aborts
            with that reason.
        show_bar: a tqdm progress bar on stderr.

    Raises:
        CalibrationError: nothing came up (no odometry, no cmd_vel subscriber) or a child
            died before the excitation started.
    """
    from ssmr_control.ros.recorder import BagRecorder  # lazily: rosbags is only needed here

    say = progress or (lambda s: None)
    context = rclpy.Context()
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    node: CalibratorNode | None = None
    recorder: Any = None
    bar = None
    result = CalibrateResult(bag=opts.out, state="aborted")
    try:
        node = _create_node(opts, context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        recorder = BagRecorder(
            node,
            opts.out,
            topics=recorded_topics(opts),
            storage=opts.storage,
            wait=0.0,
            on_event=say,
        )
        gt_name = str(recorded_topics(opts)[-1]) if opts.ground_truth else ""
        _wait_for_robot(node, executor, opts, alive)
        if gt_name:
            result.ground_truth = _wait_for_ground_truth(executor, recorder, gt_name, opts, say)
        node.start()
        say(
            f"excitation: {node.excitation.total:.1f} s, {len(node.excitation.schedule)} "
            "segments, "
            f"v_max {opts.v_max:g} m/s, square {2 * opts.half_width:g} m"
            + (" (lock-step)" if opts.lockstep else "")
        )
        bar = _progress_bar(node.excitation.total, show_bar)
        _drive(node, executor, opts, alive, bar, result)
    finally:
        if bar is not None:
            bar.close()
        if node is not None and node.running and not node.finished:
            # interrupted (Ctrl-C, an exception): the robot must not keep the last command
            try:
                node.halt()
                _spin_for(executor, 0.1)
            except Exception:  # pragma: no cover - best effort on the way out
                pass
        if recorder is not None:
            recorder.close()
            result.counts = recorder.counts
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
    return result
