"""The stability map over start poses, the study of ``ssmr sim region``: the batch simulator
from a grid of start poses to one goal, and the map's numbers as a typed record.

:func:`run_region` runs :func:`ssmr_lab.batch.simulate_batch` on the grid,
:func:`region_stats` reduces it to the :class:`RegionStats` the command prints (its JSON through
:func:`ssmr_control.sim.runs.to_json`). No argparse, no plotting.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Callable

import numpy as np

from ssmr_control.core import ControlParams, Law, Pose, wrap_angle
from ssmr_control.core._ops import ARRAY as _ARRAY
from ssmr_control.core.metrics import finite_or_none
from ssmr_control.core.sim import n_samples
from ssmr_control.sim.runs import ORIGIN
from ssmr_lab.batch import BatchResult, simulate_batch

__all__ = [
    "Region", "region_headings", "run_region", "Stats", "HeadingStats", "RegionStats",
    "region_stats", "region_total_steps",
]


def region_headings(m: int) -> np.ndarray:
    """``m`` start headings evenly spaced over the circle, wrapped to (-pi, pi], sorted.

    They always include 0, and pi when ``m`` is even.
    """
    return np.sort(wrap_angle(2.0 * np.pi * np.arange(m) / m, _ARRAY))


@dataclass(frozen=True)
class Region:
    """A stability map: start poses on a grid, and the batch result for each.

    Arrays of the result are in grid order ``(heading, y, x)``, flattened.
    """

    law: str
    params: ControlParams
    xs: np.ndarray
    ys: np.ndarray
    thetas: np.ndarray
    goal: Pose
    result: BatchResult

    @property
    def shape(self) -> tuple[int, int, int]:
        return (self.thetas.size, self.ys.size, self.xs.size)

    def grid(self, field: str) -> np.ndarray:
        """A result field reshaped to ``(heading, y, x)``."""
        return np.asarray(getattr(self.result, field)).reshape(self.shape)


def run_region(
    law: Law,
    *,
    grid: int = 41,
    thetas: int = 8,
    extent: float = 4.0,
    goal: Pose = ORIGIN,
    tol: float = 1e-3,
    dt: float = 1e-2,
    control_dt: float | None = None,
    t_max: float = 60.0,
    integrator: str = "rk4",
    workers: int = 1,
    progress: Callable[[int], None] | None = None,
) -> Region:
    """Stability map: point stabilisation to ``goal`` from every grid start pose.

    Start positions are ``grid x grid`` points over ``[-extent, extent]^2`` around the goal
    (world frame), each with ``thetas`` headings (:func:`region_headings`).
    """
    xs = np.linspace(-extent, extent, grid) + goal.x
    ys = np.linspace(-extent, extent, grid) + goal.y
    ths = region_headings(thetas)
    T, Y, X = np.meshgrid(ths, ys, xs, indexing="ij")
    starts = np.column_stack([X.ravel(), Y.ravel(), T.ravel()])
    res = simulate_batch(
        law, starts, goal, tol=tol, dt=dt, control_dt=control_dt, t_max=t_max,
        integrator=integrator, workers=workers, progress=progress,
    )
    return Region(law.name, law.params, xs, ys, ths, goal, res)


def region_total_steps(n: int, t_max: float, dt: float, control_dt: float | None = None) -> int:
    """Robot-control-steps a region run reports to its progress callback."""
    return n * n_samples(t_max, dt, control_dt)[0]


@dataclass(frozen=True)
class Stats:
    """Order statistics of a sample; None when it is empty."""

    min: float | None = None
    median: float | None = None
    mean: float | None = None
    p95: float | None = None
    max: float | None = None

    @classmethod
    def of(cls, a: np.ndarray) -> "Stats":
        a = a[np.isfinite(a)]
        if a.size == 0:
            return cls()
        return cls(float(a.min()), float(np.median(a)), float(a.mean()),
                   float(np.percentile(a, 95)), float(a.max()))


@dataclass(frozen=True)
class HeadingStats:
    """The map's numbers for one start heading."""

    theta: float
    converged_fraction: float
    tau_median: float | None


@dataclass(frozen=True)
class RegionStats:
    """The numbers of a stability map, the object of ``ssmr sim region``.

    - ``converged_fraction``: Sigma < tol before t_max;
    - ``reached_3pct_fraction``: Sigma fell to 3 % of Sigma_i (tau exists), converged or not;
    - ``heading_flipped_fraction``: the final heading error exceeds pi/2 (ended backwards);
    - ``tau``, ``t_end``: statistics [s] over the converged starts;
    - ``half_plane``: converged fraction for starts with X0 > goal X (``x_pos``) and
      X0 < goal X (``x_neg``), the sign of eq. 3's rho.
    """

    law: str
    grid: int
    thetas: tuple[float, ...]
    extent: float
    goal: Pose
    n: int
    dt: float
    control_dt: float | None
    t_max: float
    tol: float
    x_icr: float
    converged_fraction: float
    reached_3pct_fraction: float
    heading_flipped_fraction: float
    tau: Stats
    t_end: Stats
    half_plane: dict[str, float | None]
    per_heading: tuple[HeadingStats, ...]


def region_stats(region: Region) -> RegionStats:
    """The :class:`RegionStats` of a map."""
    r = region.result
    conv = r.converged
    eth = np.abs(wrap_angle(r.theta - region.goal.theta, _ARRAY))
    x0 = r.start[:, 0] - region.goal.x
    cg, tg = region.grid("converged"), region.grid("tau")
    per = tuple(
        HeadingStats(float(th), float(cg[j].mean()),
                     finite_or_none(np.median(tg[j][cg[j]])) if cg[j].any() else None)
        for j, th in enumerate(region.thetas)
    )
    half = {"x_pos": float(conv[x0 > 0].mean()) if np.any(x0 > 0) else None,
            "x_neg": float(conv[x0 < 0].mean()) if np.any(x0 < 0) else None}
    return RegionStats(
        law=region.law, grid=int(region.xs.size), thetas=tuple(float(t) for t in region.thetas),
        extent=float((region.xs[-1] - region.xs[0]) / 2.0), goal=region.goal, n=r.n, dt=r.dt,
        control_dt=r.control_dt, t_max=r.t_max, tol=r.tol, x_icr=region.params.x_icr,
        converged_fraction=r.converged_fraction,
        reached_3pct_fraction=float(np.mean(np.isfinite(r.tau))),
        heading_flipped_fraction=float(np.mean(eth > math.pi / 2)),
        tau=Stats.of(r.tau[conv]), t_end=Stats.of(r.t_end[conv]), half_plane=half,
        per_heading=per,
    )
