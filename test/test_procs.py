"""The child helper: parent-death signal, stop escalation, spinning that watches children."""

from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest

from ssmr_control.orchestration.procs import ChildExited, start_child, stop

_PARENT = """
import sys, time
from pathlib import Path
from ssmr_control.orchestration.procs import start_child
c = start_child("sleeper", [sys.executable, "-c", "import time; time.sleep(60)"],
                Path(sys.argv[1]))
print(c.pid, flush=True)
time.sleep(120)
"""


def _gone(pid: int, timeout: float) -> bool:
    """``pid`` has ended (a zombie waiting for init counts) within ``timeout`` [s]."""
    end = time.monotonic() + timeout
    while True:
        try:
            with open(f"/proc/{pid}/stat") as f:
                if f.read().split(")")[-1].split()[0] == "Z":
                    return True
        except FileNotFoundError:
            return True
        if time.monotonic() >= end:
            return False
        time.sleep(0.05)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux")
def test_a_child_does_not_outlive_its_killed_parent(tmp_path: Path) -> None:
    parent = subprocess.Popen([sys.executable, "-c", _PARENT, str(tmp_path / "sleeper.log")],
                              stdout=subprocess.PIPE, text=True)
    child = 0
    try:
        assert parent.stdout is not None
        child = int(parent.stdout.readline())
        assert not _gone(child, 0.3), "the child runs while its parent does"
        parent.kill()                                  # SIGKILL: no handler, no cleanup
        parent.wait()
        assert _gone(child, 10.0), "the child outlived its SIGKILLed parent"
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
        if child and not _gone(child, 0.0):
            os.kill(child, signal.SIGKILL)


def test_stop_escalates_to_sigterm_when_sigint_is_ignored(tmp_path: Path) -> None:
    code = ("import signal, time; signal.signal(signal.SIGINT, signal.SIG_IGN); "
            "print('up', flush=True); time.sleep(60)")
    c = start_child("stubborn", [sys.executable, "-c", code], tmp_path / "stubborn.log")
    end = time.monotonic() + 10.0
    while "up" not in c.log.read_text() and time.monotonic() < end:
        time.sleep(0.05)
    t0 = time.monotonic()
    assert stop(c.proc, grace=0.5) == -signal.SIGTERM
    assert time.monotonic() - t0 >= 0.5, "SIGINT got its grace before SIGTERM"


def test_check_names_the_child_its_code_and_its_log(tmp_path: Path) -> None:
    c = start_child("failing", [sys.executable, "-c", "print('boom'); raise SystemExit(3)"],
                    tmp_path / "failing.log")
    c.proc.wait(10.0)
    with pytest.raises(ChildExited,
                       match=r"failing exited with code 3 while coming up[\s\S]*boom"):
        c.check("coming up")
