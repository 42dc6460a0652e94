"""The soak: its pure parts (plan, verdict, /proc reading) and a short run over real DDS.

The full soak (200 missions, ``make soak``) is not part of the suite; the short one here runs
8 missions back to back in lock-step (2 paper missions loaded by ``mission_file``, 6 random
ones sent on ``~/waypoints``, a ``~/reset`` before each) and checks the same verdict.
"""

from __future__ import annotations

import json
import math
import os
import random
import subprocess
import sys

import pytest

from ssmr_lab.soak import (
    PAPER,
    MissionRecord,
    mission_plan,
    random_mission,
    read_rss_mb,
    summarize,
)

from rosutil import MISSIONS, REPO

SSMR = "import sys; from ssmr_control.cli.main import main; sys.exit(main())"


def _rec(k: int, state: str = "succeeded", **rss: float) -> MissionRecord:
    return MissionRecord(k, f"m{k}", "~/waypoints", state, 1, 1, 5.0, 0.5, 1e-3, rss_mb=dict(rss))


def test_random_missions_are_short_finite_and_reproducible():
    a = [random_mission(random.Random(3)) for _ in range(2)]
    assert a[0] == a[1]
    rng = random.Random(0)
    for _ in range(200):
        m = random_mission(rng)
        assert 1 <= len(m.waypoints) <= 3 and m.start is not None
        prev = m.start
        for wp in m.waypoints:
            assert all(math.isfinite(v) for v in wp)
            assert 0.29 < math.hypot(wp.x - prev.x, wp.y - prev.y) < 0.61
            prev = wp


def test_the_plan_mixes_paper_missions_in_turn_with_random_ones():
    plan = mission_plan(12, seed=1, paper_every=4)
    assert [m.name for m in plan[::4]] == list(PAPER)
    assert all(m.name.startswith("random_") for k, m in enumerate(plan) if k % 4)
    assert mission_plan(12, seed=1) == plan and mission_plan(12, seed=2) != plan
    assert all(m.name.startswith("random_") for m in mission_plan(5, paper_every=0))


def test_verdict_fails_on_a_failed_mission_and_on_growth_after_warmup():
    start = {"controller": 70.0, "fake_robot": 60.0}
    ok = [_rec(k, controller=75.0 + 0.01 * k, fake_robot=61.0) for k in range(20)]
    s = summarize(ok, start, warmup=2, max_growth_mb=10.0)
    assert s.passed and not s.reasons and s.failed == []
    assert s.growth_after_warmup_mb["controller"] == pytest.approx(0.18)   # from mission 2 to 20, not from start
    assert s.rss_max_mb["controller"] == pytest.approx(75.19)
    bad = ok[:10] + [_rec(10, "failed", controller=75.2, fake_robot=61.0)] + ok[11:]
    s = summarize(bad, start, warmup=2, max_growth_mb=10.0)
    assert not s.passed and s.failed == [10] and "did not succeed" in s.reasons[0]
    leak = [_rec(k, controller=75.0 + 1.0 * k, fake_robot=61.0) for k in range(20)]
    s = summarize(leak, start, warmup=2, max_growth_mb=10.0)
    assert not s.passed and "controller grew by 18.0 MB" in s.reasons[0]
    assert not summarize(ok[:2], start, warmup=2, max_growth_mb=10.0).passed      # nothing after warm-up


def test_rss_is_read_from_proc():
    """It follows 50 MB of fresh pages up and down and never exceeds the kernel's peak
    (getrusage). The pages are an anonymous mapping, not the heap: freed heap pages that are
    still resident would be reused and hide part of the growth."""
    import mmap
    import resource

    size = 50 * 1024 * 1024
    before = read_rss_mb(os.getpid())
    block = mmap.mmap(-1, size)
    for k in range(0, size, mmap.PAGESIZE):   # touch every page
        block[k] = 1
    after = read_rss_mb(os.getpid())
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    block.close()                             # munmap: the pages leave at once
    released = read_rss_mb(os.getpid())
    assert after - before >= 45.0 and after <= peak_mb + 1.0, (before, after, peak_mb)
    assert after - released >= 45.0, (after, released)


@pytest.mark.dds
@pytest.mark.slow
def test_short_soak_over_dds_passes_with_both_mission_sources_and_resets(tmp_path):
    out = tmp_path / "soak.json"
    # The node's defaults and each mission's own goal tolerance (the paper's 0.001).
    p = subprocess.run([sys.executable, "-c", SSMR, "soak", "--missions", "8", "--paper-every", "4", "--warmup", "2",
                        "--json", str(out), "--quiet", "--log-dir", str(tmp_path / "logs")],
                       capture_output=True, text=True, timeout=240, cwd=REPO)
    assert p.returncode == 0, p.stdout + p.stderr
    doc = json.loads(out.read_text())
    s, missions = doc["summary"], doc["missions"]
    assert s["passed"] and s["missions"] == len(missions) == 8 and s["failed"] == []
    assert s["by_source"] == {"mission_file": 2, "~/waypoints": 6}
    assert [m["name"] for m in missions[::4]] == ["paper_case1", "paper_case2"]
    for m in missions:
        assert m["state"] == "succeeded" and m["reached"] == m["total"] >= 1
        assert m["gamma_pos_max"] is not None
        assert set(m["rss_mb"]) == {"controller", "fake_robot"} and all(v > 10.0 for v in m["rss_mb"].values())
    # the nodes' own loop without DDS, with the node defaults, is the reference
    from ssmr_control.control.closedloop import node_configs, run_configs
    from ssmr_control.io.mission import load_mission

    for k, name in ((0, "paper_case1"), (4, "paper_case2")):
        mission = load_mission(MISSIONS / f"{name}.yaml")
        ctl, robot = node_configs({"law": "robust"}, {"initial_pose": list(mission.start_pose())})
        ref = run_configs(ctl, robot, mission).true.t_end
        assert missions[k]["t_end"] == pytest.approx(ref, abs=2.5), name
    for proc in ("controller", "fake_robot"):
        assert abs(s["growth_after_warmup_mb"][proc]) < 10.0
    assert "PASSED" in p.stdout
