"""``ssmr bench sim`` and ``ssmr bench region``: the batch simulator against the scalar loop.

**sim.** The same start poses, law, goal, ``dt`` and ``t_max`` go through the scalar
closed loop (:func:`ssmr_control.core.sim.simulate_posture`, one robot at a time) and the
numpy batch simulator (:func:`ssmr_lab.batch.simulate_batch`, all at once, one
process). The figure of merit is robot-control-steps per second: each robot contributes
the number of control samples it was simulated for (``len(traj.t)`` in the scalar loop,
``t_end / control_dt + 1`` in the batch; robots stop once ``Sigma < tol``). The scalar loop
runs on the first ``n_scalar`` of the poses only (it is the slow side; a rate does not
depend on how many robots are measured); the batch results for those poses are checked
against the scalar ones, so both did the same work.

**region.** ``ssmr sim region`` (:func:`ssmr_lab.region.run_region`, the function the
command calls) on a ``grid x grid x thetas`` map, timed at several ``dt`` and compared, start
by start, with a reference ``dt`` (1e-3 s, the scalar default): converged flags, ``tau``
and ``t_end``.
"""

from __future__ import annotations

import math
import time
from typing import Any, Sequence

import numpy as np

__all__ = ["start_poses", "bench_sim", "bench_region"]


