"""Identify the skid-steering constants chi and x_ICR from a logged run (pure numpy).

Two regressions through the origin, each on quasi-steady turning samples only:

**chi, the track multiplier.** The yaw rate follows the wheel-speed difference through an
effective track ``chi * S`` that is wider than the geometric one (``S = 2c``, eq. 20):

    w = (v_R - v_L) / (chi * S)

``w`` [rad/s] is the IMU yaw rate, ``v_L``, ``v_R`` [m/s] are the wheel speeds of
``joint_states`` (joint velocity times wheel radius). The regressor is the geometric yaw
rate ``d = (v_R - v_L) / S`` (encoders are the quieter signal), the slope is ``1 / chi``.
``chi = 1`` is the kinematic model of eq. 20.

**x_ICR, the ICR offset** (eq. 2's sign): the reference point slides sideways at
``v_y = -x_ICR * w`` in the body frame. Only a pose measured from outside the robot (motion
capture, a simulator's ground truth) sees that slide; wheel odometry integrated along the
IMU heading does not. The ground-truth positions are differentiated with a central
difference over ``+-diff_half_window``, rotated into the body frame with the heading at the
middle of that chord (for a circular arc the chord is parallel to the mid-point tangent, and
shorter than the arc by ``sin(a)/a`` for a half-turn ``a``, which is undone), and ``v_y``
is regressed on the yaw rate of the same chord. Without a ground truth x_ICR is
unobservable and reported as ``None``, never guessed.

**Sample selection.** A sample enters a fit when the geometric yaw rate is large enough
(``|d| >= min_turn_rate``; selected on the regressor, so the noise of the dependent
variable does not bias the slope) and both wheel speeds have been steady over the trailing
``settle_time`` (the body lags the wheels: transients are not the steady-turn law).

**chi as a function of the yaw rate** (``chi_curve``). The same fit on the samples of each
band of turn rates: the selected samples are sorted by ``|d|`` and cut into bands that each
span at most a factor ``curve_band_ratio`` of it and hold at least ``curve_min_samples``
(a short band joins its neighbour); each band gives a chi with its interval, at the band's
mean ``|w|`` (the yaw rate the robot turned at, the one the controller asks for). The bands
are chosen on the regressor, as the samples are. Left and right turns share a band: the
controller applies chi at ``|w|``. The yaw rate is the variable rather than the curvature
because the controller's law outputs it, it exists on the spot (where curvature does not),
and the slip speeds of the wheels, which set the friction forces, scale with it.

**Confidence intervals** (95 %). The residuals of a run are autocorrelated: slowly varying
model error within one manoeuvre, coloured sensor noise. The standard error of each slope
is a heteroscedasticity-and-autocorrelation-consistent one: the long-run variance of
``u_t = x_t * e_t`` sums its autocovariances over lags (on the sample grid, with the
excluded samples as zeros) until Geyer's initial positive sequence ends. That is an
effective sample size ``n_eff = n / tau``; the interval uses Student's t with
``n_eff - 1`` degrees of freedom.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any, Sequence

import numpy as np

from ssmr_control.core.model import HALF_TRACK, WHEEL_RADIUS

__all__ = [
    "POSE_SOURCES",
    "identified_params_yaml",
    "DEFAULT_WHEEL_RADIUS",
    "DEFAULT_WHEEL_SEPARATION",
    "IdentifyError",
    "IdentifyOptions",
    "SlopeFit",
    "ChiPoint",
    "chi_curve",
    "Identification",
    "RESULT_KEYS",
    "fit_through_origin",
    "t_quantile_975",
    "wheel_speeds_from_joints",
    "steady_mask",
    "body_velocity_from_poses",
    "identify",
]

#: TurtleBot3 tyre radius [m].
DEFAULT_WHEEL_RADIUS = WHEEL_RADIUS
#: TurtleBot3-SSMR wheel separation, the geometric track S = 2c [m].
DEFAULT_WHEEL_SEPARATION = 2.0 * HALF_TRACK
#: The keys of :meth:`Identification.as_dict`, in order.
RESULT_KEYS = ("chi", "chi_ci95", "x_icr", "x_icr_ci95", "samples", "duration", "residual_rms",
               "chi_curve")


class IdentifyError(ValueError):
    """The data cannot identify what was asked: the message says what is missing."""


@dataclass(frozen=True)
class IdentifyOptions:
    """How samples are selected.

    Attributes:
        min_turn_rate: a sample is turning when ``|v_R - v_L| / S`` is at least this [rad/s].
        settle_time: both wheel speeds must have been steady for this long [s].
        steady_tolerance: "steady": each wheel speed stays within this band over
            ``settle_time`` (max - min) [m/s].
        diff_half_window: half width of the central difference of the poses [s].
        min_samples: fewer selected samples than this is not enough turning [-].
        curve_band_ratio: a band of ``chi_curve`` spans at most this factor of ``|d|`` [-].
        curve_min_samples: a band of ``chi_curve`` holds at least this many samples [-].
    """

    min_turn_rate: float = 0.05
    settle_time: float = 0.5
    steady_tolerance: float = 0.01
    diff_half_window: float = 0.05
    min_samples: int = 20
    curve_band_ratio: float = 1.3
    curve_min_samples: int = 20

    def __post_init__(self) -> None:
        for name in ("min_turn_rate", "settle_time", "steady_tolerance", "diff_half_window"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise IdentifyError(f"option {name} must be > 0, got {value}")
        if self.min_samples < 3:
            raise IdentifyError(f"option min_samples must be >= 3, got {self.min_samples}")
        if not (math.isfinite(self.curve_band_ratio) and self.curve_band_ratio > 1.0):
            raise IdentifyError(f"option curve_band_ratio must be > 1, got "
                                f"{self.curve_band_ratio}")
        if self.curve_min_samples < 3:
            raise IdentifyError(f"option curve_min_samples must be >= 3, got "
                                f"{self.curve_min_samples}")


# -- statistics ---------------------------------------------------------------------------

#: Student's t 97.5 % quantiles for 1..10 degrees of freedom.
_T975 = (12.7062, 4.3027, 3.1824, 2.7764, 2.5706, 2.4469, 2.3646, 2.3060, 2.2622, 2.2281)


def t_quantile_975(dof: float) -> float:
    """Student's t 97.5 % quantile for ``dof`` degrees of freedom (rounded down; >= 1).

    A table up to 10, then the Cornish-Fisher expansion about the normal quantile (error
    below 1e-4 from 10 on).
    """
    nu = max(1, int(math.floor(dof)))
    if nu <= len(_T975):
        return _T975[nu - 1]
    z = 1.959963984540054
    return (
        z
        + (z**3 + z) / (4 * nu)
        + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * nu**2)
        + (3 * z**7 + 19 * z**5 + 17 * z**3 - 15 * z) / (384 * nu**3)
        + (79 * z**9 + 776 * z**7 + 1482 * z**5 - 1920 * z**3 - 945 * z) / (92160 * nu**4)
    )


def _autocovariance_sums(u: np.ndarray) -> np.ndarray:
    """``g[k] = sum_t u[t] u[t+k]`` for all lags ``k >= 0`` (FFT)."""
    n = u.size
    size = 1 << (2 * n - 1).bit_length()
    f = np.fft.rfft(u, size)
    return np.fft.irfft(f * np.conj(f), size)[:n]


def _integrated_autocorrelation(u: np.ndarray) -> float:
    """``tau = 1 + 2 sum_k rho_k`` over Geyer's initial positive sequence; at least 1."""
    g = _autocovariance_sums(u)
    if not g[0] > 0.0:
        return 1.0
    rho = g / g[0]
    tau = -1.0
    for m in range(rho.size // 2):
        pair = rho[2 * m] + rho[2 * m + 1]
        if pair <= 0.0:
            break
        tau += 2.0 * pair
    return max(1.0, tau)


@dataclass(frozen=True)
class SlopeFit:
    """``y = slope * x`` fitted by least squares through the origin on the selected samples.

    Attributes:
        slope: the estimate.
        se: its autocorrelation-consistent standard error.
        ci95: ``(low, high)`` 95 % interval of the slope.
        n: selected samples [-].
        n_eff: effective sample size ``n / tau`` [-].
        residual_rms: RMS of ``y - slope * x`` on the selected samples (units of y).
    """

    slope: float
    se: float
    ci95: tuple[float, float]
    n: int
    n_eff: float
    residual_rms: float


def fit_through_origin(x: np.ndarray, y: np.ndarray, used: np.ndarray) -> SlopeFit:
    """Fit ``y = b x`` on the samples where ``used`` is true (see the module docstring).

    ``x``, ``y`` and ``used`` are on the sample grid in time order; the excluded samples
    keep their place (as zeros) in the autocovariance, so lags stay lags in time.
    """
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    used = np.asarray(used, bool) & np.isfinite(x) & np.isfinite(y)
    n = int(used.sum())
    xu, yu = x[used], y[used]
    sxx = float(xu @ xu)
    if n < 2 or not sxx > 0.0:
        raise IdentifyError(
            f"a fit through the origin needs at least 2 samples with x != 0, got {n}"
        )
    b = float(xu @ yu) / sxx
    e = np.where(used, y - b * x, 0.0)
    u = np.where(used, x * e, 0.0)
    tau = _integrated_autocorrelation(u)
    se = math.sqrt(float(u @ u) * tau) / sxx
    n_eff = n / tau
    half = t_quantile_975(n_eff - 1.0) * se
    rms = math.sqrt(float(e[used] @ e[used]) / n)
    return SlopeFit(b, se, (b - half, b + half), n, n_eff, rms)


@dataclass(frozen=True)
class ChiPoint:
    """One point of ``chi_curve``: chi fitted on a band of turn rates.

    Attributes:
        yaw_rate: the band's mean ``|w|`` (IMU) [rad/s].
        chi: the band's track multiplier [-].
        chi_ci95: its 95 % interval ``(low, high)``.
        samples: samples in the band [-].
    """

    yaw_rate: float
    chi: float
    chi_ci95: tuple[float, float]
    samples: int

    def as_dict(self) -> dict[str, Any]:
        return {"yaw_rate": self.yaw_rate, "chi": self.chi,
                "chi_ci95": [self.chi_ci95[0], self.chi_ci95[1]], "samples": self.samples}


def _chi_of(fit: SlopeFit) -> tuple[float, tuple[float, float]]:
    """The multiplier 1 / slope and its interval (inf where the slope's reaches 0)."""
    lo, hi = fit.ci95
    return 1.0 / fit.slope, (1.0 / hi if hi > 0 else math.inf, 1.0 / lo if lo > 0 else math.inf)


def chi_curve(d: np.ndarray, w: np.ndarray, used: np.ndarray,
              options: IdentifyOptions | None = None) -> list[ChiPoint]:
    """The multiplier on bands of the turn rate ``|d|`` (module docstring), by yaw rate.

    ``d`` is the geometric yaw rate ``(v_R - v_L) / S`` and ``w`` the IMU's [rad/s], on one
    sample grid, ``used`` the selected samples. Bands whose slope is not positive are left out.
    """
    opt = options or IdentifyOptions()
    d, w = np.asarray(d, float), np.asarray(w, float)
    used = np.asarray(used, bool) & np.isfinite(d) & np.isfinite(w)
    idx = np.flatnonzero(used)
    if idx.size < opt.curve_min_samples:
        return []
    order = idx[np.argsort(np.abs(d[idx]), kind="stable")]
    a = np.abs(d[order])
    bands: list[list[int]] = []
    start = 0
    while start < a.size:
        stop = int(np.searchsorted(a, a[start] * opt.curve_band_ratio, side="right"))
        bands.append([start, stop])
        start = stop
    merged: list[list[int]] = []
    for band in bands:             # a short band joins the one below it, or the next one
        if merged and merged[-1][1] - merged[-1][0] < opt.curve_min_samples:
            merged[-1][1] = band[1]
        else:
            merged.append(band)
    if len(merged) > 1 and merged[-1][1] - merged[-1][0] < opt.curve_min_samples:
        merged[-2][1] = merged.pop()[1]
    out: list[ChiPoint] = []
    for lo, hi in merged:
        mask = np.zeros(d.size, bool)
        mask[order[lo:hi]] = True
        fit = fit_through_origin(d, w, mask)
        if not fit.slope > 0.0:
            continue
        chi, ci = _chi_of(fit)
        out.append(ChiPoint(float(np.mean(np.abs(w[mask]))), chi, ci, int(mask.sum())))
    out.sort(key=lambda p: p.yaw_rate)
    # yaw rates of a curve increase strictly (bands next to each other could tie)
    return [p for k, p in enumerate(out) if k == 0 or p.yaw_rate > out[k - 1].yaw_rate]


# -- signals ------------------------------------------------------------------------------


def wheel_speeds_from_joints(
    names: Sequence[str], velocity: np.ndarray, wheel_radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """Left and right wheel speeds [m/s] from joint velocities [rad/s] (``n x joints``).

    Joints whose name contains ``left`` (``right``) are the left (right) wheels; several on
    one side (front and rear) are averaged. ``wheel_left_joint``/``wheel_right_joint``
    (turtlebot3_node) and ``wheel_front_left_joint``... (four wheels) both work.
    """
    if not (math.isfinite(wheel_radius) and wheel_radius > 0.0):
        raise IdentifyError(f"wheel radius must be > 0, got {wheel_radius}")
    velocity = np.asarray(velocity, float)
    low = [n.lower() for n in names]
    left = [i for i, n in enumerate(low) if "left" in n]
    right = [i for i, n in enumerate(low) if "right" in n]
    if not left or not right:
        side = "left" if not left else "right"
        raise IdentifyError(
            f"joint_states has no {side} wheel joint (a name containing '{side}'); its joints "
            "are: " + (", ".join(names) if names else "(none)")
        )
    if velocity.ndim != 2 or velocity.shape[1] != len(names):
        raise IdentifyError(
            "joint_states carries no velocities (the velocity arrays are empty or short)"
        )
    return (
        wheel_radius * velocity[:, left].mean(axis=1),
        wheel_radius * velocity[:, right].mean(axis=1),
    )


def steady_mask(
    t_query: np.ndarray,
    t: np.ndarray,
    v_left: np.ndarray,
    v_right: np.ndarray,
    settle_time: float,
    tolerance: float,
) -> np.ndarray:
    """True where both wheel speeds stayed within ``tolerance`` [m/s] over
    ``[t_query - settle_time, t_query]`` (a full window of data is required).
    """
    t_query = np.asarray(t_query, float)
    lo = np.searchsorted(t, t_query - settle_time, side="left")
    hi = np.searchsorted(t, t_query, side="right")
    out = np.zeros(t_query.size, bool)
    if t.size == 0:
        return out
    for k in range(t_query.size):
        a, b = int(lo[k]), int(hi[k])
        if b - a < 2 or t_query[k] - settle_time < t[0]:
            continue
        wl, wr = v_left[a:b], v_right[a:b]
        out[k] = (float(wl.max() - wl.min()) <= tolerance) and (
            float(wr.max() - wr.min()) <= tolerance
        )
    return out


def body_velocity_from_poses(
    t: np.ndarray, x: np.ndarray, y: np.ndarray, yaw: np.ndarray, half_window: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Central differences of a pose series over about ``+-half_window`` [s].

    Returns ``(t_mid [s], v_x [m/s], v_y [m/s], w [rad/s], t_end [s])``: the body-frame
    velocity of the tracked point (rotated with the heading at the chord's middle) and the
    yaw rate, at the middle of each chord, and the chord's end time. Chords that do not fit
    in the data are dropped.
    """
    t = np.asarray(t, float)
    th = np.unwrap(np.asarray(yaw, float))
    if t.size < 3:
        empty = np.zeros(0)
        return empty, empty, empty, empty, empty
    # The chord spans k samples each side, k from the median sample interval (robust to
    # the rounding of accumulated stamps that a search by time would trip over).
    k = max(1, int(round(half_window / float(np.median(np.diff(t))))))
    idx = np.arange(k, t.size - k)
    i0, i1 = idx - k, idx + k
    dt = t[i1] - t[i0]
    dth = th[i1] - th[i0]
    # A chord of an arc turning by dth is shorter than the arc by sin(dth/2) / (dth/2): undo
    # it, so that a steady turn gives its speed exactly (the bias is 0.07 % at 1.3 rad/s and
    # +-0.05 s, comparable with the 3 mm asked of x_ICR on a 45 mm offset).
    half = 0.5 * dth
    arc = np.ones_like(half)
    nz = np.abs(half) > 1e-9
    arc[nz] = half[nz] / np.sin(half[nz])
    vxw = (np.asarray(x, float)[i1] - np.asarray(x, float)[i0]) / dt * arc
    vyw = (np.asarray(y, float)[i1] - np.asarray(y, float)[i0]) / dt * arc
    w = dth / dt
    mid = 0.5 * (th[i1] + th[i0])
    c, s = np.cos(mid), np.sin(mid)
    return 0.5 * (t[i1] + t[i0]), c * vxw + s * vyw, -s * vxw + c * vyw, w, t[i1]


# -- the result ---------------------------------------------------------------------------


@dataclass
class Identification:
    """What a run identifies (see the module docstring).

    ``as_dict()`` gives the JSON of ``ssmr identify``; the arrays are for the residual figure.

    Attributes:
        chi: track multiplier [-].
        chi_ci95: its 95 % interval ``(low, high)``.
        x_icr: ICR offset of the ground-truth point, eq. 2's sign [m]; ``None`` without one.
        x_icr_ci95: its 95 % interval, or ``None``.
        samples: samples in the fits, ``{"chi": n, "x_icr": n or None}``.
        duration: time span of the wheel and IMU data analysed [s].
        residual_rms: ``{"yaw_rate": [rad/s], "lateral_velocity": [m/s] or None}``.
        chi_fit, x_icr_fit: the two regressions.
        notes: remarks for the user (what was not used and why).
        chi_curve: chi on bands of the yaw rate (:func:`chi_curve`).
    """

    chi: float
    chi_ci95: tuple[float, float]
    x_icr: float | None
    x_icr_ci95: tuple[float, float] | None
    samples: dict[str, int | None]
    duration: float
    residual_rms: dict[str, float | None]
    chi_fit: SlopeFit
    x_icr_fit: SlopeFit | None = None
    notes: list[str] = field(default_factory=list)
    chi_curve: list[ChiPoint] = field(default_factory=list)
    # series for the figure
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    turn_rate: np.ndarray = field(default_factory=lambda: np.zeros(0))
    yaw_rate: np.ndarray = field(default_factory=lambda: np.zeros(0))
    used: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    gt_t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gt_yaw_rate: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gt_v_y: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gt_used: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    speed: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def turns(self, min_samples: int = 5) -> list[dict[str, float]]:
        """The fitted samples split into manoeuvres (contiguous runs of steady turning), each
        with its own chi (and x_ICR when there is a ground truth): how the single constants
        vary with curvature and speed.

        Keys: ``t0``, ``t1`` [s], ``samples``, ``speed`` (mean wheel speed [m/s]),
        ``turn_rate`` (mean ``(v_R - v_L)/S`` [rad/s]), ``chi``, ``x_icr`` [m] (NaN without
        ground truth).
        """
        out: list[dict[str, float]] = []
        u = self.used.astype(np.int8)
        edges = np.flatnonzero(np.diff(np.concatenate(([0], u, [0]))))
        for a, b in zip(edges[::2], edges[1::2]):
            if b - a < min_samples:
                continue
            d, w = self.turn_rate[a:b], self.yaw_rate[a:b]
            t0, t1 = float(self.t[a]), float(self.t[b - 1])
            x = math.nan
            if self.gt_t.size:
                g = self.gt_used & (self.gt_t >= t0) & (self.gt_t <= t1)
                wg, vy = self.gt_yaw_rate[g], self.gt_v_y[g]
                if g.sum() >= min_samples and float(wg @ wg) > 0.0:
                    x = -float(wg @ vy) / float(wg @ wg)
            out.append(
                {
                    "t0": t0,
                    "t1": t1,
                    "samples": float(b - a),
                    "speed": float(np.mean(self.speed[a:b])) if self.speed.size else math.nan,
                    "turn_rate": float(np.mean(d)),
                    "chi": float(d @ d) / float(d @ w),
                    "x_icr": x,
                }
            )
        return out

    def as_dict(self) -> dict[str, Any]:
        """The JSON object: the keys of :data:`RESULT_KEYS`, CIs as ``[low, high]``."""
        return {
            "chi": self.chi,
            "chi_ci95": [self.chi_ci95[0], self.chi_ci95[1]],
            "x_icr": self.x_icr,
            "x_icr_ci95": (
                None if self.x_icr_ci95 is None else [self.x_icr_ci95[0], self.x_icr_ci95[1]]
            ),
            "samples": dict(self.samples),
            "duration": self.duration,
            "residual_rms": dict(self.residual_rms),
            "chi_curve": [p.as_dict() for p in self.chi_curve],
        }


def _as_sorted(t: np.ndarray, *cols: np.ndarray) -> tuple[np.ndarray, ...]:
    t = np.asarray(t, float)
    order = np.argsort(t, kind="stable")
    out = [t[order]] + [np.asarray(c, float)[order] for c in cols]
    keep = np.concatenate(([True], np.diff(out[0]) > 0.0)) if t.size else np.zeros(0, bool)
    return tuple(a[keep] for a in out)


def _overlapping_samples(
    t_wheels: np.ndarray, v_left: np.ndarray, v_right: np.ndarray, t_imu: np.ndarray,
    yaw_rate: np.ndarray, opt: IdentifyOptions,
) -> tuple[np.ndarray, ...]:
    """The wheel speeds ``(tw, vl, vr)`` and the yaw rates inside their span ``(ti, wz)``,
    each in time order.

    Raises:
        IdentifyError: too few samples of either, or too few yaw rates inside the span.
    """
    tw, vl, vr = _as_sorted(t_wheels, v_left, v_right)
    ti, wz = _as_sorted(t_imu, yaw_rate)
    if tw.size < opt.min_samples:
        raise IdentifyError(
            f"not enough wheel-speed samples (joint_states): {tw.size}, need {opt.min_samples}"
        )
    if ti.size < opt.min_samples:
        raise IdentifyError(
            f"not enough yaw-rate samples (imu): {ti.size}, need {opt.min_samples}"
        )
    inside = (ti >= tw[0]) & (ti <= tw[-1])
    if int(inside.sum()) < opt.min_samples:
        raise IdentifyError(
            f"the imu and joint_states samples barely overlap in time ({int(inside.sum())} imu "
            "samples "
            f"inside the joint_states span {tw[0]:.3f}..{tw[-1]:.3f} s): different clocks?"
        )
    return tw, vl, vr, ti[inside], wz[inside]


def _steady_turns(
    ti: np.ndarray, wz: np.ndarray, tw: np.ndarray, vl: np.ndarray, vr: np.ndarray, S: float,
    opt: IdentifyOptions,
) -> tuple[np.ndarray, np.ndarray]:
    """The wheel-speed difference ``(v_R - v_L) / S`` at the IMU times and the samples of
    steady turning that fit chi.

    Raises:
        IdentifyError: fewer than ``min_samples`` such samples.
    """
    d = (np.interp(ti, tw, vr) - np.interp(ti, tw, vl)) / S
    steady = steady_mask(ti, tw, vl, vr, opt.settle_time, opt.steady_tolerance)
    turning = np.abs(d) >= opt.min_turn_rate
    used = steady & turning & np.isfinite(wz)
    n_used = int(used.sum())
    if n_used < opt.min_samples:
        raise IdentifyError(
            f"not enough turning to identify chi: {n_used} of {ti.size} samples have a steady "
            f"wheel-speed difference |v_R - v_L|/S >= {opt.min_turn_rate:g} rad/s held for "
            f"{opt.settle_time:g} s ({int(turning.sum())} turning, {int(steady.sum())} steady); "
            f"need {opt.min_samples}: record turns on the spot and arcs in both directions "
            "(ssmr calibrate)"
        )
    return d, used


def _ground_truth_turns(
    poses: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], tw: np.ndarray,
    vl: np.ndarray, vr: np.ndarray, S: float, opt: IdentifyOptions,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The body velocities of the ground truth ``(t, v_y, w)`` and its samples of steady
    turning inside the wheel-speed span, that fit x_ICR.

    Raises:
        IdentifyError: too few poses, a span shorter than the central difference, or fewer
            than ``min_samples`` samples of steady turning.
    """
    tg, xg, yg, thg = _as_sorted(*poses)
    if tg.size < opt.min_samples:
        raise IdentifyError(f"not enough ground-truth poses: {tg.size}, need {opt.min_samples}")
    tm, _vx, vy, wg, tend = body_velocity_from_poses(tg, xg, yg, thg, opt.diff_half_window)
    if tm.size == 0:
        raise IdentifyError(
            f"the ground-truth poses span {tg[-1] - tg[0]:.3f} s, shorter than the central "
            "difference "
            f"(2 x {opt.diff_half_window:g} s)"
        )
    in_wheels = (tm >= tw[0]) & (tend <= tw[-1])
    dg = (np.interp(tm, tw, vr) - np.interp(tm, tw, vl)) / S
    g_used = (
        in_wheels
        & (np.abs(dg) >= opt.min_turn_rate)
        & steady_mask(tend, tw, vl, vr, opt.settle_time, opt.steady_tolerance)
    )
    g_n = int(g_used.sum())
    if g_n < opt.min_samples:
        raise IdentifyError(
            f"not enough turning in the ground truth to identify x_icr: {g_n} of {tm.size} pose "
            "samples "
            f"fall in steady turns (|v_R - v_L|/S >= {opt.min_turn_rate:g} rad/s held for "
            f"{opt.settle_time:g} s) inside the joint_states span; need {opt.min_samples}"
            + (
                " (the ground truth and joint_states do not overlap in time: different clocks?)"
                if not in_wheels.any()
                else ""
            )
        )
    return tm, vy, wg, g_used


def identify(
    t_wheels: np.ndarray,
    v_left: np.ndarray,
    v_right: np.ndarray,
    t_imu: np.ndarray,
    yaw_rate: np.ndarray,
    poses: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None,
    *,
    wheel_separation: float = DEFAULT_WHEEL_SEPARATION,
    options: IdentifyOptions | None = None,
) -> Identification:
    """Identify chi (and x_ICR when ``poses`` are given) from time series.

    Args:
        t_wheels: wheel-speed sample times [s].
        v_left, v_right: wheel speeds [m/s].
        t_imu: IMU sample times [s] (any clock shared with the others).
        yaw_rate: IMU yaw rate [rad/s].
        poses: ground truth ``(t [s], x [m], y [m], yaw [rad])`` of the reference point, or
            ``None`` (x_ICR is then unobservable: ``None``).
        wheel_separation: the geometric track ``S`` [m].
        options: sample selection.

    Raises:
        IdentifyError: no or too few samples, or not enough steady turning (the message says
            how many samples qualified and what the threshold was).
    """
    opt = options or IdentifyOptions()
    S = float(wheel_separation)
    if not (math.isfinite(S) and S > 0.0):
        raise IdentifyError(f"wheel separation must be > 0, got {wheel_separation}")
    tw, vl, vr, ti, wz = _overlapping_samples(t_wheels, v_left, v_right, t_imu, yaw_rate, opt)
    d, used = _steady_turns(ti, wz, tw, vl, vr, S, opt)
    fit = fit_through_origin(d, wz, used)
    notes: list[str] = []
    if not fit.slope > 0.0:
        raise IdentifyError(
            f"the yaw rate does not follow the wheel-speed difference (slope {fit.slope:.3g}): "
            "left and right joints swapped, or the imu's z axis points down?"
        )
    chi, chi_ci = _chi_of(fit)
    result = Identification(
        chi=chi,
        chi_ci95=chi_ci,
        x_icr=None,
        x_icr_ci95=None,
        samples={"chi": int(used.sum()), "x_icr": None},
        duration=float(ti[-1] - ti[0]),
        residual_rms={"yaw_rate": fit.residual_rms, "lateral_velocity": None},
        chi_fit=fit,
        notes=notes,
        chi_curve=chi_curve(d, wz, used, opt),
        t=ti,
        turn_rate=d,
        yaw_rate=wz,
        used=used,
        speed=0.5 * (np.interp(ti, tw, vr) + np.interp(ti, tw, vl)),
    )
    if poses is None:
        notes.append("x_icr is unobservable without a ground-truth pose topic")
        return result
    tm, vy, wg, g_used = _ground_truth_turns(poses, tw, vl, vr, S, opt)
    gfit = fit_through_origin(wg, vy, g_used)
    lo, hi = gfit.ci95
    result.x_icr = -gfit.slope
    result.x_icr_ci95 = (-hi, -lo)
    result.x_icr_fit = gfit
    result.samples["x_icr"] = int(g_used.sum())
    result.residual_rms["lateral_velocity"] = gfit.residual_rms
    result.gt_t, result.gt_yaw_rate, result.gt_v_y, result.gt_used = tm, wg, vy, g_used
    return result


#: ``--pose-source`` choices: the pose the controller will run on.
POSE_SOURCES = ("odom", "ground-truth")


def identified_params_yaml(
    result: Identification, *, wheel_separation: float, source: str = "",
    pose_source: str = "odom",
) -> str:
    """The controller parameters the estimates imply, in the ``ros__parameters`` convention of
    ``config/ssmr_params.yaml`` (doubles with a decimal point).

    ``x_icr`` depends on the controller's pose source: turtlebot3_node-style ``odom``
    integrates the wheel travel along the IMU heading, so the point it reports is the ICR
    point itself and moves like a unicycle (``x_icr`` 0.0); a ``ground-truth`` pose tracks the
    reference point, whose offset is the identified ``x_icr``.

    Raises:
        IdentifyError: ``pose_source`` is ``ground-truth`` but x_ICR was not identified.
    """
    if pose_source not in POSE_SOURCES:
        raise IdentifyError(f"pose source {pose_source!r}: use one of {', '.join(POSE_SOURCES)}")
    if pose_source == "ground-truth" and result.x_icr is None:
        raise IdentifyError("the parameters for a ground-truth pose source need x_icr, which is "
                            "unobservable without --ground-truth")
    lines = [
        "# Controller parameters identified by `ssmr identify`"
        + (f" from {source}" if source else "")
        + f", for the controller on the {pose_source} pose.",
        "#   ssmr node controller --ros-args --params-file THIS_FILE",
        f"# chi {result.chi:.4f}, 95 % [{result.chi_ci95[0]:.4f}, {result.chi_ci95[1]:.4f}]"
        f" ({result.samples['chi']} samples); c is half the wheel separation "
        f"{wheel_separation:g} m.",
    ]
    if result.x_icr is not None and result.x_icr_ci95 is not None:
        lines.append(
            f"# identified x_icr of the ground-truth point {result.x_icr:.5f} m, 95 % "
            f"[{result.x_icr_ci95[0]:.5f}, {result.x_icr_ci95[1]:.5f}] m (eq. 2's sign)."
        )
    else:
        lines.append("# x_icr of the reference point: unobservable without a ground-truth pose.")
    if pose_source == "odom":
        lines += ["# On wheel odometry integrated along the IMU heading (turtlebot3_node) the "
                  "tracked", "# point is the ICR point: x_icr 0.0."]
    x_icr = result.x_icr if pose_source == "ground-truth" and result.x_icr is not None else 0.0
    curve = result.chi_curve
    if curve:
        lines.append(f"# chi_curve: chi on {len(curve)} bands of the yaw rate, "
                     + ", ".join(f"{p.chi:.3f} [{p.chi_ci95[0]:.3f}, {p.chi_ci95[1]:.3f}] at "
                                 f"{p.yaw_rate:.3f} rad/s" for p in curve) + ".")
    lines += [
        "controller:",
        "  ros__parameters:",
        "    # effective-track multiplier: w = (v_R - v_L) / (chi * 2c) [-]",
        f"    chi: {result.chi:.6f}",
        "    # chi as a function of the yaw rate [rad/s] (replaces chi where it applies; "
        "[] = off)",
        "    chi_curve_yaw_rate: [" + ", ".join(f"{p.yaw_rate:.6f}" for p in curve) + "]",
        "    chi_curve_chi: [" + ", ".join(f"{p.chi:.6f}" for p in curve) + "]",
        "    # half the track width, eq. 20 [m]",
        f"    c: {0.5 * wheel_separation:.6f}",
        "    # ICR offset from the pose's tracked point along the body x axis, eq. 2 [m]",
        f"    x_icr: {x_icr:.6f}",
    ]
    return "\n".join(lines) + "\n"
