"""Way-point following, Algorithm 1, with the posture law and Algorithm 2 inside."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
import math
from typing import Sequence

from ssmr_control.core.laws import Law, icr_error
from ssmr_control.core.saturation import output_stage
from ssmr_control.core.transforms import Pose, target_frame_error

__all__ = [
    "Command", "FollowerStatus", "FollowerStep", "WaypointFollower", "posture_command",
    "terminal_command", "icr_error_polar",
]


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


def _finish(v: float, w: float, law: Law, sigma: float) -> Command:
    """The law's ``(v, w)`` through the output stage
    (:func:`~ssmr_control.core.saturation.output_stage`: Algorithm 2 at ``chi c``, the chi
    scaling, the optional dead-band lift), then the core's finiteness check: a non-finite
    command is a stop. ``w`` in the result is what the bridge is sent: ``chi`` times the law's
    yaw rate.
    """
    v, w, zeta = output_stage(v, w, law.params)
    if not (math.isfinite(v) and math.isfinite(w)):
        return Command(0.0, 0.0, 1.0, sigma)
    return Command(v, w, zeta, sigma)


def terminal_command(law: Law, pose: Pose, target: Pose) -> Command:
    """Final alignment near the goal, robust to an error in x_ICR.

    With ``(p_x, p_y)`` the ICR point's error to the goal's in the target frame and
    ``x_b = p_x cos(theta~) + p_y sin(theta~)`` its component along the body axis:
    ``v = -k_rho x_b``, ``w = -k_alpha theta~``. The heading and the along-axis error decay
    exponentially; the lateral error ``p_y`` is left as it was on entry (for the nominal
    model the polar law arrives with ``|p_y|`` of order 1e-5 m). A wrong x_ICR only shifts
    the point laterally by ``dx_ICR * dtheta``: small, because little turning remains.
    """
    p = law.params
    ex, ey, eth = target_frame_error(pose.x, pose.y, pose.theta, target.x, target.y, target.theta)
    s = math.sqrt(ex * ex + ey * ey + eth * eth)
    if not math.isfinite(s):
        return Command(0.0, 0.0, 1.0, math.nan)
    c, sn = math.cos(eth), math.sin(eth)
    px, py = icr_error(ex, ey, c, sn, p.x_icr)
    return _finish(-p.k_rho * (px * c + py * sn), -p.k_alpha * eth, law, s)


#: The latch needs the ICR point's lateral error to the goal axis below this fraction of
#: the radius: the final alignment keeps the lateral error it starts with.
TERMINAL_LATERAL = 0.25
#: After an alignment that kept too much lateral error: back off until the ICR point is this
#: many terminal radii behind the goal, at this fraction of v_max, at most MAX_RETRIES times.
BACKOFF_DISTANCE = 5.0
BACKOFF_SPEED = 0.25
MAX_RETRIES = 6


def icr_error_polar(law: Law, pose: Pose, target: Pose) -> tuple[float, float]:
    """ICR point error to the target's: distance [m] and lateral part in the target frame [m]."""
    ex, ey, eth = target_frame_error(pose.x, pose.y, pose.theta, target.x, target.y, target.theta)
    px, py = icr_error(ex, ey, math.cos(eth), math.sin(eth), law.params.x_icr)
    return math.hypot(px, py), py


def posture_command(
    law: Law, pose: Pose, target: Pose, ahead: Sequence[Pose] = (), tolerance: float = 0.0
) -> Command:
    """Eq. 10, then the law, then Algorithm 2 (and the optional dead-band lift).

    Never returns a non-finite command.

    A non-finite pose or target yields zero (the robot stops) with ``sigma = nan``.

    ``ahead`` (the way-points after ``target``) and ``tolerance`` (epsilon) are handed, in
    the target frame, to a stateful law (``mppi``, whose progress critic uses them); the
    pure laws ignore them.
    """
    ex, ey, eth = target_frame_error(pose.x, pose.y, pose.theta, target.x, target.y, target.theta)
    s = math.sqrt(ex * ex + ey * ey + eth * eth)
    if not math.isfinite(s):
        return Command(0.0, 0.0, 1.0, math.nan)
    if law.stateful:
        rel = tuple(target_frame_error(a.x, a.y, a.theta, target.x, target.y, target.theta)
                    for a in ahead)
        v, w = law.plan(ex, ey, eth, rel, tolerance)
    else:
        v, w = law(ex, ey, eth)
    return _finish(v, w, law, s)


