"""The pure control core: model, transforms, laws, saturation, follower, metrics, simulation.

numpy and math only; no ROS imports.
"""

from ssmr_control.core.follower import (
    Command,
    FollowerStatus,
    FollowerStep,
    WaypointFollower,
    posture_command,
)
from ssmr_control.core.laws import LAW_NAMES, LAWS, Law, make_law
from ssmr_control.core.model import derivative, euler_step, icr_point, rk4_step, wheel_speeds
from ssmr_control.core.params import ControlParams, ParamError
from ssmr_control.core.saturation import in_rhombus, saturate
from ssmr_control.core.sim import (
    MissionSummary,
    PostureSummary,
    Trajectory,
    simulate,
    simulate_posture,
)
from ssmr_control.core.transforms import (
    Pose,
    pose_distance,
    sigma,
    signed_polar,
    target_frame_error,
    wrap_angle,
)

__all__ = [
    "Command", "FollowerStatus", "FollowerStep", "WaypointFollower", "posture_command",
    "LAW_NAMES", "LAWS", "Law", "make_law",
    "derivative", "euler_step", "icr_point", "rk4_step", "wheel_speeds",
    "ControlParams", "ParamError", "in_rhombus", "saturate",
    "MissionSummary", "PostureSummary", "Trajectory", "simulate", "simulate_posture",
    "Pose", "pose_distance", "sigma", "signed_polar", "target_frame_error", "wrap_angle",
]
