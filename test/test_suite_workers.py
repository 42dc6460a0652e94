"""The suite's own default (``test/conftest.py``): every core, each module's DDS tests in turn.

A module's DDS tests share its domain and fixtures, so they run on one worker one after another.
Two modules' DDS tests may run at once, but never on the same domain. This runs a small suite
with the real conftest in a child pytest and checks where, when and on which domain its tests ran.
"""

from __future__ import annotations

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
    time.sleep(0.3)
    with open(os.environ["LOG"], "a") as f:
        f.write(json.dumps({"kind": kind, "k": k, "worker": os.environ.get("PYTEST_XDIST_WORKER", "-"),
                            "domain": os.environ["ROS_DOMAIN_ID"],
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


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="one core: the suite runs in one process")
def test_each_modules_dds_tests_run_in_turn_on_one_worker_and_modules_at_once_on_own_domains(
        tmp_path: Path) -> None:
    pytest.importorskip("xdist")
    shutil.copy(HERE / "conftest.py", tmp_path / "conftest.py")
    (tmp_path / "pytest.ini").write_text(
        (HERE.parent / "pytest.ini").read_text().replace("testpaths = test", "testpaths = ."))
    (tmp_path / "_log.py").write_text(_LOG)
    for m in "ab":
        (tmp_path / f"test_mixed_{m}.py").write_text(_TESTS.replace("{m}", m))
    log = tmp_path / "log.jsonl"
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTEST_ADDOPTS", "PYTEST_XDIST_WORKER", "SSMR_TEST_DOMAIN_ID")}
    env["LOG"] = str(log)
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:randomly"],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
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
