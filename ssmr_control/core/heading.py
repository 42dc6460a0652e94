"""The IMU heading aligned to the odometry's: the offset between the two, from paired samples.

With ``use_imu_yaw`` the controller takes its position from odometry and its heading from the
IMU, as the paper's platform did. The two must agree: odometry integrates its position along
*its own* heading, so an IMU heading that is off by a constant (an IMU that was not reset with
the odometry, a magnetometer's absolute yaw, another bridge) makes the robot drive in a
direction the controller does not expect; a few hundredths of a radian already stall a
mission (``docs/reliability.md``). On a stock TurtleBot3 the odometry's heading *is* the
integrated IMU heading, so after the alignment the two agree exactly.

:class:`HeadingOffset` turns each IMU heading ψ into ``ψ + offset`` in the odometry's frame:

- **Alignment.** The offset is taken from a *pair*: an odometry heading θ and the IMU heading
  of the same instant (stamps within :data:`PAIR_WINDOW`, 20 ms, the IMU heading moved on by
  its yaw rate times the stamp difference). Until the first pair the odometry's heading is
  used; an odometry sample without an IMU sample of its instant is not paired.
- **Drift** (a gyro's bias, a wheel-odometry heading that slips) is followed: the offset moves
  toward each pair's difference with time constant ``time_constant`` [s], a first-order
  filter, so the IMU gives the heading's fast changes and odometry its long-term value, and
  heading and position stay consistent. Under a constant drift rate r the heading used lags
  the odometry's by r times the time constant. ``time_constant`` 0 keeps the offset of the
  alignment (renewed only on a jump).
- **Jumps and resets.** A pair whose difference moved by more than ``tolerance`` since the
  previous pair (an IMU reset, an odometry reset of the heading only) renews the offset at
  once; :meth:`HeadingOffset.reset` (the odometry relocated, time went back) re-aligns on the
  next pair. Renewals are counted.
- :attr:`HeadingOffset.drift` is how far the difference has moved since the alignment (the
  controller warns beyond ``tolerance``: :mod:`ssmr_control.control.heading`).

:func:`aligned_headings` runs the same filter over recorded series (``ssmr replay``, ``ssmr
eval --use-imu-yaw``).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence

import numpy as np

from ssmr_control.core.transforms import wrap_angle

__all__ = [
    "HeadingOffset", "PAIR_WINDOW", "DEFAULT_IMU_YAW_TOLERANCE", "DEFAULT_IMU_YAW_TIME_CONSTANT",
    "aligned_headings",
]

#: An odometry and an IMU sample pair when their stamps are this close [s]: samples of the
#: same instant (turtlebot3_node and the fake robot stamp both alike), or an IMU fast enough to
#: have one within it. Pairing two instants further apart would put the change of the yaw
#: rate between them into the offset.
PAIR_WINDOW = 0.02
#: Default ``imu_yaw_tolerance`` [rad]: the drift that warns, and the step that renews.
DEFAULT_IMU_YAW_TOLERANCE = 0.1
#: Default ``imu_yaw_time_constant`` [s] with which the offset follows the odometry.
DEFAULT_IMU_YAW_TIME_CONSTANT = 2.0


@dataclass
class HeadingOffset:
    """The offset from the IMU heading to the odometry heading (see the module docstring).

    Attributes:
        offset: ``θ_odom − ψ_imu`` in use [rad]; ``None`` until the first pair.
        anchor: the offset at the last alignment or renewal [rad].
        renewals: how often a jump renewed the offset.
        drift: the last pair's difference minus ``anchor`` [rad].
    """

    tolerance: float = DEFAULT_IMU_YAW_TOLERANCE
    time_constant: float = DEFAULT_IMU_YAW_TIME_CONSTANT
    offset: float | None = None
    anchor: float = 0.0
    renewals: int = 0
    drift: float = 0.0
    _last: float | None = None           # the previous pair's difference [rad]
    _t: float | None = None              # the previous pair's stamp [s]

    def reset(self) -> None:
        """Forget the alignment: the next pair aligns afresh (the odometry was relocated)."""
        self.offset, self._last, self._t, self.drift = None, None, None, 0.0

    def pair(self, stamp: float, odom_yaw: float, imu_yaw: float, imu_stamp: float,
             imu_rate: float = 0.0) -> str | None:
        """An odometry heading [rad] at ``stamp`` [s] and the latest IMU heading (stamped
        ``imu_stamp``, turning at ``imu_rate`` [rad/s]). Returns a line for the log when the
        offset was taken or renewed, else ``None``.
        """
        dt = stamp - imu_stamp
        values = (stamp, odom_yaw, imu_yaw, imu_stamp, imu_rate)
        if not all(math.isfinite(v) for v in values) or abs(dt) > PAIR_WINDOW:
            return None
        diff = wrap_angle(odom_yaw - (imu_yaw + imu_rate * dt))
        if self.offset is None or self._last is None or self._t is None:
            self.offset = self.anchor = diff
            self._last, self._t, self.drift = diff, stamp, 0.0
            return (f"IMU heading aligned to the odometry's: offset {diff:+.4f} rad "
                    f"(odometry {odom_yaw:+.4f} rad, IMU {imu_yaw:+.4f} rad)")
        step = wrap_angle(diff - self._last)
        elapsed = stamp - self._t
        self._last, self._t = diff, stamp
        if abs(step) > self.tolerance:
            old = self.offset
            self.offset = self.anchor = diff
            self.renewals += 1
            self.drift = 0.0
            return (f"IMU and odometry headings jumped {step:+.4f} rad apart (a reset of one of "
                    f"them): offset renewed, {old:+.4f} -> {diff:+.4f} rad (odometry "
                    f"{odom_yaw:+.4f} rad, IMU {imu_yaw:+.4f} rad)")
        if self.time_constant > 0.0 and elapsed > 0.0:
            gain = 1.0 - math.exp(-elapsed / self.time_constant)
            self.offset = wrap_angle(self.offset + gain * wrap_angle(diff - self.offset))
        self.drift = wrap_angle(diff - self.anchor)
        return None

    def heading(self, imu_yaw: float) -> float | None:
        """The IMU heading in the odometry's frame [rad], ``None`` before the first pair."""
        if self.offset is None:
            return None
        return wrap_angle(imu_yaw + self.offset)


