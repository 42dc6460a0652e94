"""Small numeric helpers for the benchmarks: percentiles and the machine description."""

from __future__ import annotations

import math
import os
import platform
from typing import Sequence

__all__ = ["percentile", "latency_summary", "machine", "machine_line", "finite_positive"]


def percentile(values: Sequence[float], q: float) -> float:
    """The ``q``-th percentile (0..100) by linear interpolation between order statistics.

    Same definition as numpy's default (``method='linear'``); nan for an empty input.
    """
    if not values:
        return math.nan
    s = sorted(values)
    pos = (len(s) - 1) * q / 100.0
    lo = int(math.floor(pos))
    hi = min(lo + 1, len(s) - 1)
    return s[lo] + (s[hi] - s[lo]) * (pos - lo)


def latency_summary(latencies_s: Sequence[float]) -> dict[str, float]:
    """``{p50_ms, p99_ms, mean_ms, max_ms, n}`` of latencies given in seconds."""
    ms = [1e3 * x for x in latencies_s]
    return {
        "p50_ms": percentile(ms, 50.0),
        "p99_ms": percentile(ms, 99.0),
        "mean_ms": (sum(ms) / len(ms)) if ms else math.nan,
        "max_ms": max(ms) if ms else math.nan,
        "n": len(ms),
    }


def machine() -> dict[str, object]:
    """Where the figures were measured: CPU model (``/proc/cpuinfo``), cores, Python, load.

    The load average at the start tells whether other work shared the machine.
    """
    model = platform.processor() or "unknown"
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        load = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        load = []
    return {"cpu": model, "nproc": os.cpu_count(), "python": platform.python_version(),
            "loadavg": load}


def finite_positive(x: object) -> bool:
    """True for a finite number > 0 (what the tests expect of every figure)."""
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) and x > 0


def machine_line(m: dict[str, object]) -> str:
    """The machine a benchmark ran on (:func:`machine`), one line."""
    return f"  machine: {m['cpu']}, {m['nproc']} CPUs, load average at start {m['loadavg']}"
