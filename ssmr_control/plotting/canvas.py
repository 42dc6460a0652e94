"""The canvas and the look of every figure: Agg figures without pyplot, the PNG writer, the
colours and line styles of successive runs, and how a run-like object's fields are read.

A figure is drawn by matplotlib's Agg renderer and never registered with pyplot
(:func:`figure`, :func:`subplots`): nothing here opens a window or changes the backend, and a
figure is freed with its last reference. :func:`save` writes it as a PNG at :data:`DPI`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
import numpy as np

__all__ = ["DPI", "COLORS", "figure", "subplots", "save"]

#: Resolution of the written PNGs [dots per inch].
DPI = 120
#: Colours of successive runs (colour-blind safe, Okabe-Ito).
COLORS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000")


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
