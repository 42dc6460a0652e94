"""Figures of coverage: the planned sweep of a field (:func:`figure_plan`) and the area a run
swept (:func:`figure_coverage`), over the field's boundary and keep-outs.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap
import numpy as np

from ssmr_control.plotting.canvas import COLORS, _arr, save, subplots

__all__ = ["figure_coverage", "figure_plan"]


def _field_outline(ax: Axes, fld: Any) -> None:
    """A field's boundary (black) and keep-outs (grey, hatched), from its vertex lists."""
    from matplotlib.patches import Polygon as PolygonPatch

    ax.add_patch(PolygonPatch(np.asarray(fld.boundary), closed=True, fill=False, ec="k",
                              lw=1.4, zorder=5))
    for i, k in enumerate(fld.keep_out):
        ax.add_patch(PolygonPatch(np.asarray(k), closed=True, fc="0.55", ec="k", lw=1.0,
                                  hatch="xx", alpha=0.9, zorder=5,
                                  label="keep-out" if i == 0 else None))


def _equal_box(ax: Axes, fld: Any, pad: float) -> None:
    xy = np.asarray(fld.boundary, float)
    ax.set_xlim(xy[:, 0].min() - pad, xy[:, 0].max() + pad)
    ax.set_ylim(xy[:, 1].min() - pad, xy[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")


def figure_coverage(path: str | Path, sweep: Any, fld: Any, x: Any, y: Any, *,
                    title: str = "") -> Path:
    """The area a run swept (:class:`~ssmr_control.coverage.sweep.Sweep`): each cell of the
    field missed (red), swept once (green) or by two or more passes (blue), the keep-outs
    hatched, the path of the robot over it; the numbers in the legend.
    """
    from matplotlib.patches import Patch

    target = np.asarray(sweep.target, bool)
    cls = np.zeros(target.shape, np.int8)
    cls[target] = 1
    cls[target & (sweep.swept > 0)] = 2
    cls[target & (sweep.passes > 1)] = 3
    cmap = ListedColormap(["white", "#D55E00", "#B8E2C8", "#3C8DC4"])
    fxy = np.asarray(fld.boundary, float)
    span = float(max(np.ptp(fxy[:, 0]), np.ptp(fxy[:, 1]), 1e-3))
    aspect = float(np.ptp(fxy[:, 1]) / max(np.ptp(fxy[:, 0]), 1e-3))
    fig, ax = subplots(1, 1, figsize=(10.0, min(max(10.0 * aspect, 4.0), 10.0) + 1.2))
    ax.imshow(cls, origin="lower", extent=sweep.extent, cmap=cmap, vmin=0, vmax=3,
              interpolation="nearest", zorder=1)
    _field_outline(ax, fld)
    xs, ys = _arr(x), _arr(y)
    ax.plot(xs, ys, "-", color="0.15", lw=0.6, alpha=0.8, zorder=6, label="path")
    if xs.size:
        ax.plot(xs[0], ys[0], "o", color="k", mfc="white", ms=7, zorder=7, label="start")
        ax.plot(xs[-1], ys[-1], "X", color="k", ms=8, zorder=7, label="end")
    handles = [
        Patch(fc="#B8E2C8", label=f"swept: coverage {100 * sweep.coverage:.2f} %"),
        Patch(fc="#3C8DC4", label=f"two or more passes: overlap {100 * sweep.overlap:.2f} %"),
        Patch(fc="#D55E00", label=f"missed: {sweep.missed_area_m2:.3f} m²"),
    ]
    h, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + h, loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=3,
              fontsize=8, frameon=False)
    _equal_box(ax, fld, 0.03 * span)
    ax.set_title(title or f"swept area, swath {sweep.swath:g} m; path in keep-outs "
                 f"{sweep.keep_out_path_m:.3f} m", fontsize=10)
    return save(fig, path, tight_layout=True)


def figure_plan(path: str | Path, plan: Any, *, title: str = "") -> Path:
    """A coverage plan (:class:`~ssmr_control.coverage.plan.CoveragePlan`): the field, the
    ideal sweep of the route (shaded), the contours and lanes, the route with its direction
    and the way-points.
    """
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as MplPath
    from shapely.geometry import LineString

    fld = plan.field
    fxy = np.asarray(fld.boundary, float)
    span = float(max(np.ptp(fxy[:, 0]), np.ptp(fxy[:, 1]), 1e-3))
    aspect = float(np.ptp(fxy[:, 1]) / max(np.ptp(fxy[:, 0]), 1e-3))
    fig, ax = subplots(1, 1, figsize=(10.0, min(max(10.0 * aspect, 4.0), 10.0) + 1.2))
    wps = plan.mission.waypoints
    line = LineString([(p.x, p.y) for p in (plan.mission.start_pose(), *wps)])
    swept = line.buffer(plan.swath / 2.0).intersection(fld.region)
    for poly in getattr(swept, "geoms", [swept]):
        if poly.is_empty or not hasattr(poly, "exterior"):
            continue
        rings = [np.asarray(poly.exterior.coords)] + [np.asarray(r.coords) for r in
                                                       poly.interiors]
        verts = np.concatenate(rings)
        codes = np.concatenate([[MplPath.MOVETO] + [MplPath.LINETO] * (len(r) - 2)
                                + [MplPath.CLOSEPOLY] for r in rings])
        ax.add_patch(PathPatch(MplPath(verts, codes), fc="#B8E2C8", ec="none", zorder=1))
    _field_outline(ax, fld)
    for i, ring in enumerate(plan.contours):
        r = np.asarray([*ring, ring[0]])
        ax.plot(r[:, 0], r[:, 1], ":", color="#009E73", lw=1.2, zorder=3,
                label="contours" if i == 0 else None)
    s0 = plan.mission.start_pose()
    rx, ry = np.asarray([(p.x, p.y) for p in (s0, *wps)]).T
    ax.plot(rx, ry, "-", color=COLORS[0], lw=0.9, zorder=4, label="route (way-points)")
    rx, ry = rx[1:], ry[1:]
    step = max(1, len(wps) // 60)
    ax.quiver(rx[::step], ry[::step], np.cos([p.theta for p in wps[::step]]),
              np.sin([p.theta for p in wps[::step]]), angles="xy", color=COLORS[1],
              width=0.003, scale=40, zorder=5, label="heading")
    ax.plot(s0.x, s0.y, "o", color="k", mfc="white", ms=7, zorder=7, label="start")
    ax.plot(rx[-1], ry[-1], "X", color="k", ms=8, zorder=7, label="goal")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=4, fontsize=8,
              frameon=False)
    _equal_box(ax, fld, 0.03 * span)
    ax.set_title(title or f"{fld.name}: {len(plan.contours)} contour(s), {len(plan.lanes)} "
                 f"lane(s), {len(wps)} way-points at swath {plan.swath:g} m; ideal sweep "
                 f"{100 * plan.planned_coverage:.2f} %", fontsize=10)
    return save(fig, path, tight_layout=True)
