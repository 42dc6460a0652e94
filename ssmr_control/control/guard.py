"""Plausibility checks on incoming odometry: no ROS, so they are unit-tested alone.

The controller drops and counts samples that cannot be true:

- non-finite values, and quaternions that are not normalised (see
  :mod:`ssmr_control.ros.conversions`);
- position jumps far beyond what the speed limit allows between two samples. The COG of
  eq. 2 moves at ``|v| + |x_ICR| |w|`` at most, and Algorithm 2 keeps
  ``|v| + c |w| <= v_max``, so ``speed <= v_max (1 + |x_ICR| / c)``. A jump is larger than
  ``JUMP_FACTOR * speed * dt + JUMP_MARGIN``. If the robot really was moved (a reset, a
  relocalisation), ``CONFIRM`` consecutive samples consistent with the new place are
  accepted as a relocation;
- time going backwards (a bag looping, a simulator reset): the reference is reset and the
  event reported, so the follower can restart.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
import math

from ssmr_control.core.transforms import Pose

__all__ = ["Verdict", "OdomGuard", "JUMP_FACTOR", "JUMP_MARGIN", "CONFIRM"]

#: Allowed displacement is this many times the largest possible one [-].
JUMP_FACTOR = 3.0
#: Plus this, for noise and a burst of delayed samples [m].
JUMP_MARGIN = 0.25
#: Consecutive samples that must agree with a jumped position to accept it [-].
CONFIRM = 3


class Verdict(str, Enum):
    """What to do with a sample."""

    OK = "ok"
    JUMP = "jump"                    # drop it
    RELOCATED = "relocated"          # accept it: the robot was moved
    TIME_BACKWARDS = "time_backwards"  # accept it, and restart from here


@dataclass
class OdomGuard:
    """Jump and time checks between consecutive accepted odometry samples.

    Args:
        max_speed: the largest COG speed the robot can have [m/s].
    """

    max_speed: float
    _last: tuple[float, float, Pose] | None = None     # (stamp [s], receipt [s], pose)
    _candidate: tuple[float, float, Pose] | None = None
    _agree: int = 0

    @staticmethod
    def speed_bound(v_max: float, x_icr: float, c: float) -> float:
        """``v_max (1 + |x_ICR| / c)`` [m/s]: COG speed inside the rhombus (eq. 2, 20)."""
        return v_max * (1.0 + abs(x_icr) / c)

    def reset(self) -> None:
        """Forget the reference: the next sample is accepted as it is."""
        self._last = None
        self._candidate = None
        self._agree = 0

    def _plausible(self, ref: tuple[float, float, Pose], stamp: float, receipt: float,
                   pose: Pose) -> bool:
        dt = max(stamp - ref[0], receipt - ref[1], 0.0)
        allowed = JUMP_FACTOR * self.max_speed * dt + JUMP_MARGIN
        return math.hypot(pose.x - ref[2].x, pose.y - ref[2].y) <= allowed

    def check(self, stamp: float, receipt: float, pose: Pose) -> Verdict:
        """Judge a finite sample with header ``stamp`` [s] received at ``receipt`` [s]."""
        sample = (stamp, receipt, pose)
        if self._last is None:
            self._last = sample
            return Verdict.OK
        if stamp < self._last[0] or receipt < self._last[1]:
            self.reset()
            self._last = sample
            return Verdict.TIME_BACKWARDS
        if self._plausible(self._last, stamp, receipt, pose):
            self._last = sample
            self._candidate = None
            self._agree = 0
            return Verdict.OK
        if self._candidate is not None and self._plausible(self._candidate, stamp, receipt, pose):
            self._agree += 1
        else:
            self._agree = 1
        self._candidate = sample
        if self._agree >= CONFIRM:
            self.reset()
            self._last = sample
            return Verdict.RELOCATED
        return Verdict.JUMP
