"""``docs/controllers.md`` from a :func:`ssmr_lab.bench.controllers.run_matrix` result.

Everything in the page is generated from the result: the tables (one per plant, and every
cell), the Pareto figure of ``t_end / t*`` against smoothness, the XY overlays of the laws
per scenario, and the verdict, whose sentences are rules applied to the numbers (so a
regenerated page cannot keep a stale claim).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ssmr_control.core.metrics import fmt
from ssmr_lab.bench.controllers import summarise

__all__ = ["render_markdown", "write_figures", "pareto_points", "pareto_figure", "write_doc"]

_COLOURS = {
    "paper": "tab:gray",
    "robust": "tab:blue",
    "astolfi": "tab:green",
    "graceful": "tab:purple",
    "pure_pursuit": "tab:orange",
    "rotation_shim": "tab:brown",
    "mppi": "tab:red",
}
_MARKERS = {"kinematic": "o", "experiment": "s", "mujoco": "^"}
_GROUP_TITLE = {
    "table2": "Table 2 poses",
    "paper": "paper missions",
    "random": "seeded random missions",
    "reverse": "reversing legs and U-turns",
}


def _cells(result: dict[str, Any], **match: Any) -> list[dict[str, Any]]:
    return [
        c
        for c in result["cells"]
        if "error" not in c and all(c.get(k) == v for k, v in match.items())
    ]


def _group_mean(
    result: dict[str, Any], plant: str, law: str, group: str
) -> tuple[float, int, int]:
    cs = _cells(result, plant=plant, law=law, group=group)
    r = [c["t_ratio"] for c in cs if c["completed"] and math.isfinite(c["t_ratio"])]
    return (float(np.mean(r)) if r else math.nan), sum(c["completed"] for c in cs), len(cs)


def pareto_points(
    summary: dict[str, dict[str, dict[str, Any]]]
) -> dict[str, list[tuple[float, float, str, str]]]:
    """Per plant, ``(mean t_end/t*, mean |dω/dt|, law, "completed/cells")`` of every law with a
    finite mean ratio (one that completed a cell), in ratio order. ``None`` (non-finite in the
    JSON) counts as missing.
    """
    def num(x: Any) -> float:
        return math.nan if x is None else float(x)

    out: dict[str, list[tuple[float, float, str, str]]] = {}
    for plant, per_law in summary.items():
        rows = [(num(s["t_ratio_mean"]), num(s["dw_dt_mean"]), law,
                 f"{s['completed']}/{s['cells']}") for law, s in per_law.items()]
        out[plant] = sorted(r for r in rows if math.isfinite(r[0]) and math.isfinite(r[1]))
    return out


def pareto_figure(summary: dict[str, dict[str, dict[str, Any]]], path: str | Path) -> Path:
    """Mean t_end/t* against mean |dω/dt| per law, one panel per plant (a law's colour is the
    same in every panel; beside each point, how many of its cells completed).

    ``summary`` is :func:`~ssmr_lab.bench.controllers.summarise`'s result, which the JSON
    keeps as ``summary``: the figure can be drawn again from the JSON alone.
    """
    from matplotlib.lines import Line2D

    from ssmr_control.plotting import save, subplots

    points = pareto_points(summary)
    plants = list(points)
    laws = list(dict.fromkeys(law for per_law in summary.values() for law in per_law))
    fig, axes = subplots(1, len(plants), figsize=(3.8 * len(plants), 4.2),
                             sharey=True, squeeze=False)
    for ax, plant in zip(axes.flat, plants):
        # labels of points in t/t* order alternate above right and below left, so that neighbours
        # do not cover each other's
        for k, (ratio, dw_dt, law, label) in enumerate(points[plant]):
            colour = _COLOURS.get(law, "k")
            ax.scatter(dw_dt, ratio, c=colour, marker=_MARKERS.get(plant, "o"), s=60,
                       edgecolors="k", linewidths=0.5, zorder=3)
            ax.annotate(label, (dw_dt, ratio), fontsize=7,
                        xytext=(5, 4) if k % 2 else (-5, -10), textcoords="offset points",
                        ha="left" if k % 2 else "right", color=colour)
        ax.margins(x=0.12, y=0.08)
        ax.set_xscale("symlog", linthresh=0.01)
        ax.axhline(1.0, color="k", lw=0.8, ls=":")
        ax.grid(True, which="major", lw=0.3, alpha=0.5)
        ax.set_title(f"plant {plant}", fontsize=9)
        ax.set_xlabel("mean |dω/dt| [rad/s²] (smoother: left)", fontsize=8)
        ax.tick_params(labelsize=7)
    axes.flat[0].set_ylabel("mean t_end / t* over completed cells\n(1 = the physical limit)",
                            fontsize=8)
    handles = [Line2D([], [], ls="", marker="o", mfc=_COLOURS.get(law, "k"), mec="k", ms=7,
                      label=law) for law in laws]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8,
               frameon=False)
    fig.suptitle("Time against the physical limit vs smoothness (lower left is better; "
                 "n/N: cells completed)", fontsize=10)
    return save(fig, path, tight_layout=(0, 0.07, 1, 0.95), dpi=110)


def write_figures(
    result: dict[str, Any], out_dir: str | Path, prefix: str = "controllers"
) -> dict[str, str]:
    """The Pareto figure and one XY-overlay figure per plant; returns ``{name: file name}``."""
    from ssmr_control.plotting import save, subplots

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: dict[str, str] = {}
    files["pareto"] = pareto_figure(summarise(result), out / f"{prefix}_pareto.png").name

    scen = result["scenarios"]
    for plant in result["plants"]:
        n = len(scen)
        cols = 5
        rows = int(math.ceil(n / cols))
        fig, axes = subplots(rows, cols, figsize=(3.2 * cols, 3.0 * rows), squeeze=False)
        for ax, sc in zip(axes.flat, scen):
            for law in result["laws"]:
                cs = _cells(result, plant=plant, law=law, scenario=sc["name"])
                if not cs or "path" not in cs[0]:
                    continue
                c = cs[0]
                ax.plot(c["path"]["x"], c["path"]["y"], color=_COLOURS.get(law, "k"), lw=1.0,
                        ls="-" if c["completed"] else "--", label=law)
            wp = np.asarray(sc["waypoints"], float)
            ax.plot(wp[:, 0], wp[:, 1], "k.", ms=5)
            for x, y, th in wp:
                ax.arrow(x, y, 0.12 * math.cos(th), 0.12 * math.sin(th), head_width=0.04,
                         color="k", lw=0.6)
            s0 = sc["start"]
            ax.plot([s0[0]], [s0[1]], "kx", ms=6)
            ax.set_title(sc["name"], fontsize=8)
            ax.set_aspect("equal", adjustable="datalim")
            ax.tick_params(labelsize=6)
        for ax in list(axes.flat)[n:]:
            ax.axis("off")
        handles, labels = axes.flat[0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="lower center", ncol=len(result["laws"]), fontsize=8)
        seed = f", noise seed {result.get('seed', 0)}" if plant in result.get(
            "noisy_plants", ()) else ""
        fig.suptitle(f"XY paths of the COG per law, plant {plant}{seed} (dashed: did not "
                     "complete)", fontsize=10)
        name = f"{prefix}_xy_{plant}.png"
        save(fig, out / name, tight_layout=(0, 0.04, 1, 0.97), dpi=90)
        files[f"xy_{plant}"] = name
    return files


def _best_per_group(result: dict[str, Any], plant: str, groups: Sequence[str]) -> str:
    """The verdict line of ``plant``: per group, the law with the lowest mean t_end/t* among
    those that completed every cell of it, and the runner-up.
    """
    best: list[str] = []
    for g in groups:
        means = {law: _group_mean(result, plant, law, g) for law in result["laws"]}
        # a law counts for a group only if it completed every cell of it
        full = {
            law: m
            for law, (m, done, n) in means.items()
            if n and done == n and math.isfinite(m)
        }
        if not full:
            best.append(f"{_GROUP_TITLE[g]}: no law completed every cell")
            continue
        win = min(full, key=lambda k: full[k])
        ranked = sorted(full, key=lambda k: full[k])
        second = f", then {ranked[1]} {full[ranked[1]]:.2f}" if len(ranked) > 1 else ""
        best.append(f"{_GROUP_TITLE[g]}: **{win}** ({full[win]:.2f}{second})")
    return (
        f"- **{plant}**, lowest mean t_end/t* among the laws that completed every cell "
        f"of a group: " + "; ".join(best) + "."
    )


def _mppi_line(plant: str, s: dict[str, dict[str, Any]]) -> str:
    """The verdict line on mppi of one plant's summary ``s``: completion against robust and
    paper, smoothness against the smoothest law, hunting and failures of every law.
    """
    m = s["mppi"]
    others = {k: v for k, v in s.items() if k != "mppi"}
    fail = [k for k, v in s.items() if v["completed"] < v["cells"]]
    smooth = min(others, key=lambda k: others[k]["dw_dt_mean"]) if others else None
    hunt = [k for k, v in s.items() if v["hunting_max"] > 1]
    txt = (
        f"- **{plant}**: mppi completed {m['completed']}/{m['cells']} cells "
        f"(mean t_end/t* {fmt(m['t_ratio_mean'], '.2f')}); "
    )
    if "robust" in s:
        r = s["robust"]
        txt += (
            f"robust {r['completed']}/{r['cells']} ({fmt(r['t_ratio_mean'], '.2f')}), "
            f"paper {s['paper']['completed']}/{s['paper']['cells']} "
            f"({fmt(s['paper']['t_ratio_mean'], '.2f')}). "
            if "paper" in s
            else ". "
        )
    if smooth is not None:
        txt += (
            f"Smoothness: mppi's mean |dω/dt| is {fmt(m['dw_dt_mean'], '.2f')} rad/s², "
            f"{m['dw_dt_mean'] / max(others[smooth]['dw_dt_mean'], 1e-9):.0f}x that of the "
            f"smoothest law ({smooth}, {fmt(others[smooth]['dw_dt_mean'], '.3f')}). "
        )
    txt += (
        "Laws with more than one ω sign change within 0.1 m of a goal in some cell: "
        + (", ".join(f"{k} (max {s[k]['hunting_max']})" for k in hunt) if hunt else "none")
        + ". "
    )
    if fail:
        txt += (
            "Laws that failed some cell: "
            + ", ".join(f"{k} ({s[k]['cells'] - s[k]['completed']})" for k in fail)
            + "."
        )
    return txt


def _compute_line(result: dict[str, Any], k: dict[str, dict[str, Any]]) -> str:
    """The verdict line on the CPU time of an mppi step against the closed-form laws', from
    the first plant's summary ``k``.
    """
    cheap = [
        v["step_p50_us"]
        for n, v in k.items()
        if n != "mppi" and math.isfinite(v["step_p50_us"])
    ]
    cheap_us = float(np.median(cheap)) if cheap else 1.0
    mp = k["mppi"]
    budget = "within" if mp["step_p99_us"] <= 10_000.0 else "over"
    rate = result["control_rate_hz"]  # [Hz]
    return (
        f"- **Compute**: an mppi control step takes {fmt(mp['step_p50_us'], '.0f')} µs "
        f"of CPU at the median and {fmt(mp['step_p99_us'], '.0f')} µs at the worst cell's "
        f"p99 ({result['plants'][0]} plant; wall-time p99 on this shared machine "
        f"{fmt(mp.get('step_wall_p99_us'), '.0f')} µs), "
        f"against {fmt(float(np.median(cheap)) if cheap else math.nan, '.0f')} µs for the "
        f"closed-form laws: about {mp['step_p50_us'] / max(cheap_us, 1e-9):.0f}x; "
        f"the CPU p99 is {budget} the 10 ms budget "
        f"(the period at {rate:g} Hz is {1e3 / rate:g} ms)."
    )


def _verdict(result: dict[str, Any]) -> list[str]:
    """Sentences from rules on the numbers."""
    summ = summarise(result)
    groups = [
        g
        for g in ("table2", "paper", "random", "reverse")
        if any(s["group"] == g for s in result["scenarios"])
    ]
    lines = [_best_per_group(result, plant, groups) for plant in result["plants"]]
    lines += [
        _mppi_line(plant, summ[plant]) for plant in result["plants"] if "mppi" in summ[plant]
    ]
    k = summ[result["plants"][0]] if result["plants"] else {}
    if "mppi" in k:
        lines.append(_compute_line(result, k))
    return lines


def _seeds_line(result: dict[str, Any]) -> str:
    """What one cell is worth on each kind of plant, and how many noise seeds ran."""
    noisy = result.get("noisy_plants", [])
    k = int(result.get("fault_seeds", 1))
    seeds = f"{result.get('seed', 0)}-{result.get('seed', 0) + k - 1}" if k > 1 else str(
        result.get("seed", 0))
    where = ", ".join(f"`{p}`" for p in noisy) or "no plant run here"
    return (
        f"- **Noise seeds**: on {where} every law and scenario runs with {k} noise seed(s) "
        f"({seeds}), one cell each, and the plant's means are over all of them. There the dead "
        "band and the bridge's truncation to 0.01 turn the smallest difference into a different "
        "command, so one run is one sample: a cell can change by tens of percent with the seed "
        "or with the last bit of the arithmetic (another CPU's math library or numpy kernels). "
        "`mppi` picks among sampled rollouts and moves the same way on every plant. The "
        "closed-form laws on the noise-free plants repeat to rounding."
    )


def _cell_text(c: dict[str, Any]) -> str:
    if "error" in c:
        return "error"
    txt = f"{fmt(c['t_ratio'], '.2f')}"
    if not c["completed"]:
        txt += f" ✗ {c['reached']}/{c['waypoints']}, Σ {fmt(c['final_sigma'], '.2g')}"
    elif c["hunting"] > 1:
        txt += f" (h {c['hunting']})"
    return txt


def _head(result: dict[str, Any], command: str, machine: dict[str, Any] | None) -> list[str]:
    """The title, the command that generated the page, and the machine and run time."""
    L: list[str] = [
        "# Controller benchmark: every law against an MPPI peer and the physical limit",
        "",
    ]
    L += [
        f"Generated by `{command or 'ssmr bench controllers --doc docs/controllers.md'}`; do not "
        f"edit by hand.",
        "",
    ]
    if machine:
        L += [
            f"Machine: {machine.get('cpu')}, {machine.get('nproc')} CPUs, load average at start "
            f"{machine.get('loadavg')}; {result['workers']} worker(s), wall time "
            f"{result['wall_s']:.0f} s.",
            "",
        ]
    return L


def _measured(result: dict[str, Any]) -> list[str]:
    """``What is measured``: a cell, each column, the plants and seeds, the plants not run."""
    L = [
        "## What is measured",
        "",
        "Each cell runs one law on one scenario on one plant through the nodes' own control step "
        "(the controller's core with the node's default parameters: final alignment radius, "
        "dead-band "
        f"lift) in lock-step time at {result['control_rate_hz']:g} Hz, with the DDS-free closed "
        f"loop. "
        "A cell that does not complete runs to its time limit (3 t* + 30 s) and reports its "
        "numbers too.",
        "",
        "- **t\\***: under Algorithm 2's rhombus |v| + c|ω| ≤ v_max, the regulated point's path "
        "length L "
        "and the total rotation R obey L + c·R ≤ v_max·T, so no law can finish faster than "
        "t* = Σ (d + c·|Δθ|)/v_max over the legs. d is measured at the point the law regulates: "
        "the COG for "
        "`paper` (eq. 16-17 act on the COG error), the ICR point P for the others (and for "
        "`mppi`).",
        "- **t_end/t\\***: 1 is the physical limit; completed cells only in the means.",
        "- **hunting**: sign changes of ω while the COG is within 0.1 m of the goal.",
        "- **smoothness**: mean |dω/dt| over the run; **sat**: share of commands on the rhombus "
        "edge.",
        "- **step**: compute time of the controller's share of a tick (sensor stages, guard, "
        "runner, law, "
        "Algorithm 2), p50 and p99 [µs], in CPU time of the thread (the wall-time p99 of the "
        "worst cell, "
        "which adds the other work of a shared machine, is in the last column).",
        "- **Plants**: `kinematic` (eq. 2), `experiment` (the `experiment` fault profile: "
        "latency, noise, slip, "
        "lag, dead band, x_ICR error), `mujoco` (the physics plant; slip and x_ICR emerge from "
        "contact).",
        _seeds_line(result),
        "",
    ]
    if result.get("skipped_plants"):
        for p, why in result["skipped_plants"].items():
            L.append(f"- Plant `{p}` was not run: {why}.")
        L.append("")
    return L


def _summary_tables(result: dict[str, Any], summ: dict[str, dict[str, Any]]) -> list[str]:
    """``Summary per plant``: one table per plant, a row per law."""
    L = ["## Summary per plant", ""]
    for plant in result["plants"]:
        L += [
            f"### {plant}",
            "",
            "| law | completed | mean t/t* | median | max | table2 | paper | random | reverse | "
            "hunting max | sat | mean abs dω/dt | γ_pos max [m] | step p50 / p99 [µs] | wall p99 "
            "[µs] |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for law in result["laws"]:
            s = summ[plant][law]
            g = []
            for grp in ("table2", "paper", "random", "reverse"):
                m, done, n = _group_mean(result, plant, law, grp)
                g.append(f"{fmt(m, '.2f')} ({done}/{n})" if n else "-")
            L.append(
                f"| {law} | {s['completed']}/{s['cells']} | {fmt(s['t_ratio_mean'], '.2f')} | "
                f"{fmt(s['t_ratio_median'], '.2f')} | {fmt(s['t_ratio_max'], '.2f')} | "
                + " | ".join(g)
                + f" | {s['hunting_max']} | {fmt(s['saturated_mean'], '.2f')} | "
                  f"{fmt(s['dw_dt_mean'], '.3f')} | "
                f"{fmt(s['gamma_max'], '.3f')} | {fmt(s['step_p50_us'], '.0f')} / "
                f"{fmt(s['step_p99_us'], '.0f')} | "
                f"{fmt(s.get('step_wall_p99_us'), '.0f')} |"
            )
        L.append("")
    return L


def _figure_links(result: dict[str, Any], figures: dict[str, str], figure_dir: str) -> list[str]:
    """The Pareto figure and the XY overlays of each plant, those that were drawn."""
    L = []
    if "pareto" in figures:
        L += [
            "## Time against smoothness",
            "",
            f"![t_end/t* against mean |dω/dt|]({figure_dir}/{figures['pareto']})",
            "",
        ]
    L += ["## XY paths", ""]
    for plant in result["plants"]:
        if f"xy_{plant}" in figures:
            L += [f"![XY paths, {plant}]({figure_dir}/{figures[f'xy_{plant}']})", ""]
    return L


def _every_cell(result: dict[str, Any]) -> list[str]:
    """``Every cell``: per plant, a row per scenario and a column per law; then the cells
    that raised.
    """
    laws = result["laws"]
    L = [
        "## Every cell",
        "",
        "t_end/t* of each cell; ✗ marks a cell that did not complete (its t_end/t* is the time "
        "limit's), "
        "with the way-points reached and the final Σ. On a noisy plant the noise seeds' cells "
        "are separated by /.",
        "",
    ]
    for plant in result["plants"]:
        L += [
            f"### {plant}",
            "",
            "| scenario | " + " | ".join(laws) + " |",
            "|---|" + "---|" * len(laws),
        ]
        for sc in result["scenarios"]:
            row = []
            for law in laws:
                cs = [
                    c
                    for c in result["cells"]
                    if c["plant"] == plant and c["law"] == law and c["scenario"] == sc["name"]
                ]
                # one cell per noise seed on a noisy plant, in seed order
                row.append(" / ".join(_cell_text(c) for c in cs) if cs else "-")
            L.append(f"| {sc['name']} | " + " | ".join(row) + " |")
        L.append("")
    errs = [c for c in result["cells"] if "error" in c]
    if errs:
        L += (
            ["## Cells that raised", ""]
            + [f"- {c['law']} / {c['scenario']} / {c['plant']}: {c['error']}" for c in errs]
            + [""]
        )
    return L


_REPRODUCE = [
    "## Reproduce",
    "",
    "```",
    "ssmr bench controllers --workers 2 --doc docs/controllers.md   # this page, its figures "
    "and JSON",
    "ssmr bench controllers --size smoke --plants kinematic --json    # a quick look",
    "```",
    "",
]


def render_markdown(
    result: dict[str, Any],
    figures: dict[str, str],
    *,
    figure_dir: str = "figures",
    command: str = "",
    machine: dict[str, Any] | None = None,
) -> str:
    """The page as Markdown; figures are linked relative to the page (``figure_dir``)."""
    L = _head(result, command, machine) + _measured(result)
    L += ["## Verdict", ""] + _verdict(result) + [""]
    L += _summary_tables(result, summarise(result))
    L += _figure_links(result, figures, figure_dir) + _every_cell(result) + _REPRODUCE
    return "\n".join(L)


def write_doc(
    result: dict[str, Any],
    doc: str | Path,
    *,
    command: str = "",
    machine: dict[str, Any] | None = None,
    figure_subdir: str = "figures",
) -> Path:
    """Write the page, its figures (``<doc dir>/figures``) and the JSON next to the page."""
    from ssmr_lab.bench.controllers import write_json

    doc = Path(doc)
    figs = write_figures(result, doc.parent / figure_subdir)
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text(
        render_markdown(result, figs, figure_dir=figure_subdir, command=command, machine=machine)
    )
    write_json(result, doc.with_suffix(".json"))
    return doc
