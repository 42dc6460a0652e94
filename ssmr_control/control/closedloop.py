"""The two nodes' loop without DDS: the fake robot's plant and the controller's core.

It replays, in simulated time, the events that the nodes exchange in lock-step
(``fake_robot lockstep:=true`` and a controller with ``use_sim_time:=true``):

1. at each clock tick ``t`` the plant advances to ``t``; its sensors (fault stages from
   :mod:`ssmr_control.sim.faults`) publish the IMU heading, then odometry stamped ``t``,
   which reaches the controller while its clock still reads the previous tick;
2. :class:`~ssmr_control.control.step.ControllerCore` answers a sample that is ahead of its
   clock at once (``control_on_odom``); then the clock becomes ``t`` and the control timer
   steps if no command for ``t`` went out (a dropped or delayed sample);
3. the plant holds the command until the next one (or ``cmd_timeout``).

The controller code is the node's own: guard, heading choice, timing rule, runner,
saturation. The plant is built from the fake robot's parameters
(:func:`~ssmr_control.control.robot_config.build_plant`, kinematic or MuJoCo), so a run here
and one over DDS in lock-step give the same trajectory (tested). It is deterministic for a
seed.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from typing import Any, Callable, Mapping

import numpy as np

from ssmr_control.control.config import CONTROLLER_PARAMS, ControllerConfig, controller_config
from ssmr_control.control.robot_config import (
    FAKE_ROBOT_PARAMS,
    FakeRobotConfig,
    build_plant,
    fake_robot_config,
)
from ssmr_control.control.runner import State
from ssmr_control.control.step import ControllerCore
from ssmr_control.core.laws import Law
from ssmr_control.core.mission import Mission
from ssmr_control.core.model import WHEEL_RADIUS
from ssmr_control.core.sim import MissionSummary, Trajectory
from ssmr_control.core.transforms import Pose
from ssmr_control.sim.fault_config import Sensors
from ssmr_control.sim.faults import FaultProfile
from ssmr_control.sim.plant import Measurement

__all__ = ["LoopResult", "run_mission", "run_configs", "node_configs"]


@dataclass
class LoopResult:
    """A closed-loop run: the true path (``true``), what the controller saw (``seen_*``) and
    the chi its law used at each tick (``chi``: the parameter, or the online estimate).
    """

    true: Trajectory
    seen_x: np.ndarray
    seen_y: np.ndarray
    seen_theta: np.ndarray
    state: State
    stale_events: int
    chi: np.ndarray

    def summary(self) -> MissionSummary:
        """Table 5 numbers on the true path (what a motion-capture system would see)."""
        return MissionSummary.of(self.true)


def node_configs(
    controller: Mapping[str, Any] | None = None, robot: Mapping[str, Any] | None = None
) -> tuple[ControllerConfig, FakeRobotConfig]:
    """The two nodes' configurations from their defaults and ``name: value`` overrides."""
    c = {s.name: s.default for s in CONTROLLER_PARAMS}
    c.update(controller or {})
    r = {s.name: s.default for s in FAKE_ROBOT_PARAMS}
    r.update(robot or {})
    return controller_config(c), fake_robot_config(r)


