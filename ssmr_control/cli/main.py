"""``ssmr``: the package's command line.

Sub-commands live in their own modules, each exposing ``register(subparsers)``:

- ``sim`` (:mod:`.sim`): closed-loop simulation, paper reproduction, stability maps;
- ``sim slip`` (:mod:`.slip`): the MuJoCo robot's emergent chi and x_ICR;
- ``sim robot`` (:mod:`.robot`): the paper missions on the MuJoCo robot, calibrated or not;
- ``node`` and ``bringup`` (:mod:`.nodes`): the ROS 2 nodes and a one-command run over DDS;
- ``record``, ``eval``, ``replay`` (:mod:`.bags`): rosbag2 recording and offline evaluation;
- ``mission coverage`` (:mod:`.mission`): the sweep of a field as a mission;
- ``bench`` (:mod:`.bench`): benchmarks;
- ``discovery-server`` (:mod:`.discovery`): the Fast DDS discovery server;
- ``fleet`` (:mod:`.fleet`): N namespaced robots over DDS in a bounded number of processes;
- ``calibrate``, ``identify`` (:mod:`.calibrate`): slip calibration of a robot.
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import sys
from typing import Sequence

# slip and robot add `ssmr sim slip` and `ssmr sim robot` to the sim group.
_MODULES = ("sim", "slip", "robot", "nodes", "bags", "mission", "bench", "calibrate",
            "discovery", "fleet", "tune")


class CliError(Exception):
    """A user-facing error: printed as ``ssmr: error: ...`` with exit status 2, no traceback."""


def finite_float(text: str) -> float:
    """An argparse type: a finite number (``nan`` and ``inf`` are refused)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return v


def _finite_floats(parser: argparse.ArgumentParser) -> None:
    """Every ``type=float`` option of ``parser`` and its sub-commands takes only finite numbers:
    a ``nan`` or ``inf`` given by mistake is a usage error (exit status 2), not a traceback deep
    in a simulation.
    """
    for action in parser._actions:
        if action.type is float:
            action.type = finite_float
        if isinstance(action, argparse._SubParsersAction):
            for child in set(action.choices.values()):
                _finite_floats(child)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ssmr", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in _MODULES:
        importlib.import_module(f"{__package__}.{name}").register(sub)
    _finite_floats(parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    # `ssmr node NAME --ros-args ...`: hand everything after NAME to the node untouched.
    if len(argv) >= 2 and argv[0] == "node":
        from ssmr_control.cli.nodes import run_node

        return run_node(argv[1], argv[2:])
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except CliError as exc:
        print(f"ssmr: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # `ssmr eval ... | head`: the reader left; not an error of ours
        # Point stdout at devnull so the interpreter's final flush does not fail again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    # Import by name, so `python -m ssmr_control.cli.main` raises and catches the same CliError
    # class as the sub-commands (not a second copy in __main__).
    from ssmr_control.cli.main import main as _main

    sys.exit(_main())
