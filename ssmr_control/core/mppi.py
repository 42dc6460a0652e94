"""Model Predictive Path Integral control (MPPI) for the SSMR, vectorised in numpy.

A sampling-based receding-horizon law in the style of Nav2's MPPI controller, written for
the model of eq. 2 and the actuator rhombus of Algorithm 2. It is *stateful*: every call
warm-starts from the previous optimal control sequence, shifted by one step, and draws its
noise from its own seeded generator. It therefore runs only on the scalar path (one robot,
one call per control period), not in the batch simulator.

One call (:meth:`Mppi.command`):

1. The pose error of eq. 10, ``(X~, Y~, theta~)``, is moved to the ICR point P
   (``P' = v (cos, sin)``, ``theta' = w``: an exact unicycle, eq. 2).
2. ``samples`` control sequences of ``steps`` periods ``dt`` are drawn around the
   warm-started mean, with smooth Gaussian noise (independent at knots every
   ``noise_knot`` periods, interpolated linearly in between, unit variance per period)
   whose spread shrinks with the error, so the same law explores metres away and polishes
   millimetres near the goal. One sample is the mean itself and one is "stop"; while far
   from the goal a share of the samples is scaled onto the rhombus edge (full speed).
3. Every sample is projected onto the rhombus ``|v| + c |w| <= v_max`` by the scaling of
   Algorithm 2, so no sample (and no weighted mean of samples: the rhombus is convex)
   violates it.
4. The sequences are rolled out with the exact arc of eq. 2 for a held command.
5. Critics, after Nav2's (each weight in :class:`MppiConfig`):

   - goal distance: the distance of P to P_d [m] (``GoalCritic``);
   - path angle: the angle between the body axis and the line of sight to P_d, taken in
     whichever direction (forward or reversed) is smaller (``PathAngleCritic``, which Nav2
     also makes bidirectional when reversing is allowed);
   - path align: the angle between the line of sight and the goal's axis, so that P
     arrives along it (the role of ``PathAlignCritic``);
   - goal angle: ``c |theta~|``, the heading error as a track distance (``GoalAngleCritic``);
   - way-point progress: with the next way-point and the switching tolerance epsilon of
     Algorithm 1, a rollout whose COG comes within epsilon of the active target is scored
     against the next one from then on (``PathFollowCritic``'s role);
   - prefer forward: reversing distance ``max(0, -v) dt``, only while the ICR point is
     farther than ``forward_radius`` from the target (``PreferForwardCritic``, with Nav2's
     ``threshold_to_consider``): near a way-point a short reverse is often the only way in,
     and penalising it parks the robot beside the target (a lateral offset with the heading
     aligned is then a local minimum of the other critics);
   - constraint: the rhombus, by projection (``ConstraintCritic``'s role, here exact).

   The angle critics are multiplied by a length scale, so far away the distance dominates
   (straight, fast), and near the goal the angles matter as much: the structure of a
   Lyapunov function for the unicycle at P (as in the ``robust`` law). Below the length
   scale the angle critics and the noise shrink with the size of the problem,
   ``|P - P_d| + c |theta~|``, so that a lateral offset of a millimetre is the same problem
   as one of ten centimetres, scaled, and is not a local minimum.
6. The new mean is the softmin-weighted average of the samples,
   ``w_k ~ exp(-(S_k - S_min) / (lambda (median S - S_min)))``: the temperature ``lambda``
   is relative to the spread of the costs, so the law behaves the same at every scale
   (Nav2 uses an absolute temperature; its costs do not shrink to zero at a goal).
7. The new mean is smoothed by a Savitzky-Golay filter (as Nav2 does) and projected onto
   the rhombus again; its first control is the command, and it is kept for the next call.

Rollouts and costs are in float32 (the trigonometry is ten times faster; positions near a
goal are small numbers in the target frame, so the resolution stays far below a
millimetre); the mean and the command are float64.

numpy and math only; no ROS.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Sequence

import numpy as np

__all__ = ["MppiConfig", "Mppi", "rollout", "project_rhombus"]


@dataclass(frozen=True)
class MppiConfig:
    """Sampling, horizon and critic weights of :class:`Mppi`.

    Attributes:
        samples: control sequences per call [-] (>= 3).
        steps: horizon length in control periods [-]; the horizon is ``steps * dt`` [s].
        dt: control period the law assumes between calls [s] (20 Hz: 0.05).
        temperature: softmin temperature relative to the cost spread [-].
        noise_v: standard deviation of the speed noise far from the goal [m/s].
        noise_w: standard deviation of the yaw-rate noise far from the goal [rad/s].
        noise_knot: periods between independent noise knots [-] (1: white noise).
        noise_radius: below this size of the problem, ``|P - P_d| + c |theta~|`` [m], the
            noise shrinks in proportion.
        noise_floor: smallest noise scale [-].
        edge_fraction: share of the samples scaled onto the rhombus edge while the noise
            is at full scale [-].
        smooth: Savitzky-Golay smoothing of the optimal sequence.
        w_distance: goal distance critic weight [-].
        w_path_angle: path angle critic weight [-] (times ``length_scale``).
        w_path_align: path align critic weight [-] (times ``length_scale``).
        w_goal_angle: goal angle critic weight [-] (times ``c``).
        w_progress: scale of the next way-point's cost once a rollout reached the active
            one [-]; 0 disables the progress critic.
        w_forward: prefer-forward weight on the reversing distance [-].
        forward_radius: the prefer-forward critic acts only while P is farther than this
            from its target [m] (Nav2's ``threshold_to_consider``).
        w_terminal: weight of the last state's cost, in seconds of stage cost [s].
        length_scale: length that turns the angle critics into metres [m]; below it the
            size of the problem takes its place, down to ``length_floor`` [m].
        seed: seed of the noise generator; :meth:`Mppi.reset` starts it again.
    """

    samples: int = 1000
    steps: int = 32
    dt: float = 0.05
    temperature: float = 0.03
    noise_v: float = 0.05
    noise_w: float = 0.35
    noise_knot: int = 2
    noise_radius: float = 0.3
    noise_floor: float = 1e-3
    edge_fraction: float = 0.5
    smooth: bool = True
    w_distance: float = 1.0
    w_path_angle: float = 1.0
    w_path_align: float = 0.5
    w_goal_angle: float = 1.0
    w_progress: float = 1.0
    w_forward: float = 0.5
    forward_radius: float = 0.5
    w_terminal: float = 0.5
    length_scale: float = 0.1
    length_floor: float = 0.1
    seed: int = 0

    def __post_init__(self) -> None:
        if self.samples < 3 or self.steps < 1 or self.noise_knot < 1:
            raise ValueError(
                "samples must be >= 3, steps and noise_knot >= 1, got "
                f"{self.samples}, {self.steps}, {self.noise_knot}"
            )
        for name in (
            "dt",
            "temperature",
            "noise_v",
            "noise_w",
            "noise_radius",
            "noise_floor",
            "length_scale",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be > 0 and finite, got {v}")
        if not 0.0 <= self.edge_fraction <= 1.0:
            raise ValueError(f"edge_fraction must be in [0, 1], got {self.edge_fraction}")
        for name in (
            "w_distance",
            "w_path_angle",
            "w_path_align",
            "w_goal_angle",
            "w_progress",
            "w_forward",
            "forward_radius",
            "w_terminal",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be >= 0 and finite, got {v}")

    @property
    def horizon(self) -> float:
        """Horizon [s]."""
        return self.steps * self.dt


def project_rhombus(
    v: np.ndarray, w: np.ndarray, c: float, v_max: float
) -> tuple[np.ndarray, np.ndarray]:
    """Algorithm 2's scaling on arrays: ``(v, w)`` times ``min(1, v_max / (|v| + c |w|))``.

    The result lies in ``|v| + c |w| <= v_max`` (to the rounding of the dtype) with the
    direction, that is the curvature, kept.
    """
    req = np.abs(v) + c * np.abs(w)
    z = np.minimum(1.0, v_max * (1.0 - 1e-6) / np.maximum(req, 1e-30)).astype(v.dtype)
    return v * z, w * z


def _cumsum_rows(a: np.ndarray) -> np.ndarray:
    """Cumulative sum along the first axis, in place, one row at a time.

    For a (32, 1000) array this is three times faster than ``np.cumsum(axis=0)``, and unlike
    a product with a triangular matrix it does not call BLAS, whose threads stall on a busy
    machine (the law must stay on one core).
    """
    for j in range(1, a.shape[0]):
        a[j] += a[j - 1]
    return a


class _Work:
    """Preallocated float32 buffers of shape (T, K) for one call.

    Fresh arrays of this size come from ``mmap`` and cost hundreds of page faults per call,
    which is most of the tail of the step time; reusing buffers removes them.
    """

    def __init__(self, t: int, k: int, n_knots: int = 0) -> None:
        def buf() -> np.ndarray:
            return np.empty((t, k), np.float32)

        self.noise = np.empty((t, 2 * k), np.float32)
        self.knots = np.empty((max(n_knots, 1), 2 * k), np.float32)
        self.v, self.w = self.noise[:, :k], self.noise[:, k:]
        self.theta, self.x, self.y, self.cth, self.sth, self.ath, self.q = (
            buf() for _ in range(7)
        )
        self.a, self.b, self.c, self.d, self.e = (buf() for _ in range(5))
        self.flag = np.empty((t, k), bool)
        self.flag2 = np.empty((t, k), bool)


def _project(
    v: np.ndarray, w: np.ndarray, c: float, v_max: float, wk: _Work, edge: bool = False
) -> None:
    """Algorithm 2's scaling in place on float32 buffers; ``edge``: scale *onto* the edge."""
    f32 = np.float32
    req = np.abs(v, out=wk.a[:, : v.shape[1]])
    t = np.abs(w, out=wk.b[:, : v.shape[1]])
    t *= f32(c)
    req += t
    np.maximum(req, f32(1e-30), out=req)
    np.divide(f32(v_max * (1.0 - 1e-6)), req, out=req)
    if not edge:
        np.minimum(req, f32(1.0), out=req)
    v *= req
    w *= req


def rollout(
    px: float,
    py: float,
    th: float,
    v: np.ndarray,
    w: np.ndarray,
    dt: float,
    work: _Work | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """States of the ICR point P after each period for sequences ``v, w`` of shape (T, K).

    Time runs along the first axis. Eq. 2 gives ``P' = v (cos theta, sin theta)``,
    ``theta' = w``; for a command held over ``dt`` the exact solution is the arc
    ``P += v dt sinc(w dt / 2) (cos, sin)(theta + w dt / 2)`` and ``theta += w dt``. Returns
    ``(px, py, theta)`` of shape (T, K): the states at ``t = dt, 2 dt, ..., T dt``.

    Args:
        work: float32 buffers to compute in (the result lives in them); default fresh ones.
    """
    v = np.asarray(v, np.float32)
    w = np.asarray(w, np.float32)
    wk = work if work is not None else _Work(*v.shape)
    f32 = np.float32
    half = np.multiply(w, f32(0.5 * dt), out=wk.a)  # h = w dt / 2
    theta = np.multiply(half, f32(2.0), out=wk.theta)
    _cumsum_rows(theta)
    theta += f32(th)
    mid = np.subtract(theta, half, out=wk.b)  # heading at mid-period
    # chord = v dt sinc(h), sinc(h) = 1 - h^2/6 + h^4/120; |h| <= w_max dt / 2 is small
    h2 = np.multiply(half, half, out=half)
    chord = np.multiply(h2, f32(1.0 / 120.0), out=wk.c)
    chord -= f32(1.0 / 6.0)
    chord *= h2
    chord += f32(1.0)
    chord *= v
    chord *= f32(dt)
    x = np.cos(mid, out=wk.x)
    x *= chord
    _cumsum_rows(x)
    x += f32(px)
    y = np.sin(mid, out=wk.y)
    y *= chord
    _cumsum_rows(y)
    y += f32(py)
    return x, y, theta


def _knot_weights(t: int, knot: int) -> list[tuple[int, float, float]]:
    """For each period: the knot before it and the weights of that knot and the next, for a
    linear interpolation between knots every ``knot`` periods, normalised so that
    independent unit knots give unit variance in every period.
    """
    out = []
    for j in range(t):
        i, f = divmod(j, knot)
        s = f / knot
        norm = math.hypot(1.0 - s, s)
        out.append((i, (1.0 - s) / norm, s / norm))
    return out


#: Savitzky-Golay coefficients, window 5, quadratic fit.
_SAVGOL5 = np.array([-3.0, 12.0, 17.0, 12.0, -3.0]) / 35.0


@dataclass
class Mppi:
    """The MPPI law for one robot (see the module docstring).

    Args:
        x_icr: ICR offset of eq. 2 [m].
        c: half the track width, eq. 20 [m] (times chi when the controller uses one).
        v_max: track speed limit of Algorithm 2 [m/s].
        config: sampling and critic settings.
    """

    x_icr: float
    c: float
    v_max: float
    config: MppiConfig = field(default_factory=MppiConfig)

    def __post_init__(self) -> None:
        cfg = self.config
        self._interp = _knot_weights(cfg.steps, cfg.noise_knot)
        self._n_knots = (cfg.steps - 1) // cfg.noise_knot + 2
        self._work = _Work(cfg.steps, cfg.samples, self._n_knots)
        self.reset()

    def reset(self) -> None:
        """Forget the warm start and start the noise generator again from its seed."""
        cfg = self.config
        self.rng = np.random.default_rng(cfg.seed)
        self.mean = np.zeros((cfg.steps, 2))
        self.history = np.zeros((2, 2))

    # -- critics -------------------------------------------------------------------------
    def _cost(
        self,
        x: np.ndarray,
        y: np.ndarray,
        cth: np.ndarray,
        sth: np.ndarray,
        ath: np.ndarray,
        ell: float,
        out: np.ndarray,
    ) -> np.ndarray:
        """Stage cost [m] of P at ``(x, y)`` relative to P_d, heading cos/sin ``(cth, sth)``,
        heading error ``ath = |theta~|``; the angle critics weigh ``ell`` metres per radian.
        Written into ``out``; uses the work buffers ``d`` and ``e``.
        """
        cfg = self.config
        f32 = np.float32
        wk = self._work
        k = x.shape[1]
        t1, t2 = wk.d[:, :k], wk.e[:, :k]
        # path angle: the line of sight d = -(x, y) / e against the body axis (cth, sth),
        # atan2(|d x axis|, |d . axis|) in [0, pi/2]: the nearer of forward and reversed
        np.multiply(x, sth, out=t1)
        np.multiply(y, cth, out=t2)
        t1 -= t2
        np.abs(t1, out=t1)
        np.multiply(x, cth, out=t2)
        np.multiply(y, sth, out=out)
        t2 += out
        np.abs(t2, out=t2)
        np.arctan2(t1, t2, out=t1)
        t1 *= f32(ell * cfg.w_path_angle)
        # path align: the line of sight against the goal's axis, either way
        np.abs(y, out=t2)
        np.abs(x, out=out)
        np.arctan2(t2, out, out=t2)
        t2 *= f32(ell * cfg.w_path_align)
        t1 += t2
        # goal distance
        np.multiply(x, x, out=out)
        np.multiply(y, y, out=t2)
        out += t2
        np.sqrt(out, out=out)
        if cfg.w_distance != 1.0:
            out *= f32(cfg.w_distance)
        out += t1
        # goal angle
        np.multiply(ath, f32(ell / cfg.length_scale * cfg.w_goal_angle * self.c), out=t2)
        out += t2
        return out

    def _cost_scalar(self, x: float, y: float, th: float, ell: float) -> float:
        """:meth:`_cost` of one state, in float64 arithmetic."""
        cfg = self.config
        c, s = math.cos(th), math.sin(th)
        path_angle = math.atan2(abs(x * s - y * c), abs(x * c + y * s))
        path_align = math.atan2(abs(y), abs(x))
        ath = abs(math.atan2(s, c))
        return (
            cfg.w_distance * math.hypot(x, y)
            + ell * cfg.w_path_angle * path_angle
            + ell * cfg.w_path_align * path_align
            + ell / cfg.length_scale * cfg.w_goal_angle * self.c * ath
        )

    def command(
        self,
        ex: float,
        ey: float,
        eth: float,
        ahead: Sequence[tuple[float, float, float]] = (),
        tolerance: float = 0.0,
    ) -> tuple[float, float]:
        """One MPPI step from the COG error of eq. 10; returns ``(v [m/s], w [rad/s])``.

        Args:
            ex, ey, eth: the robot's COG pose in the active target's frame [m, m, rad].
            ahead: the next way-points in the same frame (only the first is used), for the
                way-point progress critic; empty at the last way-point.
            tolerance: Algorithm 1's epsilon for switching to ``ahead[0]`` [-].

        A non-finite error gives ``(0, 0)`` and leaves the state as it was.
        """
        cfg = self.config
        if not (math.isfinite(ex) and math.isfinite(ey) and math.isfinite(eth)):
            return 0.0, 0.0
        f32 = np.float32
        wk = self._work
        k, dt = cfg.samples, cfg.dt
        c0, s0 = math.cos(eth), math.sin(eth)
        px = ex + self.x_icr * (c0 - 1.0)
        py = ey + self.x_icr * s0
        # warm start: shift by one period, repeat the last control
        mean = np.empty_like(self.mean)
        mean[:-1] = self.mean[1:]
        mean[-1] = self.mean[-1]
        # the size of the problem, as the lower bound of the time to go times v_max [m]:
        # below length_scale the angle critics shrink with it (down to length_floor), below
        # noise_radius the noise does
        dist = math.hypot(px, py)    # of P from its target [m]
        size = dist + self.c * abs(eth)
        ell = min(cfg.length_scale, max(cfg.length_floor, size))
        scale = min(1.0, max(cfg.noise_floor, size / cfg.noise_radius))
        # smooth noise: unit knots, interpolated; then scaled and added to the mean
        self.rng.standard_normal(dtype=np.float32, out=wk.knots)
        n = wk.noise
        for j, (i, a, b) in enumerate(self._interp):
            np.multiply(wk.knots[i], f32(a), out=n[j])
            if b:
                n[j] += f32(b) * wk.knots[i + 1]
        v, w = wk.v, wk.w
        v *= f32(cfg.noise_v * scale)
        v += mean[:, 0:1].astype(np.float32)
        w *= f32(cfg.noise_w * scale)
        w += mean[:, 1:2].astype(np.float32)
        v[:, 0] = mean[:, 0]
        w[:, 0] = mean[:, 1]
        v[:, 1] = 0.0
        w[:, 1] = 0.0
        _project(v, w, self.c, self.v_max, wk)
        if cfg.edge_fraction > 0.0 and scale >= 1.0:
            # a share of the samples runs on the rhombus edge (full track speed): the softmin
            # mean of interior samples alone would never reach the edge
            m = 2 + int(cfg.edge_fraction * (k - 2))
            _project(v[:, 2:m], w[:, 2:m], self.c, self.v_max, wk, edge=True)
        x, y, th = rollout(px, py, eth, v, w, dt, wk)
        cth = np.cos(th, out=wk.cth)
        sth = np.sin(th, out=wk.sth)
        ath = np.arctan2(sth, cth, out=wk.ath)
        np.abs(ath, out=ath)
        q = self._cost(x, y, cth, sth, ath, ell, wk.q)
        if ahead and cfg.w_progress > 0.0 and tolerance > 0.0:
            q = self._progress(q, x, y, th, cth, sth, ath, ahead[0], tolerance)
        s = q.sum(axis=0, dtype=np.float64) * dt + cfg.w_terminal * q[-1]
        if cfg.w_forward > 0.0 and dist > cfg.forward_radius:
            rev = np.negative(v, out=wk.a)
            np.maximum(rev, f32(0.0), out=rev)
            s += cfg.w_forward * dt * rev.sum(axis=0, dtype=np.float64)
        s_min = float(s.min())
        spread = float(np.partition(s, k // 2)[k // 2]) - s_min
        if not math.isfinite(spread):
            return 0.0, 0.0
        wts = np.exp(-(s - s_min) / (cfg.temperature * max(spread, 1e-300)))
        wts /= wts.sum()
        # weighted means without BLAS (see _cumsum_rows)
        tmp = np.multiply(v, wts, out=wk.a, casting="unsafe")
        mv = tmp.sum(axis=1, dtype=np.float64)
        np.multiply(w, wts, out=tmp, casting="unsafe")
        mw = tmp.sum(axis=1, dtype=np.float64)
        new = np.column_stack([mv, mw])
        if cfg.smooth:
            new = self._smooth(new)
        self.mean = new
        return float(new[0, 0]), float(new[0, 1])

    def _smooth(self, u: np.ndarray) -> np.ndarray:
        """Savitzky-Golay smoothing of the sequence (window 5, quadratic), as Nav2 does, with
        the two commands sent before it as history; projected back onto the rhombus.
        """
        padded = np.vstack([self.history, u, u[-1:], u[-1:]])
        out = sum(cf * padded[i : i + u.shape[0]] for i, cf in enumerate(_SAVGOL5))
        v, w = project_rhombus(out[:, 0], out[:, 1], self.c, self.v_max)
        out = np.column_stack([v, w])
        self.history = np.vstack([self.history[1:], out[:1]])
        return out

    def _progress(
        self,
        q: np.ndarray,
        x: np.ndarray,
        y: np.ndarray,
        th: np.ndarray,
        cth: np.ndarray,
        sth: np.ndarray,
        ath: np.ndarray,
        nxt: tuple[float, float, float],
        tolerance: float,
    ) -> np.ndarray:
        """Way-point progress: once a rollout's COG is within epsilon of the active target,
        score it against the next way-point; before that, add the cost of the active target
        seen from the next one (the rest of the way).
        """
        f32 = np.float32
        wk = self._work
        xi = f32(self.x_icr)
        # COG error to the active target: P - P_d, plus P_d = (x_ICR, 0), minus x_ICR (cos, sin)
        gx = np.multiply(cth, -xi, out=wk.a)
        gx += x
        gx += xi
        gy = np.multiply(sth, -xi, out=wk.b)
        gy += y
        gx *= gx
        gy *= gy
        gx += gy
        np.multiply(ath, ath, out=gy)
        gx += gy
        near = np.less(gx, f32(tolerance * tolerance), out=wk.flag)
        if not near.any():
            return q
        reached = np.logical_or.accumulate(near, axis=0, out=wk.flag2)
        nx, ny, nth = map(float, nxt)
        cn, sn = f32(math.cos(nth)), f32(math.sin(nth))
        # the rollout's P and heading in the next way-point's frame (eq. 10), relative to
        # that way-point's own P_d at (x_ICR, 0)
        dx = np.add(x, xi - f32(nx), out=wk.a)
        dy = np.subtract(y, f32(ny), out=wk.b)
        xn = np.multiply(dx, cn, out=np.empty_like(x))
        xn += sn * dy
        xn -= xi
        yn = np.multiply(dy, cn, out=np.empty_like(x))
        yn -= sn * dx
        thn = np.subtract(th, f32(nth), out=wk.c)
        cthn = np.cos(thn, out=np.empty_like(x))
        sthn = np.sin(thn, out=np.empty_like(x))
        athn = np.arctan2(sthn, cthn, out=thn)
        np.abs(athn, out=athn)
        ell = self.config.length_scale
        qn = self._cost(xn, yn, cthn, sthn, athn, ell, np.empty_like(x))
        # the active target (COG at the origin, heading 0, P at (x_ICR, 0)) from the next one
        tdx, tdy = float(xi) - nx, -ny
        link = self._cost_scalar(
            float(cn) * tdx + float(sn) * tdy - float(xi),
            float(cn) * tdy - float(sn) * tdx,
            -nth,
            ell,
        )
        w = f32(self.config.w_progress)
        qn *= w
        q += w * f32(link)
        np.copyto(q, qn, where=reached)
        return q
