"""The heading check of ``use_imu_yaw``: the IMU heading aligned to the odometry's, and a
warning when the two drift apart. No ROS.

The alignment itself is :class:`~ssmr_control.core.heading.HeadingOffset` (offset from paired
samples, followed through a drift, renewed on a jump or a reset). :class:`HeadingAlign` adds
the controller's finding: when the headings' difference has drifted more than ``tolerance``
from the offset taken at the alignment, :attr:`HeadingAlign.finding` is the WARN
``heading_mismatch`` with both headings (as they were when it appeared); it clears once the
drift is back under half of it, or after a renewal.
"""

from __future__ import annotations

from dataclasses import dataclass

from ssmr_control.control.health import Finding, Level
from ssmr_control.core.heading import (
    DEFAULT_IMU_YAW_TIME_CONSTANT,
    DEFAULT_IMU_YAW_TOLERANCE,
    PAIR_WINDOW,
    HeadingOffset,
)

__all__ = [
    "HeadingAlign", "PAIR_WINDOW", "DEFAULT_IMU_YAW_TOLERANCE", "DEFAULT_IMU_YAW_TIME_CONSTANT",
]


@dataclass
class HeadingAlign(HeadingOffset):
    """:class:`HeadingOffset` with the ``heading_mismatch`` warning (see the module docstring).

    Attributes:
        finding: the WARN while the headings have drifted apart, else ``None``.
    """

    finding: Finding | None = None

    def reset(self) -> None:
        super().reset()
        self.finding = None

    def pair(self, stamp: float, odom_yaw: float, imu_yaw: float, imu_stamp: float,
             imu_rate: float = 0.0) -> str | None:
        renewals = self.renewals
        line = super().pair(stamp, odom_yaw, imu_yaw, imu_stamp, imu_rate)
        if self.renewals != renewals:
            self.finding = None
        elif abs(self.drift) > self.tolerance and self.finding is None:
            assert self.offset is not None
            self.finding = Finding("heading_mismatch", Level.WARN, (
                f"IMU and odometry headings disagree: they drifted {self.drift:+.3f} rad apart "
                f"since they were aligned (imu_yaw_tolerance {self.tolerance:g} rad): odometry "
                f"{odom_yaw:+.3f} rad, IMU {imu_yaw:+.3f} rad, offset now {self.offset:+.3f} "
                "rad; the heading follows the odometry's (a drifting gyro, or slipping wheel "
                "odometry?)"))
        elif abs(self.drift) < 0.5 * self.tolerance:
            self.finding = None
        return line
