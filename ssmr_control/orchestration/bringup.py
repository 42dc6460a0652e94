"""The one DDS mission runner: the fake robot and the controller as children, observed.

:class:`Bringup` starts both nodes as child processes (:mod:`.procs`) and a
:class:`~ssmr_control.ros.monitor.Monitor` in this process; ``ssmr bringup``
(:func:`run_bringup`), ``ssmr soak``, the DDS benchmarks and the sample bags all run on it.

The children get the caller's environment unchanged (``ROS_DOMAIN_ID``,
``ROS_AUTOMATIC_DISCOVERY_RANGE``, ``ROS_DISCOVERY_SERVER`` are the caller's business). The
controller starts with ``autostart:=false``. Readiness does not need the full graph, so it
also holds for a discovery-server client, which only learns about the endpoints it matches:
the monitor has received odometry and the controller's latched status (with its mission),
and ``/controller/start`` is matched. Only the robot's ``cmd_vel`` subscription, which no
sample shows, is read from the graph, and only without a discovery server. Then
:meth:`Bringup.start_mission` calls ``/controller/start``, so the whole run is recorded from
its first sample. A node that does not come up within the start-up timeout is named, with
what is missing and the likely cause
(:func:`~.discovery.likely_causes`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import os
from pathlib import Path
import re
import tempfile
import time
from typing import Any, Callable, Sequence

from ssmr_control.control.config import law_defaults
from ssmr_control.core.transforms import Pose
from ssmr_control.io.mission import Mission
from ssmr_control.orchestration.discovery import likely_causes
from ssmr_control.orchestration.procs import ChildExited, Session, node_argv, start_child, stop_all
from ssmr_control.ros.monitor import TERMINAL, Monitor, RunRecord

__all__ = ["BringupOptions", "BringupError", "BringupResult", "Bringup", "run_bringup",
           "ros_remaps", "check_namespace", "READY_TIMEOUT", "WaypointProgress"]

#: How long the nodes get to come up [s] (wall time).
READY_TIMEOUT = 30.0
#: How long ``/controller/start`` gets to answer [s].
START_TIMEOUT = 10.0

_NS_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def check_namespace(ns: str) -> str:
    """``tb3_0`` or ``/tb3_0`` -> ``/tb3_0``; ``""`` stays ``""``; ValueError saying why not."""
    ns = ns.strip()
    if ns in ("", "/"):
        return ""
    tokens = ns.strip("/").split("/")
    bad = [t for t in tokens if not _NS_TOKEN.match(t)]
    if bad or ns.endswith("/"):
        raise ValueError(f"namespace {ns!r} is not a valid ROS name: tokens are letters, digits "
                         "and _, not starting with a digit, separated by single '/'")
    return "/" + "/".join(tokens)


class WaypointProgress:
    """One line per way-point reached, from the controller's ``~/status`` as it arrives.

    ``reached`` in a status counts the way-points passed; a status that moves it on by more
    than one (statuses arrive in bursts) gives a line for each. The time is the controller's
    since the first ``running`` status. A count that falls (the follower restarted: a new
    mission, time going back) starts the count over.
    """

    def __init__(self) -> None:
        self.reached = 0
        self._seen = 0
        self._t0: float | None = None

    def lines(self, statuses: Sequence[dict[str, Any]]) -> list[str]:
        """The lines for the statuses not seen yet (``statuses`` only grows)."""
        out = []
        for st in statuses[self._seen:]:
            reached, total = int(st.get("reached") or 0), int(st.get("total") or 0)
            t = st.get("t")
            t = float(t) if isinstance(t, (int, float)) else None
            if reached < self.reached:
                self.reached, self._t0 = 0, None
            if self._t0 is None and st.get("state") == "running":
                self._t0 = t
            when = (f" at t = {t - self._t0:.2f} s" if t is not None and self._t0 is not None
                    else "")
            out += [f"way-point {k}/{total} reached{when}"
                    for k in range(self.reached + 1, reached + 1)]
            self.reached = max(self.reached, reached)
        self._seen = len(statuses)
        return out


class BringupError(RuntimeError):
    """The run could not be set up (a child died, a node was not discovered)."""


@dataclass
class BringupOptions:
    """What to run.

    Attributes:
        mission_file: the mission YAML (already validated into ``mission``); None: the
            controller starts without a mission (the soak loads them later).
        mission: the validated mission.
        law: the controller's law.
        start: the fake robot's initial pose; None: ``mission.start_pose()`` (its ``start``,
            else the origin), the rule of every command.
        timeout: wall-time bound for the mission [s].
        stamped: TwistStamped (True) or Twist on cmd_vel, for both nodes.
        controller_params: extra ``NAME:=VALUE`` for the controller.
        robot_params: extra ``NAME:=VALUE`` for the fake robot.
        record: a bag directory to record into, or None: the controller's inputs, commands,
            status and mission, and the fake robot's ``ground_truth/pose``.
        lockstep: the fake robot owns /clock and steps as fast as the controller answers;
            the controller and the monitor use simulated time.
        log_dir: where the children's output goes (default: a temporary directory).
        namespace: the robot's namespace (``/tb3_0``), or ``""``. Both nodes and the monitor
            run in it (``/tb3_0/odom``, ``/tb3_0/controller/status``); in lock-step the clock
            is ``<namespace>/clock``, so robots in different namespaces each have their own.
        faults: fault profiles for the fake robot (``drop30,noise``), or ``""``.
        fault_seed: seed of the random faults.
        fault_file: a YAML file of named fault profiles, or None.
        host: run each node as ``python -m host[0] NAME host[1:] --ros-args ...`` instead of
            its own module (the benchmarks' executors); empty: the node's own ``main``.
        ready_timeout: how long the nodes get to come up [s].
    """

    mission_file: Path | None
    mission: Mission | None
    law: str = "robust"
    start: Pose | None = None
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
    host: Sequence[str] = ()
    ready_timeout: float = READY_TIMEOUT


@dataclass
class BringupResult:
    """What happened: the record, the final state, the wall time and where the logs are."""

    record: RunRecord
    state: str
    wall_s: float
    log_dir: Path
    mission_wall_s: float = 0.0
    exit_codes: dict[str, int] = field(default_factory=dict)


def ros_remaps(namespace: str, lockstep: bool) -> list[str]:
    """``-r`` arguments for a namespace: ``__ns``, and in lock-step the clock into it."""
    if not namespace:
        return []
    out = ["-r", f"__ns:={namespace}"]
    if lockstep:
        out += ["-r", f"/clock:={namespace}/clock"]
    return out


def _commands(opts: BringupOptions, start: Pose | None) -> dict[str, list[str]]:
    """The children's command lines, controller first (it is stopped first)."""
    stamped = f"use_stamped_cmd_vel:={'true' if opts.stamped else 'false'}"
    law_ctl, law_robot = law_defaults(opts.law)     # before the user's: those win
    robot = [stamped, *(f"{k}:={v}" for k, v in law_robot.items())]
    if start is not None:
        robot.insert(0, "initial_pose:=[{!r},{!r},{!r}]".format(*map(float, start)))
    # A simulated run always starts fresh: no resume from a progress file of an earlier run.
    controller = [f"law:={opts.law}", "autostart:=false", "resume:=false", stamped,
                  *(f"{k}:={v!r}" for k, v in law_ctl.items())]
    if opts.mission_file is not None:
        controller.insert(0, f"mission_file:={Path(opts.mission_file).resolve()}")
    if opts.lockstep:
        robot.append("lockstep:=true")
        controller.append("use_sim_time:=true")
    if opts.faults:
        robot.append(f"faults:='{opts.faults}'")
    if opts.fault_seed:
        robot.append(f"fault_seed:={int(opts.fault_seed)}")
    if opts.fault_file is not None:
        robot.append(f"fault_file:={opts.fault_file.resolve()}")
    remaps = ros_remaps(opts.namespace, opts.lockstep)
    out = {}
    for name, params in (("controller", [*controller, *opts.controller_params]),
                         ("fake_robot", [*robot, *opts.robot_params])):
        module, args = (opts.host[0], [name, *opts.host[1:]]) if opts.host else (None, [])
        out[name] = node_argv(name, params, remaps, module=module, args=args)
    return out


class Bringup:
    """The fake robot and the controller as children, a :class:`Monitor` in a :class:`Session`.

    A context manager: leaving it stops the children (the controller first), closes the
    recorder and the session.
    """

    def __init__(self, opts: BringupOptions,
                 progress: Callable[[str], None] | None = None) -> None:
        from rclpy.parameter import Parameter

        self.opts = opts
        self.say = progress or (lambda msg: None)
        self.log_dir = opts.log_dir or Path(tempfile.mkdtemp(prefix="ssmr_bringup_"))
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.start = opts.mission.start_pose(opts.start) if opts.mission else opts.start
        self.exit_codes: dict[str, int] = {}
        self.recorder: Any = None
        ns = opts.namespace
        overrides = [Parameter("use_sim_time", value=True)] if opts.lockstep else []
        cli_args = ["--ros-args", *ros_remaps(ns, opts.lockstep)] if ns else None
        self.session = Session(lambda ctx: Monitor(
            stamped=opts.stamped, context=ctx, parameter_overrides=overrides, namespace=ns or None,
            controller=f"{ns}/controller", cli_args=cli_args))
        self.monitor: Monitor = self.session.node
        try:
            if opts.record is not None:
                self._record(opts.record)
            for name, argv in _commands(opts, self.start).items():
                self.session.children.append(start_child(name, argv, self.log_dir / f"{name}.log"))
            self.say(f"started fake_robot and controller (logs in {self.log_dir})")
        except BaseException:
            self.close()
            raise

    def _record(self, path: Path) -> None:
        from ssmr_control.ros.recorder import BagRecorder  # lazily: rosbags is only needed here

        # Types given, so nothing waits on discovery (a short mission could end before a
        # late-discovered cmd_vel was subscribed); names in the robot's namespace.
        ns = self.opts.namespace
        twist = f"geometry_msgs/msg/{'TwistStamped' if self.opts.stamped else 'Twist'}"
        self.recorder = BagRecorder(self.monitor, path, topics=[
            (f"{ns}/odom", "nav_msgs/msg/Odometry"), (f"{ns}/imu", "sensor_msgs/msg/Imu"),
            (f"{ns}/cmd_vel", twist), (f"{ns}/controller/status", "std_msgs/msg/String"),
            (f"{ns}/controller/mission", "std_msgs/msg/String"),
            (f"{ns}/ground_truth/pose", "geometry_msgs/msg/PoseStamped"),
        ], wait=0.0, on_event=self.say)

    @property
    def record(self) -> RunRecord:
        return self.monitor.record

    @property
    def children(self) -> list[Any]:
        return self.session.children

    def spin_until(self, cond: Callable[[], bool], timeout: float, what: str = "") -> bool:
        """Spin until ``cond()`` or ``timeout`` [s]; BringupError if a child exits."""
        try:
            return self.session.spin_until(cond, timeout, what)
        except ChildExited as exc:
            raise BringupError(str(exc)) from None

    def missing(self, need_mission: bool = True) -> dict[str, list[str]]:
        """What readiness still lacks, by node: the topics and services not seen yet."""
        ns = self.opts.namespace
        rec = self.record
        robot, controller = [], []
        if not rec.odom:
            robot.append(f"no odometry on {ns}/odom")
        # The one thing no sample shows before the start: the robot's cmd_vel subscription.
        # It is read from the graph where the graph is complete: a discovery-server client
        # only learns about its own matches.
        graph = not os.environ.get("ROS_DISCOVERY_SERVER")
        if graph and self.monitor.count_subscribers("cmd_vel") < 2:     # the robot and us
            robot.append(f"no subscription of {ns}/cmd_vel")
        st = rec.last_status
        if st is None:
            controller.append(f"no status on {ns}/controller/status")
        elif need_mission and int(st.get("total", 0)) <= 0:
            controller.append(f"no mission loaded ({st.get('reason')})")
        if not self.monitor.start_client.service_is_ready():
            controller.append(f"service {ns}/controller/start not available")
        return {n: what for n, what in (("fake_robot", robot), ("controller", controller)) if what}

    def wait_ready(self, need_mission: bool = True) -> None:
        """Wait until both nodes are up (see the module docstring); BringupError naming the
        node, what is missing and the likely cause when they are not within
        ``opts.ready_timeout``.
        """
        t = self.opts.ready_timeout
        if not self.spin_until(lambda: not self.missing(need_mission), t, "coming up"):
            ns = self.opts.namespace
            what = "; ".join(f"{node} ({ns}/{node}): {', '.join(items)}"
                             for node, items in self.missing(need_mission).items())
            raise BringupError(f"not discovered within {t:g} s: {what}. "
                               f"{likely_causes(self.monitor)} (node logs in {self.log_dir})")

    def start_mission(self) -> str:
        """Call ``/controller/start``; its message. BringupError if it refuses or is silent."""
        from std_srvs.srv import Trigger

        name = f"{self.opts.namespace}/controller/start"
        future = self.monitor.start_client.call_async(Trigger.Request())
        if not self.spin_until(future.done, START_TIMEOUT, "starting the mission"):
            raise BringupError(f"{name} did not answer within {START_TIMEOUT:g} s")
        answer = future.result()
        if answer is None or not answer.success:
            raise BringupError(f"{name} refused: {answer.message if answer else 'no answer'}")
        return str(answer.message)

    def state(self) -> str:
        """The controller's last reported state (``unknown`` before its first status)."""
        return str((self.record.last_status or {}).get("state", "unknown"))

    def close(self) -> dict[str, int]:
        """Stop the children (the controller first), close the recorder and the session."""
        if self.session.children:
            self.exit_codes = stop_all(self.session.children)
            self.session.children.clear()
        if self.recorder is not None:
            self.recorder.close()
            self.recorder = None
        self.session.close()
        return self.exit_codes

    def __enter__(self) -> Bringup:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def run_bringup(opts: BringupOptions,
                progress: Callable[[str], None] | None = None) -> BringupResult:
    """Run the mission over DDS and return what the monitor saw (see the module docstring)."""
    t0 = time.monotonic()
    with Bringup(opts, progress) as b:
        b.wait_ready()
        b.say(b.start_mission())
        t_run = time.monotonic()
        waypoints = WaypointProgress()

        def done() -> bool:
            for line in waypoints.lines(b.record.status):
                b.say(line)
            return b.state() in TERMINAL

        b.spin_until(done, opts.timeout, "running")
        mission_wall = time.monotonic() - t_run
        # The samples still in flight: until odometry stamped at or after the end has arrived
        # (the monitor reads reliably, so nothing before it is lost), at most 2 s.
        t_end = b.record.t_terminal()
        if t_end is not None:
            b.session.spin_until(lambda: bool(b.record.odom) and b.record.odom[-1][0] >= t_end,
                                 2.0)
        b.session.spin_for(0.05)
        state = b.state() if b.state() in TERMINAL else "timeout"
    return BringupResult(record=b.record, state=state, wall_s=time.monotonic() - t0,
                         log_dir=b.log_dir, exit_codes=b.exit_codes, mission_wall_s=mission_wall)

