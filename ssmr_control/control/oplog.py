"""The operator's log of a mission, without ROS: one line per event, never one per tick.

:class:`MissionLog` watches the mission runner after each step or transition
(:meth:`MissionLog.observe`) and returns the lines to log at INFO:

- a mission starts (``~/start``, ``autostart``, a replacement): ``mission 'NAME' started:
  N way-points``;
- each way-point reached: ``mission 'NAME': way-point i of N reached (Sigma 0.0812,
  12.3 s)``, Sigma to that way-point at the step that passed it, and the time since the
  mission started;
- its end: ``mission 'NAME' succeeded: N of N way-points, t_end 34.1 s``, or ``mission 'NAME'
  failed: REASON; t_end 20.0 s`` (the reason is the runner's: the progress check, no motion,
  the geofence, the mission timeout);
- and, for the operator's own actions: paused, resumed, stopped, replaced by another mission.

Times are the controller's [s] (the node clock, simulated time with ``use_sim_time``).
"""

from __future__ import annotations

from ssmr_control.control.runner import MissionRunner, State
from ssmr_control.core.mission import Mission
from ssmr_control.core.transforms import Pose, pose_distance

__all__ = ["MissionLog"]

_ACTIVE = (State.RUNNING, State.PAUSED)


class MissionLog:
    """The last state seen of the runner; :meth:`observe` says what changed since."""

    def __init__(self) -> None:
        self._mission: Mission | None = None
        self._state: State | None = None
        self._reached = 0
        self._t0: float | None = None

    def _elapsed(self, now: float) -> float:
        return now - self._t0 if self._t0 is not None else 0.0

    def observe(self, runner: MissionRunner, now: float, pose: Pose | None = None) -> list[str]:
        """The lines for what changed since the last call.

        Args:
            runner: the mission runner, after the step or transition.
            now: the controller's time [s].
            pose: the pose the step used (for Sigma to a way-point just reached), if any.
        """
        m, state = runner.mission, runner.state
        lines: list[str] = []
        if m is None:
            return lines
        if m is not self._mission:
            old = self._mission
            if old is not None and self._state in _ACTIVE:
                lines.append(f"mission {old.name!r} replaced by {m.name!r} ({m.source}) after "
                             f"{self._reached} of {len(old.waypoints)} way-points, "
                             f"{self._elapsed(now):.1f} s")
            self._mission, self._state, self._reached, self._t0 = m, None, runner.reached, None
        name, n = m.name, len(m.waypoints)
        passed = self._reached                      # before a stop resets the follower
        if state is not self._state:
            if state is State.RUNNING and self._state is State.PAUSED:
                lines.append(f"mission {name!r} resumed at way-point {runner.index + 1} of {n}")
            elif state in _ACTIVE and self._state not in _ACTIVE:
                self._t0, self._reached = now, runner.reached
                where = f" (from way-point {runner.index + 1})" if runner.index else ""
                lines.append(f"mission {name!r} started: {n} way-points{where}")
                if state is State.PAUSED:
                    lines.append(f"mission {name!r} paused at way-point {runner.index + 1} of {n}")
            elif state is State.PAUSED:
                lines.append(f"mission {name!r} paused at way-point {runner.index + 1} of {n}")
        if runner.reached < self._reached:          # started over (time went backwards)
            self._reached = runner.reached
        for i in range(self._reached, runner.reached):
            s = pose_distance(pose, m.waypoints[i]) if pose is not None else runner.sigma
            lines.append(f"mission {name!r}: way-point {i + 1} of {n} reached (Sigma {s:.4g}, "
                         f"{self._elapsed(now):.1f} s)")
        self._reached = runner.reached
        if state is not self._state and self._state in _ACTIVE:
            if state is State.SUCCEEDED:
                lines.append(f"mission {name!r} succeeded: {runner.reached} of {n} way-points, "
                             f"t_end {self._elapsed(now):.1f} s")
            elif state is State.FAILED:
                lines.append(f"mission {name!r} failed: {runner.reason}; "
                             f"t_end {self._elapsed(now):.1f} s")
            elif state is State.IDLE:
                lines.append(f"mission {name!r} stopped after {passed} of {n} "
                             f"way-points, {self._elapsed(now):.1f} s")
        self._state = state
        return lines
