r"""Fleet scale: ``ssmr fleet`` for several fleet sizes, in real time and in lock-step.

    python -m ssmr_lab.bench.fleetscale --sizes 1 10 25 50 --modes realtime lockstep \\
        --json fleet_scale.json --plot docs/figures/fleet_scale.png

Each run is :func:`~ssmr_lab.fleet.run.run_fleet` on the grid of one mission
(:func:`~ssmr_lab.fleet.config.grid_fleet`). A row per run: completion, t_end (min, max,
and the N = 1 run of the same mode as reference), CPU per robot (all hosts, start-up
included and during the missions only), the command latency p50/p99/max, the real-time
factor, the hosts' executor and the load average before and after (``/proc/loadavg``: the
machine is shared, so a loaded run is marked, not hidden). ``--executor single`` measures
the hosts on ``SingleThreadedExecutor``. The figure is
:func:`~ssmr_lab.fleet.figure.plot_scale`.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
from typing import Any, Sequence

from ssmr_control.io.mission import load_mission
from ssmr_lab.fleet.config import grid_fleet
from ssmr_lab.fleet.run import FleetOptions, run_fleet

__all__ = ["run_scale", "main"]

MODES = ("realtime", "lockstep")


def _load() -> float:
    try:
        with open("/proc/loadavg", encoding="ascii") as f:
            return float(f.read().split()[0])
    except OSError:
        return float("nan")


def run_scale(
    mission_file: Path,
    sizes: Sequence[int],
    modes: Sequence[str],
    executor: str = "",
    hosts: int = 0,
    out: Path | None = None,
) -> list[dict[str, Any]]:
    """One fleet run per (mode, size); the rows (see the module docstring), also written to
    ``out`` after each run.
    """
    from tqdm import tqdm

    mission = load_mission(mission_file)
    rows: list[dict[str, Any]] = []
    ref: dict[str, float] = {}
    runs = [(mode, n) for mode in modes for n in sorted(sizes)]
    for mode, n in tqdm(runs, desc="fleet runs", unit="run", file=sys.stderr):
        load0 = _load()
        res = run_fleet(
            FleetOptions(
                grid_fleet(mission, n), lockstep=mode == "lockstep", executor=executor, hosts=hosts
            )
        )
        s = res.summary()
        t = s["t_end"]
        if n == 1:
            ref[mode] = t[0]
        lat = s["latency_ms"]
        rows.append(
            {
                "n": n,
                "mode": "real time" if mode == "realtime" else "lock-step",
                "executor": s["executor"],
                "hosts": s["hosts"],
                "completed": s["completed"],
                "t_end_min": min(t),
                "t_end_max": max(t),
                "t_end_ref": ref.get(mode),
                "cpu_s_per_robot": s["cpu_s_per_robot"],
                "cpu_s_per_robot_mission": s["cpu_s_per_robot_mission"],
                "latency_p50_ms": lat["p50"],
                "latency_p99_ms": lat["p99"],
                "latency_max_ms": lat["max"],
                "real_time_factor": s["real_time_factor"],
                "mission_wall_s": s["mission_wall_s"],
                "wall_s": s["wall_s"],
                "load_before": load0,
                "load_after": _load(),
            }
        )
        if out is not None:
            out.write_text(json.dumps(rows, indent=1))
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point (see the module docstring)."""
    ap = argparse.ArgumentParser(
        prog="python -m ssmr_lab.bench.fleetscale", description=__doc__.splitlines()[0]
    )
    ap.add_argument("--mission", type=Path, default=Path("config/missions/paper_case2.yaml"))
    ap.add_argument("--sizes", type=int, nargs="+", default=[1, 10, 25, 50])
    ap.add_argument("--modes", nargs="+", choices=MODES, default=list(MODES))
    ap.add_argument("--executor", choices=("events", "single"), default="")
    ap.add_argument("--hosts", type=int, default=0, help="hosts of each kind (0: automatic)")
    ap.add_argument("--json", type=Path, help="write the rows here (after every run)")
    ap.add_argument("--plot", type=Path, help="draw the scale figure from the rows")
    ap.add_argument(
        "--rows",
        type=Path,
        nargs="*",
        default=[],
        help="only draw: rows from these JSON files (no runs)",
    )
    a = ap.parse_args(argv)
    if a.rows:
        rows = [r for p in a.rows for r in json.loads(p.read_text())]
    else:
        rows = run_scale(a.mission, a.sizes, a.modes, a.executor, a.hosts, a.json)
    for r in rows:
        print(json.dumps(r))
    if a.plot is not None:
        from ssmr_lab.fleet.figure import plot_scale

        plot_scale(
            a.plot, rows, title="ssmr fleet on this machine (2 cores): paper_case2, robust law"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