def _sigma(pose: Pose, target: Pose) -> float:
    """Sigma of eq. 10 to ``target`` (nan for a non-finite pose)."""
    ex, ey, eth = target_frame_error(pose.x, pose.y, pose.theta, target.x, target.y, target.theta)
    return math.sqrt(ex * ex + ey * ey + eth * eth)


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

    Final alignment (not in the paper; on when ``law.params.terminal_radius > 0``): polar
    laws steer with a curvature of order ``1/e``, so near the goal an x_ICR error of
    ``dx`` [m] moves the ICR point sideways by ``dx`` per radian turned and the loop
    becomes unstable once ``e`` is a few ``dx`` (the robot spins on the spot). When the ICR
    point *enters* the disc of radius ``terminal_radius`` around the last way-point's, the
    follower latches :func:`terminal_command`, which turns little and never by ``1/e``; it
    leaves the latch beyond twice the radius. Since the alignment keeps the lateral error
    it starts with, it latches on entry only if the point's lateral error to the goal axis is
    under ``TERMINAL_LATERAL`` of the radius, and otherwise (a start inside the disc, or a
    sideways arrival) only once that error is under half the goal tolerance; until then the
    polar law, whose Lyapunov convergence needs no latch, keeps working. If the alignment
    converges along the axis and in heading (or cycles about zero in the dead-band lift's
    smallest step) with the lateral error still above the goal tolerance, the follower backs
    straight off along the goal axis to ``BACKOFF_DISTANCE`` radii behind the goal and lets
    the polar law approach again; each approach from there needs little turning, so it
    shrinks the lateral error (by about 30x nominally, 3x under a 30 % x_ICR error). At most
    ``MAX_RETRIES`` times.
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
        self._start()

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
        """Start the mission again from the first way-point (and a stateful law afresh)."""
        self.law.reset()
        self._start()

    def _start(self) -> None:
        """The state of a mission at its first way-point."""
        self.index = 0
        self.status = FollowerStatus.RUNNING
        self.terminal = False
        self.backing = False
        self.retries = 0
        self._outside = False
        self._last = [0.0, 0.0]  # along-axis error [m], heading error [rad] at the last step
        self._crossed = [False, False]

    def _final_approach(self, pose: Pose, cmd: Command) -> Command:
        r = self.law.params.terminal_radius
        e, lateral = icr_error_polar(self.law, pose, self.target)
        if not math.isfinite(e):
            return cmd
        if self.backing:
            # Straight back along the goal axis until the ICR point is BACKOFF_DISTANCE behind
            # the goal, then the polar law approaches again, nearly along the axis.
            ex, _, eth = target_frame_error(pose.x, pose.y, pose.theta, *self.target)
            px, _ = icr_error(ex, 0.0, math.cos(eth), math.sin(eth), self.law.params.x_icr)
            if px < -BACKOFF_DISTANCE * r:
                self.backing = False
                self._outside = True
                return cmd
            p = self.law.params
            return _finish(-BACKOFF_SPEED * p.v_max, -p.k_alpha * eth, self.law, cmd.sigma)
        if self.terminal and e > 2.0 * r:
            self.terminal = False
        elif not self.terminal and e < r and (
            (self._outside and abs(lateral) < TERMINAL_LATERAL * r)
            or abs(lateral) < 0.5 * self.goal_tolerance
        ):
            self.terminal = True
        self._outside = e >= r
        if not self.terminal:
            return cmd
        out = terminal_command(self.law, pose, self.target)
        # Converged along the axis and in heading, but the lateral error it kept is above the
        # goal tolerance: back off and approach again (a parking manoeuvre).
        ex, ey, eth = target_frame_error(pose.x, pose.y, pose.theta, *self.target)
        along = ex * math.cos(eth) + ey * math.sin(eth)
        if (self._settled(along, eth) and self.retries < MAX_RETRIES
                and cmd.sigma >= self.goal_tolerance):
            self.terminal = False
            self.backing = True
            self.retries += 1
            self._last, self._crossed = [0.0, 0.0], [False, False]
        return out

    def _settled(self, along: float, eth: float) -> bool:
        """The final alignment has done what it can along the axis [m] and in heading [rad].

        Each error is under a fifth of the goal tolerance, or under the goal tolerance and it
        has changed sign since it last was above it: with the dead-band lift on, the smallest
        step the bridge takes (``deadband * period``, 5e-4 at 0.01 and 20 Hz) overshoots
        zero, and the error cycles about zero as close as the actuator gets.
        """
        g = self.goal_tolerance
        settled = True
        for i, e in enumerate((along, eth)):
            if abs(e) >= g:
                self._crossed[i] = False
            elif self._last[i] * e < 0.0:
                self._crossed[i] = True
            self._last[i] = e
            settled = settled and (abs(e) < 0.2 * g or self._crossed[i])
        return settled

    def step(self, pose: Pose) -> FollowerStep:
        """One control step from the current pose (Algorithm 1, steps 1-5)."""
        if self.status is FollowerStatus.SUCCEEDED:
            return FollowerStep(ZERO, self.index, 0, self.status)
        advanced = 0
        last = self.total - 1
        while True:
            # Sigma decides the switching before the law runs, so that a stateful law is
            # called once per step, for the target it steers to.
            s = _sigma(pose, self.waypoints[self.index])
            if self.index < last and s < self.tolerance:
                self.index += 1
                advanced += 1
                continue
            if self.index == last and s < self.goal_tolerance:
                self.status = FollowerStatus.SUCCEEDED
                return FollowerStep(Command(0.0, 0.0, 1.0, s), self.index, advanced, self.status)
            cmd = posture_command(self.law, pose, self.waypoints[self.index],
                                  self.waypoints[self.index + 1:self.index + 2], self.tolerance)
            if self.index == last and self.law.params.terminal_radius > 0.0:
                cmd = self._final_approach(pose, cmd)
            return FollowerStep(cmd, self.index, advanced, self.status)
