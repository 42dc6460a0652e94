"""``ssmr fleet``: N namespaced robots (fake robot + controller each) over DDS.

    ssmr fleet --robots N --mission FILE [--spacing M] [--plant kinematic|mujoco] [--lockstep]
               [--faults ...] [--json] [--plot FILE.png]
    ssmr fleet FLEET.yaml [...]

The robots run in a bounded number of processes whatever N is: K host every controller,
K every fake robot (K = one per 50 robots, at most 4 and the cores, or ``--hosts``), this
one observes (:mod:`ssmr_lab.fleet.run`). With ``--robots``
the mission is repeated on a grid, each copy translated into its own cell
(:func:`ssmr_lab.fleet.config.grid_fleet`); a fleet file gives each robot's namespace, start
and mission (:mod:`ssmr_lab.fleet.config`). Prints per-robot status and metrics and a fleet
summary, or with ``--json`` one object with ``robots, completed, t_end, gamma_pos_max,
wall_s, cpu_s_per_robot`` (then details). Exit status 0 when every robot completed.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import sys
from typing import Any

from ssmr_control.cli.common import add_law_option, add_node_options, check_faults, node_params
from ssmr_control.core.metrics import fmt

__all__ = ["register"]


def _text(summary: dict[str, Any], result: Any) -> str:
    lat = summary["latency_ms"]
    lines = [
        f"{'robot':<12} {'state':<10} {'reached':>8} {'t_end [s]':>10} {'gamma_pos_max [m]':>18} "
        f"{'latency p99 [ms]':>17}"
    ]
    import numpy as np

    for r in result.robots:
        m = r.metrics
        p99 = float(np.percentile(r.latency, 99)) * 1e3 if r.latency.size else None
        lines.append(
            f"{r.namespace:<12} {r.state:<10} {m['reached']:>4}/{m['total']:<3} "
            f"{m['t_end']:>10.2f} {fmt(m['gamma_pos_max']):>18} {fmt(p99, '.1f'):>17}"
        )
    t = summary["t_end"]
    mode = "lock-step" if summary["lockstep"] else "real time"
    k = summary["hosts"]
    gmax = max((g for g in summary["gamma_pos_max"] if g is not None), default=None)
    spread = fmt(summary["t_end_spread"], ".3f")
    rtf = fmt(summary["real_time_factor"], ".2f")
    lines += [
        f"fleet of {summary['robots']} over DDS ({mode}, {k} + {k} hosts on "
        f"{summary['executor']} executors): {summary['completed']}/{summary['robots']} completed",
        f"  t_end               {min(t):.2f} .. {max(t):.2f} s (spread {spread} s)",
        f"  gamma_pos_max       <= {fmt(gmax)} m",
        f"  command latency     p50 {fmt(lat['p50'], '.2f')} ms, p99 {fmt(lat['p99'], '.2f')} "
        f"ms, max {fmt(lat['max'], '.1f')} ms ({lat['samples']} commands)",
        f"  CPU per robot       {summary['cpu_s_per_robot']:.2f} s in all, "
        f"{summary['cpu_s_per_robot_mission']:.2f} s during the missions (all hosts)",
        f"  wall time           {summary['mission_wall_s']:.1f} s for the missions (real-time "
        f"factor {rtf}), {summary['wall_s']:.1f} s in all",
    ]
    return "\n".join(lines)


def _fleet_of(args: argparse.Namespace) -> Any:
    """The :class:`~ssmr_lab.fleet.config.Fleet` of FLEET.yaml, or of ``--robots N
    --mission FILE [--spacing M]``; CliError for both, neither or a bad one.
    """
    from ssmr_control.cli.main import CliError
    from ssmr_control.io.mission import MissionError, load_mission
    from ssmr_lab.fleet.config import DEFAULT_SPACING, FleetError, grid_fleet, load_fleet

    if args.fleet_file is not None:
        if args.robots is not None or args.mission is not None or args.spacing is not None:
            raise CliError(
                "give either FLEET.yaml or --robots N --mission FILE [--spacing M], not both"
            )
        try:
            return load_fleet(args.fleet_file)
        except FleetError as exc:
            raise CliError(str(exc)) from None
    if args.robots is None or args.mission is None:
        raise CliError("give FLEET.yaml, or --robots N and --mission FILE")
    try:
        return grid_fleet(
            load_mission(args.mission),
            args.robots,
            DEFAULT_SPACING if args.spacing is None else args.spacing,
        )
    except MissionError as exc:
        raise CliError(str(exc)) from None
    except FleetError as exc:
        raise CliError(f"--{exc}") from None


def _options(args: argparse.Namespace, fl: Any) -> Any:
    """The checked :class:`~ssmr_lab.fleet.run.FleetOptions` of fleet ``fl``."""
    from ssmr_control.cli.main import CliError

    if not 0 <= args.hosts <= 16:
        raise CliError(f"--hosts must be in 1..16 (0: automatic), got {args.hosts}")
    for name in ("timeout", "ready_timeout"):
        v = getattr(args, name)
        if v is not None and not (v > 0 and math.isfinite(v)):
            raise CliError(f"--{name.replace('_', '-')} must be > 0, got {v}")
    cparams, rparams = node_params(args)
    check_faults(args.faults, args.fault_file)
    if not 0 <= args.fault_seed < 2**31 - len(fl.robots):
        raise CliError(f"--fault-seed must be in [0, 2^31 - N), got {args.fault_seed}")

    from ssmr_lab.fleet.run import FleetOptions

    return FleetOptions(
        fleet=fl,
        law=args.law,
        plant=args.plant,
        lockstep=args.lockstep,
        faults=args.faults.strip(),
        fault_seed=args.fault_seed,
        fault_file=args.fault_file,
        timeout=args.timeout,
        ready_timeout=args.ready_timeout,
        controller_params=cparams,
        robot_params=rparams,
        executor=args.executor or "",
        hosts=args.hosts,
        log_dir=args.log_dir,
    )


def fleet(args: argparse.Namespace) -> int:
    """``ssmr fleet``: see the module docstring."""
    from ssmr_control.cli.main import CliError

    fl = _fleet_of(args)
    opts = _options(args, fl)

    from ssmr_lab.fleet.run import FleetError as RunError
    from ssmr_lab.fleet.run import run_fleet

    say = (lambda s: print(s, file=sys.stderr)) if not args.json else None
    try:
        result = run_fleet(opts, say, bar=not args.json)
    except RunError as exc:
        raise CliError(str(exc)) from None
    summary = result.summary()
    if args.plot is not None:
        from ssmr_lab.fleet.figure import plot_fleet

        plot_fleet(args.plot, result, fl)
    if args.json:
        print(json.dumps(summary))
    else:
        print(_text(summary, result))
        if args.plot is not None:
            print(f"  figure: {args.plot}")
    if result.completed < len(result.robots):
        print(
            f"ssmr fleet: {len(result.robots) - result.completed} robot(s) did not complete; "
            f"host logs in {result.log_dir}",
            file=sys.stderr,
        )
        return 1
    return 0


def _add_fleet_options(p: argparse.ArgumentParser) -> None:
    """The robots: FLEET.yaml, or ``--robots N --mission FILE [--spacing M]``."""
    from ssmr_lab.fleet.config import DEFAULT_SPACING, MAX_ROBOTS

    p.add_argument(
        "fleet_file",
        nargs="?",
        type=Path,
        metavar="FLEET.yaml",
        help="robots with namespace, start and mission (instead of --robots/--mission)",
    )
    p.add_argument("--robots", type=int, metavar="N", help=f"number of robots (1..{MAX_ROBOTS})")
    p.add_argument(
        "--mission", type=Path, metavar="FILE", help="mission YAML repeated for every robot"
    )
    p.add_argument(
        "--spacing",
        type=float,
        metavar="M",
        help=f"clearance between the grid cells of neighbouring robots [m] "
        f"(default {DEFAULT_SPACING:g})",
    )


def _add_fault_options(p: argparse.ArgumentParser) -> None:
    """The fake robots' fault profiles and their seeds."""
    p.add_argument(
        "--faults",
        default="",
        metavar="NAME[,NAME...]",
        help="fault profiles for every fake robot (docs/reliability.md); robot k uses "
        "seed --fault-seed + k",
    )
    p.add_argument(
        "--fault-seed", type=int, default=0, help="seed of robot 0's random faults (default 0)"
    )
    p.add_argument(
        "--fault-file", type=Path, metavar="FILE.yaml", help="YAML file of named fault profiles"
    )


