"""``ssmr bench lockstep``: a mission over DDS in lock-step simulation time, against real time.

Lock-step: the fake robot publishes ``/clock`` and advances its simulation as soon as the
controller (``use_sim_time:=true``) has answered, so a 60 s mission should take a few
seconds of wall time (goal: RTF >= 10). The benchmark runs the mission once that way
(``ssmr bringup --lockstep``, :func:`~ssmr_control.orchestration.bringup.run_bringup`) and,
with ``--compare``, once in real time, and reports both clocks and the metric differences.
``--realtime`` measures only the real-time run.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from ssmr_control.core.params import ControlParams
from ssmr_control.evaluation.report import run_metrics
from ssmr_control.io.mission import load_mission

__all__ = ["bench_lockstep", "METRICS_COMPARED", "ODOM_RATE"]

#: The fake robot's default odometry rate [Hz] (``publish_rate``).
ODOM_RATE = 20.0
#: Metrics compared between the lock-step and the real-time run.
METRICS_COMPARED = ("gamma_pos_max", "t_end", "path_length", "max_wheel_speed")


def _run(mission_file: Path, law: str, timeout: float, lockstep: bool, executor: str,
         plant: str) -> dict[str, Any]:
    """One run: both clocks, the samples the observer saw and the metrics."""
    from ssmr_control.orchestration.bringup import BringupOptions, run_bringup

    mission = load_mission(mission_file)
    host = ("ssmr_lab.bench.host", "--executor", executor) if executor != "default" else ()
    robot = [f"plant:={plant}"] if plant != "kinematic" else []
    res = run_bringup(BringupOptions(mission_file, mission, law=law, timeout=timeout,
                                     lockstep=lockstep, host=host, robot_params=robot))
    rec, wall = res.record, res.mission_wall_s
    t_run, t_end = rec.t_running(), rec.t_terminal()
    if t_run is not None and t_end is None and rec.status:
        t_end = float(rec.status[-1].get("t", t_run))
    sim = t_end - t_run if t_run is not None and t_end is not None else math.nan
    lo = t_run if t_run is not None else -math.inf
    hi = t_end if t_end is not None else math.inf
    metrics = run_metrics(rec, law=law, mission=mission.name, waypoints=mission.waypoints,
                          c=ControlParams().c)
    return {
        "sim_time_s": sim, "wall_s": wall,
        "rtf": sim / wall if wall > 0 and math.isfinite(sim) else math.nan,
        "completed": bool(metrics.get("completed")), "state": res.state,
        # what the observer saw: at 20 Hz odometry a complete record has sim_time_s * 20 samples
        "odom_samples": sum(1 for o in rec.odom if lo <= o[0] <= hi),
        "odom_expected": int(sim * ODOM_RATE) + 1 if math.isfinite(sim) else None,
        "metrics": {k: metrics.get(k) for k in ("reached", "total", *METRICS_COMPARED)},
    }


def _diff(a: Any, b: Any) -> float | None:
    return abs(a - b) if isinstance(a, (int, float)) and isinstance(b, (int, float)) else None


def bench_lockstep(mission_file: Path, *, law: str = "robust", timeout: float = 300.0,
                   realtime: bool = False, compare: bool = False, executor: str = "default",
                   plant: str = "kinematic") -> dict[str, Any]:
    """The JSON of ``ssmr bench lockstep`` (see the module docstring).

    ``realtime``: measure only the real-time run. ``compare``: both.
    ``executor``: of both nodes (``default``: their own ``main``; else see :mod:`.host`).
    ``plant``: the fake robot's ``plant`` parameter.
    """
    out: dict[str, Any] = {"mission": str(mission_file), "law": law, "executor": executor}
    rt = _run(mission_file, law, timeout, False, executor, plant) if realtime or compare else None
    if realtime:
        assert rt is not None
        out.update(rt, mode="realtime")
        return out
    ls = _run(mission_file, law, timeout, True, executor, plant)
    out.update(ls, mode="lockstep", parameter="lockstep")
    if rt is not None:
        out["realtime"] = rt
        out["metric_diff"] = {k: _diff(ls["metrics"][k], rt["metrics"][k])
                              for k in METRICS_COMPARED}
        out["metric_rel_diff"] = {
            k: (d / abs(rt["metrics"][k]) if d is not None and rt["metrics"][k] else None)
            for k, d in out["metric_diff"].items()
        }
    return out
