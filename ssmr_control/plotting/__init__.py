"""Paper-style figures (Figures 8-25 of Ibrahim et al.): XY path, states, Sigma, commands.

matplotlib's Agg renderer, without pyplot: nothing here opens a window or changes the
backend (importing this package in a notebook leaves the notebook's own), every function
writes a PNG (or draws into axes you pass) and returns, and a figure is freed with its last
reference (:func:`figure`, :func:`subplots`).

Every name is importable from here (``from ssmr_control.plotting import figure_run``); the
figures live by what they draw:

- :mod:`.canvas`: :func:`figure`, :func:`subplots`, :func:`save`, the colours and :data:`DPI`;
- :mod:`.runs`: the building blocks (:func:`plot_xy`, :func:`plot_waypoints`,
  :func:`plot_states`, :func:`plot_sigma`, :func:`plot_commands`) and the figures of runs:
  :func:`figure_run` (one run, optionally against a reference run on the same axes,
  simulation vs experiment as the paper plots them), :func:`figure_compare` (several laws on
  one mission), :func:`figure_cases` (one panel per case);
- :mod:`.calibration`: :func:`figure_identification` (``ssmr identify``'s residuals);
- :mod:`.fields`: :func:`figure_plan` and :func:`figure_coverage` (a coverage plan, a swept
  area).

Run-like objects are anything with attributes (or mapping keys) ``t, x, y, theta`` and
optionally ``sigma, v, w``: :class:`ssmr_control.core.sim.Trajectory`, a dict, a bag export.
"""

from __future__ import annotations

from ssmr_control.plotting.calibration import figure_identification
from ssmr_control.plotting.canvas import COLORS, DPI, figure, save, subplots
from ssmr_control.plotting.fields import figure_coverage, figure_plan
from ssmr_control.plotting.runs import (
    figure_cases,
    figure_compare,
    figure_run,
    plot_commands,
    plot_sigma,
    plot_states,
    plot_waypoints,
    plot_xy,
)

__all__ = [
    "DPI",
    "COLORS",
    "plot_xy",
    "plot_waypoints",
    "plot_states",
    "plot_sigma",
    "plot_commands",
    "figure_run",
    "figure_compare",
    "figure_cases",
    "figure_identification",
    "figure_coverage",
    "figure_plan",
    "figure",
    "subplots",
    "save",
]
