"""YAML way-point missions: load and dump (the data type is :mod:`ssmr_control.core.mission`).

A mission file::

    name: paper_case2
    tolerance: 0.1            # epsilon: switch to the next way-point when Sigma < epsilon
    goal_tolerance: 0.001     # stop at the last way-point when Sigma < goal_tolerance
    start: {x: 0.0, y: 0.0, theta: 0.5}   # optional, used by simulation
    waypoints:
      - {x: 1.0, y: 0.73, theta: 0.44}

Validation happens on load and is all-or-nothing: a mission is either valid as a whole or
rejected with a :class:`MissionError` naming the file, the way-point index and the field.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from ssmr_control.core.mission import (
    MAX_COORD,
    MAX_WAYPOINTS,
    ORIGIN,
    Mission,
    MissionError,
    parse_mission,
)

__all__ = [
    "Mission", "MissionError", "load_mission", "parse_mission", "mission_from_text",
    "dump_mission", "MAX_COORD", "MAX_WAYPOINTS", "ORIGIN", "SAFE_LOADER", "yaml_data",
    "read_text",
]


#: libyaml's safe loader when PyYAML has it (a 10 000-way-point file: 1 s instead of 6 s here);
#: like ``yaml.SafeLoader`` it builds plain data only (no Python objects).
SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def yaml_data(text: str, source: str, error: type[Exception]) -> Any:
    """YAML text as plain data (the safe loader); bad YAML raises ``error`` naming ``source``."""
    try:
        return yaml.load(text, Loader=SAFE_LOADER)  # noqa: S506  (a safe loader)
    except yaml.YAMLError as exc:
        raise error(f"{source}: not valid YAML: {exc}") from None


def read_text(path: str | Path, error: type[Exception]) -> str:
    """A UTF-8 file's text; an unreadable file raises ``error`` naming it."""
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"{p}: cannot read: {exc}") from None


def mission_from_text(text: str, source: str = "<memory>") -> Mission:
    """Parse and validate mission YAML text (the safe loader: plain data only)."""
    return parse_mission(yaml_data(text, source, MissionError), source)


def load_mission(path: str | Path) -> Mission:
    """Load and validate a mission file."""
    return mission_from_text(read_text(path, MissionError), str(Path(path)))


def dump_mission(mission: Mission) -> str:
    """Mission as YAML text that :func:`mission_from_text` reads back to an equal mission."""
    return yaml.safe_dump(mission.to_dict(), sort_keys=False)
