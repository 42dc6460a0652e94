"""Batch posture simulation: N robots at once, one goal, per-robot start poses.

The arithmetic is the scalar :func:`ssmr_control.core.sim.simulate` with one way-point
(:func:`~ssmr_control.core.sim.simulate_posture`), written on numpy arrays: at each
control step every robot samples its pose, computes eq. 10, the law and the follower's
output stage (Algorithm 2, chi, the optional dead-band lift: the same functions with
``ops=ARRAY``, :func:`~ssmr_control.core.saturation.output_stage`), stops once
``Sigma < tol`` (its pose is then frozen and ``t_end`` recorded), otherwise holds the
command for ``control_dt`` while eq. 2 is integrated with ``dt``. Final poses, ``t_end``,
``tau`` and ``converged`` agree with the scalar simulator to rounding (tested to 1e-9).

Memory is bounded: only per-robot summaries are kept (a few arrays of length N), robots
that have stopped are dropped from the working set, and work proceeds in chunks of
robots. Sub-sampled trajectories can be recorded on request.

The lab's (the stability maps, the tuner, the benchmarks): it is the array form of the
runtime's loop, not a copy of it, so the law, the output stage and the plant's turn rate are
the runtime's own. numpy only; no ROS imports.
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
from ssmr_control.core.saturation import output_stage
from ssmr_control.core.sim import n_samples, plant_turn_rate
from ssmr_control.core.transforms import Pose, target_frame_error
from ssmr_lab.pool import map_jobs

__all__ = ["BatchResult", "BatchRecord", "simulate_batch", "GAIN_NAMES"]

#: Gains that may differ from robot to robot (``simulate_batch(gains=...)``): a sweep over
#: gain candidates x start poses is one batch.
GAIN_NAMES = ("k1", "k2", "k_rho", "k_alpha", "k_beta")

#: Robots per chunk: large enough to amortise Python overhead, small enough to stay in cache.
DEFAULT_CHUNK = 2048  # robots per block: fits the caches (ssmr bench fastpaths)

ProgressFn = Callable[[int], None]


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
    _check_arguments(law, integrator, dt, t_max, control_dt, tol, chunk)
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
    out = _new_summaries(st, n_max, h, hunting_radius is not None)
    rec = _new_record(n, n_max, record_every, record_robots)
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


def _check_arguments(
    law: Law, integrator: str, dt: float, t_max: float, control_dt: float | None, tol: float,
    chunk: int,
) -> None:
    """Refuse what :func:`simulate_batch` cannot run (``ValueError`` with the reason)."""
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


def _new_summaries(st: np.ndarray, n_max: int, h: float, hunting: bool) -> dict[str, np.ndarray]:
    """The per-robot summaries before the run: a robot that never stops keeps its start
    pose until it is written, and ends at the last sample, ``(n_max - 1) h`` [s].
    """
    n = st.shape[0]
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
    if hunting:
        out["hunting"] = np.zeros(n, int)
    return out


def _new_record(
    n: int, n_max: int, record_every: int | None, record_robots: Any
) -> dict[str, Any] | None:
    """The record's arrays, all nan (``None`` without ``record_every``): one row every
    ``record_every`` control samples, one column per recorded robot.
    """
    if record_every is None:
        return None
    if record_every < 1:
        raise ValueError("record_every must be >= 1")
    robots = np.arange(n) if record_robots is None else np.asarray(record_robots, int).ravel()
    ks = np.arange(0, n_max, record_every)
    shape = (ks.size, robots.size)
    return {"robots": robots, "ks": ks,
            **{name: np.full(shape, np.nan) for name in ("x", "y", "theta", "sigma")}}


class _Working:
    """The robots of a chunk that are still moving: their poses and running summaries,
    one element each. :meth:`keep` drops the ones that stopped.
    """

    _ARRAYS = ("idx", "x", "y", "th", "tau_thr", "tau", "pending", "vmax", "plen", "h_count",
               "h_last", "rmap")

    def __init__(self, st: np.ndarray, lo: int, hi: int,
                 gain_arrays: dict[str, np.ndarray] | None, rec: dict[str, Any] | None) -> None:
        m = hi - lo
        self.idx = np.arange(lo, hi)             # the robots' indices in the batch
        self.x = st[lo:hi, 0].copy()
        self.y = st[lo:hi, 1].copy()
        self.th = st[lo:hi, 2].copy()
        self.px = self.py = self.x               # the previous sample, for the path length
        self.tau_thr = np.full(m, np.nan)        # TAU_FRACTION * Sigma_i, set at k = 0
        self.tau = np.full(m, np.nan)            # nan until reached
        self.pending = np.ones(m, bool)          # tau not reached yet
        self.vmax = np.zeros(m)                  # max wheel speed so far [m/s]
        self.plen = np.zeros(m)                  # path length so far [m]
        self.h_count = np.zeros(m, int)          # yaw-rate sign changes near the goal
        self.h_last = np.zeros(m)                # the last non-zero sign there, 0 outside
        self.rmap = np.full(m, -1)               # record column of each robot, -1 if none
        if rec is not None:
            col = np.full(st.shape[0], -1)
            col[rec["robots"]] = np.arange(rec["robots"].size)
            self.rmap = col[self.idx]
        self.gains = None if not gain_arrays else {
            k: a[lo:hi].copy() for k, a in gain_arrays.items()}

    def keep(self, keep: np.ndarray) -> None:
        """Only the robots where ``keep`` is true go on."""
        for name in self._ARRAYS:
            setattr(self, name, getattr(self, name)[keep])
        if self.gains is not None:
            self.gains = {k: a[keep] for k, a in self.gains.items()}

    def observe(self, k: int, h: float, s: np.ndarray, v: np.ndarray, w: np.ndarray, c: float,
                sigma_i: np.ndarray) -> None:
        """Sample ``k`` (Sigma ``s`` and the command sent): Sigma_i at ``k = 0`` (written into
        ``sigma_i``), the path since the previous sample, tau, the largest wheel speed.
        """
        if k == 0:
            self.tau_thr = TAU_FRACTION * s
            sigma_i[self.idx] = s
        else:
            ddx = self.x - self.px
            ddy = self.y - self.py
            self.plen += np.sqrt(ddx * ddx + ddy * ddy)  # np.hypot is several times slower
        new = self.pending & (s <= self.tau_thr)
        if new.any():
            self.tau[new] = k * h
            self.pending &= ~new
        # max(|v - c w|, |v + c w|) of eq. 20 is |v| + c |w|
        self.vmax = np.maximum(self.vmax, np.abs(v) + c * np.abs(w))

    def count_hunting(self, w: np.ndarray, goal: Pose, r2: float) -> None:
        """Count the yaw-rate sign changes within ``sqrt(r2)`` [m] of the goal (zero commands
        skipped, leaving the disc breaks the chain).
        """
        inside = (self.x - goal.x) ** 2 + (self.y - goal.y) ** 2 <= r2
        sw = np.where(w > 1e-9, 1.0, np.where(w < -1e-9, -1.0, 0.0))
        self.h_count += inside & (sw != 0.0) & (self.h_last != 0.0) & (sw != self.h_last)
        self.h_last = np.where(inside, np.where(sw != 0.0, sw, self.h_last), 0.0)

    def record(self, rec: dict[str, Any], j: int, s: np.ndarray) -> None:
        """Row ``j`` of the record: the recorded robots' poses and Sigma."""
        m = self.rmap >= 0
        if m.any():
            cols = self.rmap[m]
            rec["x"][j, cols] = self.x[m]
            rec["y"][j, cols] = self.y[m]
            rec["theta"][j, cols] = self.th[m]
            rec["sigma"][j, cols] = s[m]

    def retire(self, stop: np.ndarray, done: np.ndarray, s: np.ndarray, t: float,
               out: dict[str, np.ndarray]) -> None:
        """Write the summaries of the robots where ``stop`` is true, stopping at ``t`` [s]."""
        ids = self.idx[stop]
        out["converged"][ids] = done[stop]
        out["t_end"][ids] = t
        out["sigma_ss"][ids] = s[stop]
        out["tau"][ids] = self.tau[stop]
        out["x"][ids] = self.x[stop]
        out["y"][ids] = self.y[stop]
        out["theta"][ids] = self.th[stop]
        out["max_wheel_speed"][ids] = self.vmax[stop]
        out["path_length"][ids] = self.plen[stop]
        if "hunting" in out:
            out["hunting"][ids] = self.h_count[stop]


