"""CPU time of a process, what the benchmarks and the fleet measure: from ``/proc/PID/stat``
(``utime`` + ``stime``, all its threads), so it is the process's own.
"""

from __future__ import annotations

import os
import time

__all__ = ["cpu_seconds", "CpuMeter"]

_TICK = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of ``pid`` so far [s] (all its threads), from ``/proc``."""
    with open(f"/proc/{pid}/stat", encoding="ascii") as f:
        stat = f.read()
    # the command name (field 2) may contain spaces; it is parenthesised
    fields = stat[stat.rindex(")") + 2:].split()
    return (int(fields[11]) + int(fields[12])) / _TICK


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
