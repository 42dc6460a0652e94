"""``sim.launch.py`` restarts a crashed controller a bounded number of times, never after a
parameter error, with a progress file of its own per launch.

``launch`` and ``launch_ros`` are not installed here: the test gives the launch file minimal
stand-ins (launch_stubs.py) that record what it asks for (the actions and their arguments) and checks that. The
controller's exits are played through the ``on_exit`` callable it hands launch_ros's ``Node``
(launch calls it with the ProcessExited event, which has ``returncode``, and the context, which
has ``is_shutdown``).
"""

from __future__ import annotations

from pathlib import Path
import types
from typing import Any

from launch_stubs import load_launch_file
import pytest


def _actions(monkeypatch: pytest.MonkeyPatch, given: dict[str, str]) -> list[Any]:
    mod = load_launch_file(monkeypatch, "sim.launch.py", given)
    return mod._nodes(types.SimpleNamespace(launch_configurations={}))


def _node(actions: list[Any], name: str) -> dict[str, Any]:
    return next(a.kwargs for a in actions if a.kwargs.get("name") == name)


def _exit(ctl: dict[str, Any], returncode: int, shutting_down: bool = False) -> list[Any]:
    """What the launch does when the controller of ``ctl`` exits with ``returncode``."""
    event = types.SimpleNamespace(returncode=returncode)
    return ctl["on_exit"](event, types.SimpleNamespace(is_shutdown=shutting_down))


def _restarted(actions: list[Any]) -> dict[str, Any] | None:
    """The controller a TimerAction among ``actions`` starts again, else None."""
    for a in actions:
        if "period" in a.kwargs:
            assert a.kwargs["period"] > 0.0
            (node,) = a.kwargs["actions"]
            return node.kwargs
    return None


def _stops(actions: list[Any]) -> bool:
    return any("reason" in a.kwargs for a in actions)


def _log(actions: list[Any]) -> str:
    return " ".join(a.kwargs["msg"] for a in actions if "msg" in a.kwargs)


def test_only_the_controller_is_restarted_and_not_by_launch_itself(monkeypatch):
    actions = _actions(monkeypatch, {})
    ctl, robot = _node(actions, "controller"), _node(actions, "fake_robot")
    assert callable(ctl["on_exit"]) and not ctl.get("respawn")
    assert "on_exit" not in robot and not robot.get("respawn")


@pytest.mark.parametrize("returncode", [1, -9, -11])
def test_a_crashed_controller_is_restarted_a_bounded_number_of_times_then_the_launch_stops(
        monkeypatch, returncode):
    from ssmr_control.control.launch_args import RESPAWN_MAX

    ctl = _node(_actions(monkeypatch, {}), "controller")
    first = ctl
    for k in range(1, RESPAWN_MAX + 1):
        acts = _exit(ctl, returncode)
        again = _restarted(acts)
        assert again is not None and not _stops(acts), _log(acts)
        assert f"restart {k} of at most {RESPAWN_MAX}" in _log(acts)
        assert again["parameters"] == first["parameters"] and again["name"] == "controller"
        ctl = again
    acts = _exit(ctl, returncode)
    assert _restarted(acts) is None and _stops(acts)
    assert f"after {RESPAWN_MAX} restart(s)" in _log(acts)


def test_a_parameter_error_is_not_retried_and_stops_the_launch(monkeypatch):
    ctl = _node(_actions(monkeypatch, {}), "controller")
    acts = _exit(ctl, 2)
    assert _restarted(acts) is None and _stops(acts)
    assert "refused its parameters" in _log(acts) and "not restarted" in _log(acts)


def test_a_clean_end_and_the_launch_shutting_down_restart_nothing(monkeypatch):
    ctl = _node(_actions(monkeypatch, {}), "controller")
    acts = _exit(ctl, 0)
    assert _restarted(acts) is None and not _stops(acts) and "ended cleanly" in _log(acts)
    assert _exit(ctl, 1, shutting_down=True) == []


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


def test_the_launch_description_declares_every_argument_unset_then_the_nodes(monkeypatch):
    """generate_launch_description: one DeclareLaunchArgument per launch argument, in order,
    each defaulting to "not given" with its description, and then the function that makes the
    nodes (``_nodes``) from the resolved arguments."""
    from ssmr_control.control.launch_args import LAUNCH_ARGUMENTS, NOT_GIVEN

    mod = load_launch_file(monkeypatch, "sim.launch.py", {})
    (entities,) = mod.generate_launch_description().args
    *declared, opaque = entities
    assert [d.args for d in declared] == [(a.name,) for a in LAUNCH_ARGUMENTS]
    assert [d.kwargs for d in declared] == [
        {"default_value": NOT_GIVEN, "description": a.description} for a in LAUNCH_ARGUMENTS]
    assert opaque.kwargs == {"function": mod._nodes}
