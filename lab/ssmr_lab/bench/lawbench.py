"""``ssmr bench laws``: microseconds per control step on the scalar path, per law.

Three levels, each on floats only (the ``SCALAR`` ops of :mod:`ssmr_control.core._ops`):

- ``law_us``: the posture law alone, ``law(ex, ey, eth)`` (eq. 16-17 or a baseline);
- ``posture_us``: eq. 10, the law and Algorithm 2 (``posture_command``);
- ``step_us``: one Algorithm 1 step (``WaypointFollower.step``), which is what the
  controller runs per control period.

The stateful ``mppi`` law costs milliseconds and depends on its warm start, so it is timed
separately, step by step in closed loop (:func:`bench_stateful`), as percentiles.

Each figure is the best of ``repeats`` timed loops of ``calls`` calls over a fixed set of
random poses (the minimum is the figure least disturbed by the rest of the machine). A
cProfile pass over ``step`` lists the hot spots and checks that no numpy function is
called on this path.
"""

from __future__ import annotations

import cProfile
import math
import pstats
import random
import time
from typing import Any, Callable

__all__ = ["time_per_call", "bench_laws", "profile_step", "bench_stateful"]

#: Poses are drawn in this box around the origin [m, m, rad]; the target is far outside it,
#: so Algorithm 1 never switches during a timing loop.
_BOX = 1.0
_TARGET = (5.0, 3.0, 1.0)


def time_per_call(fn: Callable[[int], Any], calls: int, repeats: int) -> float:
    """Best over ``repeats`` of the mean time of ``fn(i)`` for ``i < calls`` [µs]."""
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        for i in range(calls):
            fn(i)
        best = min(best, (time.perf_counter_ns() - t0) / calls)
    return best * 1e-3


def _poses(n: int, seed: int = 1) -> list[Any]:
    from ssmr_control.core.transforms import Pose

    u = random.Random(seed).uniform
    return [Pose(u(-_BOX, _BOX), u(-_BOX, _BOX), u(-math.pi, math.pi)) for _ in range(n)]


def bench_laws(
    calls: int = 20000, repeats: int = 5, laws: tuple[str, ...] | None = None
) -> dict[str, Any]:
    """µs per call of each law at the three levels (see the module docstring)."""
    from ssmr_control.core.follower import WaypointFollower, posture_command
    from ssmr_control.core.laws import LAW_NAMES, make_law
    from ssmr_control.core.saturation import saturate
    from ssmr_control.core.transforms import Pose, target_frame_error

    if calls < 1 or repeats < 1:
        raise ValueError("calls and repeats must be >= 1")
    poses = _poses(1024)
    mask = len(poses) - 1
    target = Pose(*_TARGET)
    errors = [target_frame_error(p.x, p.y, p.theta, *target) for p in poses]
    out: dict[str, Any] = {}
    for name in laws or LAW_NAMES:
        law = make_law(name)
        follower = WaypointFollower([target], law, tolerance=0.1, goal_tolerance=1e-3)
        out[name] = {
            "law_us": time_per_call(lambda i: law(*errors[i & mask]), calls, repeats),
            "posture_us": time_per_call(
                lambda i: posture_command(law, poses[i & mask], target), calls, repeats),
            "step_us": time_per_call(lambda i: follower.step(poses[i & mask]), calls, repeats),
        }
    p = make_law("robust").params
    parts = {
        "target_frame_error_us": time_per_call(
            lambda i: target_frame_error(*poses[i & mask], *target), calls, repeats),
        "saturate_us": time_per_call(
            lambda i: saturate(0.3, 2.0 * (i & 1) - 0.5, p.c, p.v_max), calls, repeats),
    }
    return {"calls": calls, "repeats": repeats, "laws": out, "parts": parts}


