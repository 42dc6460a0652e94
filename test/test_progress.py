"""Mission progress file: stable hash, atomic writes that survive interruption and SIGKILL,
and a verdict (never an exception) for missing, corrupt and foreign files."""

from __future__ import annotations

from dataclasses import replace
import json
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from conftest import MISSIONS
import pytest

from ssmr_control.control import progress as pg
from ssmr_control.control.progress import (
    Outcome,
    Progress,
    ProgressKeeper,
    clear_progress,
    default_state_path,
    load_progress,
    mission_hash,
    write_progress,
)
from ssmr_control.core.transforms import Pose
from ssmr_control.io.mission import load_mission

WPS = (Pose(1.0, 0.5, 0.3), Pose(2.0, -0.25, 1.2), Pose(3.0, 0.0, 0.0))
H = mission_hash(WPS, 0.1, 1e-3)


def _record(index: int = 1, state: str = "running", h: str = H, total: int = 3) -> Progress:
    return Progress(h, index, total, state, "m")


# -- the hash -------------------------------------------------------------------------------
def test_hash_is_the_same_in_another_process() -> None:
    """No per-process salt (Python's str hash is salted): a restarted node computes the same."""
    m = load_mission(MISSIONS / "paper_case2.yaml")
    code = ("from ssmr_control.io.mission import load_mission as l; "
            "from ssmr_control.control.progress import mission_hash as h; "
            f"m = l({str(MISSIONS / 'paper_case2.yaml')!r}); "
            "print(h(m.waypoints, m.tolerance, m.goal_tolerance))")
    env = dict(os.environ, PYTHONHASHSEED="12345")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == mission_hash(m.waypoints, m.tolerance, m.goal_tolerance)


def test_hash_changes_with_any_waypoint_or_tolerance() -> None:
    base = mission_hash(WPS, 0.1, 1e-3)
    seen = {base}
    for i in range(len(WPS)):
        for field in range(3):
            vals = list(WPS[i])
            vals[field] = math.nextafter(vals[field], 10.0)  # one ulp
            wps = WPS[:i] + (Pose(*vals),) + WPS[i + 1:]
            seen.add(mission_hash(wps, 0.1, 1e-3))
    seen.add(mission_hash(WPS, 0.1000001, 1e-3))
    seen.add(mission_hash(WPS, 0.1, 2e-3))
    seen.add(mission_hash(WPS[::-1], 0.1, 1e-3))
    seen.add(mission_hash(WPS[:2], 0.1, 1e-3))
    assert len(seen) == 3 * 3 + 4 + 1


def test_hash_treats_negative_zero_as_zero() -> None:
    zero = mission_hash([Pose(0.0, 0.0, 0.0)], 0.1, 1e-3)
    assert mission_hash([Pose(-0.0, 0.0, -0.0)], 0.1, 1e-3) == zero


# -- paths ------------------------------------------------------------------------------------
def test_default_path_under_ros_home(tmp_path: Path) -> None:
    p = default_state_path("/robot1/controller", {"ROS_HOME": str(tmp_path)}, domain_id=30)
    assert p == tmp_path / "ssmr_control" / "domain30" / "robot1.controller.progress.json"
    home = default_state_path("/controller", {"HOME": os.environ.get("HOME", "/root")})
    assert home == (Path("~/.ros").expanduser() / "ssmr_control" / "domain0"
                    / "controller.progress.json")


def test_default_paths_of_distinct_nodes_differ() -> None:
    names = ["/controller", "/robot1/controller", "/robot1_controller", "/robot1/controller_",
             "/a/b/c", "/a_b/c", "/a/b_c"]
    paths = {default_state_path(n, {"ROS_HOME": "/x"}, domain_id=d) for n in names
             for d in (0, 1, 30)}
    assert len(paths) == 3 * len(names)


# -- round trip and verdicts ---------------------------------------------------------------------
def test_round_trip_resumes_at_saved_index(tmp_path: Path) -> None:
    f = tmp_path / "deep" / "dir" / "c.progress.json"
    write_progress(f, _record(2))
    r = load_progress(f, H, 3)
    assert (r.outcome, r.index, r.warn) == (Outcome.RESUME, 2, False)
    assert r.saved == _record(2)
    assert str(f) in r.reason
    write_progress(f, _record(1, "paused"))
    assert load_progress(f, H, 3).index == 1


def test_missing_file_is_fresh_without_warning(tmp_path: Path) -> None:
    r = load_progress(tmp_path / "none.json", H, 3)
    assert (r.outcome, r.index, r.warn) == (Outcome.MISSING, 0, False)


@pytest.mark.parametrize("state", ["succeeded", "failed", "stopped"])
def test_an_ended_mission_waits_for_start(tmp_path: Path, state: str) -> None:
    f = tmp_path / "p.json"
    write_progress(f, replace(_record(2, state), end="stop" if state == "stopped" else ""))
    r = load_progress(f, H, 3)
    assert (r.outcome, r.index, r.warn) == (Outcome.ENDED, 0, False)
    assert ("~/stop" if state == "stopped" else state) in r.reason and "~/start" in r.reason


