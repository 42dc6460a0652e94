"""``make mutation``'s reader (test/mutation/run.py): how a mutant is named, how the equivalent
list matches it, and the summary it prints."""

from __future__ import annotations

import importlib.util
from pathlib import Path
import sys

import pytest

RUN = Path(__file__).resolve().parent / "mutation" / "run.py"
spec = importlib.util.spec_from_file_location("mutation_run", RUN)
assert spec is not None and spec.loader is not None
run = importlib.util.module_from_spec(spec)
sys.modules["mutation_run"] = run     # (dataclasses look their module up)
spec.loader.exec_module(run)


def test_names_and_diffs():
    assert run.function_name("ssmr_control.control.guard.xǁOdomGuardǁcheck__mutmut_12") == \
        "OdomGuard.check"
    assert run.function_name("ssmr_control.core.follower.x__finish__mutmut_3") == "_finish"
    diff = ("--- a.py\n+++ a.py\n@@ -1,3 +1,3 @@\n def f(x):\n-    return  x * 2\n"
            "+    return x / 2\n")
    assert run.split_diff(diff) == ("return x * 2", "return x / 2")


def _m(name: str, line: str, mutant: str, code: int) -> object:
    return run.Mutant(name, "ssmr_control/core/x.py", "f", line, mutant, code)


def test_the_summary_takes_out_listed_survivors_and_reports_stale_entries():
    mutants = [_m("a", "v = min(a, b)", "v = b", 0), _m("b", "y = 1", "y = 2", 1),
               _m("c", "z = 1", "z = 2", 0), _m("d", "w = 1", "w = 2", 33),
               _m("e", "t = 1", "t = 2", -24)]
    entries = [
        {"file": "ssmr_control/core/x.py", "function": "f", "line": "v  = min(a, b)",
         "mutant": "v = b", "reason": "r"},
        {"file": "ssmr_control/core/x.py", "function": "f", "line": "y = 1", "mutant": "y = 2",
         "reason": "killed: stale"},
    ]
    summary, survived, stale = run.tally(mutants, entries)
    assert summary == {"mutants": 5, "killed": 2, "survived": 2, "equivalent": 1,
                       "score": 0.5}
    assert [m.name for m in survived] == ["c", "d"]
    assert stale == [entries[1]]
    summary, _, _ = run.tally(mutants + [_m("f", "u = 1", "u = 2", None)], entries)
    assert summary["unchecked"] == 1 and summary["score"] == 0.5 and summary["mutants"] == 6


def test_a_malformed_entry_is_refused_with_its_number(tmp_path):
    bad = tmp_path / "eq.yaml"
    bad.write_text("- file: a.py\n  function: f\n  line: x = 1\n  mutant: x = 2\n")
    with pytest.raises(SystemExit, match="entry 1 lacks reason"):
        run.load_equivalents(bad)


def test_the_committed_list_is_well_formed():
    entries = run.load_equivalents()
    assert len({run.entry_key(e) for e in entries}) == len(entries)
