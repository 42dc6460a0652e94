"""Closed-loop simulation, one robot: eq. 2 under Algorithm 1, the law and Algorithm 2.

The loop is the same as on the robot: sample the pose, compute a command, hold it for
``control_dt``, integrate eq. 2 with a finer step ``dt``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any, Callable, Protocol, Sequence

import numpy as np

from ssmr_control.core._ops import Real
from ssmr_control.core.follower import FollowerStatus, FollowerStep, WaypointFollower
from ssmr_control.core.laws import Law
from ssmr_control.core.metrics import Gamma, gamma, max_wheel_speed, path_length, tau
from ssmr_control.core.model import HALF_TRACK, INTEGRATORS
from ssmr_control.core.params import ControlParams
from ssmr_control.core.saturation import turn_rate
from ssmr_control.core.transforms import Pose

__all__ = [
    "Trajectory", "Follower", "FollowerFactory", "Stepper", "simulate", "simulate_posture",
    "PostureSummary", "MissionSummary", "n_samples", "plant_turn_rate",
]


@dataclass
class Trajectory:
    """Samples of a run, one per control step.

    ``sigma[k]`` is the error to the way-point ``index[k]`` active at sample k, and
    ``v[k], w[k]`` the command computed from sample k (zero after the goal).
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    v: np.ndarray
    w: np.ndarray
    sigma: np.ndarray
    index: np.ndarray
    waypoints: tuple[Pose, ...]
    completed: bool
    reached: int
    law: str
    c: float = field(default=HALF_TRACK)

    @classmethod
    def from_rows(
        cls, r: np.ndarray, waypoints: Sequence[Pose], *, completed: bool, reached: int,
        law: str, c: float,
    ) -> "Trajectory":
        """Pack rows ``(t, x, y, theta, v, w, sigma, index)``, one per sample."""
        return cls(
            t=r[:, 0], x=r[:, 1], y=r[:, 2], theta=r[:, 3], v=r[:, 4], w=r[:, 5],
            sigma=r[:, 6], index=r[:, 7].astype(int), waypoints=tuple(waypoints),
            completed=completed, reached=reached, law=law, c=c,
        )

    @property
    def t_end(self) -> float:
        return float(self.t[-1]) if self.t.size else 0.0

    @property
    def final(self) -> Pose:
        return Pose(float(self.x[-1]), float(self.y[-1]), float(self.theta[-1]))

    def gamma(self) -> Gamma:
        return gamma(self.x, self.y, self.theta, self.waypoints)

    def path_length(self) -> float:
        return path_length(self.x, self.y)

    def max_wheel_speed(self) -> float:
        return max_wheel_speed(self.v, self.w, self.c)


class Follower(Protocol):
    """What the loop needs of Algorithm 1: :class:`WaypointFollower`, or a variant of it."""

    @property
    def waypoints(self) -> tuple[Pose, ...]: ...

    def step(self, pose: Pose) -> FollowerStep: ...


#: ``(waypoints, law, tolerance, goal_tolerance) -> Follower``, e.g. :class:`WaypointFollower`.
FollowerFactory = Callable[[Sequence[Pose], Law, float, float], Follower]
#: One plant step ``(x, y, theta, v, w, x_icr, dt) -> (x, y, theta)``, e.g. RK4 on eq. 2.
Stepper = Callable[[float, float, float, float, float, float, float], tuple[float, float, float]]


def n_samples(t_max: float, dt: float, control_dt: float | None = None) -> tuple[int, int]:
    """``(n_max, n_sub)`` of a run of :func:`simulate` (and of the batch simulator).

    ``n_sub`` integration steps of ``dt`` per control step, ``n_max`` control samples
    including ``t = 0``.
    """
    n_sub = 1 if control_dt is None else max(1, int(round(control_dt / dt)))
    n_max = int(math.floor(t_max / (dt * n_sub) + 1e-9)) + 1
    return n_max, n_sub


def plant_turn_rate(p: ControlParams, w_cmd: Real, chi_plant: float | None = None) -> Real:
    """The simulators' plant: the yaw rate [rad/s] of a robot sent ``w_cmd`` [rad/s].

    It turns at ``w_cmd / chi_plant``; by default at the controller's chi, or with its
    ``chi_curve`` at the chi of the rate it turns at
    (:func:`~ssmr_control.core.saturation.turn_rate`).
    """
    if chi_plant is None and p.chi_curve:
        return turn_rate(p, w_cmd)
    return w_cmd / (p.chi if chi_plant is None else chi_plant)


