"""The node's loop without DDS: fake-robot plant + controller state machine, in simulated time.

This is what the two nodes do over DDS, event for event, minus the transport:

- the plant (:class:`~ssmr_control.sim.plant.SkidSteerPlant`, with fault stages from
  :mod:`ssmr_control.sim.faults`) publishes a measurement every ``1 / publish_rate`` s;
- the controller's :class:`~ssmr_control.control.runner.MissionRunner` ticks every
  ``1 / control_rate`` s with the latest measurement and its age (stale odometry gives zero),
  and its command is held by the plant until the next one (or ``cmd_timeout``).

It is deterministic for a seed, and fast: the fault tables and the soak use it, and the DDS
tests check that the nodes behave the same way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ssmr_control.core.laws import Law
from ssmr_control.core.sim import MissionSummary, Trajectory
from ssmr_control.core.transforms import Pose
from ssmr_control.sim.faults import FaultProfile, build_stages
from ssmr_control.io.mission import Mission
from ssmr_control.sim.plant import SkidSteerPlant, apply_measurement_stages
from ssmr_control.control.runner import MissionRunner, State

__all__ = ["LoopResult", "run_mission"]


@dataclass
class LoopResult:
    """A closed-loop run: the true path (``true``), what the controller saw (``seen_*``)."""

    true: Trajectory
    seen_x: np.ndarray
    seen_y: np.ndarray
    seen_theta: np.ndarray
    state: State
    stale_events: int

    def summary(self) -> MissionSummary:
        """Table 5 numbers on the true path (what a motion-capture system would see)."""
        return MissionSummary.of(self.true)


def run_mission(
    law: Law,
    mission: Mission,
    *,
    faults: FaultProfile = FaultProfile(),
    start: Pose | None = None,
    control_rate: float = 20.0,
    publish_rate: float = 20.0,
    odom_timeout: float = 0.5,
    cmd_timeout: float = 1.0,
    dt: float = 1e-3,
    t_max: float = 300.0,
    goal_tolerance: float = 0.0,
    seed: int = 0,
) -> LoopResult:
    """Run ``mission`` with ``law`` through the plant under ``faults`` until it ends or ``t_max``.

    Args:
        goal_tolerance: override of the mission's (``<= 0`` keeps it).
        seed: seeds drops, jitter and noise.
    """
    cmd_stages, meas_stages = build_stages(faults, seed)
    pose0 = start or mission.start or mission.waypoints[0]
    plant = SkidSteerPlant(
        x_icr=law.params.x_icr * faults.x_icr_scale, c=law.params.c, dt=dt,
        cmd_timeout=cmd_timeout, initial_pose=pose0, stages=cmd_stages,
    )
    runner = MissionRunner(law, goal_tolerance=goal_tolerance, odom_timeout=odom_timeout)
    runner.set_mission(mission, autostart=True, now=0.0)
    t_pub, t_ctl = 1.0 / publish_rate, 1.0 / control_rate
    n_pub, n_ctl = 0, 0
    seen: Pose | None = None
    t_seen = -math.inf
    rows: list[tuple[float, ...]] = []
    while True:
        tp, tc = n_pub * t_pub, n_ctl * t_ctl
        if tp <= tc:  # a measurement goes out first when both fall on the same instant
            m = apply_measurement_stages(plant.advance(tp), meas_stages)
            if m is not None:
                seen, t_seen = m.pose, tp
            n_pub += 1
            continue
        true = plant.advance(tc).pose
        cmd = runner.tick(tc, seen, tc - t_seen)
        v, w = cmd if cmd is not None else (0.0, 0.0)
        plant.command(v, w, tc)
        s = seen or Pose(math.nan, math.nan, math.nan)
        rows.append((tc, true.x, true.y, true.theta, v, w, runner.sigma, runner.index, s.x, s.y, s.theta))
        n_ctl += 1
        if runner.state is not State.RUNNING or tc >= t_max:
            break
    r = np.array(rows)
    traj = Trajectory(
        t=r[:, 0], x=r[:, 1], y=r[:, 2], theta=r[:, 3], v=r[:, 4], w=r[:, 5], sigma=r[:, 6],
        index=r[:, 7].astype(int), waypoints=mission.waypoints,
        completed=runner.state is State.SUCCEEDED, reached=runner.reached, law=law.name,
        c=law.params.c,
    )
    return LoopResult(traj, r[:, 8], r[:, 9], r[:, 10], runner.state, runner.counters.stale_events)
