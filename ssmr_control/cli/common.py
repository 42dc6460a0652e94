"""What several commands share: option types, option groups, the command groups.

argparse only (the command modules import this at start-up, so nothing heavy here).
"""

from __future__ import annotations

import argparse
import math
from typing import Any, Callable

__all__ = ["ROBOT_PLANTS", "positive", "add_law_option", "add_node_options", "node_params",
           "namespace", "check_plant", "check_faults", "command_group"]

#: The fake robot's ``plant`` values.
ROBOT_PLANTS = ("kinematic", "mujoco")


def positive(
    name: str, kind: Callable[[str], Any] = float, high: float = math.inf
) -> Callable[[str], Any]:
    """An argparse type: a finite number in (0, ``high``], with ``kind=int`` an integer in
    [1, ``high``]; the error names the option ``name``.
    """
    integer = kind is int
    what = "an integer" if integer else "a number"
    span = f"[1, {int(high)}]" if integer and math.isfinite(high) else f"(0, {high:g}]"

    def parse(text: str) -> Any:
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected {what}, got {text!r}") from None
        if not (math.isfinite(v) and 0 < v <= high):
            raise argparse.ArgumentTypeError(f"{name}: must be in {span}, got {text}")
        return v

    return parse


def add_law_option(
    p: argparse.ArgumentParser, text: str, default: str | None = "robust"
) -> argparse.Action:
    """``--law NAME`` with the names of every command and of the controller node's ``law``
    parameter: :data:`~ssmr_control.core.laws.ALL_LAW_NAMES` (a command that cannot run one
    of them, as the batch simulator cannot run ``mppi``, says so when it runs).
    """
    from ssmr_control.core.laws import ALL_LAW_NAMES

    return p.add_argument("--law", default=default, choices=ALL_LAW_NAMES, help=text)


def add_node_options(
    p: argparse.ArgumentParser, robots: str, controllers: str | None = None
) -> None:
    """``--plant`` and ``--robot-param`` of the fake robot(s) a command starts (``robots``
    names them in the help), and ``--controller-param`` if ``controllers`` names controllers.
    """
    p.add_argument(
        "--plant",
        default="kinematic",
        choices=ROBOT_PLANTS,
        help=f"plant of {robots}: kinematic (eq. 2, the default) or mujoco (physics, slip "
        "emerges; docs/physics.md)",
    )
    params = ([("controller", controllers)] if controllers else []) + [("robot", robots)]
    for node, who in params:
        p.add_argument(
            *(["-p"] if node == "controller" else []),
            f"--{node}-param",
            action="append",
            default=[],
            metavar="NAME:=VALUE",
            help=f"extra parameter of {who} (repeatable)",
        )


def node_params(args: argparse.Namespace) -> tuple[list[str], list[str]]:
    """The ``--controller-param`` and ``--robot-param`` values of :func:`add_node_options`,
    checked (a :class:`~ssmr_control.cli.main.CliError` names the first malformed one, or
    says how to install MuJoCo when ``--plant mujoco`` needs it and it is missing).
    """
    from ssmr_control.cli.main import CliError
    from ssmr_control.orchestration.procs import check_node_params

    check_plant(getattr(args, "plant", "kinematic"))
    try:
        return (check_node_params("--controller-param", getattr(args, "controller_param", [])),
                check_node_params("--robot-param", args.robot_param))
    except ValueError as exc:
        raise CliError(str(exc)) from None


def check_plant(plant: str, what: str = "--plant mujoco") -> None:
    """Raise a :class:`~ssmr_control.cli.main.CliError` saying how to install MuJoCo when
    ``plant`` is ``mujoco`` and the ``mujoco`` package does not import (it is optional).
    """
    if plant != "mujoco":
        return
    from ssmr_control.cli.main import CliError
    from ssmr_control.sim.mujoco_plant import MujocoMissingError, import_mujoco

    try:
        import_mujoco()
    except MujocoMissingError as exc:
        raise CliError(f"{what}: {exc}") from None


def namespace(args: argparse.Namespace) -> str:
    """``--namespace``, normalised (``tb3_0`` -> ``/tb3_0``); a CliError says why it is not a
    ROS namespace.
    """
    from ssmr_control.cli.main import CliError
    from ssmr_control.orchestration.bringup import check_namespace

    try:
        return check_namespace(args.namespace)
    except ValueError as exc:
        raise CliError(f"--namespace: {exc}") from None


def check_faults(faults: str, fault_file: Any) -> None:
    """Raise a :class:`~ssmr_control.cli.main.CliError` unless ``--faults`` (with
    ``--fault-file``) names known profiles with valid settings.
    """
    from ssmr_control.cli.main import CliError
    from ssmr_control.sim.fault_config import FaultConfigError, fault_profile

    try:
        fault_profile(faults, fault_file=str(fault_file) if fault_file else "")
    except FaultConfigError as exc:
        msg = str(exc)
        raise CliError("--" + msg if msg.startswith("faults:") else msg) from None


def command_group(sub: argparse._SubParsersAction, name: str) -> argparse._SubParsersAction:
    """The sub-command action of ``ssmr NAME`` (``sim``, ``bag``), registered before: the
    modules that add a sub-command to a group of another module (``sim plant``, the lab's
    ``sim reproduce`` or ``bag samples``) add it here.
    """
    parser = sub.choices[name]
    for action in parser._actions:   # noqa: SLF001 - argparse keeps sub-parsers only here
        if isinstance(action, argparse._SubParsersAction):
            return action
    raise RuntimeError(f"ssmr {name} has no sub-commands to add to")
