"""Paper-style figures (Figures 8-25 of Ibrahim et al.): XY path, states, Sigma, commands.

matplotlib's Agg renderer, without pyplot: nothing here opens a window or changes the
backend (importing this module in a notebook leaves the notebook's own), every function
writes a PNG (or draws into axes you pass) and returns, and a figure is freed with its last
reference (:func:`figure`, :func:`subplots`).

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
- :func:`figure_region`: stability maps over start poses (converged or not, and tau).

Run-like objects are anything with attributes (or mapping keys) ``t, x, y, theta`` and
optionally ``sigma, v, w``: :class:`ssmr_control.core.sim.Trajectory`, a dict, a bag export.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Mapping, Sequence

import matplotlib
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
import numpy as np

if TYPE_CHECKING:  # a type only: plotting does not load the identification
    from ssmr_control.evaluation.identify import Identification

__all__ = [
    "DPI",
    "plot_xy",
    "plot_waypoints",
    "plot_states",
    "plot_sigma",
    "plot_commands",
    "figure_run",
    "figure_compare",
    "figure_region",
    "figure_bars",
    "figure_cases",
    "figure_heatmap",
    "figure_lines",
    "figure_panels",
    "figure_identification",
    "figure_slip",
    "figure_coverage",
    "figure_plan",
    "figure",
    "subplots",
    "save",
]

#: Resolution of the written PNGs [dots per inch].
DPI = 120
#: Colours of successive runs (colour-blind safe, Okabe-Ito).
COLORS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000")
_STATE_LABELS = ("X [m]", "Y [m]", r"$\theta$ [rad]")


def _get(run: Any, key: str) -> Any:
    """Field ``key`` of a run (an object with attributes or a mapping); None if absent."""
    if isinstance(run, Mapping):
        value = run.get(key)
    else:
        value = getattr(run, key, None)
    return None if value is None else value


def _arr(a: Any) -> np.ndarray:
    return np.asarray(a, dtype=float).ravel()


def _pose_tuple(w: Any) -> tuple[float, float, float]:
    if isinstance(w, Mapping):
        return float(w["x"]), float(w["y"]), float(w["theta"])
    x, y, th = w
    return float(x), float(y), float(th)


def _series_style(i: int) -> tuple[str, str, float]:
    """Colour, line style and width of the i-th run in a comparison.

    Earlier runs are drawn wider and later ones dashed, so runs that coincide (two laws
    driving the same path) stay visible.
    """
    styles = ("-", "-", "--", "-.", ":", "--", "-.")
    return COLORS[i % len(COLORS)], styles[i % len(styles)], max(1.0, 2.6 - 0.35 * i)


def figure(**kw: Any) -> Figure:
    """A new figure (``Figure`` keyword arguments) drawn by Agg and not registered with pyplot:
    no global state, nothing to close.
    """
    fig = Figure(**kw)
    FigureCanvasAgg(fig)
    return fig


def subplots(nrows: int = 1, ncols: int = 1, *, figsize: tuple[float, float] | None = None,
             **kw: Any) -> tuple[Figure, Any]:
    """:func:`figure` with a grid of axes: ``pyplot.subplots`` without pyplot."""
    fig = figure(figsize=figsize)
    return fig, fig.subplots(nrows, ncols, **kw)


def save(fig: Figure, path: str | Path, *,
         tight_layout: bool | tuple[float, float, float, float] = False, dpi: int = DPI) -> Path:
    """Write ``fig`` as a PNG at ``dpi`` (creating the folder), return the path.

    ``tight_layout``: lay the figure out with ``tight_layout`` (inside this ``(left, bottom,
    right, top)`` rectangle of the figure, if one is given) and write it as it is; else it is
    cropped to its contents (which costs one more full draw).
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    if tight_layout is not False:
        fig.tight_layout(rect=None if tight_layout is True else tight_layout)
        # tight_layout leaves a placeholder layout engine behind, and savefig then draws the
        # whole figure once more (without rendering) before it writes it: drop it, the
        # layout is done (the same pixels, about a quarter less time per figure).
        fig.set_layout_engine(None)
    fig.savefig(p, dpi=dpi, bbox_inches="tight" if tight_layout is False else None)
    return p