def start_poses(n: int, extent: float = 2.0, seed: int = 1) -> np.ndarray:
    """``n`` start poses, uniform in ``[-extent, extent]^2 x [-pi, pi)`` (fixed seed)."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-extent, extent, (n, 2))
    th = rng.uniform(-math.pi, math.pi, n)
    return np.column_stack([xy, th])


def bench_sim(n: int = 4096, t_sim: float = 10.0, *, n_scalar: int = 8, law: str = "robust",
              dt: float = 1e-3, tol: float = 1e-3, extent: float = 2.0,
              workers: int = 1, rounds: int = 3) -> dict[str, Any]:
    """Scalar vs batch robot-steps per second (see the module docstring).

    ``rounds`` alternating rounds (scalar, then batch); each side's rate is its best round.
    Another process on the machine can only slow a round down, so the best round is the least
    disturbed measure of each side, and alternating exposes both to the same conditions. Every
    round's own ratio is reported too (``ratio_rounds``).
    """
    from ssmr_control.core.laws import make_law
    from ssmr_control.core.sim import simulate_posture
    from ssmr_control.core.transforms import Pose
    from ssmr_lab.batch import simulate_batch

    if n < 1 or n_scalar < 1 or not t_sim > 0 or not dt > 0 or rounds < 1:
        raise ValueError("n, n_scalar, t_sim, dt and rounds must be positive")
    n_scalar = min(n_scalar, n)
    lw = make_law(law)
    starts = start_poses(n, extent)

    scalar_wall, scalar_cpu, batch_wall, batch_cpu = [], [], [], []
    for _ in range(rounds):
        t0 = time.perf_counter()
        c0 = time.process_time()
        scalar_steps = 0
        finals = []
        for p in starts[:n_scalar]:
            traj = simulate_posture(lw, Pose(*map(float, p)), tol=tol, dt=dt, t_max=t_sim)
            scalar_steps += int(traj.t.size)
            finals.append((traj.x[-1], traj.y[-1], traj.theta[-1], traj.t_end))
        scalar_wall.append(time.perf_counter() - t0)
        scalar_cpu.append(time.process_time() - c0)

        t0 = time.perf_counter()
        c0 = time.process_time()
        res = simulate_batch(lw, starts, tol=tol, dt=dt, t_max=t_sim, workers=workers)
        batch_wall.append(time.perf_counter() - t0)
        batch_cpu.append(time.process_time() - c0)
    batch_steps = int(np.sum(np.rint(res.t_end / res.control_dt) + 1))

    f = np.asarray(finals)
    b = np.column_stack([res.x, res.y, res.theta, res.t_end])[:n_scalar]
    scalar_s, batch_s = min(scalar_wall), min(batch_wall)
    scalar_rate = scalar_steps / scalar_s
    batch_rate = batch_steps / batch_s
    cpu_ok = workers == 1 and min(batch_cpu) > 0 and min(scalar_cpu) > 0
    return {
        "law": law, "n": n, "n_scalar": n_scalar, "t_sim_s": t_sim, "dt_s": dt, "workers": workers,
        "rounds": rounds,
        "scalar_steps": scalar_steps, "scalar_wall_s": scalar_s,
        "batch_steps": batch_steps, "batch_wall_s": batch_s,
        "scalar_steps_per_s": scalar_rate,
        "batch_steps_per_s": batch_rate,
        "ratio": batch_rate / scalar_rate,
        "ratio_rounds": [(batch_steps / bw) / (scalar_steps / sw)
                         for sw, bw in zip(scalar_wall, batch_wall)],
        # the same in CPU time of this process (less disturbed by other work on a shared
        # machine; with workers > 1 the batch's CPU is in the children and this is not comparable)
        "scalar_cpu_s": min(scalar_cpu), "batch_cpu_s": min(batch_cpu),
        "ratio_cpu": (batch_steps / min(batch_cpu)) / (scalar_steps / min(scalar_cpu))
        if cpu_ok else None,
        "max_abs_diff_vs_scalar": float(np.max(np.abs(f - b))),
    }


def _agreement(res: Any, ref: Any) -> dict[str, Any]:
    both = res.converged & ref.converged
    dtau = np.abs(res.tau - ref.tau)[both & np.isfinite(res.tau) & np.isfinite(ref.tau)]
    dend = np.abs(res.t_end - ref.t_end)[both]
    return {
        "converged_equal_fraction": float(np.mean(res.converged == ref.converged)),
        "converged_differ": int(np.count_nonzero(res.converged != ref.converged)),
        "tau_abs_diff_p99_s": float(np.percentile(dtau, 99)) if dtau.size else None,
        "tau_abs_diff_max_s": float(np.max(dtau)) if dtau.size else None,
        "t_end_abs_diff_p99_s": float(np.percentile(dend, 99)) if dend.size else None,
        "t_end_abs_diff_max_s": float(np.max(dend)) if dend.size else None,
    }


def bench_region(
    grid: int = 112, thetas: int = 8, dts: Sequence[float] = (1e-2,), *,
    ref_dt: float | None = 1e-3, t_max: float = 60.0, law: str = "robust", extent: float = 4.0,
    workers: int = 2, tol: float = 1e-3,
) -> dict[str, Any]:
    """Wall time of the region map at each ``dt``, and agreement with ``ref_dt`` start by start."""
    from ssmr_control.core.laws import make_law
    from ssmr_lab.region import run_region

    lw = make_law(law)
    runs: dict[float, tuple[Any, float]] = {}
    for dt in sorted(set([*dts, *([ref_dt] if ref_dt else [])]), reverse=True):
        t0 = time.perf_counter()
        region = run_region(lw, grid=grid, thetas=thetas, extent=extent, tol=tol, dt=dt,
                            t_max=t_max, workers=workers)
        runs[dt] = (region.result, time.perf_counter() - t0)
    ref = runs[ref_dt][0] if ref_dt else None
    rows = []
    for dt in sorted(runs, reverse=True):
        res, wall = runs[dt]
        row: dict[str, Any] = {
            "dt_s": dt, "wall_s": wall, "converged_fraction": float(np.mean(res.converged)),
            "robot_steps_per_s": float(np.sum(np.rint(res.t_end / res.control_dt) + 1)) / wall,
        }
        if ref is not None and dt != ref_dt:
            row.update(_agreement(res, ref))
        rows.append(row)
    n = grid * grid * thetas
    return {"law": law, "n": n, "grid": grid, "thetas": thetas, "extent": extent, "t_max_s": t_max,
            "workers": workers, "ref_dt_s": ref_dt, "runs": rows}
