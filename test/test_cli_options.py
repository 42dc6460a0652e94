"""Every numeric option of every ``ssmr`` command refuses a bad value at parse time: exit
status 2, argparse's one usage error naming the option, no traceback.

The parser is walked, not listed by hand, so a command added later is covered too.
"""

from __future__ import annotations

import argparse
from typing import Iterator

import pytest

from ssmr_control.cli.main import build_parser, main

BAD = ("nan", "inf", "-inf", "foo")


def _leaves(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()
            ) -> Iterator[tuple[tuple[str, ...], argparse.ArgumentParser]]:
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield path, parser
    for a in subs:
        for name, child in a.choices.items():
            yield from _leaves(child, path + (name,))


def _filler(action: argparse.Action) -> list[str]:
    n = action.nargs if isinstance(action.nargs, int) else 1
    return ["1"] * n


def _numeric(action: argparse.Action) -> bool:
    return action.type is not None and getattr(action.type, "__name__", "") in (
        "finite_float", "float", "int", "parse") and bool(action.option_strings)


def _cases() -> Iterator[tuple[tuple[str, ...], str, int, list[str]]]:
    for path, leaf in _leaves(build_parser()):
        if path[:1] == ("node",):
            continue
        required: list[str] = []
        for a in leaf._actions:
            if not a.option_strings and a.nargs != argparse.REMAINDER and a.dest != "help":
                required += _filler(a)
            elif a.required:
                required += [a.option_strings[0], *_filler(a)]
        for a in leaf._actions:
            if _numeric(a):
                yield path, a.option_strings[0], len(_filler(a)), required


CASES = list(_cases())


def test_the_walk_finds_the_numeric_options():
    names = {(" ".join(p), o) for p, o, _, _ in CASES}
    assert ("bag simulate", "--t-max") in names and ("bringup", "--timeout") in names
    assert len(names) > 50


@pytest.mark.parametrize("path, option, nargs, required", CASES,
                         ids=[f"{' '.join(p)} {o}" for p, o, _, _ in CASES])
def test_a_bad_number_is_a_usage_error(path, option, nargs, required, capsys):
    for bad in BAD:
        with pytest.raises(SystemExit) as exc:
            main([*path, *required, option, *[bad] * nargs])
        err = capsys.readouterr().err
        assert exc.value.code == 2, (bad, err)
        assert "Traceback" not in err and "error:" in err and option.lstrip("-") in err, err


def test_controller_parameters_are_name_colon_equals_value_on_every_command(tmp_path):
    """``-p NAME:=VALUE``, as ROS writes it, for the bag commands as for bringup; the older
    ``NAME=VALUE`` of the bag commands is still read."""
    from ssmr_control.cli.bags import _parse_params
    from ssmr_control.cli.main import CliError

    assert _parse_params(["k1:=2.5", "v_max=0.15"]) == {"k1": 2.5, "v_max": 0.15}
    with pytest.raises(CliError, match="expected NAME:=VALUE"):
        _parse_params(["k1"])
    bringup = build_parser().parse_args(["bringup", "--mission", "m.yaml", "-p", "k1:=2",
                                         "--controller-param", "k2:=3"])
    assert bringup.controller_param == ["k1:=2", "k2:=3"]


def test_sim_takes_the_same_parameter_syntax(capsys):
    import json
    from pathlib import Path

    mission = str(Path(__file__).resolve().parents[1] / "config" / "missions" / "paper_case1.yaml")
    runs = []
    for extra in (["-p", "k_rho:=1.5"], ["--k-rho", "1.5"], []):
        assert main(["sim", "mission", mission, "--json", *extra]) == 0
        runs.append(json.loads(capsys.readouterr().out))
    assert runs[0] == runs[1] and runs[0]["t_end"] != runs[2]["t_end"]
    assert main(["sim", "mission", mission, "-p", "k_rho=1.5"]) == 2
    assert "expected NAME:=VALUE" in capsys.readouterr().err
