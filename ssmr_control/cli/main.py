"""``ssmr``: the package's command line.

Sub-commands live in their own modules, each exposing ``register(subparsers)``:

- ``sim`` (:mod:`.sim`): closed-loop simulation;
- ``sim plant`` (:mod:`.plant`): the MuJoCo robot's own checks;
- ``node`` and ``bringup`` (:mod:`.nodes`): the ROS 2 nodes and a one-command run over DDS;
- ``record``, ``eval``, ``replay``, ``bag`` (:mod:`.bags`): rosbag2 recording and offline
  evaluation;
- ``mission coverage`` (:mod:`.mission`): the sweep of a field as a mission;
- ``discovery-server`` (:mod:`.discovery`): the Fast DDS discovery server;
- ``calibrate``, ``identify`` (:mod:`.calibrate`): slip calibration of a robot.

The lab (``lab/`` in the repository, package ``ssmr_lab``) adds the commands that study the
controller: ``bench``, ``tune``, ``fleet``, ``soak``, ``sim region``, ``sim reproduce``, ``sim
robot``, ``sim slip`` and ``bag samples``. It registers them through the entry-point group
:data:`COMMANDS_GROUP` (each entry a ``register(subparsers)``); this package never imports it.
"""
from __future__ import annotations

import argparse
import importlib
from importlib import metadata
import math
import os
import sys
from typing import Any, Callable, Sequence

# plant adds `ssmr sim plant` to the sim group.
_MODULES = ("sim", "plant", "nodes", "bags", "mission", "calibrate", "discovery")

#: The entry-point group through which other distributions (the lab) add sub-commands.
COMMANDS_GROUP = "ssmr_control.commands"
#: The lab's commands, as the words that name them: without the lab they say where they went.
LAB_COMMANDS = (("bench",), ("tune",), ("fleet",), ("soak",), ("sim", "region"),
                ("sim", "reproduce"), ("sim", "robot"), ("sim", "slip"), ("bag", "samples"))
LAB_MISSING = "part of the lab: lab/ in the repository; `make venv` installs it"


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


def command_entries() -> list[Callable[[Any], None]]:
    """The ``register(subparsers)`` of every entry of :data:`COMMANDS_GROUP`, by entry name
    (none when the lab is not installed).

    An entry that does not load (a lab installed from another checkout than the runtime's) is
    left out with one line on stderr, so the other commands still run; its command then says
    it is part of the lab.
    """
    out = []
    for ep in sorted(metadata.entry_points(group=COMMANDS_GROUP), key=lambda ep: ep.name):
        try:
            out.append(ep.load())
        except (ImportError, AttributeError) as exc:
            print(f"ssmr: warning: the command entry {ep.name!r} ({ep.value}) does not load "
                  f"({type(exc).__name__}: {exc}); reinstall the lab (make venv)",
                  file=sys.stderr)
    return out


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ssmr", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in _MODULES:
        importlib.import_module(f"{__package__}.{name}").register(sub)
    for register in command_entries():
        register(sub)
    _finite_floats(parser)
    return parser


def _choices(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def missing_lab_command(parser: argparse.ArgumentParser, argv: Sequence[str]) -> str | None:
    """``"ssmr bench"`` when ``argv`` names a command of the lab that ``parser`` lacks."""
    for words in LAB_COMMANDS:
        if tuple(argv[:len(words)]) != words:
            continue
        p: argparse.ArgumentParser | None = parser
        for w in words:
            p = _choices(p).get(w) if p is not None else None
        if p is None:
            return "ssmr " + " ".join(words)
    return None


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    # `ssmr node NAME --ros-args ...`: hand everything after NAME to the node untouched.
    if len(argv) >= 2 and argv[0] == "node":
        from ssmr_control.cli.nodes import run_node

        return run_node(argv[1], argv[2:])
    parser = build_parser()
    missing = missing_lab_command(parser, argv)
    if missing is not None:
        print(f"{missing}: {LAB_MISSING}", file=sys.stderr)
        return 2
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