def _add_timeouts(p: argparse.ArgumentParser) -> None:
    """The wall-time bounds of the missions and of the start-up."""
    p.add_argument(
        "--timeout",
        type=float,
        default=180.0,
        help="wall-time bound for the missions [s] (default 180)",
    )
    p.add_argument(
        "--ready-timeout",
        type=float,
        help="wall time for every robot to be discovered [s] (default 30 + 0.5 per robot)",
    )


def _add_host_options(p: argparse.ArgumentParser) -> None:
    """The host processes: their executor and how many."""
    p.add_argument(
        "--executor",
        choices=("events", "single"),
        help="the hosts' executor (default: the nodes' own, events)",
    )
    p.add_argument(
        "--hosts",
        type=int,
        default=0,
        metavar="K",
        help="processes for the controllers, and as many for the fake robots "
        "(default: one per 50 robots, at most 4 and the CPU cores)",
    )


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``fleet``."""
    p = sub.add_parser(
        "fleet",
        help="run N namespaced robots (fake robot + controller) over DDS",
        description=__doc__.splitlines()[0],
        epilog="docs/fleet.md: the fleet file, the discovery server, scale.",
    )
    _add_fleet_options(p)
    add_law_option(p, "posture law (default: robust)")
    p.add_argument(
        "--lockstep",
        action="store_true",
        help="simulated time: each fake robot owns NS/clock and steps as its controller answers",
    )
    _add_fault_options(p)
    _add_timeouts(p)
    add_node_options(p, "every fake robot", "every controller")
    _add_host_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument(
        "--plot", type=Path, metavar="FILE.png", help="draw every robot's path on one figure"
    )
    p.add_argument("--log-dir", type=Path, help="keep the hosts' logs, specs and missions here")
    p.set_defaults(func=fleet)
