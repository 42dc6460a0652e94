"""Stand-ins for ``launch`` and ``launch_ros``, which are not installed here, for the tests
that load the launch files (test_launch_respawn.py, test_robot_launch.py).

Each stand-in records what the launch file asks for (its arguments); a launch file loaded
through :func:`load_launch_file` builds its description from them, and the test reads it back.
"""

from __future__ import annotations

import importlib.util
import sys
import types
from typing import Any

from conftest import REPO
import pytest


class Recorded:
    """Any launch action or description: its positional and keyword arguments."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args, self.kwargs = args, kwargs


class Config:
    """``LaunchConfiguration``: resolves to the value given to the launch, else ``""``."""

    values: dict[str, str] = {}

    def __init__(self, name: str) -> None:
        self.name = name

    def perform(self, context: Any) -> str:
        return self.values.get(self.name, "")


def _stub(monkeypatch: pytest.MonkeyPatch, name: str, **attrs: Any) -> None:
    mod = types.ModuleType(name)
    for k, v in attrs.items():
        setattr(mod, k, v)
    monkeypatch.setitem(sys.modules, name, mod)


def load_launch_file(monkeypatch: pytest.MonkeyPatch, filename: str,
                     given: dict[str, str]) -> Any:
    """Load ``launch/<filename>`` against the stand-ins, with the launch arguments ``given``."""
    _stub(monkeypatch, "launch", LaunchDescription=Recorded)
    _stub(monkeypatch, "launch.actions", LogInfo=Recorded, TimerAction=Recorded,
          Shutdown=Recorded, DeclareLaunchArgument=Recorded, OpaqueFunction=Recorded)
    _stub(monkeypatch, "launch.substitutions", LaunchConfiguration=Config)
    _stub(monkeypatch, "launch_ros")
    _stub(monkeypatch, "launch_ros.actions", Node=Recorded)
    _stub(monkeypatch, "ament_index_python")
    _stub(monkeypatch, "ament_index_python.packages",
          get_package_share_directory=lambda package: str(REPO))
    monkeypatch.setattr(Config, "values", given)
    spec = importlib.util.spec_from_file_location(filename.replace(".", "_"),
                                                  REPO / "launch" / filename)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
