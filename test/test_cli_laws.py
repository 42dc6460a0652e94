"""``--law`` takes the same names on every ``ssmr`` command as the controller node's ``law``
parameter (:data:`~ssmr_control.core.laws.ALL_LAW_NAMES`), ``mppi`` included; a command
that cannot run one of them says so in one line, exit status 2.

The parser is walked, not listed by hand, so a command added later is covered too.
"""

from __future__ import annotations

import argparse
import json
from typing import Iterator

from conftest import MISSIONS
import pytest

from ssmr_control.cli.main import build_parser, main
from ssmr_control.core.laws import ALL_LAW_NAMES, LAW_NAMES

START = ("1", "0.5", "0")
#: mppi plans at every command: a coarse command period keeps the runs short.
FAST = ("--t-max", "2", "--control-dt", "0.1")


def _law_options(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()
                 ) -> Iterator[tuple[str, argparse.Action]]:
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            for name, child in a.choices.items():
                yield from _law_options(child, path + (name,))
        elif "--law" in a.option_strings:
            yield " ".join(path), a


def test_every_law_option_takes_every_law():
    found = dict(_law_options(build_parser()))
    assert {"sim posture", "sim mission", "sim region", "bringup", "replay",
            "bag simulate"} <= set(found)
    for command, action in found.items():
        assert tuple(action.choices or ()) == ALL_LAW_NAMES, command


def test_an_unknown_law_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["sim", "posture", "--start", *START, "--law", "nope"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "--law" in err and "nope" in err and "Traceback" not in err


def _json(capsys, *argv):
    assert main([*argv, "--json"]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.strip()]
    assert len(lines) == 1
    return json.loads(lines[0])


def test_sim_posture_runs_mppi(capsys):
    from ssmr_control.core import Pose, make_law
    from ssmr_control.core.sim import PostureSummary, simulate_posture

    r = _json(capsys, "sim", "posture", "--start", *START, "--law", "mppi", *FAST)
    assert r["law"] == "mppi"
    assert r["sigma_ss"] < 0.9 * r["sigma_i"]      # it drove towards the goal
    traj = simulate_posture(make_law("mppi"), Pose(1.0, 0.5, 0.0), t_max=2.0, control_dt=0.1)
    assert r["sigma_ss"] == PostureSummary.of(traj).sigma_ss
    assert main(["sim", "posture", "--start", *START, "--law", "mppi", *FAST]) == 0
    assert "law mppi" in capsys.readouterr().out


def test_sim_compare_starts_mppi_afresh_for_every_case(capsys):
    from ssmr_control.sim.runs import TABLE2_STARTS

    r = _json(capsys, "sim", "compare", "--table2", "--laws", "robust,mppi", *FAST)
    runs = r["table2"]["laws"]["mppi"]
    assert len(runs) == 5
    for start, run in zip(TABLE2_STARTS[:2], runs[:2]):
        alone = _json(capsys, "sim", "posture", "--start", *map(str, start), "--law", "mppi",
                      *FAST)
        assert run["sigma_ss"] == alone["sigma_ss"]


def test_sim_mission_and_bag_simulate_run_mppi(tmp_path, capsys):
    m = _json(capsys, "sim", "mission", str(MISSIONS / "paper_case2.yaml"), "--law", "mppi",
              *FAST)
    assert m["law"] == "mppi" and m["path_length"] > 0.1
    assert main(["bag", "simulate", str(MISSIONS / "paper_case2.yaml"), str(tmp_path / "b"),
                 "--law", "mppi", "--t-max", "2", "--rate", "10"]) == 0
    assert "mppi on paper_case2" in capsys.readouterr().out


def test_region_says_in_one_line_that_the_batch_simulator_cannot_run_mppi(capsys):
    assert main(["sim", "region", "--law", "mppi", "--grid", "2", "--thetas", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ssmr: error: --law mppi") and err.count("\n") == 1
    assert all(n in err for n in LAW_NAMES) and "Traceback" not in err
