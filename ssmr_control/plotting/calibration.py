"""The calibration figure of ``ssmr identify``: each fit against its regressor, and its
residual over time.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from matplotlib.axes import Axes
import numpy as np

from ssmr_control.plotting.canvas import save, subplots

if TYPE_CHECKING:  # a type only: plotting does not load the identification
    from ssmr_control.evaluation.identify import Identification

__all__ = ["figure_identification"]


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