def aligned_headings(t_odom: Sequence[float], yaw_odom: Sequence[float],
                     t_imu: Sequence[float], yaw_imu: Sequence[float], *,
                     stamp_odom: Sequence[float] | None = None,
                     stamp_imu: Sequence[float] | None = None,
                     rate_imu: Sequence[float] | None = None,
                     tolerance: float = DEFAULT_IMU_YAW_TOLERANCE,
                     time_constant: float = DEFAULT_IMU_YAW_TIME_CONSTANT) -> np.ndarray:
    """The offset in use after each odometry sample [rad] (NaN before the first pair).

    Each odometry sample (receipt times ``t_odom`` [s], in order; headings ``yaw_odom`` [rad])
    is paired, as the controller pairs it, with the IMU sample of its instant (``t_imu``,
    ``yaw_imu``): of the samples received around it, the one whose header stamp is nearest
    (``stamp_odom``, ``stamp_imu`` [s], on one clock; by default the receipt times; a recorder
    may receive the two of one instant in either order), moved on by its yaw rate
    (``rate_imu`` [rad/s], default 0); none within :data:`PAIR_WINDOW`: not paired.
    """
    f = HeadingOffset(tolerance, time_constant)
    to, yo = np.asarray(t_odom, float), np.asarray(yaw_odom, float)
    ti, yi = np.asarray(t_imu, float), np.asarray(yaw_imu, float)
    so = to if stamp_odom is None else np.asarray(stamp_odom, float)
    si = ti if stamp_imu is None else np.asarray(stamp_imu, float)
    ri = np.zeros(ti.size) if rate_imu is None else np.asarray(rate_imu, float)
    out = np.full(to.size, math.nan)
    for k in range(to.size):
        m = int(np.searchsorted(ti, to[k], side="right")) - 1
        near = [i for i in (m - 1, m, m + 1) if 0 <= i < ti.size and math.isfinite(yi[i])]
        if near:
            i = min(near, key=lambda j: abs(si[j] - so[k]))
            f.pair(float(so[k]), float(yo[k]), float(yi[i]), float(si[i]), float(ri[i]))
        if f.offset is not None:
            out[k] = f.offset
    return out
