"""Figures of runs (Figures 8-25 of Ibrahim et al.): XY path, states, Sigma, commands.

Building blocks draw into given axes:

- :func:`plot_xy`: the XY path ("phase plane"), start and end marked, equal axes;
- :func:`plot_waypoints`: way-points with an arrow for each heading, numbered;
- :func:`plot_states`: X [m], Y [m], theta [rad] over time on three stacked axes;
- :func:`plot_sigma`: Sigma(t) on a log axis;
- :func:`plot_commands`: v [m/s] and w [rad/s] over time.

Whole figures:

- :func:`figure_run`: one run, optionally against a reference run on the same axes
  (simulation vs experiment, as the paper plots them);
- :func:`figure_compare`: several laws on one mission;
- :func:`figure_cases`: one XY panel per case, every law of a case on its panel.

Run-like objects are anything with attributes (or mapping keys) ``t, x, y, theta`` and
optionally ``sigma, v, w``: :class:`ssmr_control.core.sim.Trajectory`, a dict, a bag export.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.gridspec import SubplotSpec
import numpy as np

from ssmr_control.plotting.canvas import (
    COLORS,
    _arr,
    _get,
    _pose_tuple,
    _series_style,
    _span,
    figure,
    save,
    subplots,
)

__all__ = [
    "plot_xy",
    "plot_waypoints",
    "plot_states",
    "plot_sigma",
    "plot_commands",
    "figure_run",
    "figure_compare",
    "figure_cases",
]

_STATE_LABELS = ("X [m]", "Y [m]", r"$\theta$ [rad]")


def plot_waypoints(
    ax: Axes, waypoints: Iterable[Any], *, arrow_len: float | None = None, numbers: bool = True
) -> None:
    """Way-points as numbered squares, each with a heading arrow ``arrow_len`` [m] long."""
    wps = [_pose_tuple(w) for w in waypoints]
    if not wps:
        return
    wx, wy, wth = (np.array(c) for c in zip(*wps))
    if arrow_len is None:
        arrow_len = 0.08 * _span(wx, wy) if len(wps) > 1 else 0.25
    ax.quiver(
        wx, wy, np.cos(wth) * arrow_len, np.sin(wth) * arrow_len, angles="xy",
        scale_units="xy", scale=1.0, color="0.25", width=0.004, zorder=4,
    )
    ax.plot(wx, wy, "s", ms=6, mfc="none", mec="0.15", mew=1.2, zorder=5, label="way-points")
    if numbers and len(wps) > 1:
        for i, (x, y, _) in enumerate(wps, start=1):
            ax.annotate(
                str(i), (x, y), xytext=(4, 4), textcoords="offset points", fontsize=7, color="0.3"
            )


def plot_xy(
    ax: Axes,
    x: Any,
    y: Any,
    theta: Any = None,
    *,
    label: str | None = None,
    color: str | None = None,
    style: str = "-",
    waypoints: Iterable[Any] = (),
    mark_ends: bool = True,
    heading_arrows: bool = True,
    lw: float = 1.6,
) -> None:
    """The XY path of the COG (paper Figures 9, 11, ..., 18, 20, 22), equal axes.

    The start is a circle, the end a cross; with ``theta`` given, arrows at start and end
    show the heading.
    """
    x = _arr(x)
    y = _arr(y)
    (line,) = ax.plot(x, y, style, color=color, lw=lw, label=label, zorder=3)
    col = line.get_color()
    if mark_ends and x.size:
        ax.plot(x[0], y[0], "o", color=col, ms=6, mfc="white", mew=1.5, zorder=6)
        ax.plot(x[-1], y[-1], "X", color=col, ms=7, zorder=6)
        if theta is not None and heading_arrows:
            th = _arr(theta)
            size = 0.06 * _span(x, y)
            for i in (0, -1):
                ax.annotate(
                    "", xy=(x[i] + size * math.cos(th[i]), y[i] + size * math.sin(th[i])),
                    xytext=(x[i], y[i]),
                    arrowprops=dict(arrowstyle="->", color=col, lw=1.3), zorder=6,
                )
    plot_waypoints(ax, waypoints)
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)


def plot_states(
    axes: Sequence[Axes],
    t: Any,
    x: Any,
    y: Any,
    theta: Any,
    *,
    label: str | None = None,
    color: str | None = None,
    style: str = "-",
    goal: Any = None,
    lw: float = 1.4,
) -> None:
    """X [m], Y [m] and theta [rad] over time on three stacked axes (paper Figures 8, 10, ...).

    ``goal`` (a pose) draws thin horizontal lines at the target values.
    """
    t = _arr(t)
    for ax, data, ylabel in zip(axes, (x, y, theta), _STATE_LABELS):
        ax.plot(t, _arr(data), style, color=color, lw=lw, label=label)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    if goal is not None:
        for ax, g in zip(axes, _pose_tuple(goal)):
            ax.axhline(g, color="0.5", lw=0.8, ls=":")
    axes[-1].set_xlabel("t [s]")


def plot_sigma(
    ax: Axes,
    t: Any,
    sigma: Any,
    *,
    label: str | None = None,
    color: str | None = None,
    style: str = "-",
    tolerance: float | None = None,
    lw: float = 1.4,
) -> None:
    """Sigma(t) on a log axis; ``tolerance`` draws the stopping threshold."""
    t = _arr(t)
    s = _arr(sigma)
    s = np.where(s > 0.0, s, np.nan)
    ax.semilogy(t, s, style, color=color, lw=lw, label=label)
    if tolerance is not None:
        ax.axhline(tolerance, color="0.5", lw=0.8, ls=":")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"$\Sigma$ [-]")
    ax.grid(True, which="both", alpha=0.3)


def plot_commands(
    axes: Sequence[Axes],
    t: Any,
    v: Any,
    w: Any,
    *,
    label: str | None = None,
    color: str | None = None,
    style: str = "-",
    v_max: float | None = None,
    w_max: float | None = None,
) -> None:
    """Commands over time: v [m/s] on ``axes[0]``, w [rad/s] on ``axes[1]``, with limits dotted."""
    t = _arr(t)
    for ax, data, ylabel, lim in zip(axes, (v, w), ("v [m/s]", r"$\omega$ [rad/s]"),
                                     (v_max, w_max)):
        ax.plot(t, _arr(data), style, color=color, lw=1.2, label=label, drawstyle="steps-post")
        if lim is not None:
            for s in (-1, 1):
                ax.axhline(s * lim, color="0.5", lw=0.8, ls=":")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [s]")


def figure_run(
    path: str | Path,
    t: Any,
    x: Any,
    y: Any,
    theta: Any,
    *,
    waypoints: Iterable[Any] = (),
    v: Any = None,
    w: Any = None,
    sigma: Any = None,
    reference: Mapping[str, Any] | None = None,
    title: str = "",
    labels: tuple[str, str] = ("run", "reference"),
    tolerance: float | None = None,
    v_max: float | None = None,
    w_max: float | None = None,
) -> Path:
    """One run as the paper draws it: XY path beside X, Y, theta over time.

    A second row holds Sigma(t) (log) if ``sigma`` is given and v, w over time if both
    are. ``reference`` (keys ``t, x, y, theta``, optionally ``sigma``, ``v``, ``w``) is a
    second run drawn dashed on the same axes, e.g. simulation against experiment.

    Returns the written path.
    """
    wps = [_pose_tuple(p) for p in waypoints]
    has_cmd = v is not None and w is not None
    has_sigma = sigma is not None
    second_row = has_cmd or has_sigma
    fig = figure(figsize=(12.0, 8.0 if second_row else 5.2))
    outer = fig.add_gridspec(2 if second_row else 1, 2,
                             height_ratios=[1.6, 1.0] if second_row else None,
                             width_ratios=[1.1, 1.0])
    ax_xy = fig.add_subplot(outer[0, 0])
    right = outer[0, 1].subgridspec(3, 1, hspace=0.08)
    ax_s = [fig.add_subplot(right[i]) for i in range(3)]
    for a in ax_s[:-1]:
        a.sharex(ax_s[-1])
        a.tick_params(labelbottom=False)
    c_run, c_ref = COLORS[0], COLORS[1]
    goal = wps[-1] if wps else None
    plot_xy(ax_xy, x, y, theta, label=labels[0], color=c_run, waypoints=wps)
    plot_states(ax_s, t, x, y, theta, label=labels[0], color=c_run, goal=goal)
    if reference is not None:
        rt, rx, ry, rth = (_get(reference, k) for k in ("t", "x", "y", "theta"))
        plot_xy(ax_xy, rx, ry, rth, label=labels[1], color=c_ref, style="--")
        plot_states(ax_s, rt, rx, ry, rth, label=labels[1], color=c_ref, style="--")
    ax_xy.legend(loc="best", fontsize=8)
    if reference is not None:
        ax_s[0].legend(loc="best", fontsize=8)
    ax_xy.set_title("XY path")
    ax_s[0].set_title("states over time")
    if second_row:
        bottom = outer[1, :].subgridspec(1, int(has_sigma) + int(has_cmd), wspace=0.25)
        if has_sigma:
            _sigma_panel(fig.add_subplot(bottom[0, 0]), t, sigma, reference, labels, tolerance)
        if has_cmd:
            _command_panels(fig, bottom[0, int(has_sigma)], t, v, w, reference, labels,
                            v_max, w_max)
    if title:
        fig.suptitle(title, fontsize=12)
    return save(fig, path, tight_layout=True)


def _sigma_panel(ax: Axes, t: Any, sigma: Any, reference: Mapping[str, Any] | None,
                 labels: tuple[str, str], tolerance: float | None) -> None:
    """:func:`figure_run`'s Sigma(t), the reference's dashed if it has one."""
    plot_sigma(ax, t, sigma, label=labels[0], color=COLORS[0], tolerance=tolerance)
    if reference is not None and _get(reference, "sigma") is not None:
        plot_sigma(ax, _get(reference, "t"), _get(reference, "sigma"),
                   label=labels[1], color=COLORS[1], style="--")
        ax.legend(fontsize=8)
    ax.set_title(r"error norm $\Sigma$")


def _command_panels(fig: Figure, cell: SubplotSpec, t: Any, v: Any, w: Any,
                    reference: Mapping[str, Any] | None, labels: tuple[str, str],
                    v_max: float | None, w_max: float | None) -> None:
    """:func:`figure_run`'s v and w over time in ``cell``, the reference's dashed if it has
    both.
    """
    cmd = cell.subgridspec(2, 1, hspace=0.08)
    ax_c = [fig.add_subplot(cmd[i]) for i in range(2)]
    ax_c[0].sharex(ax_c[1])
    ax_c[0].tick_params(labelbottom=False)
    plot_commands(ax_c, t, v, w, label=labels[0], color=COLORS[0], v_max=v_max, w_max=w_max)
    ref_has_cmd = (reference is not None and _get(reference, "v") is not None
                   and _get(reference, "w") is not None)
    if ref_has_cmd:
        plot_commands(ax_c, _get(reference, "t"), _get(reference, "v"),
                      _get(reference, "w"), label=labels[1], color=COLORS[1], style="--")
    ax_c[0].set_title("commands")


def figure_compare(
    path: str | Path,
    runs: Mapping[str, Any],
    waypoints: Iterable[Any] = (),
    title: str = "",
    *,
    tolerance: float | None = None,
) -> Path:
    """Several runs (e.g. one per law) on one mission: XY paths, theta(t) and Sigma(t).

    ``runs`` maps a label to a run-like object (``t, x, y, theta`` and optionally ``sigma``).
    """
    wps = [_pose_tuple(p) for p in waypoints]
    has_sigma = all(_get(r, "sigma") is not None for r in runs.values()) and bool(runs)
    fig = figure(figsize=(12.0, 5.6))
    gs = fig.add_gridspec(1, 2, width_ratios=[1.15, 1.0])
    ax_xy = fig.add_subplot(gs[0, 0])
    right = gs[0, 1].subgridspec(2 if has_sigma else 1, 1, hspace=0.1)
    ax_th = fig.add_subplot(right[0])
    ax_sig = fig.add_subplot(right[1], sharex=ax_th) if has_sigma else None
    for i, (name, run) in enumerate(runs.items()):
        col, style, lw = _series_style(i)
        t, x, y, th = (_get(run, k) for k in ("t", "x", "y", "theta"))
        plot_xy(ax_xy, x, y, th, label=name, color=col, style=style, heading_arrows=False, lw=lw)
        ax_th.plot(_arr(t), _arr(th), style, color=col, lw=lw, label=name)
        if ax_sig is not None:
            plot_sigma(ax_sig, t, _get(run, "sigma"), label=name, color=col, style=style,
                       tolerance=tolerance if i == 0 else None, lw=lw)
    plot_waypoints(ax_xy, wps)
    ax_xy.set_title("XY path")
    ax_xy.legend(loc="best", fontsize=8)
    if wps:
        ax_th.axhline(wps[-1][2], color="0.5", lw=0.8, ls=":")
    ax_th.set_ylabel(r"$\theta$ [rad]")
    ax_th.grid(True, alpha=0.3)
    ax_th.set_title("heading and error norm" if has_sigma else "heading")
    if ax_sig is not None:
        ax_th.tick_params(labelbottom=False)
    else:
        ax_th.set_xlabel("t [s]")
    if title:
        fig.suptitle(title, fontsize=12)
    return save(fig, path, tight_layout=True)


def figure_cases(
    path: str | Path,
    cases: Sequence[tuple[str, Mapping[str, Any], Iterable[Any]]],
    *,
    title: str = "",
    ncol: int = 3,
) -> Path:
    """One XY panel per case, every run of a case on its panel (e.g. all laws on Table 2).

    ``cases`` is a sequence of ``(panel title, {label: run-like}, way-points)``. The legend
    is drawn once, in the first panel.
    """
    m = len(cases)
    ncol = max(1, min(ncol, m))
    nrow = int(math.ceil(m / ncol)) if m else 1
    fig, axs = subplots(nrow, ncol, figsize=(4.3 * ncol, 3.9 * nrow), squeeze=False)
    for k in range(nrow * ncol):
        ax = axs[k // ncol][k % ncol]
        if k >= m:
            ax.set_visible(False)
            continue
        name, runs, wps = cases[k]
        for i, (label, run) in enumerate(runs.items()):
            col, style, lw = _series_style(i)
            plot_xy(ax, _get(run, "x"), _get(run, "y"), _get(run, "theta"), label=label,
                    color=col, style=style, heading_arrows=False, lw=lw)
        plot_waypoints(ax, wps)
        ax.set_title(name, fontsize=10)
        if k == 0:
            ax.legend(fontsize=7, loc="best")
    if title:
        fig.suptitle(title, fontsize=12)
    return save(fig, path, tight_layout=True)
