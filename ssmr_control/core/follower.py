"""Way-point following, Algorithm 1, with the posture law and Algorithm 2 inside."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Sequence

from .laws import Law
from .saturation import lift_deadband, saturate
from .transforms import Pose, target_frame_error

__all__ = ["Command", "FollowerStatus", "FollowerStep", "WaypointFollower", "posture_command"]


@dataclass(frozen=True)
class Command:
    """A saturated body command and how it was made.

    Attributes:
        v: longitudinal speed after Algorithm 2 [m/s].
        w: yaw rate after Algorithm 2 [rad/s].
        zeta: the Algorithm 2 factor, 1 when unsaturated [-].
        sigma: error norm to the active target [-].
    """

    v: float
    w: float
    zeta: float
    sigma: float


ZERO = Command(0.0, 0.0, 1.0, 0.0)


def posture_command(law: Law, pose: Pose, target: Pose) -> Command:
    """Eq. 10, then the law, then Algorithm 2 (and the optional dead-band lift).

    Never returns a non-finite command.

    A non-finite pose or target yields zero (the robot stops) with ``sigma = nan``.
    """
    ex, ey, eth = target_frame_error(pose.x, pose.y, pose.theta, target.x, target.y, target.theta)
    s = math.sqrt(ex * ex + ey * ey + eth * eth)
    if not math.isfinite(s):
        return Command(0.0, 0.0, 1.0, math.nan)
    v, w = law(ex, ey, eth)
    p = law.params
    v, w, zeta = saturate(v, w, p.c, p.v_max)
    if p.deadband_v > 0.0 or p.deadband_w > 0.0:
        v, w = lift_deadband(v, w, p.deadband_v, p.deadband_w)
    if not (math.isfinite(v) and math.isfinite(w)):
        return Command(0.0, 0.0, 1.0, s)
    return Command(v, w, zeta, s)


class FollowerStatus(str, Enum):
    """Where the follower is in its mission."""

    RUNNING = "running"
    SUCCEEDED = "succeeded"


@dataclass(frozen=True)
class FollowerStep:
    """The result of one follower step.

    Attributes:
        command: the saturated command to send.
        index: the active way-point index (0-based) after this step.
        advanced: how many way-points were passed in this step.
        status: running, or succeeded once the last way-point is within ``goal_tolerance``.
    """

    command: Command
    index: int
    advanced: int
    status: FollowerStatus


class WaypointFollower:
    """Algorithm 1: steer to each way-point in turn.

    A way-point counts as reached when ``Sigma < tolerance`` (epsilon, 0.1 in the paper);
    the last one is stabilised further, down to ``Sigma < goal_tolerance``, and then the
    command is zero.
    """

    def __init__(
        self,
        waypoints: Sequence[Pose],
        law: Law,
        tolerance: float = 0.1,
        goal_tolerance: float = 1e-3,
    ) -> None:
        if not waypoints:
            raise ValueError("a mission needs at least one way-point")
        if not (tolerance > 0.0 and goal_tolerance > 0.0):
            raise ValueError("tolerance and goal_tolerance must be > 0")
        self.waypoints: tuple[Pose, ...] = tuple(Pose(*w) for w in waypoints)
        self.law = law
        self.tolerance = float(tolerance)
        self.goal_tolerance = float(goal_tolerance)
        self.index = 0
        self.status = FollowerStatus.RUNNING

    @property
    def total(self) -> int:
        """Number of way-points."""
        return len(self.waypoints)

    @property
    def reached(self) -> int:
        """Number of way-points reached so far."""
        return self.total if self.status is FollowerStatus.SUCCEEDED else self.index

    @property
    def target(self) -> Pose:
        """The active way-point."""
        return self.waypoints[self.index]

    def reset(self) -> None:
        """Start the mission again from the first way-point."""
        self.index = 0
        self.status = FollowerStatus.RUNNING

    def step(self, pose: Pose) -> FollowerStep:
        """One control step from the current pose (Algorithm 1, steps 1-5)."""
        if self.status is FollowerStatus.SUCCEEDED:
            return FollowerStep(ZERO, self.index, 0, self.status)
        advanced = 0
        last = self.total - 1
        while True:
            cmd = posture_command(self.law, pose, self.waypoints[self.index])
            if self.index < last and cmd.sigma < self.tolerance:
                self.index += 1
                advanced += 1
                continue
            if self.index == last and cmd.sigma < self.goal_tolerance:
                self.status = FollowerStatus.SUCCEEDED
                return FollowerStep(Command(0.0, 0.0, 1.0, cmd.sigma), self.index, advanced, self.status)
            return FollowerStep(cmd, self.index, advanced, self.status)