def _span(*arrays: np.ndarray) -> float:
    vals = [a[np.isfinite(a)] for a in arrays if a.size]
    vals = [v for v in vals if v.size]
    if not vals:
        return 1.0
    allv = np.concatenate(vals)
    return float(max(allv.max() - allv.min(), 1e-3))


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
        n = int(has_sigma) + int(has_cmd)
        bottom = outer[1, :].subgridspec(1, n, wspace=0.25)
        col = 0
        if has_sigma:
            ax_sig = fig.add_subplot(bottom[0, col])
            col += 1
            plot_sigma(ax_sig, t, sigma, label=labels[0], color=c_run, tolerance=tolerance)
            if reference is not None and _get(reference, "sigma") is not None:
                plot_sigma(ax_sig, _get(reference, "t"), _get(reference, "sigma"),
                           label=labels[1], color=c_ref, style="--")
                ax_sig.legend(fontsize=8)
            ax_sig.set_title(r"error norm $\Sigma$")
        if has_cmd:
            cmd = bottom[0, col].subgridspec(2, 1, hspace=0.08)
            ax_c = [fig.add_subplot(cmd[i]) for i in range(2)]
            ax_c[0].sharex(ax_c[1])
            ax_c[0].tick_params(labelbottom=False)
            plot_commands(ax_c, t, v, w, label=labels[0], color=c_run, v_max=v_max, w_max=w_max)
            ref_has_cmd = (reference is not None and _get(reference, "v") is not None
                           and _get(reference, "w") is not None)
            if ref_has_cmd:
                plot_commands(ax_c, _get(reference, "t"), _get(reference, "v"),
                              _get(reference, "w"), label=labels[1], color=c_ref, style="--")
            ax_c[0].set_title("commands")
    if title:
        fig.suptitle(title, fontsize=12)
    return save(fig, path, tight_layout=True)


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
    fail_cmap = ListedColormap(["#B0B0B0", "#D55E00"])
    img = None
    gx, gy, gth = _pose_tuple(goal)
    arrow = 0.08 * (extent[1] - extent[0])
    for k in range(nrow * ncol):
        ax = axs[k // ncol][k % ncol]
        if k >= m:
            ax.set_visible(False)
            continue
        shown = np.where(conv[k] & np.isfinite(tu[k]), tu[k], np.nan)
        img = ax.imshow(shown, origin="lower", extent=extent, cmap="viridis", vmin=0.0, vmax=vmax,
                        interpolation="nearest", aspect="equal")
        partial = ~conv[k] & np.isfinite(tu[k])
        fail = np.where(partial, 0.0, np.where(~conv[k], 1.0, np.nan))
        ax.imshow(fail, origin="lower", extent=extent, cmap=fail_cmap, vmin=0, vmax=1,
                  interpolation="nearest", aspect="equal")
        ax.annotate("", xy=(gx + arrow * math.cos(gth), gy + arrow * math.sin(gth)),
                    xytext=(gx, gy),
                    arrowprops=dict(arrowstyle="->", color="white", lw=1.5))
        ax.plot(gx, gy, "o", color="white", ms=4)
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


# -- the calibration and slip figures ----------------------------------------------------------

def _points(ax: Axes, x: np.ndarray, y: np.ndarray, used: np.ndarray,
            unused_label: str | None = None, used_label: str | None = None) -> None:
    """The samples a fit did not use in grey, the used ones in colour."""
    ax.plot(x[~used], y[~used], ".", ms=2, color="0.7", label=unused_label)
    ax.plot(x[used], y[used], ".", ms=3, label=used_label)


def _fit_panel(ax: Axes, x: np.ndarray, y: np.ndarray, used: np.ndarray, unused_label: str,
               lines: list[tuple[float, str, str]], xlabel: str, ylabel: str) -> None:
    """``y`` against its regressor ``x``, with the lines ``(slope, style, label)`` through 0."""
    _points(ax, x, y, used, unused_label, "steady turns")
    span = np.array([x.min(initial=0.0), x.max(initial=0.0)])
    for slope, style, label in lines:
        ax.plot(span, slope * span, style, lw=1, label=label)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(fontsize=8)


def _residual_panel(ax: Axes, t: np.ndarray, res: np.ndarray, used: np.ndarray, ylabel: str,
                    title: str) -> None:
    """A fit's residual over time [s]."""
    _points(ax, t, res, used)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=9)


