"""``ssmr bench cpu``: CPU use of the controller and the fake robot at 20 Hz over DDS.

Both nodes run as children exactly as ``ssmr bringup`` starts them (their own ``main``, or
an executor of :mod:`.host`), at ``publish_rate = control_rate = rate``, on a mission long
enough that the controller is computing commands for the whole window (one way-point 20 m
away). CPU time is read from ``/proc/PID/stat`` at both ends of the window and given as %
of one core. A node that busy-waits would show close to 100 %.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

from ssmr_control.orchestration.dds_run import DdsRunOptions, run_dds_mission

__all__ = ["bench_cpu"]


def _long_mission(directory: Path) -> Path:
    from ssmr_control.core.transforms import Pose
    from ssmr_control.io.mission import Mission, dump_mission

    m = Mission(name="bench_cpu", waypoints=(Pose(20.0, 0.0, 0.0),), start=Pose(0.0, 0.0, 0.0))
    path = directory / "bench_cpu.yaml"
    path.write_text(dump_mission(m), encoding="utf-8")
    return path


def bench_cpu(duration: float = 20.0, rate: float = 20.0, executor: str = "default") -> dict[str, Any]:
    """CPU % of one core of each node over ``duration`` [s] while a mission runs."""
    if not duration > 0 or not rate > 0:
        raise ValueError("duration and rate must be > 0")
    with tempfile.TemporaryDirectory(prefix="ssmr_bench_cpu_") as tmp:
        run = run_dds_mission(DdsRunOptions(
            _long_mission(Path(tmp)), timeout=duration, cpu_window=duration, executor=executor,
            controller_params=[f"control_rate:={float(rate)!r}"], robot_params=[f"publish_rate:={float(rate)!r}"],
            log_dir=Path(tmp) / "logs"))
    return {
        "rate": float(rate), "duration_s": float(duration), "executor": executor,
        "controller_cpu_percent": run.cpu_percent.get("controller"),
        "fake_robot_cpu_percent": run.cpu_percent.get("fake_robot"),
        "state": run.state,
    }