@pytest.mark.parametrize("end", ["SIGINT", "SIGTERM", "shutdown"])
@pytest.mark.parametrize("state", ["running", "paused"])
def test_a_clean_end_of_a_running_mission_is_halted_not_resumed(tmp_path: Path, end: str,
                                                                  state: str) -> None:
    f = tmp_path / "p.json"
    write_progress(f, replace(_record(2, state), end=end))
    assert json.loads(f.read_text())["end"] == end
    r = load_progress(f, H, 3)
    assert (r.outcome, r.index, r.warn) == (Outcome.HALTED, 2, False)
    assert end in r.reason and "waiting" in r.reason


def test_a_record_without_end_is_a_crash_and_resumes(tmp_path: Path) -> None:
    """The running controller writes ``end: null``; an older file has no ``end`` at all."""
    f = tmp_path / "p.json"
    write_progress(f, _record(2))
    assert json.loads(f.read_text())["end"] is None
    doc = json.loads(f.read_text())
    del doc["end"]
    f.write_text(json.dumps(doc))
    r = load_progress(f, H, 3)
    assert (r.outcome, r.index) == (Outcome.RESUME, 2)


def test_foreign_mission_is_fresh_with_warning(tmp_path: Path) -> None:
    f = tmp_path / "p.json"
    other = mission_hash(WPS[:2] + (Pose(3.0, 0.0, 0.1),), 0.1, 1e-3)
    write_progress(f, _record(2, h=other))
    r = load_progress(f, H, 3)
    assert (r.outcome, r.index, r.warn) == (Outcome.DIFFERENT, 0, True)
    assert "another mission" in r.reason
    # same hash text but another length (a record edited by hand) is foreign as well
    write_progress(f, _record(2, total=5))
    assert load_progress(f, H, 3).outcome is Outcome.DIFFERENT


def _valid_doc() -> dict:
    return json.loads(_record(1).to_json())


CORRUPT = {
    "empty": b"",
    "truncated": _record(1).to_json().encode()[:40],
    "not_json": b"index: 1\n",
    "list": b"[1, 2]",
    "binary": bytes(range(256)),
    "nul_bytes": b"\x00" * 64,
    "huge": b" " * (pg.MAX_BYTES + 10) + _record(1).to_json().encode(),
    "nan_index": json.dumps(_valid_doc() | {"index": float("nan")}).encode(),
    "bool_index": json.dumps(_valid_doc() | {"index": True}).encode(),
    "float_index": json.dumps(_valid_doc() | {"index": 1.0}).encode(),
    "negative_index": json.dumps(_valid_doc() | {"index": -1}).encode(),
    "index_past_end": json.dumps(_valid_doc() | {"index": 3}).encode(),
    "zero_total": json.dumps(_valid_doc() | {"total": 0}).encode(),
    "bad_hash": json.dumps(_valid_doc() | {"mission_hash": "abc"}).encode(),
    "wrong_format": json.dumps(_valid_doc() | {"format": "something_else"}).encode(),
    "future_version": json.dumps(_valid_doc() | {"version": 99}).encode(),
    "bad_state": json.dumps(_valid_doc() | {"state": "flying"}).encode(),
    "bad_end": json.dumps(_valid_doc() | {"end": "SIGKILL"}).encode(),
    "missing_index": json.dumps({k: v for k, v in _valid_doc().items() if k != "index"}).encode(),
}


@pytest.mark.parametrize("name", sorted(CORRUPT))
def test_corrupt_file_is_fresh_with_warning_and_never_raises(tmp_path: Path, name: str) -> None:
    f = tmp_path / "p.json"
    f.write_bytes(CORRUPT[name])
    r = load_progress(f, H, 3)
    assert (r.outcome, r.index, r.warn) == (Outcome.CORRUPT, 0, True), r.reason
    assert str(f) in r.reason


def test_a_directory_in_place_of_the_file_is_corrupt(tmp_path: Path) -> None:
    f = tmp_path / "p.json"
    f.mkdir()
    r = load_progress(f, H, 3)
    assert r.outcome is Outcome.CORRUPT and "cannot be read" in r.reason


def test_clear_then_missing(tmp_path: Path) -> None:
    f = tmp_path / "p.json"
    write_progress(f, _record(1))
    clear_progress(f)
    assert load_progress(f, H, 3).outcome is Outcome.MISSING
    clear_progress(f)                                 # twice is fine


# -- atomicity ---------------------------------------------------------------------------------
class Interrupted(BaseException):
    """Stands for a crash at an instant inside the writer (a BaseException, like SIGINT)."""


