"""Placeholder: `ssmr nodes` sub-commands are being written. Replace this module whole."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:  # noqa: D103
    pass


def run_node(name: str, ros_args: list[str]) -> int:  # noqa: D103
    raise SystemExit(f"ssmr: error: node {name!r} is not available yet")
