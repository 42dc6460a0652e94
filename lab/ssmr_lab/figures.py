"""The lab's figures of studies, drawn from tables of numbers rather than runs: the stability
map over start poses, grouped bars, a table as a heat map, line plots. They draw on the
runtime's canvas (:mod:`ssmr_control.plotting.canvas`: Agg, no pyplot, the colours).

- :func:`figure_region`: stability maps over start poses (converged or not, and tau);
- :func:`figure_bars`: one bar per series (e.g. a law) for each group (e.g. a Table 2 case);
- :func:`figure_heatmap`: a table as a colour map with every cell annotated;
- :func:`figure_lines`, :func:`figure_panels`: ``label: (x, y)`` curves on one axis, or
  panels of them side by side.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping, Sequence

from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap
from matplotlib.image import AxesImage
import numpy as np

from ssmr_control.plotting.canvas import COLORS, _arr, _pose_tuple, save, subplots

__all__ = ["figure_region", "figure_bars", "figure_heatmap", "figure_lines", "figure_panels"]


def figure_region(
    path: str | Path,
    xs: Any,
    ys: Any,
    thetas: Any,
    converged: Any,
    tau: Any,
    *,
    title: str = "",
    goal: Any = (0.0, 0.0, 0.0),
    tau_max: float | None = None,
) -> Path:
    """Stability map over start poses: one panel per start heading.

    Args:
        xs, ys: grid coordinates of the start positions [m], lengths ``nx``, ``ny``.
        thetas: the start headings [rad], length ``m``.
        converged: booleans, shape ``(m, ny, nx)``: Sigma < tol before t_max.
        tau: tau [s] per start pose, same shape, nan where never reached.
        goal: the target pose, drawn as an arrow in every panel.
        tau_max: top of the colour scale [s]; default the largest finite tau.

    Converged starts are coloured by tau. Starts that did not converge are grey when Sigma
    still fell to 3 % of Sigma_i (tau exists: e.g. the position converged but the heading
    froze) and red otherwise. The panel title gives the heading and the converged fraction.
    """
    xs = _arr(xs)
    ys = _arr(ys)
    th = _arr(thetas)
    conv = np.asarray(converged, bool).reshape(th.size, ys.size, xs.size)
    tu = np.asarray(tau, float).reshape(conv.shape)
    m = th.size
    ncol = min(4, m)
    nrow = int(math.ceil(m / ncol))
    fig, axs = subplots(nrow, ncol, figsize=(3.3 * ncol + 1.2, 3.2 * nrow + 0.6),
                            squeeze=False,
                            sharex=True, sharey=True)
    finite = tu[np.isfinite(tu) & conv]
    vmax = tau_max if tau_max is not None else (float(finite.max()) if finite.size else 1.0)
    dx = (xs[1] - xs[0]) / 2 if xs.size > 1 else 0.5
    dy = (ys[1] - ys[0]) / 2 if ys.size > 1 else 0.5
    extent = (xs[0] - dx, xs[-1] + dx, ys[0] - dy, ys[-1] + dy)
    img = None
    for k in range(nrow * ncol):
        ax = axs[k // ncol][k % ncol]
        if k >= m:
            ax.set_visible(False)
            continue
        img = _region_panel(ax, conv[k], tu[k], extent, vmax, goal)
        frac = float(conv[k].mean()) if conv[k].size else math.nan
        ax.set_title(rf"$\theta_0$ = {th[k]:+.2f} rad: {100 * frac:.0f} % conv.", fontsize=9)
        if k % ncol == 0:
            ax.set_ylabel("Y$_0$ [m]")
        if k // ncol == nrow - 1:
            ax.set_xlabel("X$_0$ [m]")
    if img is not None:
        cb = fig.colorbar(img, ax=axs.ravel().tolist(), shrink=0.85, pad=0.02)
        cb.set_label(r"$\tau$ [s] of converged starts")
    fig.text(0.5, 0.005,
             "red: never reached 3 % of $\\Sigma_i$;  grey: reached 3 % but not the tolerance",
             ha="center", fontsize=9)
    total = float(conv.mean()) if conv.size else math.nan
    fig.suptitle((title + "  " if title else "") + f"converged: {100 * total:.1f} % of "
                                                   f"{conv.size} starts",
                 fontsize=11)
    return save(fig, path)


def _region_panel(ax: Axes, conv: np.ndarray, tau: np.ndarray,
                  extent: tuple[float, float, float, float], vmax: float, goal: Any
                  ) -> AxesImage:
    """One heading's map in :func:`figure_region`: tau of the converged starts, grey and red
    over the others, the goal's arrow; returns the tau image (for the colour bar).
    """
    shown = np.where(conv & np.isfinite(tau), tau, np.nan)
    img = ax.imshow(shown, origin="lower", extent=extent, cmap="viridis", vmin=0.0, vmax=vmax,
                    interpolation="nearest", aspect="equal")
    partial = ~conv & np.isfinite(tau)
    fail = np.where(partial, 0.0, np.where(~conv, 1.0, np.nan))
    ax.imshow(fail, origin="lower", extent=extent, cmap=ListedColormap(["#B0B0B0", "#D55E00"]),
              vmin=0, vmax=1, interpolation="nearest", aspect="equal")
    gx, gy, gth = _pose_tuple(goal)
    arrow = 0.08 * (extent[1] - extent[0])
    ax.annotate("", xy=(gx + arrow * math.cos(gth), gy + arrow * math.sin(gth)),
                xytext=(gx, gy),
                arrowprops=dict(arrowstyle="->", color="white", lw=1.5))
    ax.plot(gx, gy, "o", color="white", ms=4)
    return img


def figure_bars(
    path: str | Path,
    groups: Sequence[str],
    series: Mapping[str, Sequence[float]],
    *,
    ylabel: str,
    title: str = "",
    log: bool = False,
    hline: float | None = None,
) -> Path:
    """Grouped bar chart: for each group (e.g. a Table 2 case), one bar per series (e.g. a law).

    Non-finite values are drawn as a hatched stub at the bottom and marked "n/a".
    """
    n = len(series)
    width = 0.8 / max(n, 1)
    xs = np.arange(len(groups))
    fig, ax = subplots(figsize=(max(6.0, 1.3 * len(groups) + 2), 4.0))
    for i, (name, vals) in enumerate(series.items()):
        vals_a = np.asarray(vals, float)
        pos = xs - 0.4 + width * (i + 0.5)
        ok = np.isfinite(vals_a)
        ax.bar(pos[ok], vals_a[ok], width, color=COLORS[i % len(COLORS)], label=name)
        for p in pos[~ok]:
            ax.text(p, 0.02, "n/a", transform=ax.get_xaxis_transform(), ha="center", fontsize=7,
                    rotation=90, color=COLORS[i % len(COLORS)])
    if hline is not None:
        ax.axhline(hline, color="0.3", lw=0.9, ls="--")
    if log:
        ax.set_yscale("log")
    ax.set_xticks(xs, groups)
    ax.set_ylabel(ylabel)
    ax.grid(True, axis="y", which="both", alpha=0.3)
    ax.legend(fontsize=8, ncol=min(n, 4))
    if title:
        ax.set_title(title)
    return save(fig, path, tight_layout=True)


def figure_heatmap(
    path: str | Path,
    rows: Sequence[str],
    cols: Sequence[str],
    values: Any,
    *,
    title: str = "",
    cbar_label: str = "",
    log: bool = True,
    fmt: str = "{:.1e}",
    good_below: float | None = None,
) -> Path:
    """A table as a colour map with every cell annotated (e.g. Sigma_ss per variant and case).

    ``values`` has shape ``(len(rows), len(cols))``; nan cells are blank and marked "n/a".
    With ``good_below``, cells under it get a bold annotation.
    """
    v = np.asarray(values, float).reshape(len(rows), len(cols))
    shown = np.log10(np.where(v > 0, v, np.nan)) if log else v
    fig, ax = subplots(figsize=(1.45 * len(cols) + 3.6, 0.42 * len(rows) + 1.6))
    img = ax.imshow(shown, cmap="magma_r", aspect="auto")
    for i in range(len(rows)):
        for j in range(len(cols)):
            x = v[i, j]
            text = "n/a" if not np.isfinite(x) else fmt.format(x)
            bold = good_below is not None and np.isfinite(x) and x < good_below
            finite = shown[np.isfinite(shown)]
            mid = float(np.nanmean(finite)) if finite.size else 0.0
            dark = np.isfinite(shown[i, j]) and shown[i, j] > mid
            ax.text(j, i, text, ha="center", va="center", fontsize=8,
                    color="white" if dark else "black", fontweight="bold" if bold else "normal")
    ax.set_xticks(range(len(cols)), cols)
    ax.set_yticks(range(len(rows)), rows)
    ax.tick_params(length=0)
    cb = fig.colorbar(img, ax=ax, pad=0.02)
    cb.set_label(("log$_{10}$ " if log else "") + cbar_label)
    if title:
        ax.set_title(title, fontsize=11)
    return save(fig, path, tight_layout=True)


def _line_panel(ax: Axes, spec: Mapping[str, Any]) -> None:
    for i, (label, (x, y)) in enumerate(spec["series"].items()):
        ax.plot(_arr(x), _arr(y), "o-" if spec.get("markers") else "-", ms=4, lw=1.4, label=label,
                color=COLORS[i % len(COLORS)])
    for value, label in spec.get("hlines", ()):
        ax.axhline(value, color="0.4", lw=0.9, ls="--")
        ax.annotate(label, (1.0, value), xycoords=("axes fraction", "data"), xytext=(-4, 3),
                    textcoords="offset points", ha="right", fontsize=8, color="0.3")
    if spec.get("logx"):
        ax.set_xscale("log")
    if spec.get("logy"):
        ax.set_yscale("log")
    if spec.get("invert_x"):
        ax.invert_xaxis()
    if spec.get("ylim") is not None:
        ax.set_ylim(*spec["ylim"])
    ax.set_xlabel(spec.get("xlabel", ""))
    ax.set_ylabel(spec.get("ylabel", ""))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    if spec.get("title"):
        ax.set_title(spec["title"], fontsize=10)


def figure_panels(path: str | Path, panels: Sequence[Mapping[str, Any]], *,
                  title: str = "") -> Path:
    """Line panels side by side. Each panel is a mapping with ``series`` (``label: (x, y)``) and
    optional ``xlabel, ylabel, title, logx, logy, markers, invert_x, ylim, hlines``
    (``[(value, label)]``).
    """
    n = max(1, len(panels))
    fig, axs = subplots(1, n, figsize=(6.2 * n, 4.4), squeeze=False)
    for ax, spec in zip(axs[0], panels):
        _line_panel(ax, spec)
    if title:
        fig.suptitle(title, fontsize=11)
    return save(fig, path, tight_layout=True)


def figure_lines(
    path: str | Path,
    series: Mapping[str, tuple[Any, Any]],
    *,
    xlabel: str,
    ylabel: str,
    title: str = "",
    logx: bool = False,
    logy: bool = False,
    markers: bool = False,
    invert_x: bool = False,
    hlines: Sequence[tuple[float, str]] = (),
    ylim: tuple[float, float] | None = None,
) -> Path:
    """Several ``label: (x, y)`` curves on one axis, optional log scales and reference lines."""
    fig, ax = subplots(figsize=(7.5, 4.4))
    _line_panel(ax, dict(series=series, xlabel=xlabel, ylabel=ylabel, title=title, logx=logx,
                         logy=logy, markers=markers, invert_x=invert_x, hlines=hlines,
                         ylim=ylim))
    return save(fig, path, tight_layout=True)
