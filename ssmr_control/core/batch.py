"""Batch posture simulation: N robots at once, one goal, per-robot start poses.

The arithmetic is the scalar :func:`ssmr_control.core.sim.simulate` with one way-point
(:func:`~ssmr_control.core.sim.simulate_posture`), written on numpy arrays: at each
control step every robot samples its pose, computes eq. 10, the law and Algorithm 2 (the
same functions with ``ops=ARRAY``; the optional dead-band lift in array form), stops once
``Sigma < tol`` (its pose is then frozen and ``t_end`` recorded), otherwise holds the
command for ``control_dt`` while eq. 2 is integrated with ``dt``. Final poses, ``t_end``,
``tau`` and ``converged`` agree with the scalar simulator to rounding (tested to 1e-9).

Memory is bounded: only per-robot summaries are kept (a few arrays of length N), robots
that have stopped are dropped from the working set, and work proceeds in chunks of
robots. Sub-sampled trajectories can be recorded on request.

numpy only; no ROS imports.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Callable, Mapping

import numpy as np

from ssmr_control.core._ops import ARRAY, FloatArray
from ssmr_control.core.laws import LAWS, Law
from ssmr_control.core.metrics import TAU_FRACTION
from ssmr_control.core.model import INTEGRATORS
from ssmr_control.core.params import ControlParams
from ssmr_control.core.pool import map_jobs
from ssmr_control.core.saturation import DEADBAND_MARGIN, saturate_chi, turn_rate
from ssmr_control.core.transforms import Pose, target_frame_error

__all__ = ["BatchResult", "BatchRecord", "simulate_batch", "n_samples", "GAIN_NAMES"]

#: Gains that may differ from robot to robot (``simulate_batch(gains=...)``): a sweep over
#: gain candidates x start poses is one batch.
GAIN_NAMES = ("k1", "k2", "k_rho", "k_alpha", "k_beta")

#: Robots per chunk: large enough to amortise Python overhead, small enough to stay in cache.
DEFAULT_CHUNK = 2048  # robots per block: fits the caches (ssmr bench fastpaths)

ProgressFn = Callable[[int], None]


def n_samples(t_max: float, dt: float, control_dt: float | None = None) -> tuple[int, int]:
    """``(n_max, n_sub)`` as in :func:`~ssmr_control.core.sim.simulate`.

    ``n_sub`` integration steps of ``dt`` per control step, ``n_max`` control samples
    including ``t = 0``.
    """
    n_sub = 1 if control_dt is None else max(1, int(round(control_dt / dt)))
    n_max = int(math.floor(t_max / (dt * n_sub) + 1e-9)) + 1
    return n_max, n_sub


@dataclass(frozen=True)
class BatchRecord:
    """Sub-sampled trajectories of the recorded robots.

    ``x[j, i]`` is robot ``robots[i]`` at time ``t[j]``; after a robot stops its last pose
    is repeated and its ``sigma`` is nan.
    """

    robots: np.ndarray
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    sigma: np.ndarray


@dataclass(frozen=True)
class BatchResult:
    """Per-robot summaries of a batch run, arrays of length N (the numbers of Tables 2-3).

    Attributes:
        start: (N, 3) start poses [m, m, rad].
        goal: the target pose.
        converged: ``Sigma < tol`` before ``t_max``.
        t_end: time of the last sample [s]: when it stopped, or the last sample before t_max.
        tau: first time with ``Sigma <= 0.03 Sigma_i`` [s]; nan where never.
        sigma_i: Sigma at t = 0.
        sigma_ss: Sigma at the last sample.
        x, y, theta: final pose [m, m, rad].
        max_wheel_speed: ``max |v +- c w|`` over the run (eq. 20) [m/s].
        path_length: length of the sampled XY path [m].
        record: sub-sampled trajectories if requested, else None.
        hunting: with ``hunting_radius``, the number of sign changes of the yaw-rate command
            while the COG is within that radius of the goal (zero commands skipped, leaving
            the disc breaks the chain), else None.
    """

    law: str
    start: np.ndarray
    goal: Pose
    tol: float
    dt: float
    control_dt: float
    t_max: float
    converged: np.ndarray
    t_end: np.ndarray
    tau: np.ndarray
    sigma_i: np.ndarray
    sigma_ss: np.ndarray
    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray
    max_wheel_speed: np.ndarray
    path_length: np.ndarray
    record: BatchRecord | None = None
    hunting: np.ndarray | None = None

    @property
    def n(self) -> int:
        """Number of robots."""
        return int(self.converged.size)

    @property
    def converged_fraction(self) -> float:
        """Fraction of robots that converged."""
        return float(np.mean(self.converged)) if self.n else math.nan


def _as_starts(starts: Any) -> np.ndarray:
    a = np.asarray(starts, dtype=float)
    if a.ndim == 1 and a.size == 3:
        a = a.reshape(1, 3)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"starts must have shape (N, 3) of (x, y, theta), got {a.shape}")
    return a


def simulate_batch(
    law: Law,
    starts: Any,
    goal: Pose = Pose(0.0, 0.0, 0.0),
    *,
    tol: float = 1e-3,
    dt: float = 1e-3,
    control_dt: float | None = None,
    t_max: float = 60.0,
    integrator: str = "rk4",
    x_icr_plant: float | None = None,
    chunk: int = DEFAULT_CHUNK,
    record_every: int | None = None,
    record_robots: Any = None,
    progress: ProgressFn | None = None,
    workers: int = 1,
    gains: Mapping[str, Any] | None = None,
    hunting_radius: float | None = None,
) -> BatchResult:
    """Point stabilisation of N robots to ``goal``, each from its own start pose.

    Args:
        law: the posture law with its parameters.
        starts: (N, 3) start poses ``(x [m], y [m], theta [rad])``.
        goal: the target pose.
        tol: a robot stops once ``Sigma < tol``.
        dt: integration step [s].
        control_dt: command period [s], a multiple of ``dt``; default ``dt``.
        t_max: time limit [s].
        integrator: ``rk4`` or ``euler``.
        x_icr_plant: the plant's x_ICR [m]; default the law's.
        chunk: robots simulated together; memory is O(chunk) plus O(N) for the summaries.
        record_every: keep every this many control samples of the recorded robots.
        record_robots: indices of the robots to record (default all, only with ``record_every``).
        progress: called with the number of robot-control-steps done since the last call
            (the total is ``N * n_max``; robots that stop early report their remaining steps).
        workers: processes to share the robots among (stdlib ``multiprocessing``, spawned,
            so nothing of the caller's threads is inherited). Results are identical to
            ``workers=1``; with several workers, progress is reported per finished block.
        gains: per-robot values of some of :data:`GAIN_NAMES` (arrays of length N, or
            scalars), replacing the law's; each must be > 0.
        hunting_radius: count the yaw-rate sign changes within this distance of the goal [m]
            (:attr:`BatchResult.hunting`).
    """
    if integrator not in INTEGRATORS:
        raise ValueError(f"unknown integrator {integrator!r}; choose one of "
                         f"{', '.join(INTEGRATORS)}")
    if law.params.terminal_radius > 0.0:
        raise ValueError("simulate_batch runs the posture law without the follower's final "
                         "alignment: terminal_radius must be 0 (use core.sim.simulate)")
    if not (dt > 0.0 and math.isfinite(dt)) or not (t_max >= 0.0 and math.isfinite(t_max)):
        raise ValueError("dt must be > 0 and t_max >= 0, both finite")
    if control_dt is not None and not (control_dt > 0.0 and math.isfinite(control_dt)):
        raise ValueError("control_dt must be > 0 and finite")
    if not tol > 0.0:
        raise ValueError("tol must be > 0")
    if chunk < 1:
        raise ValueError("chunk must be >= 1")
    st = _as_starts(starts)
    n = st.shape[0]
    gain_arrays = _check_gains(gains, n, law)
    if hunting_radius is not None and not (hunting_radius > 0.0 and math.isfinite(hunting_radius)):
        raise ValueError("hunting_radius must be > 0 and finite")
    goal = Pose(*map(float, goal))
    n_max, n_sub = n_samples(t_max, dt, control_dt)
    if workers > 1 and n >= 2 * chunk and record_every is None:
        return _parallel(law, st, goal, workers, progress, n_max, dict(
            tol=tol, dt=dt, control_dt=control_dt, t_max=t_max, integrator=integrator,
            x_icr_plant=x_icr_plant, chunk=chunk, hunting_radius=hunting_radius), gain_arrays)
    h = dt * n_sub
    out = {
        "converged": np.zeros(n, bool),
        "t_end": np.full(n, (n_max - 1) * h),
        "tau": np.full(n, np.nan),
        "sigma_i": np.full(n, np.nan),
        "sigma_ss": np.full(n, np.nan),
        "x": st[:, 0].copy(),
        "y": st[:, 1].copy(),
        "theta": st[:, 2].copy(),
        "max_wheel_speed": np.zeros(n),
        "path_length": np.zeros(n),
    }
    if hunting_radius is not None:
        out["hunting"] = np.zeros(n, int)
    rec = None
    if record_every is not None:
        if record_every < 1:
            raise ValueError("record_every must be >= 1")
        robots = np.arange(n) if record_robots is None else np.asarray(record_robots, int).ravel()
        ks = np.arange(0, n_max, record_every)
        shape = (ks.size, robots.size)
        rec = {"robots": robots, "ks": ks,
               **{name: np.full(shape, np.nan) for name in ("x", "y", "theta", "sigma")}}
    with np.errstate(all="ignore"):
        for lo in range(0, n, chunk):
            _run_chunk(law, st, lo, min(n, lo + chunk), goal, tol, dt, n_sub, n_max, h,
                       INTEGRATORS[integrator],
                       law.params.x_icr if x_icr_plant is None else float(x_icr_plant),
                       out, rec, record_every, progress, gain_arrays, hunting_radius)
    record = None
    if rec is not None:
        record = BatchRecord(robots=rec["robots"], t=rec["ks"] * h, x=rec["x"], y=rec["y"],
                             theta=rec["theta"], sigma=rec["sigma"])
    return BatchResult(
        law=law.name, start=st, goal=goal, tol=float(tol), dt=float(dt), control_dt=h,
        t_max=float(t_max), record=record, **out,
    )


def _run_chunk(
    law: Law, st: np.ndarray, lo: int, hi: int, goal: Pose, tol: float, dt: float, n_sub: int,
    n_max: int, h: float, step_fn: Any, x_icr: float, out: dict[str, np.ndarray],
    rec: dict[str, Any] | None, record_every: int | None, progress: ProgressFn | None,
    gain_arrays: dict[str, np.ndarray] | None = None, hunting_radius: float | None = None,
) -> None:
    """Simulate robots ``lo:hi`` to completion, writing their summaries into ``out``."""
    p = law.params
    gw = None if not gain_arrays else {k: a[lo:hi].copy() for k, a in gain_arrays.items()}
    fn = LAWS[law.name] if gw is not None else None
    hunt = hunting_radius is not None
    r2 = 0.0 if hunting_radius is None else float(hunting_radius) ** 2  # [m^2]
    h_count = np.zeros(hi - lo, int)
    h_last = np.zeros(hi - lo)
    c, chi = p.c, p.chi
    curve = p if p.chi_curve else None
    lift = p.deadband_v > 0.0 or p.deadband_w > 0.0
    idx = np.arange(lo, hi)
    x = st[lo:hi, 0].copy()
    y = st[lo:hi, 1].copy()
    th = st[lo:hi, 2].copy()
    tau_thr = np.empty(0)
    tau_w = np.full(hi - lo, np.nan)  # tau of the working robots, nan until reached
    pending = np.ones(hi - lo, bool)
    vmax_w = np.zeros(hi - lo)
    plen = np.zeros(hi - lo)
    px = py = None  # previous sample, for the path length
    rmap: np.ndarray = np.empty(0, int)  # record column of each working robot, -1 if none
    every = 0  # record every this many control samples
    if rec is not None:
        assert record_every is not None, "a record is kept only with record_every"
        every = record_every
        col = np.full(st.shape[0], -1)
        col[rec["robots"]] = np.arange(rec["robots"].size)
        rmap = col[idx]
    reported = 0
    for k in range(n_max):
        if idx.size == 0:
            break
        ex, ey, eth = target_frame_error(x, y, th, goal.x, goal.y, goal.theta, ARRAY)
        s = np.sqrt(ex * ex + ey * ey + eth * eth)
        if gw is None:
            v, w = law.batch(ex, ey, eth)
        else:
            assert fn is not None  # set together with gw
            v, w = fn(ex, ey, eth, _Gains(p, gw), ARRAY)
        v, w, _, _ = saturate_chi(v, w, p, ARRAY)  # the bridge's command (follower._finish)
        if lift:
            v, w = _lift_deadband(v, w, p.deadband_v, p.deadband_w)
        done = s < tol
        # a stopped robot commands zero; a non-finite pose or command is zero as well. The sum
        # is finite exactly when all three are (|v|, |w| are bounded by the rhombus, so it
        # cannot overflow), and the common case (all finite, none done) needs no masking.
        fin = np.isfinite(s + v + w)
        any_done = bool(done.any())
        if any_done or not fin.all():
            ok = fin & ~done
            v = np.where(ok, v, 0.0)
            w = np.where(ok, w, 0.0)
        if k == 0:
            tau_thr = TAU_FRACTION * s
            out["sigma_i"][idx] = s
        else:
            ddx = x - px
            ddy = y - py
            plen += np.sqrt(ddx * ddx + ddy * ddy)  # np.hypot is several times slower
        new = pending & (s <= tau_thr)
        if new.any():
            tau_w[new] = k * h
            pending &= ~new
        # max(|v - c w|, |v + c w|) of eq. 20 is |v| + c |w|
        vmax_w = np.maximum(vmax_w, np.abs(v) + c * np.abs(w))
        if hunt:
            inside = (x - goal.x) ** 2 + (y - goal.y) ** 2 <= r2
            sw = np.where(w > 1e-9, 1.0, np.where(w < -1e-9, -1.0, 0.0))
            h_count += inside & (sw != 0.0) & (h_last != 0.0) & (sw != h_last)
            h_last = np.where(inside, np.where(sw != 0.0, sw, h_last), 0.0)
        if rec is not None and k % every == 0:
            j = k // every
            m = rmap >= 0
            if m.any():
                cols = rmap[m]
                rec["x"][j, cols] = x[m]
                rec["y"][j, cols] = y[m]
                rec["theta"][j, cols] = th[m]
                rec["sigma"][j, cols] = s[m]
        last = k == n_max - 1
        if any_done or last:
            stop = np.ones_like(done) if last else done
            ids = idx[stop]
            out["converged"][ids] = done[stop]
            out["t_end"][ids] = k * h
            out["sigma_ss"][ids] = s[stop]
            out["tau"][ids] = tau_w[stop]
            out["x"][ids] = x[stop]
            out["y"][ids] = y[stop]
            out["theta"][ids] = th[stop]
            out["max_wheel_speed"][ids] = vmax_w[stop]
            out["path_length"][ids] = plen[stop]
            if hunt:
                out["hunting"][ids] = h_count[stop]
            if rec is not None:
                _fill_record_tail(rec, rmap[stop], x[stop], y[stop], th[stop], k, record_every)
            if progress is not None:
                # stopped robots account for their remaining steps
                n_stop = int(np.count_nonzero(stop))
                progress(n_stop * (n_max - k))
            keep = ~stop
            idx, x, y, th, v, w = idx[keep], x[keep], y[keep], th[keep], v[keep], w[keep]
            tau_thr, vmax_w, plen = tau_thr[keep], vmax_w[keep], plen[keep]
            tau_w, pending = tau_w[keep], pending[keep]
            if hunt:
                h_count, h_last = h_count[keep], h_last[keep]
            if gw is not None:
                gw = {kk: a[keep] for kk, a in gw.items()}
            if rec is not None:
                rmap = rmap[keep]
            if idx.size == 0:
                break
        px, py = x, y
        # the robot turns at w / chi (with a chi_curve: at the chi of the rate it turns at)
        w_plant = w / chi if curve is None else turn_rate(curve, w)
        for _ in range(n_sub):
            x, y, th = step_fn(x, y, th, v, w_plant, x_icr, dt, ARRAY)
        if progress is not None:
            reported += idx.size
            if reported >= 1 << 18:
                progress(reported)
                reported = 0
    if progress is not None and reported:
        progress(reported)


def _lift_deadband(
    v: np.ndarray, w: np.ndarray, deadband_v: float, deadband_w: float
) -> tuple[np.ndarray, np.ndarray]:
    """Array form of :func:`ssmr_control.core.saturation.lift_deadband`, same arithmetic."""
    m = np.zeros_like(v)
    if deadband_v > 0.0:
        m = np.abs(v) / (deadband_v * (1.0 + DEADBAND_MARGIN))
    if deadband_w > 0.0:
        m = np.maximum(m, np.abs(w) / (deadband_w * (1.0 + DEADBAND_MARGIN)))
    up = (m > 0.0) & (m < 1.0)
    safe = np.where(up, m, 1.0)
    return np.where(up, v / safe, v), np.where(up, w / safe, w)


def _fill_record_tail(
    rec: dict[str, Any], cols: np.ndarray, x: np.ndarray, y: np.ndarray, th: np.ndarray, k: int,
    record_every: int | None,
) -> None:
    """After a robot stops, repeat its last pose in the remaining record rows (sigma stays nan)."""
    m = cols >= 0
    if not m.any() or record_every is None:
        return
    j0 = k // record_every + 1
    if j0 >= rec["x"].shape[0]:
        return
    c = cols[m]
    rec["x"][j0:, c] = x[m]
    rec["y"][j0:, c] = y[m]
    rec["theta"][j0:, c] = th[m]


class _Gains:
    """The law's parameters with some gains replaced by per-robot arrays (the working set).

    A :class:`~ssmr_control.core.laws.LawGains` of arrays: the gains named in ``arrays`` are
    instance attributes, every other name is read from ``base``.
    """

    x_icr: float  # [m]
    v_max: float  # [m/s]
    k1: FloatArray | float  # [1/s], and the same for the other gains of GAIN_NAMES
    k2: FloatArray | float
    k_rho: FloatArray | float
    k_alpha: FloatArray | float
    k_beta: FloatArray | float

    def __init__(self, base: ControlParams, arrays: dict[str, np.ndarray]) -> None:
        self._base = base
        self.__dict__.update(arrays)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._base, name)


def _check_gains(
    gains: Mapping[str, Any] | None, n: int, law: Law
) -> dict[str, np.ndarray] | None:
    """Per-robot gain arrays of length ``n``, checked (names, finiteness, > 0)."""
    if not gains:
        return None
    if law.name not in LAWS:
        raise ValueError(f"law {law.name!r} has no batch path")
    out = {}
    for name, val in gains.items():
        if name not in GAIN_NAMES:
            raise ValueError(f"gains: {name!r} is not one of {', '.join(GAIN_NAMES)}")
        a = np.broadcast_to(np.asarray(val, float), (n,)).copy()
        if not np.all(np.isfinite(a) & (a > 0.0)):
            raise ValueError(f"gains: {name} must be finite and > 0 for every robot")
        out[name] = a
    return out


def _block(job: tuple[Law, np.ndarray, Pose, dict[str, Any], dict[str, np.ndarray] | None]
           ) -> BatchResult:
    """One block of robots of :func:`_parallel` (module level: it runs in a worker)."""
    law, st, goal, kw, gains = job
    return simulate_batch(law, st, goal, **kw, gains=gains)


def _parallel(
    law: Law, st: np.ndarray, goal: Pose, workers: int, progress: ProgressFn | None, n_max: int,
    kw: dict[str, Any], gain_arrays: dict[str, np.ndarray] | None = None,
) -> BatchResult:
    """Split the robots into blocks, simulate them in ``workers`` processes, concatenate."""
    n = st.shape[0]
    n_blocks = min(int(math.ceil(n / kw["chunk"])), 4 * workers)
    bounds = np.linspace(0, n, n_blocks + 1).astype(int)
    spans = list(zip(bounds[:-1], bounds[1:]))
    jobs = [(law, st[a:b], goal, kw,
             None if gain_arrays is None else {k: g[a:b] for k, g in gain_arrays.items()})
            for a, b in spans]
    done = map_jobs(_block, jobs, workers, progress, weights=[(b - a) * n_max for a, b in spans])
    first = done[0]
    cat = {name: np.concatenate([getattr(p, name) for p in done]) for name in _ARRAY_FIELDS}
    if first.hunting is not None:
        cat["hunting"] = np.concatenate([p.hunting for p in done])
    return BatchResult(
        law=first.law, start=st, goal=goal, tol=first.tol, dt=first.dt,
        control_dt=first.control_dt, t_max=first.t_max, record=None, **cat,
    )


_ARRAY_FIELDS = ("converged", "t_end", "tau", "sigma_i", "sigma_ss", "x", "y", "theta",
                 "max_wheel_speed", "path_length")
