"""Placeholder: `ssmr bags` sub-commands are being written. Replace this module whole."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:  # noqa: D103
    pass
