"""``ssmr bench controllers``: every law against the MPPI peer and against the physical limit.

The matrix is laws x scenarios x plants. Each cell is one run of the nodes' own control step
(:class:`~ssmr_control.control.step.ControllerCore`, with the controller node's default
parameters and the law set) against the fake robot's plant, through the DDS-free closed
loop :func:`ssmr_control.control.closedloop.run_configs`, in lock-step time at the control
rate (20 Hz). Nothing is special-cased for a law or a scenario: a cell that does not
complete runs to its time limit and reports its numbers all the same.

Scenarios (all seeded):

- ``table2``: the five point-stabilisation cases of Table 2 (``config/missions``);
- ``paper``: the three paper missions (Table 4);
- ``random``: random way-point missions (0.5-1.5 m legs, any heading);
- ``reverse``: missions whose way-points lie behind the robot (reversing legs) and tight
  U-turns (a way-point beside the robot facing the other way).

Plants: ``kinematic`` (eq. 2, the fake robot's default), ``experiment`` (the same under the
``experiment`` fault profile: latency, noise, slip, lag, dead band, x_ICR error) and
``mujoco`` (the physics plant, when ``mujoco`` imports). A plant with noise
(:data:`NOISY_PLANTS`) runs every law and scenario with ``fault_seeds`` noise seeds, each seed
a cell of its own: with a dead band and the bridge's truncation, one noisy run is one sample
of a distribution, not a measurement.

The metrics are :func:`ssmr_lab.bench.metrics.cell_metrics`. The compute
time of a control step is measured around the controller's part of each lock-step tick
(from the plant's measurement to the command reaching the plant: the sensor stages, the
guard, the runner, the law and Algorithm 2), by a thin wrapper around the plant, as CPU
time of the thread (``step_p50_us``, ``step_p99_us``: what the step costs, independent of
the other work on a shared machine) and as wall time (``step_wall_*``).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import os
from pathlib import Path
import time
from typing import Any, Callable, Sequence

import numpy as np

from ssmr_control.core.mission import Mission
from ssmr_control.core.transforms import Pose
from ssmr_lab.pool import map_jobs

__all__ = [
    "BENCH_LAWS",
    "PLANTS",
    "Scenario",
    "scenarios",
    "available_plants",
    "run_cell",
    "run_matrix",
    "count_cells",
    "summarise",
    "json_object",
    "write_json",
]

#: The laws of the matrix, in table order.
BENCH_LAWS: tuple[str, ...] = (
    "paper", "robust", "astolfi", "graceful", "pure_pursuit", "rotation_shim", "mppi")
#: Plant name -> the fake robot's parameters that make it.
PLANTS: dict[str, dict[str, Any]] = {
    "kinematic": {"odom_point": "cog"},
    "experiment": {"faults": "experiment", "odom_point": "cog"},
    "mujoco": {"plant": "mujoco"},
}
#: Plant name -> the controller's parameters for it. The kinematic plants are eq. 2 with the
#: paper's x_ICR, their odometry the reference point (``odom_point`` cog), so the controller
#: gets that x_ICR. The MuJoCo robot runs with its calibration (``ssmr calibrate`` + ``ssmr
#: identify`` on the default model, docs/physics.md): chi 1.788 and, on its turtlebot3-style
#: odometry, x_icr 0 (the law ``paper`` cannot take 0: it gets the identified offset of the
#: ground-truth point, 0.0219 m). The node's progress check is off: a cell measures the law
#: up to its time limit.
PLANT_CONTROLLER: dict[str, dict[str, Any]] = {
    "kinematic": {"x_icr": 0.045, "progress_timeout": 0.0},
    "experiment": {"x_icr": 0.045, "progress_timeout": 0.0},
    "mujoco": {"chi": 1.788, "x_icr": 0.0, "progress_timeout": 0.0},
}
PAPER_X_ICR_MUJOCO = 0.0219
#: Plants with seeded noise: each (law, scenario) runs with several noise seeds.
NOISY_PLANTS: frozenset[str] = frozenset({"experiment"})
#: Noise seeds per (law, scenario) on a noisy plant, by default.
FAULT_SEEDS = 3
#: Sizes: ``(random missions, reverse/U-turn missions)``.
SIZES: dict[str, tuple[int, int]] = {"smoke": (1, 1), "full": (4, 4)}
#: Control rate of the runs [Hz] (the node's default).
CONTROL_RATE = 20.0
#: Decimation of the recorded XY path (samples at 20 Hz).
PATH_EVERY = 4


@dataclass(frozen=True)
class Scenario:
    """One mission of the matrix and the group it belongs to."""

    name: str
    group: str
    mission: Mission


def _table2_and_paper() -> list[Scenario]:
    from ssmr_control.io.mission import load_mission
    from ssmr_control.io.resources import missions_dir

    d = missions_dir()
    out = [
        Scenario(f"table2_case{i}", "table2", load_mission(d / f"table2_case{i}.yaml"))
        for i in range(1, 6)
    ]
    out += [
        Scenario(f"paper_case{i}", "paper", load_mission(d / f"paper_case{i}.yaml"))
        for i in range(1, 4)
    ]
    return out


def random_mission(rng: np.random.Generator, name: str, n_wp: int = 4) -> Mission:
    """Legs of 0.5-1.5 m in any direction, any heading; start at the origin facing +X."""
    x, y = 0.0, 0.0
    wps = []
    for _ in range(n_wp):
        a = rng.uniform(-math.pi, math.pi)
        r = rng.uniform(0.5, 1.5)
        x, y = x + r * math.cos(a), y + r * math.sin(a)
        wps.append(Pose(round(x, 3), round(y, 3), round(float(rng.uniform(-math.pi, math.pi)), 3)))
    return Mission(name, tuple(wps), 0.1, 1e-3, Pose(0.0, 0.0, 0.0), "seeded random way-points")


def reverse_mission(rng: np.random.Generator, name: str) -> Mission:
    """A reversing leg (the way-point straight behind, same heading), a tight U-turn (a
    way-point 0.3-0.5 m to the side facing back), another reversing leg and a U-turn back.
    """
    back = rng.uniform(0.5, 1.0)
    side = rng.uniform(0.3, 0.5) * (1.0 if rng.random() < 0.5 else -1.0)
    wps = [
        Pose(-round(back, 3), 0.0, 0.0),  # behind: reverse
        Pose(-round(back, 3), round(side, 3), math.pi),  # U-turn on the spot
        Pose(round(-back + rng.uniform(0.5, 1.0), 3), round(side, 3), math.pi),  # behind again
        Pose(0.0, 0.0, 0.0),  # U-turn back
    ]
    return Mission(
        name, tuple(wps), 0.1, 1e-3, Pose(0.0, 0.0, 0.0), "seeded reversing legs and tight U-turns"
    )


def scenarios(size: str = "full", seed: int = 0) -> list[Scenario]:
    """The matrix's scenarios: Table 2, the paper missions and ``size``'s seeded missions."""
    if size not in SIZES:
        raise ValueError(f"size must be one of {', '.join(SIZES)}, got {size!r}")
    n_rand, n_rev = SIZES[size]
    rng = np.random.default_rng(seed)
    out = _table2_and_paper()
    out += [
        Scenario(f"random{i + 1}", "random", random_mission(rng, f"random{i + 1}"))
        for i in range(n_rand)
    ]
    out += [
        Scenario(f"reverse{i + 1}", "reverse", reverse_mission(rng, f"reverse{i + 1}"))
        for i in range(n_rev)
    ]
    return out


def available_plants() -> dict[str, str | None]:
    """Plant name -> None when it can run here, else why not."""
    out: dict[str, str | None] = {"kinematic": None, "experiment": None}
    from ssmr_control.sim.mujoco_plant import MujocoMissingError, import_mujoco

    try:
        import_mujoco()
        out["mujoco"] = None
    except MujocoMissingError as exc:
        out["mujoco"] = f"not available: {exc}"
    return out


class _TimedPlant:
    """The plant, unchanged, plus a stopwatch: from each measurement handed to the loop to
    the command that answers it (the controller's share of the tick), in CPU time of this
    thread and in wall time [ns]. CPU time is what the step costs; wall time adds whatever
    else the machine runs meanwhile.
    """

    def __init__(self, plant: Any) -> None:
        self._plant = plant
        self._t0: tuple[int, int] | None = None
        self.cpu_ns: list[int] = []
        self.wall_ns: list[int] = []

    def advance(self, t: float) -> Any:
        m = self._plant.advance(t)
        self._t0 = (time.thread_time_ns(), time.perf_counter_ns())
        return m

    def command(self, v: float, w: float, t: float) -> None:
        if self._t0 is not None:
            self.cpu_ns.append(time.thread_time_ns() - self._t0[0])
            self.wall_ns.append(time.perf_counter_ns() - self._t0[1])
            self._t0 = None
        self._plant.command(v, w, t)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._plant, name)


def _t_max(mission: Mission, t_star: float) -> float:
    """Time limit of a cell [s]: three times the lower bound plus 30 s."""
    return 3.0 * t_star + 30.0


def run_cell(
    law: str,
    scenario: Scenario,
    plant: str,
    seed: int = 0,
    controller: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """One cell: run, measure, and return the metrics, the XY path and the run's settings."""
    from ssmr_control.control.closedloop import node_configs, run_configs
    from ssmr_control.control.robot_config import build_plant
    from ssmr_control.evaluation.controllers import regulated_x_icr, t_star
    from ssmr_lab.bench.metrics import cell_metrics

    m = scenario.mission
    start = m.start_pose(None)
    calibration = dict(PLANT_CONTROLLER[plant])
    if law == "paper" and calibration.get("x_icr") == 0.0:
        calibration["x_icr"] = PAPER_X_ICR_MUJOCO
    ctl, robot = node_configs(
        {"law": law, "control_rate": CONTROL_RATE, **calibration, **(controller or {})},
        {
            "initial_pose": list(start),
            "lockstep_dt": 1.0 / CONTROL_RATE,
            "fault_seed": seed,
            **PLANTS[plant],
        },
    )
    p = ctl.control
    c_eff = p.c * p.chi
    ts = t_star(start, m.waypoints, c_eff, p.v_max, regulated_x_icr(law, p.x_icr))
    timed: list[_TimedPlant] = []

    def factory(cfg: Any, t0: float) -> Any:
        pl, sensors = build_plant(cfg, t0)
        tp = _TimedPlant(pl)
        timed.append(tp)
        return tp, sensors

    t0 = time.perf_counter()
    res = run_configs(ctl, robot, m, t_max=_t_max(m, ts), plant_factory=factory)
    wall = time.perf_counter() - t0
    tr = res.true
    steps_us = np.asarray(timed[0].cpu_ns, float) * 1e-3 if timed else np.zeros(0)
    wall_us = np.asarray(timed[0].wall_ns, float) * 1e-3 if timed else np.zeros(0)
    met = cell_metrics(
        law=law,
        t=tr.t,
        x=tr.x,
        y=tr.y,
        theta=tr.theta,
        v=tr.v,
        w=tr.w,
        start=start,
        waypoints=m.waypoints,
        completed=tr.completed,
        x_icr=p.x_icr,
        c=c_eff,
        v_max=p.v_max,
        step_us=steps_us,
    )
    return {
        "law": law,
        "scenario": scenario.name,
        "group": scenario.group,
        "plant": plant,
        "seed": seed,
        "reached": int(tr.reached),
        "waypoints": len(m.waypoints),
        "wall_s": wall,
        **met.as_dict(),
        "step_wall_p50_us": float(np.percentile(wall_us, 50)) if wall_us.size else math.nan,
        "step_wall_p99_us": float(np.percentile(wall_us, 99)) if wall_us.size else math.nan,
        "path": {"x": tr.x[::PATH_EVERY].tolist(), "y": tr.y[::PATH_EVERY].tolist()},
    }


def _run_one(args: tuple[str, Scenario, str, int]) -> dict[str, Any]:
    law, sc, plant, seed = args
    try:
        return run_cell(law, sc, plant, seed)
    except Exception as exc:  # noqa: BLE001 - a broken cell is reported, not fatal
        return {
            "law": law,
            "scenario": sc.name,
            "group": sc.group,
            "plant": plant,
            "seed": seed,
            "error": f"{type(exc).__name__}: {exc}",
        }


def _cost_guess(law: str, plant: str) -> float:
    return (20.0 if law == "mppi" else 1.0) * (3.0 if plant == "mujoco" else 1.0)


def _plan(
    laws: Sequence[str],
    plants: Sequence[str] | None,
    size: str,
    seed: int,
    only: Sequence[str] | None,
    fault_seeds: int,
) -> tuple[dict[str, str], list[str], list[Scenario], list[tuple[str, Scenario, str, int]]]:
    """The matrix to run: the skipped plants (with why), the plants that run, the scenarios
    and the cells ``(law, scenario, plant, noise seed)`` in table order.
    """
    avail = available_plants()
    wanted = list(plants) if plants is not None else list(PLANTS)
    for p in wanted:
        if p not in PLANTS:
            raise ValueError(f"unknown plant {p!r}; choose from {', '.join(PLANTS)}")
    skipped = {p: str(avail[p]) for p in wanted if avail.get(p) is not None}
    run_plants = [p for p in wanted if avail.get(p) is None]
    scs = scenarios(size, seed)
    if only is not None:
        unknown = set(only) - {s.name for s in scs}
        if unknown:
            raise ValueError(
                f"unknown scenarios {sorted(unknown)}; choose from "
                f"{', '.join(s.name for s in scs)}"
            )
        scs = [s for s in scs if s.name in set(only)]
    if fault_seeds < 1:
        raise ValueError("fault_seeds must be >= 1")
    table = [
        (law, sc, plant, s)
        for plant in run_plants
        for sc in scs
        for law in laws
        for s in range(seed, seed + (fault_seeds if plant in NOISY_PLANTS else 1))
    ]
    return skipped, run_plants, scs, table


def count_cells(
    laws: Sequence[str] = BENCH_LAWS,
    plants: Sequence[str] | None = None,
    size: str = "full",
    *,
    seed: int = 0,
    only: Sequence[str] | None = None,
    fault_seeds: int = FAULT_SEEDS,
) -> int:
    """How many cells :func:`run_matrix` runs with these arguments (for a progress bar)."""
    return len(_plan(laws, plants, size, seed, only, fault_seeds)[3])


def run_matrix(
    laws: Sequence[str] = BENCH_LAWS,
    plants: Sequence[str] | None = None,
    size: str = "full",
    *,
    seed: int = 0,
    workers: int = 1,
    progress: Callable[[int], None] | None = None,
    only: Sequence[str] | None = None,
    fault_seeds: int = FAULT_SEEDS,
) -> dict[str, Any]:
    """Run every cell; ``workers`` processes (spawned) share them. Returns the JSON object.

    Args:
        seed: seed of the random missions, and the first noise seed.
        fault_seeds: on a plant of :data:`NOISY_PLANTS`, each law and scenario runs with the
            noise seeds ``seed, seed + 1, ...``, one cell each; the other plants run once.
        plants: default every plant of :data:`PLANTS` that runs here; the others are
            listed under ``skipped_plants`` with the reason.
        progress: called with 1 after each finished cell.
        only: run only the scenarios with these names.
    """
    skipped, run_plants, scs, table = _plan(laws, plants, size, seed, only, fault_seeds)
    order = {(law, sc.name, plant, s): i for i, (law, sc, plant, s) in enumerate(table)}
    jobs = sorted(table, key=lambda j: -_cost_guess(j[0], j[2]))  # long cells first
    t0 = time.perf_counter()
    cells = map_jobs(_run_one, jobs, workers, progress)
    cells.sort(key=lambda c: order[(c["law"], c["scenario"], c["plant"], c["seed"])])
    return {
        "size": size,
        "seed": seed,
        "fault_seeds": fault_seeds,
        "noisy_plants": sorted(NOISY_PLANTS & set(run_plants)),
        "workers": workers,
        "control_rate_hz": CONTROL_RATE,
        "laws": list(laws),
        "plants": run_plants,
        "skipped_plants": skipped,
        "scenarios": [
            {
                "name": s.name,
                "group": s.group,
                "waypoints": [list(w) for w in s.mission.waypoints],
                "start": list(s.mission.start_pose(None)),
            }
            for s in scs
        ],
        "wall_s": time.perf_counter() - t0,
        "cpu_count": os.cpu_count(),
        "cells": cells,
    }


def _finite(xs: Sequence[float]) -> list[float]:
    return [float(x) for x in xs if x is not None and math.isfinite(float(x))]


def summarise(result: dict[str, Any]) -> dict[str, dict[str, dict[str, Any]]]:
    """Per plant and law: completion, mean/median/max ``t_end / t*`` over completed cells,
    hunting, saturation, smoothness and step time. ``{plant: {law: {...}}}``.
    """
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for plant in result["plants"]:
        out[plant] = {}
        for law in result["laws"]:
            cs = [
                c
                for c in result["cells"]
                if c["plant"] == plant and c["law"] == law and "error" not in c
            ]
            done = [c for c in cs if c["completed"]]
            ratios = _finite([c["t_ratio"] for c in done])
            saturated = float(np.mean([c["saturated_fraction"] for c in cs])) if cs else math.nan
            dw_dt = float(np.mean(_finite([c["mean_abs_dw_dt"] for c in cs]))) if cs else math.nan
            p50 = float(np.median(_finite([c["step_p50_us"] for c in cs]))) if cs else math.nan
            out[plant][law] = {
                "cells": len(cs),
                "completed": len(done),
                "errors": sum(
                    1
                    for c in result["cells"]
                    if c["plant"] == plant and c["law"] == law and "error" in c
                ),
                "t_ratio_mean": float(np.mean(ratios)) if ratios else math.nan,
                "t_ratio_median": float(np.median(ratios)) if ratios else math.nan,
                "t_ratio_max": float(np.max(ratios)) if ratios else math.nan,
                "hunting_max": max((c["hunting"] for c in cs), default=0),
                "hunting_mean": float(np.mean([c["hunting"] for c in cs])) if cs else math.nan,
                "saturated_mean": saturated,
                "dw_dt_mean": dw_dt,
                "gamma_max": max(_finite([c["gamma_pos_max"] for c in cs]), default=math.nan),
                "step_p50_us": p50,
                "step_p99_us": max(_finite([c["step_p99_us"] for c in cs]), default=math.nan),
                "step_wall_p99_us": max(
                    _finite([c.get("step_wall_p99_us", math.nan) for c in cs]), default=math.nan
                ),
                "rhombus_violations": sum(c["rhombus_violations"] for c in cs),
            }
    return out


def json_object(result: dict[str, Any], *, paths: bool = False) -> dict[str, Any]:
    """The result with its summary, ready for JSON (non-finite numbers as None); the cells' XY
    paths only if ``paths``.
    """
    from ssmr_control.sim.runs import to_json

    cells = [c if paths else {k: v for k, v in c.items() if k != "path"} for c in result["cells"]]
    out: dict[str, Any] = to_json({**result, "cells": cells, "summary": summarise(result)})
    return out


def write_json(result: dict[str, Any], path: str | Path, *, paths: bool = False) -> Path:
    """:func:`json_object` written to ``path``."""
    import json

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(json_object(result, paths=paths), indent=1) + "\n")
    return p
