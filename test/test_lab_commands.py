"""The lab's commands join ``ssmr`` through entry points, and a runtime without the lab says
where they went.

The lab (``lab/``, package ``ssmr_lab``) registers ``bench``, ``tune``, ``fleet``, ``soak``,
``sim region``, ``sim reproduce``, ``sim robot``, ``sim slip`` and ``bag samples`` in the
entry-point group ``ssmr_control.commands``; ``ssmr_control.cli.main`` loads the group. With the group empty
(a runtime installed on its own: hidden here by replacing the loader) each of them prints one
line naming the lab and exits 2, and the runtime's own commands still run.
"""

from __future__ import annotations

import argparse
from importlib import metadata

import pytest

from ssmr_control.cli import main as cli_main
from ssmr_control.cli.main import COMMANDS_GROUP, LAB_COMMANDS, build_parser, main

#: One argv per lab command, complete enough to reach the command with the lab installed.
ARGV = {
    ("bench",): ["bench", "--help"],
    ("tune",): ["tune", "--help"],
    ("fleet",): ["fleet", "--help"],
    ("soak",): ["soak", "--help"],
    ("sim", "region"): ["sim", "region", "--help"],
    ("sim", "reproduce"): ["sim", "reproduce", "--help"],
    ("sim", "robot"): ["sim", "robot", "--help"],
    ("sim", "slip"): ["sim", "slip", "--help"],
    ("bag", "samples"): ["bag", "samples", "--help"],
}


def _commands(parser: argparse.ArgumentParser) -> set[tuple[str, ...]]:
    """Every command path of ``parser`` (``("sim", "robot")``)."""
    out: set[tuple[str, ...]] = set()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, child in action.choices.items():
                out.add((name,))
                out |= {(name, *rest) for rest in _commands(child)}
    return out


def test_the_lab_registers_each_of_its_commands_through_the_entry_point_group():
    entries = {ep.value for ep in metadata.entry_points(group=COMMANDS_GROUP)}
    assert entries and all(v.startswith("ssmr_lab.cli.") for v in entries), entries
    assert set(ARGV) == set(LAB_COMMANDS)
    assert set(LAB_COMMANDS) <= _commands(build_parser())


@pytest.mark.parametrize("words", LAB_COMMANDS, ids=" ".join)
def test_a_lab_command_runs_with_the_lab_installed(words, capsys):
    with pytest.raises(SystemExit) as exc:
        main(ARGV[words])
    assert exc.value.code == 0
    assert f"usage: ssmr {' '.join(words)}" in capsys.readouterr().out


@pytest.fixture
def no_lab(monkeypatch):
    """The runtime on its own: the entry-point group has no entries."""
    monkeypatch.setattr(cli_main, "command_entries", lambda: [])


def test_without_the_lab_the_runtime_has_none_of_its_commands(no_lab):
    commands = _commands(build_parser())
    assert not set(LAB_COMMANDS) & commands
    assert {("sim", "mission"), ("sim", "plant"), ("bag", "info"), ("bringup",),
            ("calibrate",)} <= commands


@pytest.mark.parametrize("words", LAB_COMMANDS, ids=" ".join)
def test_without_the_lab_a_lab_command_says_where_it_went(no_lab, words, capsys):
    assert main([*ARGV[words][:-1], "--json"]) == 2
    out = capsys.readouterr()
    assert out.out == ""
    lines = out.err.splitlines()
    assert lines == [f"ssmr {' '.join(words)}: part of the lab: lab/ in the repository; "
                     "`make venv` installs it"]


def test_without_the_lab_the_runtime_commands_still_run(no_lab, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["sim", "--help"])
    assert exc.value.code == 0
    assert "reproduce" not in capsys.readouterr().out
    # a command that is neither the runtime's nor the lab's is still argparse's usage error
    with pytest.raises(SystemExit) as exc:
        main(["no-such-command"])
    assert exc.value.code == 2


def test_a_lab_entry_that_does_not_load_leaves_the_other_commands_running(monkeypatch, capsys):
    """A lab installed from another checkout may name a module this one does not have: that
    entry is left out with one warning, every other command (and the lab's others) still run,
    and its own command says it is part of the lab."""
    real = list(metadata.entry_points(group=COMMANDS_GROUP))
    broken = metadata.EntryPoint(name="zz_gone", value="ssmr_lab.cli.no_such_module:register",
                                 group=COMMANDS_GROUP)
    monkeypatch.setattr(cli_main.metadata, "entry_points",
                        lambda group: [*real, broken] if group == COMMANDS_GROUP else [])
    registers = cli_main.command_entries()
    assert len(registers) == len(real)
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'zz_gone'" in err and "make venv" in err
    with pytest.raises(SystemExit) as exc:
        main(["sim", "reproduce", "--help"])
    assert exc.value.code == 0
