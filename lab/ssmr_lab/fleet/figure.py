"""Figures of ``ssmr fleet``: every robot's path on one figure, and the scale measurement.

matplotlib with the Agg backend, in the style of :mod:`ssmr_control.plotting` (its colours,
way-point markers and :func:`~ssmr_control.plotting.save`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ssmr_control.evaluation.report import run_series
from ssmr_lab.fleet.config import Fleet

__all__ = ["plot_fleet", "plot_scale"]


def plot_fleet(path: str | Path, result: Any, fleet: Fleet, title: str = "") -> Path:
    """The XY path of every robot of a :class:`~ssmr_lab.fleet.run.FleetResult` (odometry
    between the start of its mission and its end), its way-points, start (circle) and end (cross);
    robots that did not complete are drawn red and named.
    """
    from ssmr_control.plotting import COLORS, plot_waypoints, save, subplots

    by_ns = {r.namespace: r for r in fleet.robots}
    xs = [r.start.x for r in fleet.robots] + [
        w.x for r in fleet.robots for w in r.mission.waypoints
    ]
    ys = [r.start.y for r in fleet.robots] + [
        w.y for r in fleet.robots for w in r.mission.waypoints
    ]
    span_x, span_y = max(np.ptp(xs), 1.0), max(np.ptp(ys), 1.0)
    width = 11.0
    fig, ax = subplots(figsize=(width, min(max(3.0, width * span_y / span_x + 1.0), 16.0)))
    many = len(result.robots) > 12
    for i, rr in enumerate(result.robots):
        robot = by_ns[rr.namespace]
        s = run_series(rr.record, robot.mission.waypoints)
        ok = bool(rr.metrics.get("completed"))
        color = COLORS[i % (len(COLORS) - 1)] if ok else "red"
        label = rr.namespace if not many or not ok else None
        if s.x.size:
            ax.plot(s.x, s.y, "-", color=color, lw=1.0 if many else 1.6, label=label, zorder=3)
            ax.plot(s.x[-1], s.y[-1], "X", color=color, ms=4 if many else 7, zorder=6)
        ax.plot(
            robot.start.x,
            robot.start.y,
            "o",
            color=color,
            mfc="white",
            ms=4 if many else 6,
            mew=1.2,
            zorder=6,
        )
        if not ok:
            ax.annotate(
                f"{rr.namespace}: {rr.state}",
                (robot.start.x, robot.start.y),
                xytext=(4, -10),
                textcoords="offset points",
                fontsize=7,
                color="red",
            )
        if many:  # small marks: at fleet scale the way-point squares hide the paths
            wps = robot.mission.waypoints
            ax.plot(
                [w.x for w in wps],
                [w.y for w in wps],
                "s",
                ms=2.5,
                mfc="none",
                mec="0.35",
                mew=0.6,
                zorder=4,
            )
        else:
            plot_waypoints(ax, robot.mission.waypoints)
    handles, labels = ax.get_legend_handles_labels()
    keep = [(h, lab) for h, lab in zip(handles, labels) if lab != "way-points"][:12]
    if keep:
        ax.legend(*zip(*keep), fontsize=7, loc="best")
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    done = sum(bool(r.metrics.get("completed")) for r in result.robots)
    ax.set_title(
        title
        or f"{fleet.name}: {done}/{len(result.robots)} robots completed "
        f"({'lock-step' if result.lockstep else 'real time'})",
        fontsize=11,
    )
    return save(fig, path, tight_layout=True)


def plot_scale(path: str | Path, rows: Sequence[Mapping[str, Any]], title: str = "") -> Path:
    """The scale measurement: per fleet size N and mode (``real time``, ``lock-step``),
    completion, t_end spread, CPU per robot and command latency p50/p99.

    ``rows``: ``{"n", "mode", "executor", "completed", "t_end_min", "t_end_max", "t_end_ref",
    "cpu_s_per_robot_mission", "latency_p50_ms", "latency_p99_ms"}`` each; a series per mode
    and executor.
    """

    def label(r: Mapping[str, Any]) -> str:
        ex = r.get("executor", "events")
        return str(r["mode"]) + ("" if ex == "events" else f", {ex} executor")

    def series(key: str, fn: Any = None) -> dict[str, tuple[list[float], list[float]]]:
        out: dict[str, tuple[list[float], list[float]]] = {}
        for name in dict.fromkeys(label(r) for r in rows):
            pts = sorted((r["n"], fn(r) if fn else r[key]) for r in rows if label(r) == name)
            pts = [(n, v) for n, v in pts if v is not None]
            out[name] = ([p[0] for p in pts], [p[1] for p in pts])
        return out

    lat: dict[str, tuple[list[float], list[float]]] = {}
    for q in ("p50", "p99"):
        for mode, xy in series(f"latency_{q}_ms").items():
            lat[f"{mode} {q}"] = xy
    panels = [
        dict(
            series=series("", lambda r: 100.0 * r["completed"] / r["n"]),
            xlabel="robots N",
            ylabel="completed [%]",
            title="completion",
            markers=True,
            ylim=(0, 105),
        ),
        dict(
            series=series(
                "",
                lambda r: (
                    100.0
                    * max(
                        abs(r["t_end_max"] - r["t_end_ref"]), abs(r["t_end_min"] - r["t_end_ref"])
                    )
                    / r["t_end_ref"]
                    if r.get("t_end_ref")
                    else None
                ),
            ),
            xlabel="robots N",
            ylabel="largest |t_end - t_end(N = 1)| [%]",
            title="t_end against the single robot",
            markers=True,
            hlines=[(2.0, "2 %")],
        ),
        dict(
            series=series("cpu_s_per_robot_mission"),
            xlabel="robots N",
            ylabel="CPU per robot during the mission [s]",
            title="CPU per robot",
            markers=True,
        ),
        dict(
            series=lat,
            xlabel="robots N",
            ylabel="command latency [ms]",
            title="odometry -> command latency",
            markers=True,
            logy=True,
            hlines=[(20.0, "20 ms")],
        ),
    ]
    from ssmr_control.plotting import save, subplots
    from ssmr_lab.figures import _line_panel

    fig, axs = subplots(2, 2, figsize=(11.0, 8.0))
    for ax, spec in zip(axs.ravel(), panels):
        _line_panel(ax, spec)
    if title:
        fig.suptitle(title, fontsize=11)
    return save(fig, path, tight_layout=True)