def _partial_os_write(real):
    def write(fd: int, data) -> int:
        real(fd, bytes(data[: len(data) // 2]))
        raise Interrupted("crash mid-write")
    return write


def _naive_write(path: Path, record: Progress) -> None:
    """What the module must not do: write in place."""
    with open(path, "wb", buffering=0) as f:
        data = record.to_json().encode()
        os.write(f.fileno(), data)


def _leftovers(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir() if p.name.endswith(".tmp"))


@pytest.mark.parametrize("where", ["mid_write", "at_fsync", "at_rename"])
def test_interrupted_write_leaves_the_old_record(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                 where: str) -> None:
    f = tmp_path / "p.json"
    write_progress(f, _record(1))
    if where == "mid_write":
        monkeypatch.setattr(pg.os, "write", _partial_os_write(os.write))
    elif where == "at_fsync":
        monkeypatch.setattr(pg.os, "fsync", lambda fd: (_ for _ in ()).throw(Interrupted("fsync")))
    else:
        monkeypatch.setattr(pg.os, "replace",
                            lambda a, b: (_ for _ in ()).throw(Interrupted("rename")))
    with pytest.raises(Interrupted):
        write_progress(f, _record(2))
    monkeypatch.undo()
    r = load_progress(f, H, 3)
    assert (r.outcome, r.index) == (Outcome.RESUME, 1)
    assert _leftovers(tmp_path) == []


def test_the_interruption_check_catches_an_in_place_writer(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Negative control: the same crash in a writer that writes in place tears the file, so the
    test above would fail for such a writer."""
    f = tmp_path / "p.json"
    _naive_write(f, _record(1))
    monkeypatch.setattr(os, "write", _partial_os_write(os.write))
    with pytest.raises(Interrupted):
        _naive_write(f, _record(2))
    monkeypatch.undo()
    assert load_progress(f, H, 3).outcome is Outcome.CORRUPT


def test_write_into_an_unwritable_place_raises_oserror_and_keeps_nothing(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OSError):
        write_progress(blocker / "p.json", _record(1))          # parent is a file


_WRITER = """
import sys
from ssmr_control.control.progress import Progress, write_progress
path, h = sys.argv[1], sys.argv[2]
write_progress(path, Progress(h, 0, 1000, "running", ""))
i = 1
print("go", flush=True)
while True:
    write_progress(path, Progress(h, i % 1000, 1000, "running", "x" * (i % 200)))
    i += 1
"""


def test_sigkill_during_writes_never_leaves_a_torn_file(tmp_path: Path) -> None:
    """A child rewrites the record in a loop and is SIGKILLed at varied instants: every time the
    file reads back as a valid record of the mission (the old one or the new one)."""
    f = tmp_path / "p.json"
    kills = 8
    for k in range(kills):
        proc = subprocess.Popen([sys.executable, "-c", _WRITER, str(f), H], stdout=subprocess.PIPE,
                                text=True)
        try:
            assert proc.stdout is not None and proc.stdout.readline().strip() == "go"
            time.sleep(0.02 + 0.017 * k)
        finally:
            proc.send_signal(signal.SIGKILL)
            proc.wait(timeout=10)
        r = load_progress(f, H, 1000)
        assert r.outcome is Outcome.RESUME, r.reason
    # the killed writers may leave a temporary file behind; it is never the state file
    assert all(name.startswith(".p.json.") for name in _leftovers(tmp_path))


# -- the node's keeper ---------------------------------------------------------------------------
def test_keeper_writes_only_on_change(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    f = tmp_path / "p.json"
    k = ProgressKeeper(f)
    writes: list[Progress] = []
    real = pg.write_progress
    monkeypatch.setattr(pg, "write_progress", lambda p, r: (writes.append(r), real(p, r)))
    for _ in range(5):
        assert k.save(_record(1)) is None
    assert k.save(_record(2)) is None
    assert k.save(_record(2)) is None
    assert writes == [_record(1), _record(2)]
    assert k.load(H, 3).index == 2


def test_keeper_disabled_neither_reads_nor_writes(tmp_path: Path) -> None:
    f = tmp_path / "p.json"
    write_progress(f, _record(1))
    before = f.read_bytes()
    k = ProgressKeeper(f, enabled=False)
    assert k.load(H, 3) is None
    assert k.save(_record(2)) is None and k.clear() is None
    assert f.read_bytes() == before


def test_keeper_reports_a_write_error_once_and_recovers(tmp_path: Path) -> None:
    blocker = tmp_path / "blocker"
    blocker.write_text("x")
    k = ProgressKeeper(blocker / "p.json")
    first = k.save(_record(1))
    assert first is not None and "cannot write the state file" in first
    assert k.save(_record(2)) is None and k.error is not None     # not repeated
    blocker.unlink()
    blocker.mkdir()
    assert k.save(_record(2)) is None and k.error is None
    assert load_progress(blocker / "p.json", H, 3).index == 2


def test_keeper_clear_forgets_the_last_record(tmp_path: Path) -> None:
    f = tmp_path / "p.json"
    k = ProgressKeeper(f)
    k.save(_record(1))
    assert k.clear() is None and not f.exists()
    k.save(_record(1))                              # the same record is written again
    assert f.exists()
