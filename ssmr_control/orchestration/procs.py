"""Child processes of a benchmark and their CPU use.

Children are started with this Python and stopped by their own pid only: SIGINT, then
SIGTERM, then SIGKILL if they hang. CPU time comes from ``/proc/PID/stat`` (``utime`` and
``stime``, in clock ticks), so the figure is the child's own, not the driver's.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

__all__ = ["Child", "start_child", "ros_args", "cpu_seconds", "CpuMeter"]

#: Seconds a child gets after SIGINT before SIGTERM, and after SIGTERM before SIGKILL.
EXIT_GRACE = 5.0
_TICK = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def ros_args(params: Sequence[str]) -> list[str]:
    """``--ros-args -p NAME:=VALUE ...``."""
    out = ["--ros-args"]
    for p in params:
        out += ["-p", p]
    return out


@dataclass
class Child:
    """A started child process with its log file."""

    name: str
    proc: subprocess.Popen[bytes]
    log: Path

    @property
    def pid(self) -> int:
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None

    def tail(self, lines: int = 15) -> str:
        try:
            return "\n".join(self.log.read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return ""

    def stop(self) -> int | None:
        """SIGINT, wait; escalate to SIGTERM and SIGKILL. Returns the exit code."""
        p = self.proc
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
        for nxt in (p.terminate, p.kill):
            try:
                return p.wait(EXIT_GRACE)
            except subprocess.TimeoutExpired:
                nxt()
        return p.wait()


def start_child(name: str, module: str, argv: Sequence[str], log_dir: Path) -> Child:
    """Run ``python -m module argv...`` with the caller's environment, output to a log."""
    log = log_dir / f"{name}.log"
    out = open(log, "wb")
    try:
        proc = subprocess.Popen([sys.executable, "-m", module, *argv], stdout=out, stderr=subprocess.STDOUT,
                                env=os.environ.copy())
    finally:
        out.close()
    return Child(name, proc, log)


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of ``pid`` so far [s] (all its threads), from ``/proc``."""
    with open(f"/proc/{pid}/stat", encoding="ascii") as f:
        stat = f.read()
    # the command name (field 2) may contain spaces; it is parenthesised
    fields = stat[stat.rindex(")") + 2:].split()
    utime, stime = int(fields[11]), int(fields[12])
    return (utime + stime) / _TICK


class CpuMeter:
    """CPU use of a process between :meth:`start` and :meth:`stop`, as % of one core."""

    def __init__(self, pid: int) -> None:
        self.pid = pid
        self._c0 = self._t0 = 0.0
        self.percent = float("nan")

    def start(self) -> None:
        self._c0, self._t0 = cpu_seconds(self.pid), time.monotonic()

    def stop(self) -> float:
        c1, t1 = cpu_seconds(self.pid), time.monotonic()
        self.percent = 100.0 * (c1 - self._c0) / max(t1 - self._t0, 1e-9)
        return self.percent
