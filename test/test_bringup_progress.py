"""``ssmr bringup`` shows its progress (a line per way-point reached) and ``make demo`` leaves the
checkout clean."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from ssmr_control.orchestration.bringup import WaypointProgress

from rosutil import REPO, write_mission

SSMR = "import sys; from ssmr_control.cli.main import main; sys.exit(main())"
#: Two short way-points, about 10 s of robot time (seconds of wall time in lock-step).
TWO = [(0.4, 0.1, 0.2), (0.8, 0.3, 0.4)]


def test_waypoint_progress_names_each_waypoint_once_even_in_a_burst():
    p = WaypointProgress()
    statuses = [{"state": "idle", "reached": 0, "total": 3, "t": 100.0},
                {"state": "running", "reached": 0, "total": 3, "t": 101.0}]
    assert p.lines(statuses) == []
    statuses += [{"state": "running", "reached": 0, "total": 3, "t": 101.5},
                 {"state": "running", "reached": 2, "total": 3, "t": 104.25}]
    assert p.lines(statuses) == ["way-point 1/3 reached at t = 3.25 s",
                                 "way-point 2/3 reached at t = 3.25 s"]
    assert p.lines(statuses) == []
    statuses.append({"state": "succeeded", "reached": 3, "total": 3, "t": 106.0})
    assert p.lines(statuses) == ["way-point 3/3 reached at t = 5.00 s"]
    # the follower restarted (a new mission): the count and the clock start over
    statuses += [{"state": "running", "reached": 0, "total": 2, "t": 200.0},
                 {"state": "running", "reached": 1, "total": 2, "t": 201.0},
                 {"state": "running", "reached": 2, "total": 2}]
    assert p.lines(statuses) == ["way-point 1/2 reached at t = 1.00 s", "way-point 2/2 reached"]


@pytest.mark.dds
def test_bringup_prints_each_waypoint_reached_in_order(tmp_path):
    f = write_mission(tmp_path / "two.yaml", TWO, name="two")
    p = subprocess.run([sys.executable, "-c", SSMR, "bringup", "--mission", str(f), "--lockstep",
                        "--start", "0", "0", "0", "--timeout", "60"],
                       capture_output=True, text=True, timeout=120, cwd=REPO)
    assert p.returncode == 0, p.stderr
    reached = re.findall(r"^way-point (\d+)/(\d+) reached at t = [0-9.]+ s", p.stderr, re.M)
    assert reached == [("1", "2"), ("2", "2")], p.stderr
    assert "way-points reached  2/2" in p.stdout


def _make_demo_figure() -> str:
    """The figure path of the Makefile's demo target (``make -n`` prints the command)."""
    out = subprocess.run(["make", "-n", "demo"], capture_output=True,
                         text=True, cwd=REPO, check=True).stdout
    line = next(x for x in out.splitlines() if "ssmr bringup" in x)
    return line.split("--plot", 1)[1].split()[0]


def test_make_demo_writes_its_figure_where_git_ignores_it(tmp_path):
    figure = _make_demo_figure()
    assert not figure.startswith("/") and ".." not in figure
    tracked = subprocess.run(["git", "ls-files", "--error-unmatch", figure], cwd=REPO,
                             capture_output=True).returncode == 0
    assert not tracked, f"{figure} is tracked"
    ignored = subprocess.run(["git", "check-ignore", "-q", figure], cwd=REPO).returncode
    assert ignored == 0, f"{figure} is not git-ignored"
    # Writing it leaves `git status` as it was.
    path = REPO / figure
    # (limited to the figure's directory: other tests running at once may write elsewhere)
    status = ["git", "status", "--porcelain", "--untracked-files=all", "--", str(path.parent)]
    before = subprocess.run(status, cwd=REPO, capture_output=True, text=True, check=True).stdout
    existed = path.exists()
    path.parent.mkdir(parents=True, exist_ok=True)
    old = path.read_bytes() if existed else None
    try:
        path.write_bytes(b"\x89PNG not really")
        after = subprocess.run(status, cwd=REPO, capture_output=True, text=True,
                               check=True).stdout
        assert after == before == ""
    finally:
        if old is None:
            path.unlink()
        else:
            path.write_bytes(old)
