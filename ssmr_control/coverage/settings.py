"""How the coverage planner plans: its constants and :class:`PlanSettings`.

The constants are the planner's tuned values (docs/coverage.md has the measurements behind
them); :class:`PlanSettings` holds what a caller may choose (``ssmr mission coverage``'s
options). Units: metres and radians.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from ssmr_control.core.model import HALF_TRACK
from ssmr_control.core.params import NODE_X_ICR
from ssmr_control.coverage.field import FieldError

__all__ = [
    "PlanSettings",
    "DEFAULT_TOLERANCE",
    "DEFAULT_GOAL_TOLERANCE",
    "DEFAULT_LANE_OVERLAP",
    "DEFAULT_EXTENSION",
    "MIN_PLANNED_COVERAGE",
]

#: Pass-through tolerance (epsilon on Sigma, eq. 10) of a coverage mission [-]. Smaller than a
#: paper mission's 0.1: the heading error left at a switch drifts a lane sideways (0.03:
#: 0.991 of the sample field covered on the kinematic plant, 0.02: 0.996).
DEFAULT_TOLERANCE = 0.02
#: Goal tolerance at the last way-point [-], as in the paper missions.
DEFAULT_GOAL_TOLERANCE = 1e-3
#: Neighbouring lanes overlap by at least this fraction of the swath [-].
DEFAULT_LANE_OVERLAP = 0.05
#: Lanes reach this fraction of the swath into the contour's strip at both ends [-].
DEFAULT_EXTENSION = 0.0
#: A plan whose ideal sweep covers less than this of the field is refused [-].
MIN_PLANNED_COVERAGE = 0.9
#: Way-points keep this much more than W/2 from the edges [m] (rounding in the offsets).
CLEARANCE_MARGIN = 1e-4
#: The turn way-point puts P this many tolerances along the new leg [-].
TURN_STEP = 1.0
#: At a corner P stops this many tolerances short of it (or past it) [-]; see turns._waypoints.
TURN_BIAS = 0.2
#: After a turn, a leg longer than :data:`ALIGN_MIN_LEG` gets a way-point this far along [m].
ALIGN = 0.4
ALIGN_MIN_LEG = 1.0
#: Corners that turn by more than this are split in two [rad] (just over a right angle: a
#: right angle's goal stays ahead of the robot by :data:`TURN_BIAS`).
MAX_TURN = math.radians(91.0)
#: Sharp corners are split with a hop this long [m].
HOP = 0.2
#: A metre of transit costs this much more than a metre of sweeping in the tour [-]: it
#: sweeps ground swept already (overlap).
TRANSIT_WEIGHT = 1.0
#: Tour cost of leaving the start on an element's entry in another direction than the robot
#: faces [m] (see tour._Tour.link_path).
START_TURN_PENALTY = 10.0
#: Legs shorter than this are merged into the next one [m].
MIN_LEG = 1e-3
#: A turn smaller than this is left to the law on the way [rad].
MIN_TURN = 1e-3


@dataclass(frozen=True)
class PlanSettings:
    """How to plan. All optional.

    Attributes:
        tolerance: pass-through tolerance of the mission [-].
        goal_tolerance: goal tolerance at the last way-point [-].
        lane_overlap: least overlap of neighbouring lanes, a fraction of the swath [-].
        extension: how far lanes reach into the contours' strip, a fraction of the swath [-].
        heading: lane direction [rad]; None: the field's, else along its longest extent.
        c: half the track width, to weigh rotation against distance [m].
        x_icr: the controller's ``x_icr`` [m]: the ICR point P it regulates is this far ahead
            of the reference point, and a turn on the spot turns about P (the node's default,
            0, for wheel odometry that tracks P itself, docs/method.md).
        reverse: let legs be driven backwards where that needs less rotation. Off by
            default: with wheel odometry (which pivots about its own point) and the
            controller's default ``x_icr``, the point the law regulates lies *behind* the
            pivot of a robot driving backwards, and a near goal makes it spin (measured on the
            MuJoCo robot); on a plant that matches ``x_icr`` reversing works.
        contours: sweep the contours (headlands); without them only lanes are planned.
    """

    tolerance: float = DEFAULT_TOLERANCE
    goal_tolerance: float = DEFAULT_GOAL_TOLERANCE
    lane_overlap: float = DEFAULT_LANE_OVERLAP
    extension: float = DEFAULT_EXTENSION
    heading: float | None = None
    c: float = HALF_TRACK
    x_icr: float = NODE_X_ICR
    reverse: bool = False
    contours: bool = True

    def __post_init__(self) -> None:
        for name in ("tolerance", "goal_tolerance", "c"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise FieldError(f"{name} must be a finite number > 0, got {v!r}")
        if not 0.0 <= self.lane_overlap < 0.5:
            raise FieldError(f"lane_overlap must be in [0, 0.5), got {self.lane_overlap!r}")
        if not (math.isfinite(self.x_icr) and abs(self.x_icr) <= 1.0):
            raise FieldError(f"x_icr must be a finite number in [-1, 1] m, got {self.x_icr!r}")
        if not 0.0 <= self.extension <= 1.0:
            raise FieldError(f"extension must be in [0, 1], got {self.extension!r}")
        if self.heading is not None and not math.isfinite(self.heading):
            raise FieldError(f"heading must be finite, got {self.heading!r}")

