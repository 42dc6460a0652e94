"""The controller without ROS: what the node does with each input, in one place.

:class:`ControllerCore` owns the mission runner (Algorithm 1 and the safety rules), the
odometry guard, the choice of heading source, the timing rule that decides when a control
step runs, and the single output path (finite, saturated by Algorithm 2, stamped). The
ROS node (:mod:`ssmr_control.ros.controller`) only converts messages and calls it; the
DDS-free closed loop (:mod:`ssmr_control.control.closedloop`) calls it with the same events in
simulated time, so both run the same code.

Timing rule (``control_on_odom``, the default): every accepted odometry sample is answered
by a control step at once; the timer is a watchdog that steps only when no odometry was
accepted for 1.5 periods (the runner then commands zero on stale odometry). In simulated
time (lock-step) the rule is per clock tick: a sample stamped ahead of the clock is the
state of the coming tick and is answered at once, with the command stamped at that tick;
the tick's timer steps only if no command for the tick went out (a dropped or delayed
sample). Without ``control_on_odom`` the timer steps at every period.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Callable

from ssmr_control.control.config import ControllerConfig
from ssmr_control.control.guard import OdomGuard, Verdict
from ssmr_control.control.runner import MissionRunner, State
from ssmr_control.core.laws import make_law
from ssmr_control.core.mission import Mission
from ssmr_control.core.saturation import saturate
from ssmr_control.core.transforms import Pose

__all__ = ["ControllerCore", "Output", "Log"]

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


class ControllerCore:
    """The controller's state and rules, fed with times [s] and checked inputs.

    Args:
        cfg: the validated configuration.
        sim_time: the node runs on simulated time (``use_sim_time``).
        log: where warnings go (the node's logger).
        on_restart: called at once when the runner restarts after a time jump, before any
            step on the new time (the node clears its path and publishes its status).
    """

    def __init__(self, cfg: ControllerConfig, *, sim_time: bool = False, log: Log = _silent,
                 on_restart: Callable[[], None] | None = None) -> None:
        self.cfg = cfg
        self.sim_time = sim_time
        self.log = log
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
        self.t_latest = -math.inf            # latest clock time seen [s]
        self._unclocked = True               # every clock reading so far was 0 (or none)
        self.last_cmd = (0.0, 0.0)

    # -- configuration -------------------------------------------------------------------
    def configure(self, cfg: ControllerConfig) -> None:
        """New parameters; the mission and its progress are kept."""
        self.cfg = cfg
        self.runner.configure(make_law(cfg.law, cfg.control), cfg.tolerance, cfg.goal_tolerance,
                              cfg.odom_timeout, cfg.mission_timeout)
        self.guard.max_speed = OdomGuard.speed_bound(cfg.control.v_max, cfg.control.x_icr,
                                                     cfg.control.c)

    def set_mission(self, mission: Mission, now: float) -> None:
        """Replace the mission (validated already); see :meth:`MissionRunner.set_mission`."""
        self.runner.set_mission(mission, self.cfg.autostart, now)

    # -- time ----------------------------------------------------------------------------
    def check_clock(self, now: float) -> None:
        """Time going backwards (a bag looping on /clock): restart, do not crash.

        In simulated time the clock reads 0 until the first ``/clock``: a sample received
        before it counts as received at the first clock time, not as that old (it would be
        stale at once, and the first step after the clock a zero).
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
            self._unclocked = False
        self.t_latest = now

    def _restart_after_time_jump(self, now: float) -> None:
        self.runner.restart_after_time_jump(now)
        self.guard.reset()
        self.odom_rx = self.imu_rx = None
        self.odom_stamp = self.cmd_stamp = -math.inf  # stamps from before the jump mean nothing
        if self.on_restart is not None:
            self.on_restart()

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
        elif verdict is Verdict.TIME_BACKWARDS:
            self.log("warning", "odometry stamps went backwards: follower reset")
            self._restart_after_time_jump(now)
        self.odom_pose, self.odom_rx, self.odom_stamp = pose, now, stamp
        if self.cfg.control_on_odom and (not self.sim_time or stamp > now):
            # In simulated time only the state of the coming tick (ahead of the clock) is
            # answered on arrival; a late (delayed) sample is answered by that tick's timer.
            return self.step(now)
        return None

    def on_imu(self, now: float, yaw: float, problem: str = "") -> None:
        """An IMU heading [rad] received at ``now`` [s]."""
        self.check_clock(now)
        if problem == "nonfinite":
            self.runner.counters.imu_nonfinite += 1
        elif problem == "quaternion":
            self.runner.counters.imu_bad_quaternion += 1
        else:
            self.imu_yaw, self.imu_rx = yaw, now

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
        """Position from odometry; heading from the IMU when ``use_imu_yaw`` and it is fresh."""
        pose = self.odom_pose
        if pose is None:
            return None
        if (self.cfg.use_imu_yaw and self.imu_yaw is not None and self.imu_rx is not None
                and now - self.imu_rx <= self.cfg.odom_timeout):
            return Pose(pose.x, pose.y, self.imu_yaw)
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
        return None if out is None else self.output(*out, now=now)

    def output(self, v: float, w: float, now: float) -> Output:
        """The only output path: finite, inside the rhombus (Algorithm 2), stamped.

        ``w`` is the yaw rate to send to the bridge, which already includes ``chi`` (the
        follower applies it); the rhombus here bounds the wheel speeds that the bridge
        computes with the geometric track, ``|v| + c |w| <= v_max``.
        """
        if not (math.isfinite(v) and math.isfinite(w)):
            self.runner.counters.nonfinite_cmd += 1
            v, w = 0.0, 0.0
        p = self.cfg.control
        v, w, _ = saturate(v, w, p.c, p.v_max)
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
