"""``make mutation``: mutation testing of ``ssmr_control/core`` and ``ssmr_control/control``.

mutmut (configured in ``setup.cfg``, section ``[mutmut]``) copies the package into
``mutants/``, where every function of the mutated modules can switch to any of its mutants,
runs the DDS-free tests once to record which tests reach which function, and then runs each
mutant against those tests only, one mutant per core. This script starts it, reads its
verdicts, takes out the mutants listed in ``equivalent.yaml`` (beside this file), prints the
survivors, and prints one JSON line last::

    {"mutants": N, "killed": K, "survived": S, "equivalent": E, "score": K / (N - E), ...}

A mutant counts as killed when a test failed, errored or ran out of time on it. One that no
test reaches counts as survived. After an interrupted run the line also has ``unchecked``,
the mutants without a verdict, and the score is that of the others.

An equivalent mutant is named by its file, its function and the line before and after the
mutation (whitespace collapsed), never by mutmut's number, which changes when the function
does. An entry that matches no surviving mutant (the code changed, or a test now kills it)
is reported as stale.

Usage: ``python test/mutation/run.py [--resume | --survivors] [--min-score 0.9]``.
``--resume`` keeps ``mutants/`` and its verdicts and runs only the mutants without one;
``--survivors`` keeps them too and runs again every mutant that was not killed (after new
tests: mutmut times the new tests first).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
import json
import os
from pathlib import Path
import re
import shutil
import subprocess
import sys
import time

import yaml

REPO = Path(__file__).resolve().parents[2]
WORK = REPO / "mutants"
EQUIVALENT = Path(__file__).resolve().with_name("equivalent.yaml")
#: mutmut's exit codes of a test run that detected the mutant: tests failed (1), pytest's
#: internal error (3), a CPU-time limit or its kill (timeout, or the kill after it).
KILLED = {1, 3, 24, -24, 152, 255, 36, -9, -11}
#: the keys of an entry of equivalent.yaml
KEYS = ("file", "function", "line", "mutant", "reason")


@dataclass(frozen=True)
class Mutant:
    """One mutant: mutmut's name, where it is, what it changes, and its verdict."""

    name: str
    file: str          # repository path, e.g. ssmr_control/core/follower.py
    function: str      # e.g. WaypointFollower._final_approach, or _finish
    line: str          # the original line(s), whitespace collapsed
    mutant: str        # the mutated line(s), whitespace collapsed
    exit_code: int | None

    @property
    def killed(self) -> bool:
        return self.exit_code in KILLED

    @property
    def key(self) -> tuple[str, str, str, str]:
        return (self.file, self.function, self.line, self.mutant)


def _collapse(lines: list[str]) -> str:
    return " / ".join(re.sub(r"\s+", " ", s).strip() for s in lines)


def function_name(mutant_name: str) -> str:
    """``Class.method`` or ``function`` from mutmut's ``pkg.mod.xǁClassǁmethod__mutmut_3`` or
    ``pkg.mod.x_function__mutmut_3``."""
    mangled = mutant_name.rpartition(".")[2].rpartition("__mutmut_")[0]
    if mangled.startswith("xǁ"):
        cls, _, meth = mangled[2:].partition("ǁ")
        return f"{cls}.{meth}"
    return mangled[2:] if mangled.startswith("x_") else mangled


def split_diff(diff: str) -> tuple[str, str]:
    """The removed and the added lines of a unified diff, each collapsed to one string."""
    minus, plus = [], []
    for s in diff.splitlines():
        if s.startswith(("---", "+++", "@@")):
            continue
        if s.startswith("-"):
            minus.append(s[1:])
        elif s.startswith("+"):
            plus.append(s[1:])
    return _collapse(minus), _collapse(plus)


def read_mutants(work: Path = WORK) -> list[Mutant]:
    """Every mutant mutmut made, with its verdict (from ``mutants/**/*.py.meta``)."""
    from mutmut.mutation.diff_apply import get_diff_for_mutant

    out = []
    cwd = os.getcwd()
    os.chdir(work.parent)   # mutmut's paths are relative to the repository
    try:
        for meta in sorted(work.rglob("*.py.meta")):
            path = meta.relative_to(work).as_posix()[:-len(".meta")]
            for name, code in json.loads(meta.read_text())["exit_code_by_key"].items():
                line, mutant = split_diff(get_diff_for_mutant(name, path=path))
                out.append(Mutant(name, path, function_name(name), line, mutant, code))
    finally:
        os.chdir(cwd)
    return out


