"""An online estimate of the track multiplier chi, from the wheels and the gyro (no ROS).

The same relation as ``ssmr identify`` (:mod:`ssmr_control.evaluation.identify`), solved as the
robot drives: the IMU yaw rate ``w`` follows the wheel-speed difference through an effective
track ``chi S``,

    w = d / chi,    d = r (omega_R - omega_L) / S,

with ``omega_L``, ``omega_R`` the wheel joint rates of ``joint_states`` [rad/s], ``r`` the wheel
radius and ``S`` the geometric track. :class:`ChiEstimator` fits the slope ``1 / chi`` through
the origin by exponentially weighted least squares,

    S_dd <- lam S_dd + d^2 dt,    S_dw <- lam S_dw + d w dt,    chi = S_dd / S_dw,

(each sample weighted by its interval ``dt``, so the rate of the samples does not matter) and
keeps it bounded to ``[chi_min, chi_max]``.

**The confidence gate.** A sample enters only while the robot turns (``|d| >=
min_turn_rate``), the wheels have been steady for ``settle_time`` (the body lags the wheels:
a transient is not the steady-turn law) and the gyro turns the same way as the wheels. Until
the accepted samples hold ``min_information`` (a sum of ``d^2 dt``: so many seconds of turning
at so many rad/s), the estimate stays at its prior ``chi0``; :attr:`ChiEstimator.confident`
says which.

**Forgetting.** ``lam = 2^(-dt / half_life)`` per accepted sample: the weight of old data
halves with every ``half_life`` seconds *of turning*, and nothing is forgotten while the robot
drives straight or stands (there is nothing new to learn then). After the surface changes
under the robot, the estimate has moved most of the way to the new chi within two or three
half-lives of turning.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import math

from ssmr_control.core.model import HALF_TRACK, WHEEL_RADIUS

__all__ = ["ChiEstimatorConfig", "ChiEstimator"]


@dataclass(frozen=True)
class ChiEstimatorConfig:
    """Settings of :class:`ChiEstimator`.

    Attributes:
        chi0: the prior, the estimate until the gate has let enough turning through [-].
        chi_min, chi_max: the estimate is kept inside [chi_min, chi_max] [-].
        half_life: the old data's weight halves with each this many seconds of turning [s].
        min_turn_rate: a sample counts only when ``|d|`` is at least this [rad/s].
        settle_time: ``d`` must have been steady for this long [s].
        steady_tolerance: "steady": ``d`` stays within this band over ``settle_time``
            (max - min) [rad/s].
        min_information: the estimate leaves ``chi0`` once the accepted samples hold this much
            ``sum d^2 dt`` [rad^2/s] (0.02: one second of turning at 0.14 rad/s).
        max_dt: a gap between samples longer than this is not integrated (the robot's state
            is not known across it) [s].
        wheel_radius: [m].
        wheel_separation: the geometric track ``S = 2c`` [m].
    """

    chi0: float = 1.0
    chi_min: float = 1.0
    chi_max: float = 4.0
    half_life: float = 0.6
    min_turn_rate: float = 0.1
    settle_time: float = 0.5
    steady_tolerance: float = 0.05
    min_information: float = 0.02
    max_dt: float = 0.5
    wheel_radius: float = WHEEL_RADIUS
    wheel_separation: float = 2.0 * HALF_TRACK

    def __post_init__(self) -> None:
        positive = ("half_life", "min_turn_rate", "settle_time", "steady_tolerance", "max_dt",
                    "wheel_radius", "wheel_separation")
        for name in positive + ("chi0", "chi_min", "chi_max", "min_information"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f"chi estimator: {name} must be a finite number, got {value!r}")
        for name in positive:
            if not getattr(self, name) > 0.0:
                raise ValueError(f"chi estimator: {name} must be > 0, got {getattr(self, name)}")
        if not 0.0 < self.chi_min <= self.chi0 <= self.chi_max:
            raise ValueError(f"chi estimator: need 0 < chi_min <= chi0 <= chi_max, got "
                             f"{self.chi_min}, {self.chi0}, {self.chi_max}")
        if self.min_information < 0.0:
            raise ValueError(f"chi estimator: min_information must be >= 0, got "
                             f"{self.min_information}")


class ChiEstimator:
    """Recursive, bounded, gated estimate of chi (see the module docstring).

    Feed it every sample with :meth:`update`; read :attr:`estimate`. Pure Python, constant
    memory (the settle window only), no allocation per sample beyond that window's entries.
    """

    def __init__(self, config: ChiEstimatorConfig = ChiEstimatorConfig()) -> None:
        self.config = config
        self.reset()

    def reset(self) -> None:
        """Forget everything: back to the prior."""
        self._sdd = 0.0        # weighted sum of d^2 dt: the information [rad^2/s]
        self._sdw = 0.0        # weighted sum of d w dt [rad^2/s]
        self._t: float | None = None
        self._window: deque[tuple[float, float]] = deque()
        self._estimate = self.config.chi0
        self.accepted = 0      # samples that passed the gate [-]

    @property
    def estimate(self) -> float:
        """The current chi [-], inside ``[chi_min, chi_max]``; ``chi0`` until confident."""
        return self._estimate

    @property
    def confident(self) -> bool:
        """True once the accepted turning holds ``min_information``."""
        return self._sdd >= self.config.min_information and self._sdw > 0.0

    @property
    def information(self) -> float:
        """The accepted ``sum d^2 dt`` still remembered [rad^2/s]."""
        return self._sdd

    def update(self, t: float, wheel_rate_left: float, wheel_rate_right: float,
               yaw_rate: float) -> float:
        """One sample: time ``t`` [s], the wheel joint rates [rad/s] (``joint_states``, each side)
        and the IMU yaw rate [rad/s]. Returns :attr:`estimate`.

        A non-finite sample, or one that goes back in time, is skipped (a time jump back also
        empties the settle window).
        """
        cfg = self.config
        values = (t, wheel_rate_left, wheel_rate_right, yaw_rate)
        if not all(isinstance(x, (int, float)) and math.isfinite(x) for x in values):
            return self._estimate
        if self._t is not None and t <= self._t:
            if t < self._t:
                self._window.clear()
                self._t = t
            return self._estimate
        dt = 0.0 if self._t is None else t - self._t
        self._t = t
        d = cfg.wheel_radius * (wheel_rate_right - wheel_rate_left) / cfg.wheel_separation
        window = self._window
        window.append((t, d))
        # keep one sample at or before t - settle_time: the window spans the whole settle time
        while len(window) >= 2 and window[1][0] <= t - cfg.settle_time:
            window.popleft()
        if dt <= 0.0 or dt > cfg.max_dt:
            return self._estimate
        ds = [x for _, x in window]
        steady = (t - window[0][0] >= cfg.settle_time
                  and max(ds) - min(ds) <= cfg.steady_tolerance)
        turning = abs(d) >= cfg.min_turn_rate and d * yaw_rate > 0.0
        if not (steady and turning):
            return self._estimate
        lam = 2.0 ** (-dt / cfg.half_life)
        self._sdd = lam * self._sdd + d * d * dt
        self._sdw = lam * self._sdw + d * yaw_rate * dt
        self.accepted += 1
        if self.confident:
            self._estimate = min(cfg.chi_max, max(cfg.chi_min, self._sdd / self._sdw))
        return self._estimate
