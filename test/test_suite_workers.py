"""The suite's own default (``test/conftest.py``): every core, the DDS tests on one worker in turn.

The DDS tests share the loopback participants and time their discovery, so no two of them may
run at once. This runs a small suite with the real conftest in a child pytest and checks where
and when its tests ran.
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

_TESTS = '''
import json, os, time
import pytest

def _log(kind, k):
    t0 = time.monotonic()
    time.sleep(0.1)
    with open(os.environ["LOG"], "a") as f:
        f.write(json.dumps({"kind": kind, "k": k, "worker": os.environ.get("PYTEST_XDIST_WORKER", "-"),
                            "t0": t0, "t1": time.monotonic()}) + "\\n")

@pytest.mark.dds
@pytest.mark.parametrize("k", range(6))
def test_dds(k):
    _log("dds", k)

@pytest.mark.parametrize("k", range(6))
def test_plain(k):
    _log("plain", k)
'''


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="one core: the suite runs in one process")
def test_dds_tests_run_on_one_worker_one_at_a_time_and_the_rest_spread(tmp_path: Path) -> None:
    pytest.importorskip("xdist")
    shutil.copy(HERE / "conftest.py", tmp_path / "conftest.py")
    (tmp_path / "pytest.ini").write_text(
        (HERE.parent / "pytest.ini").read_text().replace("testpaths = test", "testpaths = ."))
    (tmp_path / "test_mixed.py").write_text(_TESTS)
    log = tmp_path / "log.jsonl"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTEST_ADDOPTS", "PYTEST_XDIST_WORKER")}
    env["LOG"] = str(log)
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:randomly"], cwd=tmp_path,
                       env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    rows = [json.loads(line) for line in log.read_text().splitlines()]
    assert len(rows) == 12
    dds = sorted((r for r in rows if r["kind"] == "dds"), key=lambda r: r["t0"])
    plain = [r for r in rows if r["kind"] == "plain"]
    # by default the run is distributed ...
    assert all(r["worker"].startswith("gw") for r in rows), rows
    # ... the DDS tests all on one worker, never two at once ...
    assert len({r["worker"] for r in dds}) == 1, dds
    assert all(a["t1"] <= b["t0"] for a, b in zip(dds, dds[1:])), dds
    # ... and the others also on the other workers
    assert {r["worker"] for r in plain} - {dds[0]["worker"]}, plain