def load_equivalents(path: Path = EQUIVALENT) -> list[dict[str, str]]:
    """The entries of equivalent.yaml; a clear error for a malformed one."""
    entries = yaml.safe_load(path.read_text()) or []
    if not isinstance(entries, list):
        raise SystemExit(f"{path}: expected a list of entries")
    for i, e in enumerate(entries):
        missing = [k for k in KEYS if not (isinstance(e, dict) and str(e.get(k, "")).strip())]
        if missing:
            raise SystemExit(f"{path}: entry {i + 1} lacks {', '.join(missing)}")
    return entries


def entry_key(e: dict[str, str]) -> tuple[str, str, str, str]:
    return (e["file"], e["function"], _collapse([e["line"]]), _collapse([e["mutant"]]))


def tally(mutants: list[Mutant], entries: list[dict[str, str]]) -> tuple[dict, list, list]:
    """The JSON summary, the surviving non-equivalent mutants, and the stale entries."""
    listed = {entry_key(e) for e in entries}
    checked = [m for m in mutants if m.exit_code is not None]
    killed = [m for m in checked if m.killed]
    equivalent = [m for m in checked if not m.killed and m.key in listed]
    survived = [m for m in checked if not m.killed and m.key not in listed]
    used = {m.key for m in equivalent}
    stale = [e for e in entries if entry_key(e) not in used]
    counted = len(checked) - len(equivalent)
    summary = {"mutants": len(mutants), "killed": len(killed), "survived": len(survived),
               "equivalent": len(equivalent),
               "score": round(len(killed) / counted, 4) if counted else 0.0}
    if len(checked) < len(mutants):       # an interrupted run: the score is of those checked
        summary["unchecked"] = len(mutants) - len(checked)
    return summary, survived, stale


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--resume", action="store_true",
                    help="keep mutants/ and the verdicts it holds")
    ap.add_argument("--survivors", action="store_true",
                    help="keep mutants/ and run again the mutants that were not killed")
    ap.add_argument("--min-score", type=float, default=0.90,
                    help="exit 1 below this score (default 0.90)")
    ap.add_argument("--max-children", type=int, default=os.cpu_count() or 1,
                    help="mutants tested at once (default: one per core)")
    args = ap.parse_args(argv)
    entries = load_equivalents()
    names = []
    if args.survivors:
        names = [m.name for m in read_mutants() if not m.killed]
    elif not args.resume and WORK.exists():
        shutil.rmtree(WORK)
    WORK.mkdir(exist_ok=True)
    log = WORK / "mutmut-run.log"
    mutmut = Path(sys.executable).with_name("mutmut")
    t0 = time.monotonic()
    print(f"mutmut run on {args.max_children} core(s); its output goes to {log.relative_to(REPO)}",
          flush=True)
    with log.open("w") as f:
        rc = subprocess.call([str(mutmut), "run", "--max-children", str(args.max_children),
                              *names],
                             cwd=REPO, stdout=f, stderr=subprocess.STDOUT)
    seconds = time.monotonic() - t0
    if rc != 0:
        print(log.read_text()[-4000:], file=sys.stderr)
        print(f"mutmut run failed (exit {rc}); see {log}", file=sys.stderr)
        return 2
    mutants = read_mutants()
    summary, survived, stale = tally(mutants, entries)
    unchecked = [m for m in mutants if m.exit_code is None]
    if unchecked:
        print(f"{len(unchecked)} mutants have no verdict (mutmut stopped early?)", file=sys.stderr)
    for m in survived:
        why = "no test reaches it" if m.exit_code in (33, 5) else "survived"
        print(f"{why}: {m.file} {m.function}: {m.line}  ->  {m.mutant}")
    for e in stale:
        print(f"stale entry in {EQUIVALENT.name}: {e['file']} {e['function']}: {e['line']} -> "
              f"{e['mutant']}")
    print(f"{len(mutants)} mutants in {seconds:.0f} s; load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    summary["seconds"] = round(seconds)
    print(json.dumps(summary), flush=True)
    return 0 if summary["score"] >= args.min_score and not unchecked else 1


if __name__ == "__main__":
    sys.exit(main())
