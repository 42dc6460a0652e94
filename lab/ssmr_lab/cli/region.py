"""``ssmr sim region``: the stability map over start poses (the batch simulator).

    ssmr sim region [--law NAME] [--grid N] [--thetas M] [--extent L] [--goal X Y THETA]
                    [--workers K] [--no-progress] [params] [--plot F] [--json]

The options of the runtime's ``ssmr sim`` commands (parameters, simulation, output) with
their validation: a bad value is a :class:`~ssmr_control.cli.main.CliError` (one line, exit
status 2). dt defaults to 1e-2 s (``docs/reproduction.md`` measures the difference to 1e-3 s).
The batch simulator takes the pure laws only (not ``mppi``).
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

from ssmr_control.cli.common import add_law_option, command_group
from ssmr_control.cli.main import CliError
from ssmr_control.cli.sim import (
    MAX_COORD,
    _accept_negative_numbers,
    _add_out,
    _add_params,
    _add_sim,
    _emit,
    _number,
    _params,
    _plot_path,
    _pose,
    _sim_kwargs,
)
from ssmr_control.core import LAW_NAMES, make_law
from ssmr_control.core.metrics import fmt

__all__ = ["register", "workers"]

#: Largest stability map, in start poses.
MAX_REGION = 5_000_000


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``ssmr sim region`` to the ``sim`` group."""
    p = command_group(sub, "sim").add_parser(
        "region", help="stability map over start poses (batch simulator)",
        description="Point stabilisation to --goal from a grid of start poses: "
                    "X, Y in [-L, L] around the goal, M headings. Uses the numpy "
                    "batch simulator.")
    add_law_option(p, f"default robust; the batch simulator runs {', '.join(LAW_NAMES)}")
    p.add_argument("--grid", default="41", metavar="N", help="N x N start positions (default 41)")
    p.add_argument("--thetas", default="8", metavar="M", help="M start headings (default 8)")
    p.add_argument("--extent", default="4", metavar="L",
                   help="half width L of the square [m] (default 4)")
    p.add_argument("--goal", nargs=3, metavar=("X", "Y", "THETA"),
                   help="goal pose (default 0 0 0)")
    p.add_argument("--workers", metavar="K", help="processes (default: the number of CPUs)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    _add_params(p)
    _add_sim(p, dt="1e-2", t_max="60")
    _add_out(p)
    p.set_defaults(func=cmd_region)
    _accept_negative_numbers(p)


def _integer(opt: str, text: Any, lo: int, hi: int) -> int:
    try:
        value = int(str(text), 10)
    except (TypeError, ValueError):
        raise CliError(f"{opt}: expected an integer, got {text!r}") from None
    if not lo <= value <= hi:
        raise CliError(f"{opt}: must be between {lo} and {hi}, got {value}")
    return value


def workers(text: Any) -> int:
    """``--workers K``: K processes (1-64), by default the number of CPUs (at most 8)."""
    if text is None:
        return max(1, min(8, os.cpu_count() or 1))
    return _integer("--workers", text, 1, 64)


class _Progress:
    """A tqdm bar on stderr fed with robot-steps; silent when disabled or not a terminal."""

    def __init__(self, total: int, desc: str, disable: bool) -> None:
        from tqdm import tqdm

        self.bar = tqdm(total=total, desc=desc, unit="robot-step", unit_scale=True,
                        file=sys.stderr,
                        disable=True if disable else None, leave=False, dynamic_ncols=True)

    def __call__(self, n: int) -> None:
        self.bar.update(n)

    def close(self) -> None:
        self.bar.close()


def cmd_region(args: argparse.Namespace) -> int:
    """``ssmr sim region``."""
    from ssmr_control.sim.runs import ORIGIN
    from ssmr_lab.region import region_stats, region_total_steps, run_region

    if args.law not in LAW_NAMES:
        raise CliError(f"--law {args.law}: region runs the batch simulator, which takes the pure "
                       f"laws only ({', '.join(LAW_NAMES)}); `ssmr sim posture` runs {args.law}")
    law = make_law(args.law, _params(args))
    grid = _integer("--grid", args.grid, 1, 2001)
    thetas = _integer("--thetas", args.thetas, 1, 360)
    extent = _number("--extent", args.extent, positive=True, max_abs=MAX_COORD)
    tol = _number("--tol", args.tol, positive=True)
    goal = _pose("--goal", args.goal) or ORIGIN
    kw = _sim_kwargs(args, 60.0)
    kw.pop("x_icr_plant")
    if args.x_icr_plant is not None:
        raise CliError("--x-icr-plant is not supported by region (the batch map uses the law's "
                       "x_ICR)")
    n = grid * grid * thetas
    if n > MAX_REGION:
        raise CliError(f"--grid / --thetas: {n} start poses is too many (at most {MAX_REGION})")
    plot = _plot_path(args)
    bar = _Progress(region_total_steps(n, kw["t_max"], kw["dt"], kw["control_dt"]),
                    f"region {law.name}", args.no_progress)
    try:
        region = run_region(law, grid=grid, thetas=thetas, extent=extent, goal=goal, tol=tol,
                            workers=workers(args.workers), progress=bar, **kw)
    finally:
        bar.close()
    rec = region_stats(region)
    if plot is not None:
        from ssmr_lab.figures import figure_region

        figure_region(
            plot, region.xs, region.ys, region.thetas, region.grid("converged"),
            region.grid("tau"),
            goal=goal,
            title=f"law {law.name} (x_ICR = {law.params.x_icr:g} m, dt = {kw['dt']:g} s, "
                  f"t_max = {kw['t_max']:g} s)",
        )
    if args.json:
        _emit(rec)
        return 0
    print(f"region, law {law.name}: {grid} x {grid} positions in [-{extent:g}, {extent:g}] m, "
          f"{thetas} headings, {n} starts, dt = {kw['dt']:g} s, t_max = {kw['t_max']:g} s")
    hp = rec.half_plane
    print(f"  converged (Sigma < {tol:g}): {100 * rec.converged_fraction:.2f} %"
          f"  (X0 > 0: {_pct(hp['x_pos'])}, X0 < 0: {_pct(hp['x_neg'])})")
    print(f"  reached 3 % of Sigma_i: {100 * rec.reached_3pct_fraction:.2f} %, "
          f"ended facing backwards: {100 * rec.heading_flipped_fraction:.2f} %")
    t = rec.tau
    print(f"  tau over converged starts: median {fmt(t.median, '.2f', missing='never')} s, "
          f"p95 {fmt(t.p95, '.2f', missing='never')} s, "
          f"max {fmt(t.max, '.2f', missing='never')} s")
    for ph in rec.per_heading:
        print(f"    theta0 = {ph.theta:+.3f} rad: {100 * ph.converged_fraction:6.2f} % converged, "
              f"median tau {fmt(ph.tau_median, '.2f', missing='never')} s")
    if plot is not None:
        print(f"  figure: {plot}")
    return 0


def _pct(x: float | None) -> str:
    return "n/a" if x is None else f"{100 * x:.2f} %"