def figure_identification(path: str | Path, result: Identification, title: str = "") -> Path:
    """``ssmr identify``'s residual figure: each fit (chi, and x_ICR with a ground truth)
    against its regressor, and its residual over time.
    """
    rows = 2 if result.x_icr is not None else 1
    fig, axes = subplots(rows, 2, figsize=(11, 3.8 * rows), squeeze=False)
    u = result.used
    k = 1.0 / result.chi
    _fit_panel(
        axes[0][0], result.turn_rate, result.yaw_rate, u, "not used (transient, straight)",
        [(k, "k-", f"w = (v_R - v_L) / ({result.chi:.3f} S)"),
         (1.0, "k:", "chi = 1 (geometric track)")],
        "(v_R - v_L) / S [rad/s]", "IMU yaw rate [rad/s]",
    )
    _residual_panel(
        axes[0][1], result.t, result.yaw_rate - k * result.turn_rate, u,
        "yaw-rate residual [rad/s]",
        f"chi fit: rms {result.residual_rms['yaw_rate']:.3g} rad/s on {result.samples['chi']} "
        "samples",
    )
    if rows == 2 and result.x_icr is not None:
        g = result.gt_used
        _fit_panel(
            axes[1][0], result.gt_yaw_rate, result.gt_v_y, g, "not used",
            [(-result.x_icr, "k-", f"v_y = -{result.x_icr * 1000:.2f} mm x w")],
            "ground-truth yaw rate [rad/s]", "body lateral velocity v_y [m/s]",
        )
        _residual_panel(
            axes[1][1], result.gt_t, result.gt_v_y + result.x_icr * result.gt_yaw_rate, g,
            "lateral-velocity residual [m/s]",
            f"x_icr fit: rms {result.residual_rms['lateral_velocity']:.3g} m/s "
            f"on {result.samples['x_icr']} samples",
        )
    if title:
        fig.suptitle(title, fontsize=10)
    return save(fig, path, tight_layout=True, dpi=110)


def figure_slip(path: str | Path, report: Mapping[str, Any]) -> Path:
    """``ssmr sim slip``: chi and x_ICR against the commanded curvature, one line per speed,
    for both centre-of-mass offsets (``report`` is that command's JSON).
    """
    fig, (ax_chi, ax_x) = subplots(1, 2, figsize=(10.5, 4.0))
    colors = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    for si, sweep in enumerate(report["sweeps"]):
        com = sweep["com_offset_x"]
        style = "-" if si == 0 else "--"
        turns = sweep["turns"]
        speeds = sorted({t["v_cmd"] for t in turns if t["v_cmd"] > 0})
        for ci, v in enumerate(speeds):
            rows = sorted((t["w_cmd"] / t["v_cmd"], t["chi"], t["x_icr"]) for t in turns
                          if t["v_cmd"] == v and t["chi"] is not None)
            k = [r[0] for r in rows]
            label = f"v = {v:g} m/s" if si == 0 else None
            if si == 0:
                ax_chi.plot(k, [r[1] for r in rows], style, marker="o", color=colors[ci],
                            label=label)
            ax_x.plot(k, [1e3 * r[2] for r in rows], style, marker="o", color=colors[ci],
                      label=label)
        spins = [t for t in turns if t["v_cmd"] == 0 and t["chi"] is not None]
        for t in spins:
            if si == 0:
                ax_chi.axhline(t["chi"], color="grey", lw=0.8, ls=":")
                ax_chi.annotate(f"on the spot, w = {t['w_cmd']:g} rad/s", (0.98, t["chi"]),
                                xycoords=("axes fraction", "data"), fontsize=7, color="grey",
                                va="bottom", ha="right")
        ax_x.annotate(f"COM {1e3 * com:+.0f} mm" + (" (dashed)" if si else " (solid)"),
                      (0.98, 0.56 if si == 0 else 0.40), xycoords="axes fraction", fontsize=8,
                      ha="right", va="center")
    ks = sorted({t["w_cmd"] / t["v_cmd"] for s in report["sweeps"] for t in s["turns"]
                 if t["v_cmd"] > 0})
    for ax in (ax_chi, ax_x):
        ax.set_xscale("log")
        ax.set_xticks(ks, [f"{k:g}" for k in ks])
        ax.minorticks_off()
        ax.set_xlabel("commanded curvature w/v [1/m]")
        ax.grid(True, which="both", alpha=0.3)
    ax_chi.set_ylabel("chi = (v_R - v_L) / (w S) [-]")
    ax_chi.set_title("effective track factor (emergent)")
    ax_x.set_ylabel("x_ICR = -v_y / w [mm]")
    ax_x.set_title("ICR offset from base_footprint (emergent)")
    ax_x.axhline(0.0, color="k", lw=0.6)
    ax_chi.legend(fontsize=8, loc="lower left")
    p = report["params"]
    fig.suptitle(f"MuJoCo TurtleBot3-SSMR: mu_lat {p['mu_lateral']:g}, mu_long "
                 f"{p['mu_longitudinal']:g}, torsional {p['torsional']:g} m, "
                 f"L/S = {p['wheelbase']:g}/{p['track']:g}", fontsize=10)
    return save(fig, path, tight_layout=True, dpi=110)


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
