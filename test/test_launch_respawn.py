"""``sim.launch.py`` respawns the controller with a progress file of its own per launch.

``launch`` and ``launch_ros`` are not installed here: the test gives the launch file minimal
stand-ins that record what it asks for (the actions and their arguments) and checks that.
"""

from __future__ import annotations

import importlib.util
import sys
import types
from pathlib import Path
from typing import Any

import pytest

from conftest import REPO


class _Recorded:
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args, self.kwargs = args, kwargs


class _Config:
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


def _actions(monkeypatch: pytest.MonkeyPatch, given: dict[str, str]) -> list[Any]:
    _stub(monkeypatch, "launch")
    _stub(monkeypatch, "launch.actions", LogInfo=_Recorded)
    _stub(monkeypatch, "launch.substitutions", LaunchConfiguration=_Config)
    _stub(monkeypatch, "launch_ros")
    _stub(monkeypatch, "launch_ros.actions", Node=_Recorded)
    _stub(monkeypatch, "ament_index_python")
    _stub(
        monkeypatch, "ament_index_python.packages", get_package_share_directory=lambda p: str(REPO)
    )
    monkeypatch.setattr(_Config, "values", given)
    spec = importlib.util.spec_from_file_location(
        "sim_launch_respawn", REPO / "launch" / "sim.launch.py"
    )
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    context = types.SimpleNamespace(launch_configurations={})
    return mod._nodes(context)


def _node(actions: list[Any], name: str) -> dict[str, Any]:
    return next(a.kwargs for a in actions if a.kwargs.get("name") == name)


def test_the_controller_respawns_and_the_fake_robot_does_not(monkeypatch):
    actions = _actions(monkeypatch, {})
    ctl, robot = _node(actions, "controller"), _node(actions, "fake_robot")
    assert ctl["respawn"] is True and ctl["respawn_delay"] > 0.0
    assert robot.get("respawn") is False


def test_each_launch_has_its_own_state_file_and_a_params_file_wins(monkeypatch, tmp_path):
    first = _node(_actions(monkeypatch, {}), "controller")["parameters"]
    second = _node(_actions(monkeypatch, {}), "controller")["parameters"]
    files = [p[0]["state_file"] for p in (first, second)]
    assert files[0] != files[1] and all(Path(f).name == "controller.progress.json" for f in files)
    pf = tmp_path / "p.yaml"
    pf.write_text(
        "controller:\n  ros__parameters:\n    state_file: /var/lib/robot/progress.json\n"
    )
    params = _node(_actions(monkeypatch, {"params_file": str(pf)}), "controller")["parameters"]
    # rcl applies the entries in order: the params file comes after the launch's default
    assert isinstance(params[0], dict) and params.index(str(pf)) > 0
