"""``ssmr tune``: the laws' gains against the physical limit t* (:mod:`ssmr_lab.bench.tune`).

::

    ssmr tune [--laws robust,astolfi,...] [--mppi] [--train N] [--test N] [--rounds R]
              [--per-round M] [--seed S] [--workers W] [--out DIR] [--json]

Writes ``DIR/<law>.yaml`` (a parameter file for the controller node), ``DIR/tuning.json``
and ``DIR/tuning.md`` with its figures; prints a summary (or one JSON object).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
from typing import Any

from ssmr_control.cli.common import positive
from ssmr_control.cli.main import CliError
from ssmr_lab.bench.stats import machine_line

__all__ = ["register"]


def _laws(text: str) -> list[str]:
    """The laws of ``--laws A,B``; CliError for one that cannot be tuned."""
    from ssmr_lab.bench.tune import TUNABLE

    laws = [s.strip() for s in text.split(",") if s.strip()]
    for law in laws:
        if law not in TUNABLE:
            raise CliError(
                f"--laws: {law!r} cannot be tuned; choose from {', '.join(TUNABLE)} (and --mppi)"
            )
    return laws


def _print_summary(r: dict[str, Any]) -> None:
    """Per law the gains, the held-out means in both regimes and Table 2 through the nodes;
    then mppi's, if tuned.
    """
    for law, x in r["laws"].items():
        hb, hn = x["held_out"], x["held_out_node"]
        print(
            f"{law}: gains "
            + ", ".join(f"{k}={v:.3g}" for k, v in {**x["gains"], **x["node_overrides"]}.items())
        )
        print(
            f"  held out, batch: mean t/t* {hb['default']['mean_ratio']:.3f} (Table 1) -> "
            f"{hb['tuned']['mean_ratio']:.3f} ({100 * x['improvement']:.1f} %), feasible "
            f"{hb['tuned']['feasible']}"
        )
        print(
            f"  held out, node:  mean t/t* {hn['default']['mean_ratio']:.3f} (Table 1) -> "
            f"{hn['tuned']['mean_ratio']:.3f} ({100 * x['improvement_node']:.1f} %), feasible "
            f"{hn['tuned']['feasible']}"
        )
        print(
            "  Table 2, node: "
            + ", ".join(f"{c['t_ratio']:.2f}" for c in x["table2_node"]["tuned"])
        )
    if "mppi" in r:
        print(
            f"mppi: {r['mppi']['gains']}; Table 2, node: "
            + ", ".join(f"{c['t_ratio']:.2f}" for c in r["mppi"]["table2_node"]["tuned"])
        )


def cmd_tune(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from ssmr_control.sim.runs import to_json
    from ssmr_lab.bench.stats import machine
    from ssmr_lab.bench.tune import (
        MPPI_K_RHO,
        MPPI_NOISE_SCALES,
        MPPI_TEMPERATURES,
        tune,
        write_outputs,
    )

    laws = _laws(args.laws)
    m0 = machine()
    total = len(laws) * args.rounds + (
        len(MPPI_TEMPERATURES) * len(MPPI_NOISE_SCALES) * len(MPPI_K_RHO) * args.mppi_poses
        if args.mppi
        else 0
    )
    with tqdm(total=total, desc="tuning", file=sys.stderr, disable=args.no_progress) as bar:
        r = tune(
            laws,
            n_train=args.train,
            n_test=args.test,
            seed=args.seed,
            rounds=args.rounds,
            per_round=args.per_round,
            mppi=args.mppi,
            n_mppi=args.mppi_poses,
            workers=args.workers,
            progress=bar.update,
        )
    r["machine"] = m0
    if args.out is not None:
        cmd = "ssmr tune " + " ".join(sys.argv[2:])
        write_outputs(r, args.out, command=cmd.strip(), machine=m0)
    if args.json:
        slim = {k: v for k, v in r.items() if k not in ("train_poses", "test_poses")}
        print(json.dumps(to_json(slim)))
        return 0
    _print_summary(r)
    print(machine_line(m0))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``tune``."""
    p = sub.add_parser(
        "tune",
        help="tune the laws' gains against the physical limit t* (batch simulator)",
        description="Gains that minimise mean t_end/t* on seeded training poses under "
        "convergence, rhombus and hunting constraints; scored on held-out poses.",
    )
    p.add_argument(
        "--laws",
        default="robust",
        metavar="A,B",
        help="laws to tune: robust, astolfi, paper, pure_pursuit, rotation_shim (default robust)",
    )
    p.add_argument(
        "--mppi",
        action="store_true",
        help="also choose mppi's temperature and noise (closed loop)",
    )
    p.add_argument(
        "--mppi-poses",
        type=positive("--mppi-poses", int, 1000),
        default=6,
        help="training poses of the mppi grid (default 6)",
    )
    p.add_argument(
        "--train",
        type=positive("--train", int, 100_000),
        default=48,
        help="training poses (default 48)",
    )
    p.add_argument(
        "--test", type=positive("--test", int, 100_000), default=64,
        help="held-out poses (default 64)",
    )
    p.add_argument(
        "--rounds", type=positive("--rounds", int, 20), default=3, help="search rounds (default 3)"
    )
    p.add_argument(
        "--per-round",
        type=positive("--per-round", int, 100_000),
        default=96,
        help="candidates per round (default 96)",
    )
    p.add_argument(
        "--seed", type=int, default=0, help="seed of the training poses and the search (default 0)"
    )
    p.add_argument(
        "--workers", type=positive("--workers", int, 256), default=1, help="processes (default 1)"
    )
    p.add_argument(
        "--out", type=Path, metavar="DIR", help="write DIR/<law>.yaml, tuning.json, tuning.md"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_tune)
