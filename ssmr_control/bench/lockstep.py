"""``ssmr bench lockstep``: a mission over DDS in lock-step simulation time, against real time.

Lock-step: the fake robot publishes ``/clock`` and advances its simulation as soon as the
controller (``use_sim_time:=true``) has answered, so a 60 s mission should take a few
seconds of wall time (goal: RTF >= 10). The benchmark runs the mission once that way and,
with ``--compare``, once in real time, and reports both clocks and the metric differences.

The fake robot must offer the feature: :func:`lockstep_param` looks for its parameter in
:data:`ssmr_control.control.config.FAKE_ROBOT_PARAMS`. Without it the lock-step run is
*blocked* (:class:`LockstepUnavailable`); ``--realtime`` still measures the real-time run.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from ssmr_control.orchestration.dds_run import DdsRunOptions, run_dds_mission

__all__ = ["LockstepUnavailable", "lockstep_param", "bench_lockstep", "METRICS_COMPARED"]

#: Parameter names the fake robot may use for lock-step time, in order of preference.
CANDIDATES = ("lockstep", "lock_step", "publish_clock", "sim_time")
#: The fake robot's default odometry rate [Hz] (``publish_rate``).
ODOM_RATE = 20.0
#: Metrics compared between the lock-step and the real-time run.
METRICS_COMPARED = ("gamma_pos_max", "t_end", "path_length", "max_wheel_speed")


class LockstepUnavailable(RuntimeError):
    """The fake robot has no lock-step simulation time (yet)."""


def lockstep_param() -> str | None:
    """The fake robot's lock-step parameter, or None when it has none."""
    from ssmr_control.control.config import FAKE_ROBOT_PARAMS

    names = {p.name for p in FAKE_ROBOT_PARAMS}
    for c in CANDIDATES:
        if c in names:
            return c
    return None


def _record(run: Any) -> dict[str, Any]:
    sim, wall = run.sim_time_s, run.wall_s
    return {
        "sim_time_s": sim, "wall_s": wall,
        "rtf": sim / wall if wall > 0 and math.isfinite(sim) else math.nan,
        "completed": bool(run.metrics.get("completed")), "state": run.state,
        # what the observer saw: at 20 Hz odometry a complete record has sim_time_s * 20 samples
        "odom_samples": run.odom_samples,
        "odom_expected": int(sim * ODOM_RATE) + 1 if math.isfinite(sim) else None,
        "metrics": {k: run.metrics.get(k) for k in ("reached", "total", *METRICS_COMPARED)},
    }


def bench_lockstep(mission_file: Path, *, law: str = "robust", timeout: float = 300.0, realtime: bool = False,
                   compare: bool = False, executor: str = "default") -> dict[str, Any]:
    """The JSON of ``ssmr bench lockstep`` (see the module docstring).

    ``realtime``: measure only the real-time run (no lock-step needed). ``compare``: both.
    ``executor``: of both nodes (``default``: their own ``main``; else see :mod:`.host`).
    """
    out: dict[str, Any] = {"mission": str(mission_file), "law": law, "executor": executor}
    rt = None
    if realtime or compare:
        rt = _record(run_dds_mission(DdsRunOptions(mission_file, law=law, timeout=timeout, executor=executor)))
    if realtime:
        out.update(rt, mode="realtime")   # type: ignore[arg-type]
        return out
    name = lockstep_param()
    if name is None:
        raise LockstepUnavailable(
            "blocked: the fake robot has no lock-step simulation time yet (no parameter "
            f"{' / '.join(CANDIDATES)} in FAKE_ROBOT_PARAMS); use --realtime for the real-time run")
    ls = _record(run_dds_mission(DdsRunOptions(
        mission_file, law=law, timeout=timeout, robot_params=[f"{name}:=true"],
        controller_params=["use_sim_time:=true"], executor=executor)))
    out.update(ls, mode="lockstep", parameter=name)
    if rt is not None:
        out["realtime"] = rt
        out["metric_diff"] = {
            k: (abs(ls["metrics"][k] - rt["metrics"][k])
                if isinstance(ls["metrics"].get(k), (int, float)) and isinstance(rt["metrics"].get(k), (int, float))
                else None)
            for k in METRICS_COMPARED
        }
        out["metric_rel_diff"] = {
            k: (d / abs(rt["metrics"][k]) if d is not None and rt["metrics"][k] else None)
            for k, d in out["metric_diff"].items()
        }
    return out
