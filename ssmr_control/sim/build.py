"""Build the fake robot's plant: the kinematic model (eq. 2) or the MuJoCo robot, with the
fault stages in front of it and the sensors behind it (no ROS, no controller).

The fake robot node and the DDS-free closed loop both build their plant here (through
:func:`ssmr_control.control.robot_config.build_plant`, which reads the node's parameters), so
a run over DDS and one without it drive the same plant.
"""

from __future__ import annotations

from typing import Any

from ssmr_control.core.transforms import Pose
from ssmr_control.sim.fault_config import Sensors
from ssmr_control.sim.faults import FaultProfile, build_stages
from ssmr_control.sim.mujoco_plant import MujocoParams
from ssmr_control.sim.plant import SkidSteerPlant, WheelSpeedLimit

__all__ = ["make_plant"]


def make_plant(plant: str, *, faults: FaultProfile, fault_seed: int, c: float,
               cmd_timeout: float, initial_pose: Pose, x_icr: float, integration_dt: float,
               wheel_speed_limit: float, mujoco: MujocoParams, t0: float = 0.0
               ) -> tuple[Any, Sensors]:
    """The plant with its command stages (fault stages, then the motor limits) and the sensors.

    Args:
        plant: ``kinematic`` (eq. 2, integrated every ``integration_dt`` [s], each track
            limited to ``wheel_speed_limit`` [m/s]) or ``mujoco`` (the servos limit the wheels
            and x_ICR emerges: ``x_icr`` and the speed limit are not used).
        x_icr: the kinematic plant's x_ICR relative to the point its odometry reports [m].
        c: half the track width [m]; ``cmd_timeout`` [s]; ``t0`` the start time [s].
    """
    cmd_stages, meas_stages = build_stages(faults, fault_seed)
    if plant == "mujoco":
        from ssmr_control.sim.mujoco_plant import MujocoPlant  # imports mujoco

        mplant = MujocoPlant(mujoco, c=c, cmd_timeout=cmd_timeout, initial_pose=initial_pose,
                             stages=list(cmd_stages), t0=t0)
        return mplant, Sensors(meas_stages, t0)
    stages: list[Any] = [*cmd_stages, WheelSpeedLimit(wheel_speed_limit, c)]
    kinematic = SkidSteerPlant(x_icr=x_icr, c=c, dt=integration_dt, cmd_timeout=cmd_timeout,
                               initial_pose=initial_pose, stages=stages, t0=t0)
    return kinematic, Sensors(meas_stages, t0)
