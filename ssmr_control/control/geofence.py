"""A geofence: the area the robot may be sent to and may drive in. No ROS here.

The allowed area is an axis-aligned box ``x_min <= x <= x_max``, ``y_min <= y <= y_max`` [m]
in the odometry frame (the frame of the way-points, eq. 3). A box was chosen over a polygon:
four parameters that ``ros2 param set`` can change one at a time, and it is convex, so the
straight segment between two accepted way-points never leaves it.

Two checks use it:

- :meth:`Geofence.check_waypoints`: a mission is accepted whole or rejected whole; the
  rejection names the first way-point outside (index from 0, as in mission files) and its
  coordinates;
- :meth:`Geofence.excursion`: while driving, odometry more than ``margin`` [m] outside the
  box is an excursion: the controller stops (zero command) and fails the mission. The
  margin leaves room for the path's overshoot around a way-point on the boundary.

The fence is off unless enabled (:data:`OFF`); an off fence accepts everything.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence

from ssmr_control.core.transforms import Pose

__all__ = ["Geofence", "GeofenceError", "OFF", "DEFAULT_MARGIN"]

#: Default excursion margin beyond the box [m].
DEFAULT_MARGIN = 0.2


class GeofenceError(ValueError):
    """The fence's own bounds are invalid (empty box, negative margin, non-finite value)."""


@dataclass(frozen=True)
class Geofence:
    """An axis-aligned allowed box in the odometry frame.

    Attributes:
        enabled: off (the default) accepts every way-point and every pose.
        x_min, x_max, y_min, y_max: the box [m], ``x_min < x_max`` and ``y_min < y_max``.
        margin: odometry may be this far outside the box before it is an excursion [m].
    """

    enabled: bool = False
    x_min: float = -10.0
    x_max: float = 10.0
    y_min: float = -10.0
    y_max: float = 10.0
    margin: float = DEFAULT_MARGIN

    def __post_init__(self) -> None:
        if not self.enabled:
            return
        vals = (self.x_min, self.x_max, self.y_min, self.y_max, self.margin)
        if not all(math.isfinite(v) for v in vals):
            raise GeofenceError(f"geofence bounds must be finite, got {vals}")
        if not self.x_min < self.x_max:
            raise GeofenceError(f"geofence_x_min ({self.x_min:g}) must be < geofence_x_max "
                                f"({self.x_max:g})")
        if not self.y_min < self.y_max:
            raise GeofenceError(f"geofence_y_min ({self.y_min:g}) must be < geofence_y_max "
                                f"({self.y_max:g})")
        if self.margin < 0.0:
            raise GeofenceError(f"geofence_margin must be >= 0, got {self.margin:g}")

    def describe(self) -> str:
        """``x in [a, b] m, y in [c, d] m`` (or ``off``)."""
        if not self.enabled:
            return "off"
        return (f"x in [{self.x_min:g}, {self.x_max:g}] m, "
                f"y in [{self.y_min:g}, {self.y_max:g}] m")

    def outside_by(self, x: float, y: float) -> float:
        """Euclidean distance from ``(x, y)`` [m] to the box; 0 inside or on it, and when off.
        A non-finite point is infinitely far.
        """
        if not self.enabled:
            return 0.0
        if not (math.isfinite(x) and math.isfinite(y)):
            return math.inf
        dx = max(self.x_min - x, 0.0, x - self.x_max)
        dy = max(self.y_min - y, 0.0, y - self.y_max)
        return math.hypot(dx, dy)

    def contains(self, x: float, y: float) -> bool:
        """Inside the box, boundary included (always true when off)."""
        return self.outside_by(x, y) == 0.0

    def check_waypoints(self, waypoints: Sequence[Pose], source: str = "mission") -> str | None:
        """``None`` if every way-point lies in the box, else why the mission is rejected:
        the first way-point outside, by index (from 0) and coordinates, and the box.
        """
        if not self.enabled:
            return None
        for i, w in enumerate(waypoints):
            if not self.contains(w.x, w.y):
                return (f"{source}: waypoint {i} at (x={w.x:g}, y={w.y:g}) m lies "
                        f"{self.outside_by(w.x, w.y):.3g} m outside the geofence "
                        f"({self.describe()}); mission rejected")
        return None

    def excursion(self, x: float, y: float) -> str | None:
        """``None`` while odometry ``(x, y)`` [m] is within ``margin`` of the box, else the
        reason to stop and fail the mission.
        """
        d = self.outside_by(x, y)
        if d <= self.margin:
            return None
        return (f"geofence excursion: odometry at (x={x:.3f}, y={y:.3f}) m is {d:.3f} m outside "
                f"the geofence ({self.describe()}), more than the margin {self.margin:g} m")


#: The default: no fence.
OFF = Geofence()
