"""What a run swept: coverage, overlap, the missed area and the path inside keep-outs.

**The sensor** is a segment of width ``W`` [m] centred on the robot's reference point, across
its heading (a mine detector's bar, a mower's deck). A point of the ground is *swept* each
time the bar passes over it: the point's coordinate along the robot's heading changes sign
between two pose samples while its lateral coordinate, interpolated there, is within
``W/2``. The ground is a grid of cells of side ``resolution`` (default ``W/30``), each
represented by its centre; the area to cover is the cells whose centre is in the field and in
no keep-out.

**Passes and turns.** Between two samples the bar moves as a whole when the robot's turning
radius ``|ds| / |dtheta|`` is at least ``W/2``: every point of the bar moves forward and a
point it crosses is crossed once. When the radius is smaller (a turn on the spot: the centre
of rotation lies on the bar) the two halves of the bar sweep in opposite directions over the
disc around the robot; that is the sweep of the turn itself, which a skid-steer robot cannot
avoid, and it says nothing about how well the lanes were laid.

- ``coverage``: the fraction of the area swept at least once, by passes or turns [-];
- ``overlap``: the fraction of the area swept by two or more *passes* [-] (a crossing during
  a turn on the spot covers, but does not count towards the overlap: a turn at a lane end
  re-sweeps the disc around the robot however the lanes are laid);
- ``missed_area_m2``: the area never swept [m²];
- ``keep_out_path_m``: the length of the robot's path inside any keep-out [m].

numpy and shapely; no ROS, no files.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any

import numpy as np
import shapely
from shapely.geometry import LineString

from ssmr_control.coverage import SWEEP_KEYS
from ssmr_control.coverage.field import Field

__all__ = ["Sweep", "SweepSpec", "sweep_metrics", "keep_out_path", "SWEEP_KEYS",
           "CELLS_PER_SWATH", "MAX_CELLS"]

#: Default grid: this many cells across the swath.
CELLS_PER_SWATH = 30
#: At most this many cells (the resolution is made coarser for a larger field).
MAX_CELLS = 4_000_000


@dataclass(frozen=True)
class SweepSpec:
    """What to measure a run's sweep against.

    Attributes:
        field: the field (its boundary and keep-outs).
        swath: the sensor's width W [m].
        resolution: grid cell side [m]; None: ``swath / CELLS_PER_SWATH``.
    """

    field: Field
    swath: float
    resolution: float | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.swath) and self.swath > 0.0):
            raise ValueError(f"swath must be a finite number > 0 [m], got {self.swath!r}")


@dataclass(frozen=True)
class Sweep:
    """The swept area of one run, on a grid over the field's bounding box.

    Attributes:
        coverage: fraction of the area to cover swept at least once [-].
        overlap: fraction swept by two or more passes (turns on the spot excluded) [-].
        missed_area_m2: area never swept [m²].
        keep_out_path_m: path length inside the keep-outs [m].
        area_m2: the area to cover (cells in the field and in no keep-out) [m²].
        swath: sensor width [m].
        resolution: cell side [m].
        x0, y0: centre of cell ``[0, 0]`` [m]; cell ``[i, j]`` is at ``(x0 + j res, y0 + i res)``.
        target: cells to cover (bool, rows along y).
        swept: how many times each cell was swept, passes and turns [-].
        passes: how many times each cell was swept by a pass [-].
    """

    coverage: float
    overlap: float
    missed_area_m2: float
    keep_out_path_m: float
    area_m2: float
    swath: float
    resolution: float
    x0: float
    y0: float
    target: np.ndarray
    swept: np.ndarray
    passes: np.ndarray

    def as_dict(self) -> dict[str, float]:
        """The :data:`SWEEP_KEYS` values."""
        return {k: float(getattr(self, k)) for k in SWEEP_KEYS}

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(x_left, x_right, y_bottom, y_top)`` of the grid's outer edges [m] (for imshow)."""
        h = 0.5 * self.resolution
        ny, nx = self.target.shape
        return (self.x0 - h, self.x0 + (nx - 1) * self.resolution + h,
                self.y0 - h, self.y0 + (ny - 1) * self.resolution + h)


def _grid(fld: Field, swath: float, resolution: float | None) -> tuple[float, np.ndarray,
                                                                      np.ndarray]:
    x0, y0, x1, y1 = fld.outer.bounds
    res = float(resolution) if resolution is not None else swath / CELLS_PER_SWATH
    if not (math.isfinite(res) and res > 0.0):
        raise ValueError(f"resolution must be > 0, got {resolution!r}")
    cells = ((x1 - x0) / res + 1) * ((y1 - y0) / res + 1)
    if cells > MAX_CELLS:
        res *= math.sqrt(cells / MAX_CELLS)
    xs = np.arange(x0 + 0.5 * res, x1, res)
    ys = np.arange(y0 + 0.5 * res, y1, res)
    return res, xs, ys