def run_configs(
    ctl: ControllerConfig,
    robot: FakeRobotConfig,
    mission: Mission,
    *,
    t_max: float = 300.0,
    plant_factory: Callable[[FakeRobotConfig, float], tuple[Any, Sensors]] = build_plant,
) -> LoopResult:
    """Run ``mission`` as the nodes would with these parameters, in lock-step time.

    The clock ticks every ``robot.lockstep_dt`` [s]; the controller's timer runs at its
    ``control_rate`` on that clock. The robot starts at ``robot.initial_pose``.
    """
    plant, sensors = plant_factory(robot, 0.0)
    core = ControllerCore(ctl, sim_time=True)
    dt = robot.lockstep_dt
    core.set_mission(mission, -dt)
    period = ctl.period
    next_timer = 0.0
    clock = -dt
    rows: list[tuple[float, ...]] = []
    seen = Pose(math.nan, math.nan, math.nan)
    k = 0
    while True:
        t = k * dt
        m: Measurement = plant.advance(t)
        ground_truth: Pose | None = getattr(m, "ground_truth", None)
        truth = ground_truth if ground_truth is not None else m.pose
        out = None
        sensed = sensors(m)
        if sensed is not None:
            ms, imu_theta = sensed
            core.on_imu(clock, imu_theta, stamp=ms.t, rate=ms.w)
            out = core.on_odom(clock, ms.t, ms.pose)
            # joint_states after odometry, as the fake robot publishes them
            core.on_joint_states(clock, ms.v_left / WHEEL_RADIUS, ms.v_right / WHEEL_RADIUS,
                                 stamp=ms.t)
            seen = ms.pose
        clock = t
        while next_timer <= t + 1e-12:
            out = core.on_timer(t) or out
            next_timer += period
        if out is not None:
            plant.command(out.v, out.w, t)
        v, w = core.last_cmd
        r = core.runner
        rows.append((t, truth.x, truth.y, truth.theta, v, w, r.sigma, r.index,
                     seen.x, seen.y, seen.theta, core.chi_applied))
        k += 1
        if r.state is not State.RUNNING or t >= t_max:
            break
    a = np.array(rows)
    law = core.runner.law
    traj = Trajectory.from_rows(a[:, :8], mission.waypoints,
                                completed=core.runner.state is State.SUCCEEDED,
                                reached=core.runner.reached, law=law.name, c=law.params.c)
    return LoopResult(traj, a[:, 8], a[:, 9], a[:, 10], core.runner.state,
                      core.runner.counters.stale_events, a[:, 11])


def run_mission(
    law: Law,
    mission: Mission,
    *,
    faults: FaultProfile = FaultProfile(),
    start: Pose | None = None,
    control_rate: float = 20.0,
    odom_timeout: float = 0.5,
    cmd_timeout: float = 1.0,
    dt: float = 1e-3,
    t_max: float = 300.0,
    goal_tolerance: float = 0.0,
    seed: int = 0,
    controller: Mapping[str, Any] | None = None,
    robot: Mapping[str, Any] | None = None,
) -> LoopResult:
    """Run ``mission`` with ``law`` (its name and parameters) through the nodes' loop.

    The other settings are the nodes' defaults unless given here or in ``controller`` /
    ``robot`` (``name: value`` of their parameters). The robot's x_icr and c are the law's,
    and its odometry reports the reference point of eq. 2 (``odom_point`` cog), the model the
    law's x_icr describes (no model mismatch unless ``faults`` has one).

    Args:
        faults: the fake robot's fault profile (the ``faults`` parameters).
        start: start pose; default :meth:`Mission.start_pose`.
        control_rate: the controller's and the lock-step rate [Hz].
        dt: the plant's integration step [s].
        goal_tolerance: override of the mission's (``<= 0`` keeps it).
        seed: seeds drops, jitter and noise.
    """
    p = law.params
    ctl_values: dict[str, Any] = {
        "law": law.name, "control_rate": control_rate, "odom_timeout": odom_timeout,
        "goal_tolerance": max(goal_tolerance, 0.0),
        **{f: getattr(p, f) for f in ("x_icr", "k1", "k2", "k_rho", "k_alpha", "k_beta", "c",
                                      "v_max", "deadband_v", "deadband_w", "terminal_radius")},
    }
    ctl_values.update(controller or {})
    pose0 = mission.start_pose(start)
    robot_values: dict[str, Any] = {
        "x_icr": p.x_icr, "c": p.c, "integration_dt": dt, "cmd_timeout": cmd_timeout,
        "initial_pose": list(pose0), "lockstep_dt": 1.0 / control_rate, "fault_seed": seed,
        "odom_point": "cog",
    }
    robot_values.update(robot or {})
    ctl, rcfg = node_configs(ctl_values, robot_values)
    rcfg = replace(rcfg, faults=faults)
    return run_configs(ctl, rcfg, mission, t_max=t_max)