def profile_step(law_name: str = "robust", calls: int = 20000, top: int = 8) -> dict[str, Any]:
    """Profile ``calls`` follower steps (cProfile): top functions by own time, numpy calls."""
    from ssmr_control.core.follower import WaypointFollower
    from ssmr_control.core.laws import make_law
    from ssmr_control.core.transforms import Pose

    poses = _poses(1024)
    mask = len(poses) - 1
    target = Pose(*_TARGET)
    follower = WaypointFollower([target], make_law(law_name), tolerance=0.1, goal_tolerance=1e-3)
    prof = cProfile.Profile()
    prof.enable()
    for i in range(calls):
        follower.step(poses[i & mask])
    prof.disable()
    stats = pstats.Stats(prof).stats  # type: ignore[attr-defined]
    total = sum(v[2] for v in stats.values()) or 1.0
    rows = []
    numpy_calls = 0
    for (file, line, func), (cc, nc, tt, ct, callers) in stats.items():
        where = f"{file.rsplit('/', 2)[-1] if '/' in file else file}:{line}({func})"
        if "numpy" in file:
            numpy_calls += nc
        rows.append((tt, nc, where))
    rows.sort(reverse=True)
    return {
        "law": law_name,
        "calls": calls,
        "numpy_calls": numpy_calls,
        "hotspots": [{"function": w, "calls_per_step": nc / calls, "own_time_fraction": tt / total}
                     for tt, nc, w in rows[:top]],
    }


def bench_stateful(law_name: str = "mppi", steps: int = 400, repeats: int = 3,
                   control_dt: float = 0.05) -> dict[str, Any]:
    """Per-step time of a stateful law (``mppi``) in closed loop at its control rate.

    A stateful law's cost depends on its warm start, so it is timed along real runs: the
    follower steers the kinematic model (eq. 2, RK4) from the five Table 2 start poses to
    the origin, one follower step per ``control_dt`` [s], and every step is timed on its
    own, in wall time (``time.perf_counter_ns``) and in CPU time of the thread
    (``time.thread_time_ns``: what the step costs, whatever else the machine runs). Up to
    ``steps`` steps per start pose, ``repeats`` passes; the percentiles are over all timed
    steps [µs].
    """
    import numpy as np

    from ssmr_control.core.follower import FollowerStatus, WaypointFollower
    from ssmr_control.core.laws import make_law
    from ssmr_control.core.model import rk4_step
    from ssmr_control.core.transforms import Pose

    if steps < 1 or repeats < 1 or not control_dt > 0.0:
        raise ValueError("steps and repeats must be >= 1 and control_dt > 0")
    starts = [Pose(3.0, 2.0, 1.0), Pose(-2.5, 1.5, -1.0), Pose(1.0, 0.0, math.pi / 2),
              Pose(2.0, 1.0, 0.0), Pose(-1.0, -2.0, math.pi)]
    times: list[int] = []
    cpu: list[int] = []
    law = make_law(law_name)
    n_sub = 5
    h = control_dt / n_sub
    for _ in range(repeats):
        for s in starts:
            f = WaypointFollower([Pose(0.0, 0.0, 0.0)], law, tolerance=1e-3, goal_tolerance=1e-3)
            f.reset()
            x, y, th = s
            for _ in range(steps):
                c0 = time.thread_time_ns()
                t0 = time.perf_counter_ns()
                st = f.step(Pose(x, y, th))
                times.append(time.perf_counter_ns() - t0)
                cpu.append(time.thread_time_ns() - c0)
                if st.status is FollowerStatus.SUCCEEDED:
                    break
                for _ in range(n_sub):
                    x, y, th = rk4_step(x, y, th, st.command.v, st.command.w, law.params.x_icr, h)
    us = np.asarray(times, float) * 1e-3
    cus = np.asarray(cpu, float) * 1e-3
    out: dict[str, Any] = {
        "law": law_name, "steps_timed": int(us.size), "control_dt_s": control_dt,
        "p50_us": float(np.percentile(us, 50)), "p99_us": float(np.percentile(us, 99)),
        "max_us": float(us.max()), "cpu_p50_us": float(np.percentile(cus, 50)),
        "cpu_p99_us": float(np.percentile(cus, 99)), "budget_us": control_dt * 1e6,
    }
    mppi = getattr(law, "_mppi", None)
    if mppi is not None:
        out.update(samples=mppi.config.samples, horizon_s=mppi.config.horizon)
    return out
