"""The suite's own default (``test/conftest.py``): every core, each module's DDS tests in turn.

A module's DDS tests share its domain and fixtures, so they run on one worker one after another.
Two modules' DDS tests may run at once, but never on the same domain. This runs a small suite
with the real conftest in a child pytest and checks where, when and on which domain its tests ran.
"""

from __future__ import annotations

import fcntl
import json
import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest

HERE = Path(__file__).resolve().parent

_LOG = '''
import json, os, time

def log(kind, k):
    t0 = time.monotonic()
    time.sleep(float(os.environ.get("HOLD", "0.3")))
    with open(os.environ["LOG"], "a") as f:
        f.write(json.dumps({"kind": kind, "k": k, "worker": os.environ.get("PYTEST_XDIST_WORKER", "-"),
                            "domain": os.environ["ROS_DOMAIN_ID"], "run": os.environ.get("RUN", ""),
                            "t0": t0, "t1": time.monotonic()}) + "\\n")
'''

_TESTS = '''
import pytest
from _log import log

@pytest.mark.dds
@pytest.mark.parametrize("k", range(4))
def test_dds(k):
    log("dds-{m}", k)

@pytest.mark.parametrize("k", range(4))
def test_plain(k):
    log("plain", k)
'''


def _small_suite(where: Path, modules: str = "ab") -> None:
    """A suite of mixed modules beside a copy of the real conftest."""
    where.mkdir(parents=True, exist_ok=True)
    shutil.copy(HERE / "conftest.py", where / "conftest.py")
    (where / "pytest.ini").write_text(
        (HERE.parent / "pytest.ini").read_text().replace("testpaths = test", "testpaths = ."))
    (where / "_log.py").write_text(_LOG)
    for m in modules:
        (where / f"test_mixed_{m}.py").write_text(_TESTS.replace("{m}", m))


def _env(log: Path, **extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTEST_ADDOPTS", "PYTEST_XDIST_WORKER", "PYTEST_XDIST_WORKER_COUNT",
                        "SSMR_TEST_DOMAIN_ID")}
    env["LOG"] = str(log)
    env.update(extra)
    return env


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="one core: the suite runs in one process")
def test_each_modules_dds_tests_run_in_turn_on_one_worker_and_modules_at_once_on_own_domains(
        tmp_path: Path) -> None:
    pytest.importorskip("xdist")
    _small_suite(tmp_path)
    log = tmp_path / "log.jsonl"
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:randomly"],
                       cwd=tmp_path, env=_env(log), capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    rows = [json.loads(line) for line in log.read_text().splitlines()]
    assert len(rows) == 16
    assert all(r["worker"].startswith("gw") for r in rows), rows  # distributed ...
    for m in "ab":  # ... each module's DDS tests on one worker, one after another, one domain
        dds = sorted((r for r in rows if r["kind"] == f"dds-{m}"), key=lambda r: r["t0"])
        assert len({r["worker"] for r in dds}) == 1, dds
        assert len({r["domain"] for r in dds}) == 1, dds
        assert all(a["t1"] <= b["t0"] for a, b in zip(dds, dds[1:])), dds
    a, b = ([r for r in rows if r["kind"] == f"dds-{m}"] for m in "ab")
    # the two modules ran at once (each worker took one), on two domains
    assert a[0]["worker"] != b[0]["worker"], rows
    assert a[0]["domain"] != b[0]["domain"], rows
    # the DDS groups went out first: each worker that ran one began with it
    for w in {r["worker"] for r in rows if r["kind"] != "plain"}:
        first = min((r for r in rows if r["worker"] == w), key=lambda r: r["t0"])
        assert first["kind"].startswith("dds"), rows
    # the plain tests spread over the workers
    assert len({r["worker"] for r in rows if r["kind"] == "plain"}) >= 2, rows
    # every test ran on a domain of the suite's range
    assert all(61 <= int(r["domain"]) <= 101 for r in rows), rows


def test_two_runs_side_by_side_never_share_a_domain(tmp_path: Path) -> None:
    """Two runs of the suite at once, with all but two of the domains locked by a third party:
    every module of both runs takes one of the two free domains, and two modules that run at the
    same time never share one (a pid-chosen domain would ignore the locks)."""
    locks = tmp_path / "locks"
    locks.mkdir()
    free = {"70", "71"}
    held = []
    for d in range(61, 102):
        if str(d) not in free:
            fd = os.open(locks / f"{d}.lock", os.O_CREAT | os.O_RDWR)
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            held.append(fd)
    log = tmp_path / "log.jsonl"
    runs = []
    try:
        for run in "12":
            _small_suite(tmp_path / run, modules="abc")
            runs.append(subprocess.Popen(
                [sys.executable, "-m", "pytest", "-q", "-n", "0", "-p", "no:randomly"],
                cwd=tmp_path / run,
                env=_env(log, RUN=run, HOLD="0.15", SSMR_TEST_LOCK_DIR=str(locks)),
                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True))
        for p in runs:
            out, _ = p.communicate(timeout=120)
            assert p.returncode == 0, out
    finally:
        for fd in held:
            os.close(fd)
    rows = [json.loads(line) for line in log.read_text().splitlines()]
    assert len(rows) == 2 * 3 * 8
    assert {r["domain"] for r in rows} <= free, rows
    # a module's span: from its first DDS test's start to its last one's end
    spans: dict[tuple[str, str], list[float]] = {}
    domain: dict[tuple[str, str], str] = {}
    for r in rows:
        if r["kind"] == "plain":
            continue
        key = (r["run"], r["kind"])
        span = spans.setdefault(key, [r["t0"], r["t1"]])
        span[0], span[1] = min(span[0], r["t0"]), max(span[1], r["t1"])
        assert domain.setdefault(key, r["domain"]) == r["domain"], rows
    overlapping = [(a, b) for a in spans if a[0] == "1" for b in spans if b[0] == "2"
                   if spans[a][0] < spans[b][1] and spans[b][0] < spans[a][1]]
    assert overlapping, spans          # the two runs did run at the same time
    for a, b in overlapping:
        assert domain[a] != domain[b], (a, b, domain)


def test_the_suite_runs_without_xdist(tmp_path: Path) -> None:
    """``-p no:xdist`` runs everything in this process (it used to stop with an INTERNALERROR
    where the conftest asked for xdist's ``dist`` option)."""
    _small_suite(tmp_path)
    log = tmp_path / "log.jsonl"
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:xdist"],
                       cwd=tmp_path, env=_env(log, HOLD="0"), capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    rows = [json.loads(line) for line in log.read_text().splitlines()]
    assert len(rows) == 16 and all(r["worker"] == "-" for r in rows), rows
