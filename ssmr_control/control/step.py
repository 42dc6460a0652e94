"""The controller without ROS: what the node does with each input, in one place.

:class:`ControllerCore` owns the mission runner (Algorithm 1 and the safety rules), the
odometry guard, the choice of heading source, the timing rule that decides when a control
step runs, and the single output path (:func:`last_line_guard`: finite, inside the
rhombus; stamped). The ROS node (:mod:`ssmr_control.ros.controller`) only converts messages
and calls it; the DDS-free closed loop (:mod:`ssmr_control.control.closedloop`) calls it
with the same events in simulated time, so both run the same code.

Timing rule (``control_on_odom``, the default): every accepted odometry sample is answered
by a control step at once; the timer is a watchdog that steps only when no odometry was
accepted for 1.5 periods (the runner then commands zero on stale odometry). In simulated
time (lock-step) the rule is per clock tick: a sample stamped ahead of the clock is the
state of the coming tick and is answered at once, with the command stamped at that tick;
a sample stamped at the clock's tick is answered at once too when no command for the
tick went out yet (the tick's /clock arrived first); the tick's timer steps only if no
command for the tick went out (a dropped or delayed sample). Without ``control_on_odom``
the timer steps at every period.

Supervision (:meth:`ControllerCore.supervise`, on every command of a running mission): the
geofence excursion, no motion (:class:`~ssmr_control.control.health.MotionWatch`) and no
progress (:class:`~ssmr_control.control.health.ProgressWatch`); any of them replaces the
command by a zero and fails the mission with its reason (:attr:`ControllerCore.findings`).
The heading: with ``use_imu_yaw`` the IMU heading aligned to the odometry's
(:class:`~ssmr_control.control.heading.HeadingAlign`), else the odometry's.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import Callable

from ssmr_control.control.chi_estimator import ChiEstimator, ChiEstimatorConfig
from ssmr_control.control.config import ControllerConfig
from ssmr_control.control.guard import OdomGuard, Verdict
from ssmr_control.control.heading import HeadingAlign
from ssmr_control.control.health import Finding, Level, MotionWatch, ProgressWatch
from ssmr_control.control.oplog import MissionLog
from ssmr_control.control.runner import MissionRunner, State
from ssmr_control.core.laws import make_law
from ssmr_control.core.mission import Mission
from ssmr_control.core.saturation import saturate
from ssmr_control.core.transforms import Pose, target_frame_error

__all__ = ["ControllerCore", "Output", "Log", "last_line_guard"]

#: ``log(level, message)`` with level ``"info"``, ``"warning"`` or ``"error"``.
Log = Callable[[str, str], None]


def _silent(level: str, message: str) -> None:
    return None


@dataclass(frozen=True)
class Output:
    """A command that leaves the controller: finite, inside the rhombus, with its stamp.

    Attributes:
        v: longitudinal speed [m/s].
        w: yaw rate as sent to the bridge [rad/s] (``chi`` times the law's yaw rate).
        stamp: the time the command answers [s].
    """

    v: float
    w: float
    stamp: float


def last_line_guard(v: float, w: float, c: float, v_max: float) -> tuple[float, float, bool]:
    """The last line between a command and the bridge: finite, and inside the rhombus of the
    wheel speeds the bridge computes with the geometric track, ``|v| + c |w| <= v_max``.

    A non-finite ``v`` or ``w`` becomes a stop ``(0, 0)``; anything else is scaled by
    :func:`~ssmr_control.core.saturation.saturate` (Algorithm 2 at ``c``: the curvature is
    kept, a command inside is returned as it is). This is not the law's saturation, which is
    the follower's (:func:`~ssmr_control.core.saturation.output_stage`, at ``chi c`` before
    the chi scaling, the same rhombus for the command sent, and its dead-band lift stays far
    inside it); it bounds what the follower never saw: a command from outside the loop
    (:meth:`ControllerCore.output`: services, shutdown) and any future stage after the
    follower's. Defence in depth on the one path to the wheels.

    Returns ``(v, w, nonfinite)``: the command to send and whether it was a stop for a
    non-finite one.
    """
    if not (math.isfinite(v) and math.isfinite(w)):
        return 0.0, 0.0, True
    v, w, _ = saturate(v, w, c, v_max)
    return v, w, False


#: The online chi replaces the one in use when it has moved by more than this fraction [-].
CHI_STEP = 0.005
#: The online chi's upper bound [-] (real skid-steer robots: 1.5-2.6; a low-traction patch more).
CHI_ADAPT_MAX = 4.0


def _chi_estimator(cfg: ControllerConfig) -> ChiEstimator | None:
    """The estimator of ``chi_adapt`` (``None`` when off): its prior is ``chi``."""
    if not cfg.chi_adapt:
        return None
    chi = cfg.control.chi
    return ChiEstimator(ChiEstimatorConfig(
        chi0=chi, chi_min=min(1.0, chi), chi_max=max(CHI_ADAPT_MAX, chi),
        half_life=cfg.chi_adapt_half_life, wheel_separation=2.0 * cfg.control.c))


class ControllerCore:
    """The controller's state and rules, fed with times [s] and checked inputs.

    Args:
        cfg: the validated configuration.
        sim_time: the node runs on simulated time (``use_sim_time``).
        log: where warnings go (the node's logger).
        mission_log: where the operator's mission lines go (:meth:`report`; the node's logger
            at INFO); default nowhere.
        on_restart: called at once when the runner restarts after a time jump, before any
            step on the new time (the node clears its path and publishes its status).
    """

    def __init__(self, cfg: ControllerConfig, *, sim_time: bool = False, log: Log = _silent,
                 on_restart: Callable[[], None] | None = None,
                 mission_log: Log = _silent) -> None:
        self.cfg = cfg
        self.sim_time = sim_time
        self.log = log
        self.mission_log_to = mission_log
        self.on_restart = on_restart
        self.runner = MissionRunner(make_law(cfg.law, cfg.control), cfg.tolerance,
                                    cfg.goal_tolerance, cfg.odom_timeout, cfg.mission_timeout)
        self.guard = OdomGuard(OdomGuard.speed_bound(cfg.control.v_max, cfg.control.x_icr,
                                                     cfg.control.c))
        self.odom_pose: Pose | None = None
        self.odom_rx: float | None = None   # receipt time of the last accepted odometry [s]
        self.odom_stamp = -math.inf          # header stamp of the last accepted odometry [s]
        self.cmd_stamp = -math.inf           # stamp of the last command that went out [s]
        self.imu_yaw: float | None = None
        self.imu_rx: float | None = None
        self.imu_stamp = math.nan            # header stamp of the last IMU sample [s]
        self.imu_rate = 0.0                  # its yaw rate [rad/s]
        self.t_latest = -math.inf            # latest clock time seen [s]
        self._unclocked = True               # every clock reading so far was 0 (or none)
        self.last_cmd = (0.0, 0.0)
        # Supervision: safety stops on the command about to go out, and the heading check.
        self.motion = MotionWatch(cfg.stall_timeout)
        self.progress = ProgressWatch(cfg.progress_timeout, cfg.progress_fraction,
                                      cfg.control.v_max)
        self.heading = HeadingAlign(cfg.imu_yaw_tolerance, cfg.imu_yaw_time_constant)
        self.excursion: Finding | None = None
        self._was_running = False
        self._findings: tuple[Finding, ...] = ()
        self.mission_log = MissionLog()
        #: Incremented whenever :attr:`findings` changes (the node then logs and publishes).
        self.health_version = 0
        # chi on the move (chi_adapt): the estimator and the chi the law uses now [-]
        self.chi_estimator = _chi_estimator(cfg)
        self.chi_applied = cfg.control.chi

    # -- configuration -------------------------------------------------------------------
    def configure(self, cfg: ControllerConfig) -> None:
        """New parameters; the mission and its progress are kept (and so is the online chi,
        unless ``chi`` or the adaptation's settings changed).
        """
        old = self.cfg
        self.cfg = cfg
        keep = (cfg.chi_adapt and old.chi_adapt and cfg.control.chi == old.control.chi
                and cfg.chi_adapt_half_life == old.chi_adapt_half_life
                and cfg.control.c == old.control.c)
        if not keep:
            self.chi_estimator = _chi_estimator(cfg)
            self.chi_applied = cfg.control.chi
        self._configure_law()
        self.guard.max_speed = OdomGuard.speed_bound(cfg.control.v_max, cfg.control.x_icr,
                                                     cfg.control.c)
        self.motion.stall_timeout = cfg.stall_timeout
        self.progress.timeout, self.progress.fraction = cfg.progress_timeout, cfg.progress_fraction
        self.progress.v_max = cfg.control.v_max
        self.heading.tolerance = cfg.imu_yaw_tolerance
        self.heading.time_constant = cfg.imu_yaw_time_constant

    def _configure_law(self) -> None:
        """The law with the parameters and the chi in use (:attr:`chi_applied`)."""
        cfg = self.cfg
        control = cfg.control
        if self.chi_applied != control.chi:
            control = replace(control, chi=self.chi_applied)
        self.runner.configure(make_law(cfg.law, control), cfg.tolerance, cfg.goal_tolerance,
                              cfg.odom_timeout, cfg.mission_timeout)

    @property
    def chi_estimate(self) -> float | None:
        """The online chi [-] (``chi_adapt``), ``None`` when off; ``chi`` until confident."""
        return None if self.chi_estimator is None else self.chi_estimator.estimate

    def on_joint_states(self, now: float, rate_left: float, rate_right: float,
                        stamp: float | None = None) -> None:
        """The wheel joint rates [rad/s] (each side's mean), received at ``now`` [s], stamped
        ``stamp`` (default: ``now``). With ``chi_adapt`` they and the IMU's yaw rate feed the
        chi estimator (:mod:`~ssmr_control.control.chi_estimator`); once it is confident and
        its estimate moves by more than :data:`CHI_STEP` of the chi in use, the law takes it.
        Without a fresh IMU sample there is no yaw rate to compare: nothing is learnt.
        """
        self.check_clock(now)
        est = self.chi_estimator
        if est is None or not self._imu_fresh(now):
            return
        chi = est.update(now if stamp is None else stamp, rate_left, rate_right, self.imu_rate)
        if est.confident and abs(chi - self.chi_applied) > CHI_STEP * self.chi_applied:
            self.chi_applied = chi
            self._configure_law()

    def set_mission(self, mission: Mission, now: float) -> None:
        """Replace the mission (validated already); see :meth:`MissionRunner.set_mission`.
        The safety findings of the old mission are cleared.
        """
        self.runner.set_mission(mission, self.cfg.autostart, now)
        self._reset_supervision()
        self._refresh_findings()
        self.report(now)

    def _reset_supervision(self) -> None:
        self.motion.reset()
        self.progress.reset()
        self.excursion = None

    def reactivate(self) -> None:
        """Control resumes after the node did not control for a while (lifecycle inactive):
        the robot may have been moved meanwhile (teleoperation), so the odometry reference is
        forgotten (the next sample is taken as it is) and the supervision starts over at the
        next running step, as after a pause. Until odometry arrives the command is zero.
        """
        self.guard.reset()
        self.heading.reset()
        self.odom_pose = None
        self.odom_rx = None
        self._was_running = False

    # -- the operator's log ------------------------------------------------------------------
    def report(self, now: float, pose: Pose | None = None) -> None:
        """Log at INFO what the mission did since the last report (:mod:`.oplog`): started,
        a way-point reached, ended; called after every step and transition.
        """
        for line in self.mission_log.observe(self.runner, self.status_time(now), pose):
            self.mission_log_to("info", line)

    # -- time ----------------------------------------------------------------------------
    def check_clock(self, now: float) -> None:
        """Time going backwards (a bag looping on /clock): restart, do not crash.

        In simulated time the clock reads 0 until the first ``/clock``: a sample received
        before it counts as received at the first clock time, not as that old (it would be
        stale at once, and the first step after the clock a zero); and the safety watches
        start their clocks again (a step answered at 0, before the first ``/clock``, would
        otherwise make the jump to the simulated time look like seconds without motion).
        """
        if now < self.t_latest - 1e-6:
            self.log("warning", f"time went backwards by {self.t_latest - now:.3f} s: "
                                "follower reset")
            self._restart_after_time_jump(now)
        elif self._unclocked and now != 0.0:
            if self.sim_time and self.t_latest == 0.0:   # events came while the clock read 0
                if self.odom_rx is not None:
                    self.odom_rx = now
                if self.imu_rx is not None:
                    self.imu_rx = now
                self.motion.update(now, None, None)      # no anchor from before the clock
                self.progress.restart()
            self._unclocked = False
        self.t_latest = now

    def _restart_after_time_jump(self, now: float) -> None:
        self.runner.restart_after_time_jump(now)
        self.guard.reset()
        self.heading.reset()
        self.progress.restart()
        self.odom_rx = self.imu_rx = None
        self.odom_stamp = self.cmd_stamp = -math.inf  # stamps from before the jump mean nothing
        if self.on_restart is not None:
            self.on_restart()

    def _unanswered_tick(self, now: float, stamp: float) -> bool:
        """In simulated time, ``stamp`` is the current tick's and no command answered it yet."""
        return abs(stamp - now) <= 1e-6 and self.cmd_stamp < now - 1e-6

    def _ahead(self, now: float) -> bool:
        """In simulated time, the last sample is the state of the coming tick."""
        return self.cfg.control_on_odom and self.sim_time and self.odom_stamp > now

    # -- inputs --------------------------------------------------------------------------
    def on_odom(self, now: float, stamp: float, pose: Pose, problem: str = "") -> Output | None:
        """An odometry sample received at ``now`` [s]; the command it triggers, if any.

        Args:
            stamp: its header stamp [s].
            pose: the pose it reports.
            problem: ``""``, ``"nonfinite"`` or ``"quaternion"`` (it is then dropped).
        """
        self.check_clock(now)
        c = self.runner.counters
        if problem == "nonfinite":
            c.odom_nonfinite += 1
            return None
        if problem == "quaternion":
            c.odom_bad_quaternion += 1
            return None
        verdict = self.guard.check(stamp, now, pose)
        if verdict is Verdict.JUMP:
            c.odom_jump += 1
            return None
        if verdict is Verdict.RELOCATED:
            c.odom_relocated += 1
            self.log("warning", f"odometry relocated to ({pose.x:.3f}, {pose.y:.3f})")
            self.heading.reset()        # a new odometry origin: align the IMU to it again
        elif verdict is Verdict.TIME_BACKWARDS:
            self.log("warning", "odometry stamps went backwards: follower reset")
            self._restart_after_time_jump(now)
        self.odom_pose, self.odom_rx, self.odom_stamp = pose, now, stamp
        self._pair_headings(now, stamp, pose.theta)
        if self.cfg.control_on_odom and (not self.sim_time or stamp > now
                                         or self._unanswered_tick(now, stamp)):
            # In simulated time the state of the coming tick (ahead of the clock) is answered
            # on arrival, and so is the state of the current tick when no command for it went
            # out yet (its /clock came first); a late (delayed) sample is answered by that
            # tick's timer.
            return self.step(now)
        return None

    def on_imu(self, now: float, yaw: float, problem: str = "", stamp: float | None = None,
               rate: float = 0.0) -> None:
        """An IMU heading [rad] received at ``now`` [s], stamped ``stamp`` [s] (default: its
        receipt time), turning at ``rate`` [rad/s] (for the pairing with odometry).
        """
        self.check_clock(now)
        if problem == "nonfinite":
            self.runner.counters.imu_nonfinite += 1
        elif problem == "quaternion":
            self.runner.counters.imu_bad_quaternion += 1
        else:
            self.imu_yaw, self.imu_rx = yaw, now
            self.imu_stamp = now if stamp is None else stamp
            self.imu_rate = rate if math.isfinite(rate) else 0.0

    def _imu_fresh(self, now: float) -> bool:
        return (self.imu_yaw is not None and self.imu_rx is not None
                and now - self.imu_rx <= self.cfg.odom_timeout)

    def _pair_headings(self, now: float, stamp: float, odom_yaw: float) -> None:
        """Align the IMU heading to this odometry heading (:class:`HeadingAlign`)."""
        if not (self.cfg.use_imu_yaw and self._imu_fresh(now)):
            return
        assert self.imu_yaw is not None
        renewals = self.heading.renewals
        finding = self.heading.finding
        line = self.heading.pair(stamp, odom_yaw, self.imu_yaw, self.imu_stamp, self.imu_rate)
        if line is not None:
            renewed = self.heading.renewals != renewals
            if renewed:
                self.runner.counters.heading_renewed += 1
            self.log("warning" if renewed else "info", line)
        if self.heading.finding is not finding:
            self._refresh_findings()

    def on_timer(self, now: float) -> Output | None:
        """The control timer; see the module docstring for when it steps."""
        if self.cfg.control_on_odom and self.odom_rx is not None:
            if self.sim_time:
                if self.cmd_stamp >= now - 1e-9:
                    return None
            elif 0.0 <= now - self.odom_rx <= 1.5 * self.cfg.period:
                return None
        return self.step(now)

    # -- the step ------------------------------------------------------------------------
    def control_pose(self, now: float) -> Pose | None:
        """Position from odometry; heading from the IMU, aligned to the odometry's
        (:class:`HeadingAlign`), when ``use_imu_yaw`` and it is fresh and aligned; else the
        odometry's heading.
        """
        pose = self.odom_pose
        if pose is None:
            return None
        if self.cfg.use_imu_yaw and self._imu_fresh(now):
            assert self.imu_yaw is not None
            yaw = self.heading.heading(self.imu_yaw)
            if yaw is not None:
                return Pose(pose.x, pose.y, yaw)
        return pose

    def step(self, now: float) -> Output | None:
        """One control step: Algorithm 1 on the latest pose; ``None`` when not running."""
        self.check_clock(now)
        pose = self.control_pose(now)
        age = now - self.odom_rx if self.odom_rx is not None else math.inf
        if pose is None and self.runner.state is State.RUNNING:
            self.runner.reason = "waiting for odometry"
            out: tuple[float, float] | None = (0.0, 0.0)
        else:
            if pose is not None and self.runner.reason == "waiting for odometry":
                self.runner.reason = "odometry received: running"
            out = self.runner.tick(now, pose, age)
        result = self.supervise(now, None if out is None else self.output(*out, now=now), pose)
        self.report(now, pose)
        return result

    # -- supervision -----------------------------------------------------------------------
    @property
    def findings(self) -> tuple[Finding, ...]:
        """The loop's findings in force: no motion, no progress, the geofence excursion (all
        ERROR, each failed the mission) and the heading mismatch (WARN).
        """
        return self._findings

    def _refresh_findings(self) -> None:
        found = tuple(f for f in (self.motion.stalled, self.progress.stalled, self.excursion,
                                  self.heading.finding) if f is not None)
        if found != self._findings:
            self._findings = found
            self.health_version += 1

    def _where(self) -> str:
        r, t = self.runner, self.runner.target
        if t is None:
            return "the active way-point"
        return f"way-point {r.index} of {r.total} ({t.x:.3f}, {t.y:.3f}, {t.theta:.3f})"

    def supervise(self, now: float, out: Output | None, pose: Pose | None) -> Output | None:
        """The safety checks on the command about to go out (see the module docstring): a
        zero instead of ``out`` and a failed mission when one of them finds a fault.

        Args:
            out: the step's command (``None``: not running, nothing to send).
            pose: the control pose the step used.
        """
        r = self.runner
        running = r.state is State.RUNNING
        if running and not self._was_running:
            self._reset_supervision()
            self._refresh_findings()
        self._was_running = running
        if not running or out is None:
            self.motion.update(now, None, None)
            return out
        fresh = self.odom_rx is not None and 0.0 <= now - self.odom_rx <= self.cfg.odom_timeout
        odom = self.odom_pose
        found: Finding | None = None
        why = self.cfg.geofence.excursion(odom.x, odom.y) if odom is not None else None
        if why is not None:
            found = self.excursion = Finding("geofence_excursion", Level.ERROR, why)
        else:
            found = self.motion.update(now, (out.v, out.w), odom if fresh else None)
        target = r.target
        if found is None and pose is not None and target is not None:
            ex, ey, eth = target_frame_error(pose.x, pose.y, pose.theta, *target)
            drive = abs(out.v) + self.cfg.control.c * abs(out.w)
            found = self.progress.update(now, r.phase, math.hypot(ex, ey), abs(eth), drive,
                                         pose, active=not r.stale, where=self._where())
        if found is None:
            return out
        r.fail(found.reason)
        self._was_running = False
        self._refresh_findings()         # the node logs it and publishes the status
        return self.zero(now)

    def output(self, v: float, w: float, now: float) -> Output:
        """The only output path: every command that leaves the controller (the loop's, a
        zero, one from outside the loop) passes :func:`last_line_guard` here, which is where a
        non-finite command becomes a stop (counted in ``nonfinite_cmd``); then it is stamped.

        ``w`` is the yaw rate to send to the bridge, which already includes ``chi`` (the
        follower applies it).
        """
        p = self.cfg.control
        v, w, nonfinite = last_line_guard(v, w, p.c, p.v_max)
        if nonfinite:
            self.runner.counters.nonfinite_cmd += 1
        # In simulated time the state at t arrives before /clock = t: the command answers
        # that state, so it carries its time (lock-step waits for an answer stamped >= t).
        self.cmd_stamp = self.odom_stamp if self._ahead(now) else now
        self.last_cmd = (v, w)
        return Output(v, w, self.cmd_stamp)

    def zero(self, now: float) -> Output:
        """A zero command (stop, pause, shutdown) through the same path."""
        return self.output(0.0, 0.0, now)

    def status_time(self, now: float) -> float:
        """The time a status refers to [s]: the command's stamp rule (see :meth:`output`)."""
        return self.odom_stamp if self._ahead(now) else now
