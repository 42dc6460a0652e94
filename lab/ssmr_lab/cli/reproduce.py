"""``ssmr sim reproduce``: the paper reproduction, every number and figure of
``docs/reproduction.md``.

    ssmr sim reproduce [--out-dir docs/figures] [--report docs/reproduction.md] [--quick]
                       [--workers K] [--no-progress] [--json]
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys

from ssmr_control.cli.common import command_group
from ssmr_control.cli.main import CliError
from ssmr_control.cli.sim import _emit
from ssmr_lab.cli.region import workers

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``ssmr sim reproduce`` to the ``sim`` group."""
    p = command_group(sub, "sim").add_parser("reproduce",
                     help="regenerate every number and figure of docs/reproduction.md",
                     description="Run the paper reproduction: Tables 2, 3, 5 for every law, the "
                     "hypotheses for the discrepancy of docs/method.md §7, stability maps, "
                     "figures, and the report.")
    p.add_argument("--out-dir", default="docs/figures", metavar="DIR",
                   help="figures (default docs/figures)")
    p.add_argument("--report", metavar="FILE.md",
                   help="report to write (default: reproduction.md next to DIR, i.e. "
                        "docs/reproduction.md)")
    p.add_argument("--no-report", action="store_true", help="do not write the report")
    p.add_argument("--quick", action="store_true",
                   help="coarse settings (dt 1e-2, small maps) for a smoke run; not the report's "
                        "numbers")
    p.add_argument("--workers", metavar="K",
                   help="processes for the maps (default: the number of CPUs)")
    p.add_argument("--no-progress", action="store_true", help="no progress output on stderr")
    p.add_argument("--json", action="store_true", help="print all results as one JSON object")
    p.set_defaults(func=cmd_reproduce)


def cmd_reproduce(args: argparse.Namespace) -> int:
    """``ssmr sim reproduce``."""
    from ssmr_lab.paper import report as paper_report
    from ssmr_lab.paper.reproduction import reproduce

    out_dir = Path(args.out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise CliError(f"--out-dir: {out_dir} is not a directory")
    report = None
    if not args.no_report:
        report = Path(args.report) if args.report else out_dir.resolve().parent / "reproduction.md"
        if report.suffix.lower() != ".md":
            raise CliError(f"--report: {report} must end in .md")
    log = None if args.no_progress else (lambda msg: print(msg, file=sys.stderr, flush=True))
    results = reproduce(out_dir, quick=args.quick, workers=workers(args.workers), log=log)
    out = results.as_dict()
    if report is not None:
        out["report"] = str(paper_report.write(results, report, out_dir))
    if args.json:
        _emit(out)
        return 0
    for line in paper_report.summary_lines(results):
        print(line)
    if report is not None:
        print(f"report: {report}")
    print(f"figures: {out_dir}/repro_*.png")
    return 0
