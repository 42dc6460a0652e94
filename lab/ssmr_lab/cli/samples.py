"""``ssmr bag samples [DIR] [--only NAME ...] [--force]``: regenerate the sample bags of
``bags/`` (:mod:`ssmr_lab.bag_samples`; see ``bags/README.md``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys

from ssmr_control.cli.bags import _user_errors
from ssmr_control.cli.common import command_group
from ssmr_control.cli.main import CliError

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``ssmr bag samples`` to the ``bag`` group."""
    bs = command_group(sub, "bag").add_parser(
        "samples", help="regenerate the sample bags (runs the nodes over DDS)")
    bs.add_argument("dir", type=Path, nargs="?", default=Path("bags"),
                    help="output directory (default bags/)")
    bs.add_argument("--only", nargs="+", metavar="NAME", help="only these samples")
    bs.add_argument("--force", action="store_true", help="replace existing sample bags")
    bs.set_defaults(func=cmd_bag_samples)


@_user_errors
def cmd_bag_samples(args: argparse.Namespace) -> int:
    """Regenerate the sample bags (see ``bags/README.md``)."""
    from ssmr_lab.bag_samples import SAMPLES, generate

    names = args.only or list(SAMPLES)
    unknown = [n for n in names if n not in SAMPLES]
    if unknown:
        raise CliError(f"unknown sample(s) {', '.join(unknown)}; known: {', '.join(SAMPLES)}")
    for name in names:
        path = generate(name, args.dir, force=args.force,
                        progress=lambda s: print(s, file=sys.stderr))
        print(path)
    return 0
