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
   warm-started mean, with time-correlated Gaussian noise (AR(1) over the horizon) whose
   spread shrinks with the error, so the same law explores metres away and polishes
   millimetres near the goal. One sample is the mean itself and one is "stop".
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
   - prefer forward: reversing distance ``max(0, -v) dt`` (``PreferForwardCritic``);
   - constraint: the rhombus, by projection (``ConstraintCritic``'s role, here exact).

   The angle critics are multiplied by a length scale, so far away the distance dominates
   (straight, fast), and near the goal the angles dominate: the structure of a Lyapunov
   function for the unicycle at P (as in the ``robust`` law), which has no local minimum
   at a lateral offset.
6. The new mean is the softmin-weighted average of the samples,
   ``w_k ~ exp(-(S_k - S_min) / (lambda (mean S - S_min)))``: the temperature ``lambda``
   is relative to the spread of the costs, so the law behaves the same at every scale
   (Nav2 uses an absolute temperature; its costs do not shrink to zero at a goal).
7. The command is the first control of the new mean; the mean is kept for the next call.

numpy and math only; no ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

__all__ = ["MppiConfig", "Mppi", "rollout", "project_rhombus"]


@dataclass(frozen=True)
class MppiConfig:
    """Sampling, horizon and critic weights of :class:`Mppi`.

    Attributes:
        samples: control sequences per call [-] (>= 2).
        steps: horizon length in control periods [-]; the horizon is ``steps * dt`` [s].
        dt: control period the law assumes between calls [s] (20 Hz: 0.05).
        temperature: softmin temperature relative to the cost spread [-].
        noise_v: standard deviation of the speed noise far from the goal [m/s].
        noise_w: standard deviation of the yaw-rate noise far from the goal [rad/s].
        noise_corr: AR(1) correlation of the noise from one period to the next [-].
        noise_radius: below this distance of P to P_d [m] (or heading error of
            ``noise_radius / length_scale`` [rad]) the noise shrinks in proportion.
        noise_floor: smallest noise scale [-].
        w_distance: goal distance critic weight [-].
        w_path_angle: path angle critic weight [-] (times ``length_scale``).
        w_path_align: path align critic weight [-] (times ``length_scale``).
        w_goal_angle: goal angle critic weight [-] (times ``c``).
        w_progress: scale of the next way-point's cost once a rollout reached the active
            one [-]; 0 disables the progress critic.
        w_forward: prefer-forward weight on the reversing distance [-].
        w_terminal: weight of the last state's cost, in seconds of stage cost [s].
        length_scale: length that turns the angle critics into metres [m].
        seed: seed of the noise generator; :meth:`Mppi.reset` starts it again.
    """

    samples: int = 1000
    steps: int = 32
    dt: float = 0.05
    temperature: float = 0.1
    noise_v: float = 0.1
    noise_w: float = 0.7
    noise_corr: float = 0.8
    noise_radius: float = 0.3
    noise_floor: float = 1e-3
    w_distance: float = 1.0
    w_path_angle: float = 1.0
    w_path_align: float = 0.5
    w_goal_angle: float = 1.0
    w_progress: float = 1.0
    w_forward: float = 0.5
    w_terminal: float = 0.5
    length_scale: float = 0.1
    seed: int = 0

    def __post_init__(self) -> None:
        if self.samples < 2 or self.steps < 1:
            raise ValueError(f"samples must be >= 2 and steps >= 1, got {self.samples}, {self.steps}")
        for name in ("dt", "temperature", "noise_v", "noise_w", "noise_radius", "noise_floor",
                     "length_scale"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be > 0 and finite, got {v}")
        if not 0.0 <= self.noise_corr < 1.0:
            raise ValueError(f"noise_corr must be in [0, 1), got {self.noise_corr}")
        for name in ("w_distance", "w_path_angle", "w_path_align", "w_goal_angle", "w_progress",
                     "w_forward", "w_terminal"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be >= 0 and finite, got {v}")

    @property
    def horizon(self) -> float:
        """Horizon [s]."""
        return self.steps * self.dt


def project_rhombus(v: np.ndarray, w: np.ndarray, c: float, v_max: float) -> tuple[np.ndarray, np.ndarray]:
    """Algorithm 2's scaling on arrays: ``(v, w)`` times ``min(1, v_max / (|v| + c |w|))``.

    The result lies in ``|v| + c |w| <= v_max`` with the direction (curvature) kept.
    """
    req = np.abs(v) + c * np.abs(w)
    z = np.minimum(1.0, v_max * (1.0 - 1e-12) / np.maximum(req, 1e-300))
    return v * z, w * z


def rollout(
    px: float, py: float, th: float, v: np.ndarray, w: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """States of the ICR point P after each period for sequences ``v, w`` of shape (K, T).

    Eq. 2 gives ``P' = v (cos theta, sin theta)``, ``theta' = w``; for a command held over
    ``dt`` the exact solution is the arc ``P += v dt sinc(w dt / 2) (cos, sin)(theta + w dt / 2)``
    and ``theta += w dt``. Returns ``(px, py, theta)`` of shape (K, T): the states at
    ``t = dt, 2 dt, ..., T dt``.
    """
    dth = w * dt
    theta = th + np.cumsum(dth, axis=1)
    half = 0.5 * dth
    mid = theta - half
    # sinc(h) = sin(h) / h; |h| <= w_max dt / 2 is small, so the series is exact to 1e-16
    h2 = half * half
    chord = v * dt * (1.0 - h2 / 6.0 * (1.0 - h2 / 20.0 * (1.0 - h2 / 42.0)))
    x = px + np.cumsum(chord * np.cos(mid), axis=1)
    y = py + np.cumsum(chord * np.sin(mid), axis=1)
    return x, y, theta


@dataclass
class Mppi:
    """The MPPI law for one robot (see the module docstring).

    Args:
        x_icr: ICR offset of eq. 2 [m].
        c: half the track width, eq. 20 [m].
        v_max: track speed limit of Algorithm 2 [m/s].
        config: sampling and critic settings.
    """

    x_icr: float
    c: float
    v_max: float
    config: MppiConfig = field(default_factory=MppiConfig)

    def __post_init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Forget the warm start and start the noise generator again from its seed."""
        cfg = self.config
        self.rng = np.random.default_rng(cfg.seed)
        self.mean = np.zeros((cfg.steps, 2))

    # -- critics -------------------------------------------------------------------------
    def _cost(self, x: np.ndarray, y: np.ndarray, cth: np.ndarray, sth: np.ndarray,
              ath: np.ndarray) -> np.ndarray:
        """Stage cost of P at ``(x, y)`` with heading cos/sin ``(cth, sth)`` and ``|theta~|`` [m]."""
        cfg = self.config
        e = np.sqrt(x * x + y * y)
        # line of sight d = -(x, y) / e; body axis (cth, sth): cos(alpha) = d . axis,
        # sin(alpha) = d x axis. The angle to the nearer of the two body directions is
        # atan2(|sin|, |cos|) in [0, pi/2]: bidirectional.
        along = x * cth + y * sth
        cross = x * sth - y * cth
        path_angle = np.arctan2(np.abs(cross), np.abs(along))
        path_align = np.arctan2(np.abs(y), np.abs(x))
        return (cfg.w_distance * e
                + cfg.length_scale * (cfg.w_path_angle * path_angle + cfg.w_path_align * path_align)
                + cfg.w_goal_angle * self.c * ath)

    def _costs(self, x: np.ndarray, y: np.ndarray, th: np.ndarray) -> np.ndarray:
        """Stage costs against the active target (the origin of the target frame)."""
        cth, sth = np.cos(th), np.sin(th)
        ath = np.abs(np.arctan2(sth, cth))
        return self._cost(x, y, cth, sth, ath), cth, sth, ath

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
        """
        cfg = self.config
        if not (math.isfinite(ex) and math.isfinite(ey) and math.isfinite(eth)):
            return 0.0, 0.0
        k, t, dt = cfg.samples, cfg.steps, cfg.dt
        c0, s0 = math.cos(eth), math.sin(eth)
        px = ex + self.x_icr * (c0 - 1.0)
        py = ey + self.x_icr * s0
        # warm start: shift by one period, repeat the last control
        mean = np.empty_like(self.mean)
        mean[:-1] = self.mean[1:]
        mean[-1] = self.mean[-1]
        e0 = math.hypot(px, py)
        scale = min(1.0, max(cfg.noise_floor, e0 / cfg.noise_radius,
                             abs(eth) * cfg.length_scale / cfg.noise_radius))
        # time-correlated noise, unit variance per period
        n = self.rng.standard_normal((2, k, t))
        a = cfg.noise_corr
        b = math.sqrt(1.0 - a * a)
        for j in range(1, t):
            n[:, :, j] = a * n[:, :, j - 1] + b * n[:, :, j]
        v = mean[:, 0] + (cfg.noise_v * scale) * n[0]
        w = mean[:, 1] + (cfg.noise_w * scale) * n[1]
        v[0] = mean[:, 0]
        w[0] = mean[:, 1]
        v[1] = 0.0
        w[1] = 0.0
        v, w = project_rhombus(v, w, self.c, self.v_max)
        x, y, th = rollout(px, py, eth, v, w, dt)
        q, cth, sth, ath = self._costs(x, y, th)
        if ahead and cfg.w_progress > 0.0 and tolerance > 0.0:
            q = self._progress(q, x, y, th, cth, sth, ath, ahead[0], tolerance)
        s = q.sum(axis=1) * dt + cfg.w_terminal * q[:, -1]
        s += cfg.w_forward * dt * np.maximum(-v, 0.0).sum(axis=1)
        s_min = float(s.min())
        spread = float(s.mean()) - s_min
        if not math.isfinite(spread):
            return 0.0, 0.0
        wts = np.exp(-(s - s_min) / (cfg.temperature * max(spread, 1e-300)))
        wts /= wts.sum()
        self.mean = np.column_stack([wts @ v, wts @ w])
        return float(self.mean[0, 0]), float(self.mean[0, 1])

    def _progress(self, q: np.ndarray, x: np.ndarray, y: np.ndarray, th: np.ndarray,
                  cth: np.ndarray, sth: np.ndarray, ath: np.ndarray,
                  nxt: tuple[float, float, float], tolerance: float) -> np.ndarray:
        """Way-point progress: once a rollout's COG is within epsilon of the active target,
        score it against the next way-point (plus nothing for the target it passed), and
        before that add the cost of going from the active target to the next."""
        xi = self.x_icr
        # COG error to the active target: P - P_d, plus P_d = (x_ICR, 0), minus x_ICR (cos, sin)
        gx = x + xi * (1.0 - cth)
        gy = y - xi * sth
        reached = np.logical_or.accumulate(gx * gx + gy * gy + ath * ath < tolerance * tolerance, axis=1)
        if not reached.any():
            return q
        nx, ny, nth = map(float, nxt)
        cn, sn = math.cos(nth), math.sin(nth)
        # the rollout (P and heading) in the next way-point's frame (eq. 10), and the next
        # way-point's own P_d at (x_ICR, 0) there
        dx, dy = x + xi - nx, y - ny
        xn = cn * dx + sn * dy - xi
        yn = -sn * dx + cn * dy
        thn = th - nth
        cthn, sthn = np.cos(thn), np.sin(thn)
        athn = np.abs(np.arctan2(sthn, cthn))
        qn = self._cost(xn, yn, cthn, sthn, athn)
        # the active target's P_d is (x_ICR, 0) in its frame, heading 0
        tx, ty = -nx, -ny
        ppx = cn * (tx + xi) + sn * ty - xi
        ppy = -sn * (tx + xi) + cn * ty
        tth = -nth
        link = float(self._cost(np.array(ppx), np.array(ppy), np.array(math.cos(tth)),
                                np.array(math.sin(tth)), np.array(abs(math.atan2(math.sin(tth),
                                                                                 math.cos(tth))))))
        w = self.config.w_progress
        return np.where(reached, w * qn, q + w * link)