def keep_out_path(x: Any, y: Any, fld: Field) -> float:
    """Length of the polyline ``(x, y)`` [m] inside the field's keep-outs [m]."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y)
    if not fld.keep_out or np.count_nonzero(ok) < 2:
        return 0.0
    path = LineString(np.column_stack([x[ok], y[ok]]))
    return float(path.intersection(fld.obstacles).length)


def sweep_metrics(x: Any, y: Any, theta: Any, fld: Field, swath: float, *,
                  resolution: float | None = None) -> Sweep:
    """Coverage, overlap, missed area and keep-out path of the pose samples ``(x, y, theta)``
    [m, m, rad] (one per odometry or ground-truth message, in time order) with a sensor of
    width ``swath`` [m] (see the module docstring). Non-finite samples are skipped.
    """
    if not (math.isfinite(swath) and swath > 0.0):
        raise ValueError(f"swath must be a finite number > 0, got {swath!r}")
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    th = np.asarray(theta, float)
    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(th)
    x, y, th = x[ok], y[ok], th[ok]
    res, xs, ys = _grid(fld, swath, resolution)
    gx, gy = np.meshgrid(xs, ys)
    target = np.asarray(shapely.contains_xy(fld.region, gx, gy), bool)
    swept = np.zeros(target.shape, np.int32)
    passes = np.zeros(target.shape, np.int32)
    half = 0.5 * swath
    c, s = np.cos(th), np.sin(th)
    # the bar's two ends at every sample
    ex = np.stack([x - half * s, x + half * s])
    ey = np.stack([y + half * c, y - half * c])
    nx, ny = len(xs), len(ys)
    for k in range(len(x) - 1):
        lo_x = min(ex[0, k], ex[1, k], ex[0, k + 1], ex[1, k + 1])
        hi_x = max(ex[0, k], ex[1, k], ex[0, k + 1], ex[1, k + 1])
        lo_y = min(ey[0, k], ey[1, k], ey[0, k + 1], ey[1, k + 1])
        hi_y = max(ey[0, k], ey[1, k], ey[0, k + 1], ey[1, k + 1])
        j0 = max(int(math.floor((lo_x - xs[0]) / res)), 0) if nx else 0
        j1 = min(int(math.ceil((hi_x - xs[0]) / res)) + 1, nx)
        i0 = max(int(math.floor((lo_y - ys[0]) / res)), 0) if ny else 0
        i1 = min(int(math.ceil((hi_y - ys[0]) / res)) + 1, ny)
        if j1 <= j0 or i1 <= i0:
            continue
        px = xs[j0:j1][None, :]
        py = ys[i0:i1][:, None]
        dx0, dy0 = px - x[k], py - y[k]
        dx1, dy1 = px - x[k + 1], py - y[k + 1]
        a0 = dx0 * c[k] + dy0 * s[k]              # along the heading, at sample k
        a1 = dx1 * c[k + 1] + dy1 * s[k + 1]
        crossed = (a0 >= 0.0) != (a1 >= 0.0)
        if not crossed.any():
            continue
        b0 = -dx0 * s[k] + dy0 * c[k]             # across the heading
        b1 = -dx1 * s[k + 1] + dy1 * c[k + 1]
        with np.errstate(invalid="ignore", divide="ignore"):
            f = a0 / (a0 - a1)
        b = b0 + f * (b1 - b0)
        hit = crossed & (np.abs(b) <= half)
        swept[i0:i1, j0:j1] += hit
        ds = math.hypot(x[k + 1] - x[k], y[k + 1] - y[k])
        dth = abs(math.remainder(th[k + 1] - th[k], 2.0 * math.pi))
        if ds >= half * dth:                      # the bar moves as a whole: a pass
            passes[i0:i1, j0:j1] += hit
    cell = res * res
    n_target = int(np.count_nonzero(target))
    area = n_target * cell
    covered = int(np.count_nonzero(target & (swept > 0)))
    twice = int(np.count_nonzero(target & (passes > 1)))
    return Sweep(
        coverage=covered / n_target if n_target else math.nan,
        overlap=twice / n_target if n_target else math.nan,
        missed_area_m2=(n_target - covered) * cell,
        keep_out_path_m=keep_out_path(x, y, fld),
        area_m2=area, swath=float(swath), resolution=res,
        x0=float(xs[0]) if nx else 0.0, y0=float(ys[0]) if ny else 0.0,
        target=target, swept=swept, passes=passes,
    )
