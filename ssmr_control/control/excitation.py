"""The calibration excitation: a scripted sequence of turns and straights, kept in a box.

Pure (no ROS): :mod:`ssmr_control.ros.calibrator` calls :meth:`Excitation.command` once per
control tick with the time since the start and the odometry pose.

**What it drives.** Segments of constant ``(v, w)`` on the wheel rhombus
``|v| + c|w| <= scale * v_max`` (the bound of Algorithm 2, eq. 20: each wheel at most
``v_max``): turns on the spot, tight turns (inner wheel backwards), pivots (inner wheel at
rest), wide arcs, each to the left and to the right, at full and at half speed, gentle arcs,
and straight segments forwards and backwards. The turn rates ``c|w|`` run from 6 % to 100 %
of the bound, a factor 17 (about 0.05 to 0.75 rad/s of true yaw rate on the MuJoCo robot), so
that ``ssmr identify``'s ``chi_curve`` spans the yaw rates a mission asks for. Turns last
long enough for the body to settle into the steady turn that ``ssmr identify`` fits.
:func:`default_schedule` scales the pattern to the duration asked for.

**Where it stays.** A square of side ``2 * half_width`` around the start pose, axis-aligned
with the start heading, measured with odometry:

- *planning*: at the start of a segment, the direction of travel (forwards or backwards,
  same yaw rate) is the one whose predicted arc stays closest to the start. The prediction
  assumes yaw rates between ``w`` and ``w / chi_max`` (a skid-steer robot turns slower than
  the geometric track says, so its arcs are wider);
- *reacting*: when the robot is outside the inner square (``half_width - margin``) and moving
  outwards, it reverses for the rest of the segment (same yaw rate, so it keeps turning).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence

from ssmr_control.core.model import HALF_TRACK
from ssmr_control.core.transforms import Pose

__all__ = ["Segment", "NOMINAL_PATTERN", "default_schedule", "clip_to_rhombus", "Excitation"]


@dataclass(frozen=True)
class Segment:
    """Hold ``(v [m/s], w [rad/s])`` for ``duration`` [s]; ``label`` names the manoeuvre."""

    v: float
    w: float
    duration: float
    label: str


#: ``(label, v share, c*w share, weight)``: each segment's speed and turn as fractions of the
#: rhombus bound (``|v share| + |c*w share| <= 1``) and its relative duration.
NOMINAL_PATTERN: tuple[tuple[str, float, float, float], ...] = (
    ("rest", 0.0, 0.0, 1.0),
    ("spin left", 0.0, 1.0, 3.6),
    ("spin right", 0.0, -1.0, 3.6),
    ("tight left", 0.25, 0.75, 3.6),
    ("tight right", 0.25, -0.75, 3.6),
    ("straight forwards", 1.0, 0.0, 2.0),
    ("pivot left", 0.5, 0.5, 3.6),
    ("pivot right", 0.5, -0.5, 3.6),
    ("straight backwards", -1.0, 0.0, 2.0),
    ("wide left", 0.75, 0.25, 3.6),
    ("wide right", 0.75, -0.25, 3.6),
    ("slow spin left", 0.0, 0.5, 3.6),
    ("slow spin right", 0.0, -0.5, 3.6),
    ("slow pivot left", 0.25, 0.25, 3.6),
    ("slow pivot right", 0.25, -0.25, 3.6),
    ("slow wide left", 0.375, 0.125, 3.6),
    ("slow wide right", 0.375, -0.125, 3.6),
    ("gentle left", 0.5, 0.06, 3.6),
    ("gentle right", 0.5, -0.06, 3.6),
    ("straight forwards", 1.0, 0.0, 2.0),
    ("straight backwards", -1.0, 0.0, 2.0),
    ("rest", 0.0, 0.0, 0.6),
)


def default_schedule(
    duration: float = 60.0, v_max: float = 0.2, c: float = HALF_TRACK, scale: float = 0.95
) -> tuple[Segment, ...]:
    """:data:`NOMINAL_PATTERN` stretched to ``duration`` [s] on the rhombus of ``v_max`` [m/s]
    and ``c`` [m], at ``scale`` of its bound (room for the bridge's rounding).
    """
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f"duration must be > 0, got {duration}")
    if not (math.isfinite(v_max) and v_max > 0.0):
        raise ValueError(f"v_max must be > 0, got {v_max}")
    if not (math.isfinite(c) and c > 0.0):
        raise ValueError(f"c must be > 0, got {c}")
    if not 0.0 < scale <= 1.0:
        raise ValueError(f"scale must be in (0, 1], got {scale}")
    total = sum(p[3] for p in NOMINAL_PATTERN)
    bound = scale * v_max
    return tuple(
        Segment(a * bound, b * bound / c, duration * wgt / total, label)
        for label, a, b, wgt in NOMINAL_PATTERN
    )


def clip_to_rhombus(v: float, w: float, v_max: float, c: float) -> tuple[float, float]:
    """Scale ``(v, w)`` down, keeping the curvature, into ``|v| + c|w| <= v_max`` (Algorithm 2)."""
    need = abs(v) + c * abs(w)
    if need > v_max > 0.0:
        k = v_max / need
        return v * k, w * k
    return v, w


def _arc_excursion(
    x: float, y: float, th: float, v: float, w: float, duration: float, steps: int = 24
) -> float:
    """Largest ``max(|x|, |y|)`` [m] along the unicycle arc ``(v, w)`` from ``(x, y, th)``."""
    out = max(abs(x), abs(y))
    h = duration / steps
    for _ in range(steps):
        if abs(w) > 1e-9:
            th2 = th + w * h
            x += v / w * (math.sin(th2) - math.sin(th))
            y -= v / w * (math.cos(th2) - math.cos(th))
            th = th2
        else:
            x += v * h * math.cos(th)
            y += v * h * math.sin(th)
        out = max(out, abs(x), abs(y))
    return out


class Excitation:
    """The schedule, with the box logic of the module docstring.

    Args:
        schedule: the segments, in order.
        v_max: the wheel speed bound [m/s]; every command is clipped into the rhombus.
        c: half the geometric track [m].
        half_width: half the side of the square [m].
        margin: the inner square is ``half_width - margin`` [m].
        chi_max: the widest yaw-rate deficit assumed by the planning [-].
    """

    def __init__(
        self,
        schedule: Sequence[Segment],
        *,
        v_max: float,
        c: float,
        half_width: float = 0.75,
        margin: float = 0.2,
        chi_max: float = 2.5,
    ) -> None:
        if not schedule:
            raise ValueError("the schedule is empty")
        if not 0.0 < margin < half_width:
            raise ValueError(f"margin must be in (0, half_width), got {margin} and {half_width}")
        self.schedule = tuple(schedule)
        self.v_max, self.c = float(v_max), float(c)
        self.half_width, self.margin, self.chi_max = (
            float(half_width),
            float(margin),
            float(chi_max),
        )
        self.total = float(sum(s.duration for s in self.schedule))
        self._ends = []
        acc = 0.0
        for s in self.schedule:
            acc += s.duration
            self._ends.append(acc)
        self.origin: Pose | None = None
        self._index = -1
        self._sign = 1.0
        self.reversals = 0
        self.max_excursion = 0.0

    def start(self, pose: Pose) -> None:
        """The square is centred on ``pose`` and aligned with its heading."""
        self.origin = Pose(*map(float, pose))
        self._index = -1
        self.reversals = 0
        self.max_excursion = 0.0

    def local(self, pose: Pose) -> tuple[float, float, float]:
        """``pose`` in the start frame ``(x [m], y [m], theta [rad])``."""
        if self.origin is None:
            raise RuntimeError("Excitation.start() was not called")
        o = self.origin
        dx, dy = pose.x - o.x, pose.y - o.y
        co, so = math.cos(o.theta), math.sin(o.theta)
        return co * dx + so * dy, -so * dx + co * dy, pose.theta - o.theta

    def segment_at(self, t: float) -> int:
        """Index of the segment at time ``t`` [s] since the start (``len`` when done)."""
        for k, end in enumerate(self._ends):
            if t < end:
                return k
        return len(self.schedule)

    def done(self, t: float) -> bool:
        return t >= self.total

    def _plan_sign(self, seg: Segment, x: float, y: float, th: float) -> float:
        if seg.v == 0.0:
            return 1.0
        inner = self.half_width - self.margin

        def worst(sign: float) -> float:
            return max(
                _arc_excursion(x, y, th, sign * seg.v, seg.w / chi, seg.duration)
                for chi in (1.0, 0.5 * (1.0 + self.chi_max), self.chi_max)
            )

        fwd, back = worst(1.0), worst(-1.0)
        if fwd <= inner or fwd <= back:
            return 1.0
        return -1.0

    def command(self, t: float, pose: Pose) -> tuple[float, float]:
        """The command ``(v [m/s], w [rad/s])`` at ``t`` [s] since the start, from the odometry
        ``pose``; ``(0, 0)`` once the schedule is over.
        """
        x, y, th = self.local(pose)
        self.max_excursion = max(self.max_excursion, abs(x), abs(y))
        k = self.segment_at(t)
        if k >= len(self.schedule):
            return 0.0, 0.0
        seg = self.schedule[k]
        if k != self._index:
            self._index = k
            self._sign = self._plan_sign(seg, x, y, th)
        v = self._sign * seg.v
        if v != 0.0:
            inner = self.half_width - self.margin
            hx, hy = math.copysign(1.0, v) * math.cos(th), math.copysign(1.0, v) * math.sin(th)
            outward = (abs(x) > inner and hx * x > 0.0) or (abs(y) > inner and hy * y > 0.0)
            if outward:
                self._sign = -self._sign
                self.reversals += 1
                v = -v
        return clip_to_rhombus(v, seg.w, self.v_max, self.c)
