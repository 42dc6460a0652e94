"""The controller's mission state machine, without ROS: Algorithm 1 plus the safety rules.

States: ``idle -> running <-> paused -> succeeded | failed``; ``stop`` returns to idle from
anywhere. :meth:`MissionRunner.tick` is called at the control rate with the latest pose and
its age and returns the command to publish, or ``None`` when nothing is to be published
(not running). The node sends one zero on each transition out of ``running``.

Safety, as the node needs it:

- no pose, or a pose older than ``odom_timeout`` [s]: command zero and flag ``stale``; the
  mission resumes when a fresh pose arrives;
- ``mission_timeout`` [s] > 0: a mission still running that long after its first control
  step with odometry fails;
- the command comes from :func:`~ssmr_control.core.follower.posture_command`, which never
  returns a non-finite value; :meth:`MissionRunner.tick` passes it on as it is: the
  controller's output path (:func:`~ssmr_control.control.step.last_line_guard`) turns any
  non-finite command into a stop and counts it (``nonfinite_cmd``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
import math

from ssmr_control.core.follower import FollowerStatus, WaypointFollower
from ssmr_control.core.laws import Law
from ssmr_control.core.mission import Mission
from ssmr_control.core.transforms import Pose

__all__ = ["State", "MissionRunner", "Counters", "INPUT_EVENTS"]


class State(str, Enum):
    """Mission state, as published in the status."""

    IDLE = "idle"
    RUNNING = "running"
    PAUSED = "paused"
    SUCCEEDED = "succeeded"
    FAILED = "failed"


@dataclass
class Counters:
    """Events counted since start-up (reported in the status and on /diagnostics)."""

    odom_nonfinite: int = 0
    odom_bad_quaternion: int = 0
    odom_jump: int = 0
    odom_relocated: int = 0
    imu_nonfinite: int = 0
    imu_bad_quaternion: int = 0
    time_backwards: int = 0
    stale_events: int = 0
    missions_accepted: int = 0
    missions_rejected: int = 0
    params_rejected: int = 0
    nonfinite_cmd: int = 0
    heading_renewed: int = 0

    def as_dict(self) -> dict[str, int]:
        return dict(self.__dict__)

    def events_since(self, before: dict[str, int]) -> dict[str, int]:
        """Increases of the :data:`INPUT_EVENTS` counters since ``before`` (an :meth:`as_dict`)."""
        now = self.as_dict()
        return {k: now[k] - before.get(k, 0) for k in INPUT_EVENTS if now[k] > before.get(k, 0)}


#: Counters of rejected input and time jumps: an increase makes /diagnostics WARN for a period.
INPUT_EVENTS = ("odom_nonfinite", "odom_bad_quaternion", "odom_jump", "odom_relocated",
                "imu_nonfinite",
                "imu_bad_quaternion", "time_backwards", "nonfinite_cmd", "missions_rejected",
                "heading_renewed")


@dataclass
class MissionRunner:
    """Runs one mission at a time with a :class:`WaypointFollower`.

    Args:
        law: the posture law with its parameters.
        tolerance: epsilon override; ``<= 0`` uses the mission's.
        goal_tolerance: goal override; ``<= 0`` uses the mission's.
        odom_timeout: pose age beyond which the command is zero [s].
        mission_timeout: time after the mission's first control step with odometry after
            which it fails [s]; ``<= 0`` never.
    """

    law: Law
    tolerance: float = 0.0
    goal_tolerance: float = 0.0
    odom_timeout: float = 0.5
    mission_timeout: float = 0.0
    mission: Mission | None = None
    state: State = State.IDLE
    reason: str = "no mission"
    stale: bool = False
    sigma: float = math.nan
    counters: Counters = field(default_factory=Counters)
    _follower: WaypointFollower | None = None
    _t_start: float | None = None

    # -- configuration -------------------------------------------------------------------
    def _tolerances(self, m: Mission) -> tuple[float, float]:
        tol = self.tolerance if self.tolerance > 0.0 else m.tolerance
        gtol = self.goal_tolerance if self.goal_tolerance > 0.0 else m.goal_tolerance
        return tol, gtol

    def configure(self, law: Law, tolerance: float, goal_tolerance: float,
                  odom_timeout: float, mission_timeout: float) -> None:
        """New gains or limits; the mission and its progress are kept."""
        self.law = law
        self.tolerance, self.goal_tolerance = tolerance, goal_tolerance
        self.odom_timeout, self.mission_timeout = odom_timeout, mission_timeout
        if self._follower is not None and self.mission is not None:
            self._follower.law = law
            tolerances = self._tolerances(self.mission)
            self._follower.tolerance, self._follower.goal_tolerance = tolerances

    def set_mission(self, mission: Mission, autostart: bool, now: float) -> None:
        """Replace the mission (already validated). A running or paused mission keeps its
        state on the new way-points, from the first; otherwise it starts if ``autostart``.
        """
        tol, gtol = self._tolerances(mission)
        self.mission = mission
        self._follower = WaypointFollower(mission.waypoints, self.law, tol, gtol)
        self.counters.missions_accepted += 1
        self.sigma = math.nan
        if self.state in (State.RUNNING, State.PAUSED):
            self._t_start = None
            self.reason = f"new mission {mission.name!r}"
        elif autostart:
            self.start(now)
        else:
            self.state, self.reason = State.IDLE, f"mission {mission.name!r} loaded"

    # -- services ------------------------------------------------------------------------
    def start(self, now: float) -> tuple[bool, str]:
        """Start the mission from its first way-point."""
        if self._follower is None or self.mission is None:
            return False, "no mission loaded (set mission_file or publish ~/waypoints)"
        if self.state is State.RUNNING:
            return False, "already running (call ~/stop first to restart)"
        self._follower.reset()
        self.state, self.reason = State.RUNNING, "started"
        self._t_start = None
        return True, f"running mission {self.mission.name!r} ({self._follower.total} way-points)"

    def stop(self) -> tuple[bool, str]:
        """Abandon the mission: idle, follower back to the first way-point."""
        if self._follower is not None:
            self._follower.reset()
        self.state, self.reason = State.IDLE, "stopped"
        return True, "stopped"

    def wait(self, reason: str) -> None:
        """Idle with the mission loaded, follower at its first way-point (``~/start`` runs it):
        a restart after the mission had ended, which must not drive off on its own.
        """
        if self._follower is not None:
            self._follower.reset()
        self.state, self.reason = State.IDLE, reason

    def pause(self) -> tuple[bool, str]:
        if self.state is not State.RUNNING:
            return False, f"cannot pause: state is {self.state.value}"
        self.state, self.reason = State.PAUSED, "paused"
        return True, "paused"

    def resume(self) -> tuple[bool, str]:
        if self.state is not State.PAUSED:
            return False, f"cannot resume: state is {self.state.value}"
        self.state, self.reason = State.RUNNING, "resumed"
        return True, "resumed"

    def resume_at(self, index: int, running: bool, now: float, reason: str) -> None:
        """Continue the loaded mission at way-point ``index`` (from 0), as saved before a
        restart: running, or paused (``~/resume`` continues, ``~/start`` starts over).
        """
        if self._follower is None or not 0 <= index < self._follower.total:
            raise ValueError(f"cannot resume at way-point {index}: {self.total} way-points")
        self._follower.reset()
        self._follower.index = index
        self.sigma = math.nan
        self._t_start = None
        self.state = State.RUNNING if running else State.PAUSED
        self.reason = reason

    def fail(self, reason: str) -> None:
        """End the mission as failed (a safety stop: no motion, geofence excursion)."""
        if self._follower is not None:
            self.state, self.reason = State.FAILED, reason

    def restart_after_time_jump(self, now: float) -> None:
        """Time went backwards (a bag looped): start the mission over, from way-point 0."""
        self.counters.time_backwards += 1
        if self._follower is not None:
            self._follower.reset()
        self._t_start = None
        if self.state in (State.SUCCEEDED, State.FAILED):
            self.state = State.RUNNING
        self.reason = "time went backwards: follower reset"

    # -- the loop ------------------------------------------------------------------------
    @property
    def index(self) -> int:
        return self._follower.index if self._follower is not None else 0

    @property
    def total(self) -> int:
        return self._follower.total if self._follower is not None else 0

    @property
    def reached(self) -> int:
        return self._follower.reached if self._follower is not None else 0

    @property
    def target(self) -> Pose | None:
        return self._follower.target if self._follower is not None else None

    @property
    def phase(self) -> tuple[int, int]:
        """The approach under way: the active way-point and the follower's back-off retries
        (each retry approaches the goal afresh). The progress check restarts on a change.
        """
        f = self._follower
        return (f.index, f.retries) if f is not None else (0, 0)

    def tick(self, now: float, pose: Pose | None, pose_age: float) -> tuple[float, float] | None:
        """One control period: the command ``(v [m/s], w [rad/s])`` or ``None`` (silence)."""
        if self.state is not State.RUNNING or self._follower is None:
            return None
        if pose is None or not pose_age <= self.odom_timeout:
            if not self.stale:
                self.counters.stale_events += 1
            self.stale = True
            self.reason = "odometry stale: holding zero"
            return 0.0, 0.0
        if self.stale:
            self.stale = False
            self.reason = "odometry fresh again: resumed"
        if self._t_start is None:
            # The clock runs from the mission's first control step with odometry, not from
            # when it was loaded or started: on simulated time the load may come before the
            # first /clock (the node then reads 0), and a robot may wait for odometry.
            self._t_start = now
        timed_out = self.mission_timeout > 0.0 and now - self._t_start > self.mission_timeout
        if timed_out:
            self.state = State.FAILED
            self.reason = f"mission_timeout {self.mission_timeout:g} s exceeded"
            return 0.0, 0.0
        out = self._follower.step(pose)
        self.sigma = out.command.sigma
        if out.status is FollowerStatus.SUCCEEDED:
            self.state, self.reason = State.SUCCEEDED, f"all {self.total} way-points reached"
            return 0.0, 0.0
        return out.command.v, out.command.w
