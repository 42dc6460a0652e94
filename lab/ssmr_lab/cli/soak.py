"""``ssmr soak``: many missions back to back over DDS in lock-step (:mod:`ssmr_lab.soak`)."""

from __future__ import annotations

import argparse

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``ssmr soak``."""
    from ssmr_lab.soak import add_arguments

    s = sub.add_parser(
        "soak",
        help="many missions back to back over DDS in lock-step; memory and failures",
        description="Soak: missions back to back over real DDS in lock-step simulated time "
                    "(paper missions via mission_file, random short ones via ~/waypoints, "
                    "resets via ~/reset); fails if a mission fails or memory grows.")
    add_arguments(s)
    s.set_defaults(func=soak)


def soak(args: argparse.Namespace) -> int:
    """``ssmr soak``: see :mod:`ssmr_lab.soak`. Exit 0 when it passed, 1 when
    not.
    """
    from ssmr_control.cli.main import CliError
    from ssmr_lab.soak import run_from_args

    return run_from_args(args, CliError)