def _command(
    law: Law, gains: dict[str, np.ndarray] | None, ex: np.ndarray, ey: np.ndarray,
    eth: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The command each robot sends for its error: the law (with the per-robot gains, if
    any), then the follower's own output stage on arrays.
    """
    p = law.params
    if gains is None:
        v, w = law.batch(ex, ey, eth)
    else:
        v, w = LAWS[law.name](ex, ey, eth, _Gains(p, gains), ARRAY)
    v, w, _ = output_stage(v, w, p, ARRAY)
    return v, w


def _stop_rule(
    s: np.ndarray, v: np.ndarray, w: np.ndarray, done: np.ndarray
) -> tuple[np.ndarray, np.ndarray, bool]:
    """A robot that stopped (``done``) commands zero; a non-finite pose or command is zero as
    well. Returns the commands and whether any robot is done.
    """
    # The sum is finite exactly when all three are (|v| and |w| are finite values of the
    # output stage, far from overflow), and the common case (all finite, none done) needs no
    # masking.
    fin = np.isfinite(s + v + w)
    any_done = bool(done.any())
    if any_done or not fin.all():
        ok = fin & ~done
        v = np.where(ok, v, 0.0)
        w = np.where(ok, w, 0.0)
    return v, w, any_done


def _run_chunk(
    law: Law, st: np.ndarray, lo: int, hi: int, goal: Pose, tol: float, dt: float, n_sub: int,
    n_max: int, h: float, step_fn: Any, x_icr: float, out: dict[str, np.ndarray],
    rec: dict[str, Any] | None, record_every: int | None, progress: ProgressFn | None,
    gain_arrays: dict[str, np.ndarray] | None = None, hunting_radius: float | None = None,
) -> None:
    """Simulate robots ``lo:hi`` to completion, writing their summaries into ``out``."""
    p = law.params
    r2 = 0.0 if hunting_radius is None else float(hunting_radius) ** 2  # [m^2]
    wk = _Working(st, lo, hi, gain_arrays, rec)
    reported = 0
    for k in range(n_max):
        if wk.idx.size == 0:
            break
        ex, ey, eth = target_frame_error(wk.x, wk.y, wk.th, goal.x, goal.y, goal.theta, ARRAY)
        s = np.sqrt(ex * ex + ey * ey + eth * eth)
        done = s < tol
        v, w, any_done = _stop_rule(s, *_command(law, wk.gains, ex, ey, eth), done)
        wk.observe(k, h, s, v, w, p.c, out["sigma_i"])
        if hunting_radius is not None:
            wk.count_hunting(w, goal, r2)
        if rec is not None and record_every is not None and k % record_every == 0:
            wk.record(rec, k // record_every, s)
        last = k == n_max - 1
        if any_done or last:
            stop = np.ones_like(done) if last else done
            wk.retire(stop, done, s, k * h, out)
            if rec is not None:
                _fill_record_tail(rec, wk.rmap[stop], wk.x[stop], wk.y[stop], wk.th[stop], k,
                                  record_every)
            if progress is not None:
                # stopped robots account for their remaining steps
                progress(int(np.count_nonzero(stop)) * (n_max - k))
            keep = ~stop
            wk.keep(keep)
            v, w = v[keep], w[keep]
            if wk.idx.size == 0:
                break
        wk.px, wk.py = wk.x, wk.y
        w_plant = plant_turn_rate(p, w)
        for _ in range(n_sub):
            wk.x, wk.y, wk.th = step_fn(wk.x, wk.y, wk.th, v, w_plant, x_icr, dt, ARRAY)
        if progress is not None:
            reported += wk.idx.size
            if reported >= 1 << 18:
                progress(reported)
                reported = 0
    if progress is not None and reported:
        progress(reported)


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
