"""``controller``: way-point following (Algorithm 1) for a skid-steering robot over ROS 2.

Thin by design: parameters -> :class:`~ssmr_control.control.config.ControllerConfig` -> the
controller without ROS (:class:`~ssmr_control.control.step.ControllerCore`, which runs the
pure core through :class:`~ssmr_control.control.runner.MissionRunner`) -> messages
(:mod:`ssmr_control.ros.conversions`). Topics, QoS and safety rules are described in
``docs/nodes.md``.

Run it as ``ros2 run ssmr_control controller`` or ``ssmr node controller --ros-args ...``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import traceback
from typing import Any, Sequence

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from nav_msgs.msg import Path as PathMsg
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from ssmr_control.control.config import (
    CONTROLLER_PARAMS,
    ConfigError,
    ControllerConfig,
    controller_config,
)
from ssmr_control.control.health import (
    GRAPH_PERIOD,
    ODOMETRY,
    TWIST,
    TWIST_STAMPED,
    Finding,
    GraphHealth,
    HealthBoard,
    Level,
)
from ssmr_control.control.progress import (
    Outcome,
    Progress,
    ProgressKeeper,
    default_state_path,
    mission_hash,
)
from ssmr_control.control.runner import State
from ssmr_control.control.step import ControllerCore, Output
from ssmr_control.core.transforms import Pose
from ssmr_control.io.mission import Mission, MissionError, dump_mission, load_mission
from ssmr_control.ros.conversions import (
    fill_twist,
    imu_yaw,
    mission_from_path,
    odom_sample,
    path_msg,
    pose_msg,
    sec_to_stamp,
    stamp_to_sec,
    wheel_rates,
)
from ssmr_control.ros.parameters import declare_all, merged_values, values_of
from ssmr_control.ros.qos import CMD_QOS, LATCHED_QOS, PLAN_QOS, SENSOR_QOS
from ssmr_control.ros.spin import make_executor, spin_node

__all__ = ["ControllerNode", "main", "CMD_QOS", "LATCHED_QOS", "SENSOR_QOS"]


#: Achieved-path decimation: keep a pose when it moved this far [m] or turned this much [rad].
PATH_STEP = 0.01
PATH_TURN = 0.02
#: At most this many poses in ~/path (the oldest are dropped).
PATH_MAX = 20000
#: With a matched subscriber and odometry publisher, the graph is read every this many
#: GRAPH_PERIODs (a subscriber of another type beside them is reported within 2 s).
GRAPH_FULL_EVERY = 4
#: How long a shutdown waits for the final zero command to be acknowledged [s].
ZERO_ACK_TIMEOUT = 1.0


class ControllerNode(LifecycleNode):
    """The path-following controller node (see the module docstring).

    A managed (lifecycle) node: unconfigured after construction; ``on_configure`` validates
    the parameters, builds the controller, loads ``mission_file`` and subscribes to its
    inputs; ``on_activate`` opens the gate of the one output path, so control runs;
    ``on_deactivate`` sends one zero and closes it; ``on_cleanup`` and ``on_shutdown`` send
    a zero and drop the inputs. With ``auto_activate`` (the default) the node configures
    and activates itself here, so it runs as an unmanaged node did.
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("controller", **kwargs)
        try:
            declare_all(self, CONTROLLER_PARAMS)
            cfg = controller_config(values_of(self, CONTROLLER_PARAMS))
        except ConfigError:      # bad start-up values: one line, exit status 2 (ros/spin.py)
            self.destroy_node()
            raise
        self._cfg = cfg
        #: The gate of the one output path: open only while the lifecycle state is active.
        self._active = False
        self._inputs: list[Any] = []       # the subscriptions, made by on_configure
        self._odom_sub: Any = None
        self._build(cfg)
        self._pending: tuple[ControllerConfig, Mission | None] | None = None
        self._last_status_key: tuple[Any, ...] | None = None
        self._diag_counters: dict[str, int] = {}

        self._cmd_type = TwistStamped if cfg.use_stamped_cmd_vel else Twist
        self._cmd_pub = self.create_publisher(self._cmd_type, "cmd_vel", CMD_QOS)
        self._status_pub = self.create_publisher(String, "~/status", LATCHED_QOS)
        self._mission_pub = self.create_publisher(String, "~/mission", LATCHED_QOS)
        self._markers_pub = self.create_publisher(MarkerArray, "~/markers", LATCHED_QOS)
        self._path_pub = self.create_publisher(PathMsg, "~/path", 1)
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)

        self.create_service(Trigger, "~/start", self._srv(lambda: self._runner.start(self._now())))
        self.create_service(Trigger, "~/stop", self._srv(lambda: self._stop(), zero=True))
        # (lambdas: configure and cleanup build a new runner)
        self.create_service(Trigger, "~/pause", self._srv(lambda: self._runner.pause(), zero=True))
        self.create_service(Trigger, "~/resume", self._srv(lambda: self._runner.resume()))

        self._control_timer = self.create_timer(cfg.period, self._on_control)
        self.create_timer(1.0, self._on_slow)

        # Loud failures (control/health.py): the graph is read on wall time, also in lock-step.
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._graph_health = GraphHealth()
        self._graph_findings: list[Finding] = []
        self._graph_tick = 0
        self._board = HealthBoard()
        self.create_timer(GRAPH_PERIOD, self._on_graph, clock=self._steady)

        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        if cfg.auto_activate:
            self.trigger_configure()
            if self._lifecycle_label() == "inactive":
                self.trigger_activate()
            if self._lifecycle_label() != "active":   # a crash at start-up, as before
                self.destroy_node()
                raise RuntimeError(f"auto_activate: the controller is "
                                   f"{self._lifecycle_label()}, not active (see the log)")
        else:
            self._publish_status(force=True)
            self.get_logger().info("unconfigured (auto_activate false): waiting for "
                                   "~/change_state configure, then activate")
        self.get_logger().info(
            f"law={cfg.law} rate={cfg.control_rate:g} Hz cmd_vel={self._cmd_type.__name__} "
            f"mission={self._runner.mission.name if self._runner.mission else '-'} "
            f"lifecycle={self._lifecycle_label()}"
        )

    def _build(self, cfg: ControllerConfig) -> None:
        """A fresh controller for ``cfg``: no mission, no progress read yet."""
        self._core = ControllerCore(cfg, sim_time=bool(self.get_parameter("use_sim_time").value),
                                    log=self._log, on_restart=self._on_restart,
                                    mission_log=self._log)
        self._runner = self._core.runner
        self._achieved: list[Pose] = []
        self._health_version = self._core.health_version
        # Mission progress (control/progress.py): resume after a crash, same mission only.
        self._progress = ProgressKeeper(
            cfg.state_file or default_state_path(self.get_fully_qualified_name(),
                                                 domain_id=self.context.get_domain_id()),
            cfg.resume)
        self._resume_pending = cfg.resume
        self._mission_hash = ""

    # -- lifecycle ---------------------------------------------------------------------------
    def _lifecycle_label(self) -> str:
        """``unconfigured``, ``inactive``, ``active``, ``finalized`` (or a transition)."""
        return str(self._state_machine.current_state[1])

    def _zero_now(self) -> None:
        """A zero through the one output path, also while the gate is closed (a transition)."""
        self._send(self._core.zero(self._now()), force=True)

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Validate the parameters, build the controller, load ``mission_file``, subscribe."""
        try:
            return self._configure(state)
        except Exception:    # rclpy turns it into ERROR without a word: say what it was
            self.get_logger().error(f"configure raised:\n{traceback.format_exc()}")
            raise

    def _configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            cfg = controller_config(values_of(self, CONTROLLER_PARAMS))
        except ConfigError as exc:
            self.get_logger().error(f"configure failed: invalid parameters: {exc}")
            return TransitionCallbackReturn.FAILURE
        self._cfg = cfg
        self._build(cfg)
        self._odom_sub = self.create_subscription(Odometry, "odom", self._on_odom, SENSOR_QOS)
        self._inputs = [
            self._odom_sub,
            self.create_subscription(Imu, "imu", self._on_imu, SENSOR_QOS),
            self.create_subscription(JointState, "joint_states", self._on_joint_states,
                                     SENSOR_QOS),
            self.create_subscription(PathMsg, "~/waypoints", self._on_waypoints, PLAN_QOS),
            self.create_subscription(PoseStamped, "goal_pose", self._on_goal_pose, PLAN_QOS),
        ]
        if cfg.mission_file:
            try:
                mission = load_mission(cfg.mission_file)
                fenced = self._fence_rejects(mission, cfg)
                if fenced:
                    raise MissionError(fenced)
                self._set_mission(mission)
            except MissionError as exc:
                self._runner.counters.missions_rejected += 1
                self._runner.reason = f"mission_file rejected: {exc}"
                self.get_logger().error(self._runner.reason)
        self._publish_status(force=True)
        self.get_logger().info("configured (inactive: no command until activated)")
        return super().on_configure(state)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Open the gate: control runs (from fresh odometry: :meth:`ControllerCore.reactivate`)."""
        self._core.reactivate()
        self._active = True
        self._publish_status(force=True)
        self.get_logger().info("activated: control runs")
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Exactly one zero, then the gate closes: no command while inactive."""
        self._zero_now()
        self._active = False
        self._publish_status(force=True)
        self.get_logger().info("deactivated: one zero sent; no command until activated")
        return super().on_deactivate(state)

    def _drop_inputs(self) -> None:
        for sub in self._inputs:
            self.destroy_subscription(sub)
        self._inputs, self._odom_sub = [], None

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """A zero; the inputs and the mission are dropped (configure starts afresh)."""
        self._zero_now()
        self._active = False
        self._drop_inputs()
        self._build(self._cfg)
        self._publish_status(force=True)
        self.get_logger().info("cleaned up: unconfigured")
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """A zero; the inputs are dropped (finalized: the process may end)."""
        self._zero_now()
        self._active = False
        self._drop_inputs()
        self._publish_status(force=True)
        self.get_logger().info("shut down: finalized")
        return super().on_shutdown(state)

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """A transition raised: a zero, the gate closed, back to unconfigured."""
        self._zero_now()
        self._active = False
        self._drop_inputs()
        self.get_logger().error(f"lifecycle transition from {state.label} failed: unconfigured")
        return TransitionCallbackReturn.SUCCESS

    @property
    def answers_on_odometry(self) -> bool:
        """``control_on_odom``: each odometry sample is answered on arrival (the executor
        choice on simulated time, :func:`executor_for`, depends on it).
        """
        return bool(self._cfg.control_on_odom)

    # -- time ----------------------------------------------------------------------------
    def _now(self) -> float:
        """Node-clock time [s] (simulation time with ``use_sim_time``)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def _log(self, level: str, message: str) -> None:
        log = self.get_logger()   # one call site per severity: rclpy refuses to mix them at one
        if level == "error":
            log.error(message)
        elif level == "warning":
            log.warning(message)
        else:
            log.info(message)

    def _on_restart(self) -> None:
        """Time jumped back and the runner restarted: the path and the status start over."""
        self._achieved.clear()
        self._publish_status(force=True)

    # -- the one output path ---------------------------------------------------------------
    def publish_cmd(self, v: float, w: float, force: bool = False) -> None:
        """A command from outside the loop (services, shutdown) through the one output path."""
        self._send(self._core.output(v, w, self._now()), force=force)

    def _send(self, out: Output, force: bool = False) -> None:
        """The only way a command leaves the node (finite, saturated, stamped by the core).

        The lifecycle gate: nothing leaves unless the node is active, except a zero that
        ``force`` sends (a lifecycle transition, the end of the process).
        """
        if not self._active and not force:
            return
        msg = self._cmd_type()
        if isinstance(msg, TwistStamped):
            msg.header.stamp = sec_to_stamp(out.stamp)
            msg.header.frame_id = self._cfg.base_frame
        fill_twist(msg, out.v, out.w)
        self._cmd_pub.publish(msg)

    def publish_zero_and_wait(self, timeout: float = ZERO_ACK_TIMEOUT) -> bool:
        """Publish zero (in any lifecycle state) and wait until reliable subscribers have
        acknowledged it.
        """
        self.publish_cmd(0.0, 0.0, force=True)
        return self._cmd_pub.wait_for_all_acked(Duration(seconds=timeout))

    # -- inputs --------------------------------------------------------------------------
    def _on_odom(self, msg: Odometry) -> None:
        if not self._active:          # inactive: no control step, no command
            return
        s = odom_sample(msg)
        index = self._runner.index
        out = self._core.on_odom(self._now(), s.stamp, s.pose, s.problem)
        if self._core.odom_pose is s.pose:
            self._record_path(s.pose)
        self._after_step(out, index)

    def _on_imu(self, msg: Imu) -> None:
        if not self._active:
            return
        yaw, problem = imu_yaw(msg)
        self._core.on_imu(self._now(), yaw, problem, stamp=stamp_to_sec(msg.header.stamp),
                          rate=float(msg.angular_velocity.z))
        self._check_health()

    def _on_joint_states(self, msg: JointState) -> None:
        """The wheels' rates, for chi on the move (``chi_adapt``; ignored without it)."""
        if self._core.chi_estimator is None:
            return
        rates = wheel_rates(msg)
        if rates is not None:
            self._core.on_joint_states(self._now(), *rates, stamp=stamp_to_sec(msg.header.stamp))

    def _record_path(self, pose: Pose) -> None:
        if self._runner.state is not State.RUNNING:
            return
        if self._achieved:
            last = self._achieved[-1]
            near = math.hypot(pose.x - last.x, pose.y - last.y) < PATH_STEP
            if near and abs(pose.theta - last.theta) < PATH_TURN:
                return
        self._achieved.append(pose)
        if len(self._achieved) > PATH_MAX:
            del self._achieved[: len(self._achieved) - PATH_MAX]

    def _on_waypoints(self, msg: PathMsg) -> None:
        self._accept_live(msg, "~/waypoints", "waypoints_topic")

    def _on_goal_pose(self, msg: PoseStamped) -> None:
        """A goal (RViz's 2D Goal Pose): a mission of one way-point, through the same path as
        ``~/waypoints`` (its frame is the pose's header.frame_id).
        """
        self._accept_live(PathMsg(header=msg.header, poses=[msg]), "goal_pose", "goal_pose")

    def _accept_live(self, msg: PathMsg, source: str, name: str) -> None:
        """The one way a mission arrives at run time (``~/waypoints``, ``goal_pose``): checked
        whole (frames, quaternions, the geofence), then it replaces the mission in progress.
        """
        m = self._runner.mission
        try:
            mission = mission_from_path(
                msg, frame_id=self._cfg.odom_frame,
                tolerance=self._cfg.tolerance or (m.tolerance if m else 0.1),
                goal_tolerance=self._cfg.goal_tolerance or (m.goal_tolerance if m else 1e-3),
                name=name, source=source,
            )
        except MissionError as exc:
            self._reject_live(source, str(exc))
            return
        fenced = self._fence_rejects(mission, self._cfg)
        if fenced:
            self._reject_live(source, fenced)
            return
        self._set_mission(mission)      # the operator's log says what it replaced

    def _reject_live(self, source: str, why: str) -> None:
        """A plan on ~/waypoints or goal_pose is refused whole; the mission in progress goes
        on.
        """
        self._runner.counters.missions_rejected += 1
        self._runner.reason = f"{source} rejected: {why}"
        self.get_logger().warning(self._runner.reason)
        self._publish_status(force=True)

    @staticmethod
    def _fence_rejects(mission: Mission, cfg: ControllerConfig) -> str | None:
        """Why the geofence refuses ``mission`` (a way-point outside), or ``None``."""
        return cfg.geofence.check_waypoints(mission.waypoints, mission.source)

    def _set_mission(self, mission: Mission) -> None:
        was_running = self._runner.state is State.RUNNING
        self._core.set_mission(mission, self._now())
        self._mission_hash = mission_hash(mission.waypoints, mission.tolerance,
                                          mission.goal_tolerance)
        self._apply_resume(mission)
        self._core.report(self._now())
        if self._runner.state is State.RUNNING and not was_running:
            self._achieved.clear()
        self._save_progress()
        self._mission_pub.publish(String(data=dump_mission(mission)))
        self._publish_markers()
        self._publish_status(force=True)
        self.get_logger().info(f"mission {mission.name!r}: {len(mission.waypoints)} way-points "
                               f"({mission.source})")

    # -- the loop ------------------------------------------------------------------------
    def _on_control(self) -> None:
        """The timer; a watchdog with ``control_on_odom`` (:mod:`ssmr_control.control.step`)."""
        if not self._active:
            return
        index = self._runner.index
        out = self._core.on_timer(self._now())
        self._after_step(out, index)

    def _after_step(self, out: Output | None, index: int) -> None:
        """Send the core's command (already supervised: a safety stop is a zero)."""
        if out is not None:
            self._send(out)
        self._check_health()
        self._save_progress()            # before the status: what is announced is on disk
        if self._runner.index != index:
            self._publish_markers()
        self._publish_status()

    # -- loud failures, progress -------------------------------------------------------------
    def _check_health(self) -> None:
        """The core's findings changed (a safety stop, the heading check): report them."""
        if self._core.health_version != self._health_version:
            self._health_version = self._core.health_version
            self._refresh_health()

    def _on_graph(self) -> None:
        """Every GRAPH_PERIOD of wall time: type mismatch, no subscriber, no odometry."""
        def endpoints(infos: Any) -> list[tuple[str, str]]:
            return [(i.node_namespace.rstrip("/") + "/" + i.node_name, i.topic_type)
                    for i in infos]
        if self._odom_sub is None:      # unconfigured: no inputs to judge
            self._graph_findings = []
            self._refresh_health()
            return
        cmd_topic, odom_topic = self._cmd_pub.topic_name, self._odom_sub.topic_name
        core = self._core
        cmd_type = TWIST_STAMPED if self._cfg.use_stamped_cmd_vel else TWIST
        # A subscriber and an odometry publisher matched (so of our types): the graph, whose
        # reads cost about 0.5 ms each in a busy process (fifty controllers in one process
        # spent 13 % of a core on them), is read only every GRAPH_FULL_EVERY periods, for a
        # subscriber of another type beside the matched one. Else it is read every period.
        n_sub, n_pub = self._cmd_pub.get_subscription_count(), self._odom_sub.get_publisher_count()
        self._graph_tick += 1
        if n_sub and n_pub and self._graph_tick % GRAPH_FULL_EVERY:
            cmd_subscriptions = [("(matched)", cmd_type)] * n_sub
            odom_publishers = [("(matched)", ODOMETRY)] * n_pub
        else:
            cmd_subscriptions = endpoints(self.get_subscriptions_info_by_topic(cmd_topic))
            odom_publishers = endpoints(self.get_publishers_info_by_topic(odom_topic))
        # The whole graph only names other odometry topics when none is published here.
        has_odom = any(t == ODOMETRY for _, t in odom_publishers)
        self._graph_findings = self._graph_health.update(
            self._steady.now().nanoseconds * 1e-9, cmd_topic=cmd_topic, cmd_type=cmd_type,
            cmd_subscriptions=cmd_subscriptions,
            # "a mission runs" once odometry came: before, no_odometry says what is missing
            mission_running=(self._active and self._runner.state is State.RUNNING
                             and core.odom_rx is not None),
            odom_topic=odom_topic,
            odom_publishers=odom_publishers,
            topics=[] if has_odom else self.get_topic_names_and_types())
        self._refresh_health()

    def _refresh_health(self) -> None:
        """Log each finding when it appears and when it clears; publish status and
        /diagnostics at once on a change.
        """
        found = self._graph_findings + list(self._core.findings)
        new, cleared = self._board.set(found)
        log = self.get_logger()
        for f in new:     # one call site per severity: rclpy refuses to mix them at one
            if f.level is Level.ERROR:
                log.error(f"[{f.name}] {f.reason}")
            else:
                log.warning(f"[{f.name}] {f.reason}")
        for f in cleared:
            log.info(f"[{f.name}] cleared")
        if new or cleared:
            self._publish_status(force=True)
            self._publish_diagnostics()

    def _apply_resume(self, mission: Mission) -> None:
        """The first mission after start-up continues where the state file says, if it is
        the same mission and the last run crashed; it waits after a clean end (an operator's
        SIGINT or SIGTERM: paused at the saved way-point; the mission's end or ``~/stop``:
        idle); else it starts fresh (with a warning for a foreign or corrupt file).
        """
        if not self._resume_pending:
            return
        self._resume_pending = False
        verdict = self._progress.load(self._mission_hash, len(mission.waypoints))
        if verdict is None:
            return
        log = self.get_logger()
        k, n = verdict.index, len(mission.waypoints)
        if verdict.outcome is Outcome.ENDED:
            self._runner.wait("the last run of this mission had ended; waiting for ~/start")
            log.info(verdict.reason)
            return
        if verdict.outcome is Outcome.HALTED:
            how = "paused: ~/resume continues, ~/start starts over"
            self._runner.resume_at(k, False, self._now(), f"the last run was stopped cleanly "
                                   f"at way-point {k} of {n}; waiting ({how})")
            log.info(f"{verdict.reason} ({how})")
            return
        if verdict.outcome is not Outcome.RESUME or verdict.saved is None:
            if verdict.warn:
                log.warning(verdict.reason)
            else:
                log.info(verdict.reason)
            return
        running = verdict.saved.state == "running" and self._cfg.autostart
        how = "running" if running else "paused: ~/resume continues, ~/start starts over"
        reason = f"resumed at way-point {k} of {n} from the state file ({how})"
        self._runner.resume_at(k, running, self._now(), reason)
        log.info(f"{verdict.reason} ({how})")

    def _save_progress(self) -> None:
        """Write the active way-point when it (or the state) changed; never in idle."""
        r = self._runner
        if r.mission is None or r.state is State.IDLE or not self._mission_hash:
            return
        err = self._progress.save(Progress(self._mission_hash, r.index, r.total, r.state.value,
                                           r.mission.name))
        if err:
            self.get_logger().error(err)

    def _stop(self) -> tuple[bool, str]:
        """~/stop: the mission is abandoned; the file says so (a restart waits for ~/start)."""
        result = self._runner.stop()
        r = self._runner
        if r.mission is not None and self._mission_hash:
            err = self._progress.save(Progress(self._mission_hash, 0, r.total, "stopped",
                                               r.mission.name, end="stop"))
            if err:
                self.get_logger().error(err)
        return result

    def record_clean_end(self, end: str) -> None:
        """The process ends cleanly (``end``: SIGINT, SIGTERM, shutdown): a running or paused
        mission is recorded as stopped by the operator, so that the next start waits instead
        of driving off. An ended mission is recorded already; a crash never gets here.
        """
        r = self._runner
        if r.mission is None or not self._mission_hash:
            return
        if r.state in (State.RUNNING, State.PAUSED):
            err = self._progress.save(Progress(self._mission_hash, r.index, r.total,
                                               r.state.value, r.mission.name, end=end))
            if err:
                self.get_logger().error(err)

    def shutdown(self, end: str) -> None:
        """Before the node is destroyed: the last zero command (acknowledged), and a clean end
        recorded in the state file (``end`` non-empty: see :meth:`record_clean_end`).
        """
        self.publish_zero_and_wait()
        if end:
            self.record_clean_end(end)

    def _on_slow(self) -> None:
        """1 Hz: diagnostics, achieved path, status refresh (Sigma changes continuously), and
        the markers again (a viewer that subscribes volatile, as RViz does, gets them too).
        """
        self._publish_status(force=True)
        self._publish_diagnostics()
        self._publish_markers()
        if self._path_pub.get_subscription_count():  # built only for a viewer: O(path) each
            self._path_pub.publish(path_msg(self._achieved, self._cfg.odom_frame,
                                            self.get_clock().now().to_msg()))

    # -- services --------------------------------------------------------------------------
    def _srv(self, action: Any, zero: bool = False) -> Any:
        def handler(request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
            ok, message = action()
            if zero:
                self.publish_cmd(0.0, 0.0)
            if ok and self._runner.state is State.RUNNING and self._runner.reason == "started":
                self._achieved.clear()
            response.success, response.message = bool(ok), str(message)
            self._core.report(self._now())
            self._publish_status(force=True)
            self._save_progress()
            return response
        return handler

    # -- parameters ----------------------------------------------------------------------
    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Validate the whole would-be configuration; reject with a reason, keep the old values."""
        values = merged_values(self, CONTROLLER_PARAMS, params)
        try:
            cfg = controller_config(values)
            mission = None
            if any(p.name == "mission_file" for p in params) and cfg.mission_file:
                try:
                    mission = load_mission(cfg.mission_file)
                except MissionError as exc:
                    raise ConfigError(str(exc)) from None
            active = (self._runner.mission
                      if self._runner.state in (State.RUNNING, State.PAUSED) else None)
            for m in (mission, active):
                fenced = self._fence_rejects(m, cfg) if m is not None else None
                if fenced:
                    raise ConfigError(fenced)
        except ConfigError as exc:
            self._runner.counters.params_rejected += 1
            self.get_logger().warning(f"parameter change rejected: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        self._pending = (cfg, mission)
        return SetParametersResult(successful=True)

    def _on_parameters_set(self, params: list[Parameter]) -> None:
        """Apply what :meth:`_on_set_parameters` accepted."""
        if self._pending is None:
            return
        cfg, mission = self._pending
        self._pending = None
        old = self._cfg
        self._cfg = cfg
        self._core.configure(cfg)
        if cfg.control_rate != old.control_rate:
            self.destroy_timer(self._control_timer)
            self._control_timer = self.create_timer(cfg.period, self._on_control)
        if mission is not None and self._inputs:     # configured (else configure loads it)
            self._set_mission(mission)
        self._publish_status(force=True)

    # -- reporting -----------------------------------------------------------------------
    def status_dict(self) -> dict[str, Any]:
        """The status published on ``~/status`` as JSON."""
        r = self._runner
        sigma = r.sigma if math.isfinite(r.sigma) else None
        return {
            "state": r.state.value, "index": r.index, "total": r.total, "reached": r.reached,
            "sigma": sigma, "law": self._cfg.law, "reason": r.reason, "stale": r.stale,
            "mission": r.mission.name if r.mission else None, "t": self._status_time(),
            "counters": r.counters.as_dict(), "params": self.params_dict(),
            "health": self._board.as_list(), "lifecycle": self._lifecycle_label(),
            "chi_estimate": self._core.chi_estimate,
        }

    def _status_time(self) -> float:
        """The time the status refers to [s] (the command's stamp rule, so that a recorder's
        window from ``running`` to ``succeeded`` includes the sample that ended the mission).
        """
        return self._core.status_time(self._now())

    def params_dict(self) -> dict[str, Any]:
        """The settings a replay needs (``ssmr replay`` reads them from a bag's status)."""
        c, m = self._cfg, self._runner.mission
        d: dict[str, Any] = dataclasses.asdict(c.control)
        d.update(law=c.law, use_imu_yaw=c.use_imu_yaw, control_rate=c.control_rate,
                 imu_yaw_tolerance=c.imu_yaw_tolerance,
                 imu_yaw_time_constant=c.imu_yaw_time_constant)
        # The tolerances in effect: the parameter, else the mission's (none without a mission).
        for name in ("tolerance", "goal_tolerance"):
            value = getattr(c, name) or (getattr(m, name) if m is not None else 0.0)
            if value > 0.0:
                d[name] = value
        return d

    def _publish_status(self, force: bool = False) -> None:
        r = self._runner
        key = (r.state, r.index, r.reason, r.stale, r.mission, self._active,
               self._core.chi_applied)
        if not force and key == self._last_status_key:
            return
        self._last_status_key = key
        self._status_pub.publish(String(data=json.dumps(self.status_dict())))

    def _publish_diagnostics(self) -> None:
        """One DiagnosticStatus: ERROR when failed; WARN when stale, paused, or when input was
        rejected (or time jumped back) since the last one, naming what and how often.
        """
        r = self._runner
        name = self.get_fully_qualified_name()
        st = DiagnosticStatus(name=f"ssmr_control: {name.lstrip('/')}", hardware_id=name)
        events = r.counters.events_since(self._diag_counters)
        self._diag_counters = r.counters.as_dict()
        if r.state is State.FAILED:
            st.level = DiagnosticStatus.ERROR
        elif r.stale or r.state is State.PAUSED or events:
            st.level = DiagnosticStatus.WARN
        else:
            st.level = DiagnosticStatus.OK
        st.level = bytes([max(st.level[0], int(self._board.level))])   # the worst finding
        st.message = f"{r.state.value}: {r.reason}"
        others = [f["reason"] for f in self._board.as_list() if f["reason"] != r.reason]
        if others:
            st.message += "; " + "; ".join(others)
        if events:
            counts = ", ".join(f"{k} +{n}" for k, n in events.items())
            st.message += f"; since the last report: {counts}"
        d = self.status_dict()
        pairs = [(k, d[k]) for k in ("state", "index", "total", "reached", "sigma", "law", "stale",
                                     "mission")]
        pairs += list(d["counters"].items())
        pairs.append(("health", ",".join(f["name"] for f in d["health"]) or "ok"))
        st.values = [KeyValue(key=k, value=str(v)) for k, v in pairs]
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(arr)

    def _publish_markers(self) -> None:
        """Way-points as arrows and the active target as a sphere (RViz)."""
        mission = self._runner.mission
        if mission is None:
            return
        stamp = self.get_clock().now().to_msg()
        markers = []
        clear = Marker(action=Marker.DELETEALL)
        markers.append(clear)
        for i, wp in enumerate(mission.waypoints):
            m = Marker(ns="waypoints", id=i, type=Marker.ARROW, action=Marker.ADD)
            m.header.frame_id, m.header.stamp = self._cfg.odom_frame, stamp
            m.pose = pose_msg(wp)
            m.scale.x, m.scale.y, m.scale.z = 0.15, 0.02, 0.02
            done = i < self._runner.reached
            m.color.r, m.color.g, m.color.b, m.color.a = (0.3, 0.3, 0.3,
                                                          0.6) if done else (0.1, 0.4, 1.0, 0.9)
            markers.append(m)
        target = self._runner.target
        if target is not None:
            t = Marker(ns="target", id=0, type=Marker.SPHERE, action=Marker.ADD)
            t.header.frame_id, t.header.stamp = self._cfg.odom_frame, stamp
            t.pose = pose_msg(target)
            t.scale.x = t.scale.y = t.scale.z = 0.08
            t.color.r, t.color.g, t.color.b, t.color.a = 1.0, 0.3, 0.0, 1.0
            markers.append(t)
        self._markers_pub.publish(MarkerArray(markers=markers))


def executor_for(nodes: Sequence[Node]) -> Any:
    """The controller's executor: :func:`~ssmr_control.ros.spin.make_executor`, except that on
    simulated time with ``control_on_odom`` (the default) it is the EventsExecutor too.

    The single-threaded executor's reason on simulated time is the tick that rclpy's
    EventsExecutor may skip two or three ticks after the first ``/clock``. With
    ``control_on_odom`` in simulated time the timer does not make the per-tick command: each
    odometry sample of the coming tick is answered on arrival (the EventsExecutor runs the
    callbacks in arrival order, so that sample is handled before the ``/clock`` behind it), and
    the timer only steps for a late or missing sample. A lock-step mission then costs the
    controller about half the CPU (``ssmr bench lockstep``, docs/physics.md).
    """
    node = nodes[0]
    sim_time = bool(node.get_parameter("use_sim_time").value)
    on_odom = isinstance(node, ControllerNode) and node.answers_on_odometry
    return make_executor(sim_time and not on_odom)


def main(args: Sequence[str] | None = None) -> int:
    """Entry point (``ros2 run ssmr_control controller``).

    rclpy's own signal handlers are not installed: ours only set a flag, so that after
    SIGINT/SIGTERM the spin loop ends, a zero command goes out and is acknowledged, and
    only then is rclpy shut down. The executor: :func:`executor_for`.
    """
    return spin_node("controller", ControllerNode, args,
                     before_destroy=lambda n, end: n.shutdown(end),
                     executor_for=executor_for)


if __name__ == "__main__":
    sys.exit(main())