def simulate(
    law: Law,
    start: Pose,
    waypoints: Sequence[Pose],
    *,
    tolerance: float = 0.1,
    goal_tolerance: float = 1e-3,
    dt: float = 1e-3,
    control_dt: float | None = None,
    t_max: float = 60.0,
    integrator: str = "rk4",
    x_icr_plant: float | None = None,
    chi_plant: float | None = None,
    follower: FollowerFactory = WaypointFollower,
    plant: Stepper | None = None,
) -> Trajectory:
    """Run Algorithm 1 from ``start`` over ``waypoints`` until done or ``t_max`` [s].

    Args:
        law: the posture law with its parameters.
        start: initial COG pose.
        waypoints: targets in order; one target is point stabilisation.
        tolerance: epsilon, the switching tolerance on Sigma.
        goal_tolerance: Sigma at which the last way-point counts as reached.
        dt: integration step [s].
        control_dt: command period [s], a multiple of ``dt``; default ``dt``.
        t_max: time limit [s].
        integrator: ``rk4`` or ``euler``.
        x_icr_plant: the plant's x_ICR [m], to study mismatch; default the law's.
        chi_plant: the plant's effective-track multiplier (it turns at ``w / chi_plant``
            for a command ``w``) [-]; default the law's ``chi`` (or its ``chi_curve``:
            :func:`~ssmr_control.core.saturation.turn_rate`).
        follower: builds Algorithm 1 from ``(waypoints, law, tolerance, goal_tolerance)``;
            a different error, stopping rule or command is a different follower.
        plant: the plant step, instead of ``integrator`` on eq. 2 (it may keep its own state).
    """
    step_fn = plant or INTEGRATORS[integrator]
    n_max, n_sub = n_samples(t_max, dt, control_dt)
    x_icr = law.params.x_icr if x_icr_plant is None else x_icr_plant
    alg1 = follower(waypoints, law, tolerance, goal_tolerance)
    rows = np.empty((n_max, 8))
    x, y, th = float(start.x), float(start.y), float(start.theta)
    h = dt * n_sub
    k = 0
    while True:
        out = alg1.step(Pose(x, y, th))
        c = out.command
        rows[k] = (k * h, x, y, th, c.v, c.w, c.sigma, out.index)
        k += 1
        if out.status is FollowerStatus.SUCCEEDED or k >= n_max:
            break
        w_plant = plant_turn_rate(law.params, c.w, chi_plant)
        for _ in range(n_sub):
            x, y, th = step_fn(x, y, th, c.v, w_plant, x_icr, dt)
    done = out.status is FollowerStatus.SUCCEEDED
    return Trajectory.from_rows(
        rows[:k], alg1.waypoints, completed=done,
        reached=len(alg1.waypoints) if done else out.index, law=law.name, c=law.params.c,
    )


def simulate_posture(
    law: Law, start: Pose, goal: Pose = Pose(0.0, 0.0, 0.0), *, tol: float = 1e-3, **kw: Any
) -> Trajectory:
    """Point stabilisation (Section 5.2): one target, stop once ``Sigma < tol``."""
    return simulate(law, start, [goal], tolerance=tol, goal_tolerance=tol, **kw)


@dataclass(frozen=True)
class PostureSummary:
    """The numbers of Tables 2-3 for one run."""

    sigma_i: float
    sigma_ss: float
    tau: float | None
    t_end: float
    converged: bool
    final: Pose
    max_wheel_speed: float
    path_length: float

    @classmethod
    def of(cls, traj: Trajectory) -> "PostureSummary":
        return cls(
            sigma_i=float(traj.sigma[0]), sigma_ss=float(traj.sigma[-1]),
            tau=tau(traj.t, traj.sigma), t_end=traj.t_end, converged=traj.completed,
            final=traj.final, max_wheel_speed=traj.max_wheel_speed(),
            path_length=traj.path_length(),
        )


@dataclass(frozen=True)
class MissionSummary:
    """The numbers of Table 5 for one run, plus completion."""

    reached: int
    total: int
    completed: bool
    gamma_pos: tuple[float, ...]
    gamma_pose: tuple[float, ...]
    gamma_pos_max: float
    t_end: float
    path_length: float
    max_wheel_speed: float

    @classmethod
    def of(cls, traj: Trajectory) -> "MissionSummary":
        g = traj.gamma()
        return cls(
            reached=traj.reached, total=len(traj.waypoints), completed=traj.completed,
            gamma_pos=g.pos, gamma_pose=g.pose, gamma_pos_max=g.pos_max, t_end=traj.t_end,
            path_length=traj.path_length(), max_wheel_speed=traj.max_wheel_speed(),
        )
