"""``ssmr bench cpu``: CPU use of the controller and the fake robot at 20 Hz over DDS.

Both nodes run as children exactly as ``ssmr bringup`` starts them
(:class:`~ssmr_control.orchestration.bringup.Bringup`: their own ``main``, or an executor of
:mod:`.host`), at ``publish_rate = control_rate = rate``, on a mission long enough that the
controller is computing commands for the whole window (one way-point 20 m away). CPU time is
read from ``/proc/PID/stat`` at both ends of the window and given as % of one core. A node
that busy-waits would show close to 100 %.
"""

from __future__ import annotations

from pathlib import Path
import tempfile
from typing import Any

from ssmr_control.core.transforms import Pose
from ssmr_control.io.mission import Mission, dump_mission
from ssmr_lab.cputime import CpuMeter

__all__ = ["bench_cpu"]


def bench_cpu(duration: float = 20.0, rate: float = 20.0,
              executor: str = "default") -> dict[str, Any]:
    """CPU % of one core of each node over ``duration`` [s] while a mission runs."""
    from ssmr_control.orchestration.bringup import Bringup, BringupOptions

    if not duration > 0 or not rate > 0:
        raise ValueError("duration and rate must be > 0")
    mission = Mission("bench_cpu", (Pose(20.0, 0.0, 0.0),), start=Pose(0.0, 0.0, 0.0))
    host = ("ssmr_lab.bench.host", "--executor", executor) if executor != "default" else ()
    with tempfile.TemporaryDirectory(prefix="ssmr_bench_cpu_") as tmp:
        path = Path(tmp) / "bench_cpu.yaml"
        path.write_text(dump_mission(mission), encoding="utf-8")
        opts = BringupOptions(path, mission, host=host, log_dir=Path(tmp) / "logs",
                              controller_params=[f"control_rate:={float(rate)!r}"],
                              robot_params=[f"publish_rate:={float(rate)!r}"])
        with Bringup(opts) as b:
            b.wait_ready()
            b.start_mission()
            meters = {c.name: CpuMeter(c.pid) for c in b.children}
            for m in meters.values():
                m.start()
            b.spin_until(lambda: False, duration, "measuring")
            cpu = {name: m.stop() for name, m in meters.items()}
            state = b.state()
    return {
        "rate": float(rate), "duration_s": float(duration), "executor": executor,
        "controller_cpu_percent": cpu.get("controller"),
        "fake_robot_cpu_percent": cpu.get("fake_robot"),
        "state": state,
    }
