"""Figures of the benchmarks (matplotlib, Agg): latency distributions."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

__all__ = ["plot_latency_cdf"]


def plot_latency_cdf(path: Path, series: Mapping[str, Sequence[float]], title: str) -> None:
    """Empirical CDF of each latency series (given in seconds), in ms, log x axis."""
    import numpy as np

    from ssmr_control.plotting import save, subplots

    fig, ax = subplots(figsize=(6.4, 3.6))
    for label, lat in series.items():
        if not lat:
            continue
        x = np.sort(np.asarray(lat, float) * 1e3)
        ax.step(x, np.arange(1, x.size + 1) / x.size, where="post", label=f"{label} (n={x.size})")
    ax.set_xscale("log")
    ax.set_xlabel("odometry stamp -> cmd_vel receipt [ms]")
    ax.set_ylabel("fraction of samples")
    ax.axhline(0.5, color="0.7", lw=0.8, ls=":")
    ax.axhline(0.99, color="0.7", lw=0.8, ls=":")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(title, fontsize=9)
    save(fig, path, tight_layout=True, dpi=120)
