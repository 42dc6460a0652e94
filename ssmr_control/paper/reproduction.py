"""The paper reproduction behind ``ssmr sim reproduce`` and ``docs/reproduction.md``.

:func:`reproduce` runs every experiment of the report (Tables 2, 3 and 5 for every law,
the eq. 13-15 identities, the heading freeze, the hypotheses of :mod:`.hypotheses`, the
stability maps and their dt check), writes the figures ``repro_*.png`` and renders the
report from the numbers it just computed: no number in the report is typed by hand.
"""

from __future__ import annotations

import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ssmr_control.core import LAW_NAMES, ControlParams, Pose, Trajectory, make_law, pose_distance
from ssmr_control.core.metrics import tau as tau_of, gamma as gamma_of
from ssmr_control.paper.hypotheses import VARIANTS, polar_identity_residuals, run_variant
from ssmr_control.io.mission import Mission, load_mission
from ssmr_control.io.resources import missions_dir
from ssmr_control.sim.runs import (
    ORIGIN,
    TABLE2_STARTS,
    finite_or_none,
    mission_start,
    region_record,
    run_mission,
    run_posture,
    run_region,
)

__all__ = ["PAPER", "reproduce", "summary_lines", "render_report", "gamma_switch", "missions_dir"]

Log = Callable[[str], None]

#: The paper's printed values (Tables 2, 3, 5), for comparison only.
PAPER: dict[str, Any] = {
    "table2_sim": {  # steady-state residuals of the simulation, Table 2
        "x": [3.1e-5, 2.6e-4, 9.9e-4, 6.3e-4, -4.9e-4],
        "y": [-6.6e-4, 3.8e-5, -1.5e-5, 4.7e-5, -1.1e-4],
        "theta": [6.6e-4, -9.6e-4, 6.9e-4, -9.8e-4, -9.9e-4],
    },
    "sigma_i": [3.7417, 3.0822, 1.8621, 2.2361, 3.8516],
    "sigma_ss_sim": [9.3e-4, 9.9e-4, 0.0012, 0.0012, 0.0011],
    "tau_sim": [21.56, 18.01, 7.78, 15.10, 19.24],
    "sigma_ss_exp": [0.0096, 0.0098, 0.0091, 0.0075, 0.0088],
    "tau_exp": [21.871, 18.319, 8.234, 15.673, 19.91],
    "gamma_max_sim": [9.97e-5, 6.76e-5, 7.93e-5],
    "gamma_max_exp": [8.4e-3, 9.0e-3, 13.9e-3],
}
MISSION_FILES = ("paper_case1.yaml", "paper_case2.yaml", "paper_case3.yaml")
#: A Table 2 run "matches" the paper's Sigma_ss when below this (the paper prints <= 1.2e-3).
SIGMA_MATCH = 2e-3
#: ... and its tau when within this fraction of the paper's tau_sim.
TAU_MATCH = 0.10


def _missions() -> list[Mission]:
    d = missions_dir()
    return [load_mission(d / f) for f in MISSION_FILES]


# --------------------------------------------------------------------------- metrics


def gamma_switch(traj: Trajectory, mission: Mission) -> list[float | None]:
    """A third reading of gamma: how far Sigma undershoots its threshold when a way-point counts.

    ``gamma = |Sigma_way-point - Sigma_path-nearest|`` read with ``Sigma_way-point`` the
    threshold (epsilon, or goal_tolerance for the last way-point) and ``Sigma_path-nearest``
    the error at the sample that reached it. This is a time-discretisation quantity, about
    ``|Sigma'| dt``. Way-points already within epsilon at t = 0, or never reached, are None.
    """
    out: list[float | None] = [None] * len(mission.waypoints)
    idx = traj.index
    for k in np.flatnonzero(np.diff(idx)) + 1:
        for i in range(int(idx[k - 1]), int(idx[k])):
            s = pose_distance(Pose(traj.x[k], traj.y[k], traj.theta[k]), mission.waypoints[i])
            out[i] = abs(mission.tolerance - s)
    if traj.completed:
        out[-1] = abs(mission.goal_tolerance - float(traj.sigma[-1]))
    return out


def _max(xs: Sequence[float | None]) -> float | None:
    v = [x for x in xs if x is not None]
    return max(v) if v else None


def _heading_freeze(traj: Trajectory, rho_small: float = 1e-2) -> dict[str, Any]:
    """Heading when the distance first drops below ``rho_small`` [m] vs at the end."""
    rho = np.hypot(traj.x, traj.y)
    hit = np.flatnonzero(rho < rho_small)
    k = int(hit[0]) if hit.size else len(rho) - 1
    turn_after = float(np.sum(np.abs(traj.w[k:])) * (traj.t[1] - traj.t[0])) if len(traj.t) > 1 else 0.0
    return {
        "t_small": float(traj.t[k]),
        "theta_small": float(traj.theta[k]),
        "theta_final": float(traj.theta[-1]),
        "turn_after": turn_after,
        "rho_final": float(rho[-1]),
    }


# --------------------------------------------------------------------------- hypothesis jobs


def _variant_table2_job(key: str, i: int, dt: float, t_max: float) -> dict[str, Any]:
    v = {x.key: x for x in VARIANTS}[key]
    tr = run_variant(v, TABLE2_STARTS[i], [ORIGIN], tolerance=1e-3, goal_tolerance=1e-3, dt=dt, t_max=t_max)
    t = tau_of(tr.t, tr.sigma)
    return {
        "sigma_ss": finite_or_none(tr.sigma[-1]),
        "tau": finite_or_none(t),
        "converged": bool(tr.completed),
        "theta_final": float(tr.theta[-1]),
        "position_final": float(math.hypot(tr.x[-1], tr.y[-1])),
        "t_end": float(tr.t[-1]),
    }


def _variant_mission_job(key: str, i: int, dt: float, t_max: float) -> dict[str, Any]:
    v = {x.key: x for x in VARIANTS}[key]
    m = _missions()[i]
    tr = run_variant(v, mission_start(m), m.waypoints, tolerance=m.tolerance,
                     goal_tolerance=m.goal_tolerance, dt=dt, t_max=t_max)
    g = gamma_of(tr.x, tr.y, tr.theta, m.waypoints)
    gs = gamma_switch(tr, m)
    return {
        "reached": int(tr.reached), "total": len(m.waypoints), "completed": bool(tr.completed),
        "t_end": float(tr.t[-1]), "gamma_pos_max": finite_or_none(g.pos_max),
        "gamma_pose_max": finite_or_none(max(g.pose)), "gamma_switch_max": finite_or_none(_max(gs)),
    }


def _run_jobs(jobs: list[tuple[Callable[..., Any], tuple[Any, ...]]], workers: int) -> list[Any]:
    if workers <= 1 or len(jobs) < 2:
        return [f(*a) for f, a in jobs]
    import multiprocessing

    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        futs = [pool.submit(f, *a) for f, a in jobs]
        return [f.result() for f in futs]


# --------------------------------------------------------------------------- the experiments


def _settings(quick: bool) -> dict[str, Any]:
    if quick:
        return {"quick": True, "dt": 1e-2, "t_max_posture": 40.0, "t_max_mission": 120.0,
                "region": {"grid": 7, "thetas": 2, "extent": 4.0, "dt": 2e-2, "t_max": 40.0},
                "dt_check": {"grid": 3, "thetas": 2, "dt_fine": 1e-2, "dt_coarse": [2e-2], "t_max": 20.0},
                "identity_n": 2000}
    return {"quick": False, "dt": 1e-3, "t_max_posture": 60.0, "t_max_mission": 300.0,
            "region": {"grid": 41, "thetas": 8, "extent": 4.0, "dt": 1e-2, "t_max": 60.0},
            "dt_check": {"grid": 11, "thetas": 4, "dt_fine": 1e-3, "dt_coarse": [1e-2, 2e-2, 5e-2],
                         "t_max": 60.0},
            "identity_n": 100_000}


REGION_CASES = (
    ("paper", "paper", 0.045),
    ("paper_xicr_neg", "paper", -0.045),
    ("robust", "robust", 0.045),
    ("robust_xicr_neg", "robust", -0.045),
)


def reproduce(
    out_dir: str | Path,
    *,
    report: str | Path | None = None,
    quick: bool = False,
    workers: int = 1,
    log: Log | None = None,
) -> dict[str, Any]:
    """Run the whole reproduction, write ``out_dir/repro_*.png`` and the report; return the numbers."""
    from ssmr_control import plotting

    say = log or (lambda _msg: None)
    t_start = time.monotonic()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    st = _settings(quick)
    dt = st["dt"]
    res: dict[str, Any] = {"settings": st, "paper": PAPER}
    figs: list[str] = []

    def fig(name: str) -> Path:
        figs.append(name)
        return out / name

    # printed Table 2 residuals against printed Sigma_ss (internal consistency of the paper)
    t2 = PAPER["table2_sim"]
    res["paper_consistency"] = {
        "sigma_from_residuals": [math.sqrt(x * x + y * y + t * t) for x, y, t in zip(t2["x"], t2["y"], t2["theta"])],
        "position_from_residuals": [math.hypot(x, y) for x, y in zip(t2["x"], t2["y"])],
        "max_component": [max(abs(x), abs(y), abs(t)) for x, y, t in zip(t2["x"], t2["y"], t2["theta"])],
    }

    # Tables 2-3: every law on the five cases
    say("Table 2-3: five cases x five laws")
    table2: dict[str, list[dict[str, Any]]] = {}
    t2_traj: dict[str, list[Trajectory]] = {}
    for name in LAW_NAMES:
        law = make_law(name)
        runs = [run_posture(law, s, ORIGIN, tol=1e-3, dt=dt, t_max=st["t_max_posture"]) for s in TABLE2_STARTS]
        t2_traj[name] = [r[0] for r in runs]
        table2[name] = [r[1] for r in runs]
    res["table2"] = table2
    res["heading_freeze"] = [_heading_freeze(tr) for tr in t2_traj["paper"]]

    # Table 5: every law on the three missions
    say("Table 5: three missions x five laws")
    missions = _missions()
    res["mission_names"] = [m.name for m in missions]
    res["mission_tolerance"] = [m.tolerance for m in missions]
    res["mission_starts"] = [list(mission_start(m)) for m in missions]
    mrec: dict[str, list[dict[str, Any]]] = {}
    m_traj: dict[str, list[Trajectory]] = {}
    for name in LAW_NAMES:
        law = make_law(name)
        mrec[name], m_traj[name] = [], []
        for m in missions:
            tr, rec = run_mission(law, m, dt=dt, t_max=st["t_max_mission"])
            gs = gamma_switch(tr, m)
            rec["gamma_pose_max"] = _max(rec["gamma_pose"])
            rec["gamma_switch"] = [finite_or_none(g) for g in gs]
            rec["gamma_switch_max"] = finite_or_none(_max(gs))
            mrec[name].append(rec)
            m_traj[name].append(tr)
    res["missions"] = mrec

    # the gamma_switch reading scales with dt: robust at dt and 10 dt
    say("gamma_switch vs dt (robust)")
    gdt = {}
    for d in (dt, 10 * dt):
        vals = []
        for m in missions:
            tr, _ = run_mission(make_law("robust"), m, dt=d, t_max=st["t_max_mission"])
            vals.append(finite_or_none(_max(gamma_switch(tr, m))))
        gdt[f"{d:g}"] = vals
    res["gamma_switch_dt"] = gdt

    # eq. 13-15 identities, for both ICR sides
    say("eq. 13-15 identities")
    res["identity"] = {
        "pos": asdict(polar_identity_residuals(st["identity_n"], seed=1, x_icr=0.045)),
        "neg": asdict(polar_identity_residuals(st["identity_n"], seed=1, x_icr=-0.045)),
    }

    # hypotheses
    say(f"hypotheses: {len(VARIANTS)} variants x (5 cases + 3 missions), {workers} worker(s)")
    jobs: list[tuple[Callable[..., Any], tuple[Any, ...]]] = []
    for v in VARIANTS:
        for i in range(5):
            jobs.append((_variant_table2_job, (v.key, i, dt, st["t_max_posture"])))
        if v.plant == "eq2":
            for i in range(3):
                jobs.append((_variant_mission_job, (v.key, i, dt, st["t_max_mission"])))
    outs = iter(_run_jobs(jobs, workers))
    hyp: dict[str, Any] = {}
    for v in VARIANTS:
        cases = [next(outs) for _ in range(5)]
        ms = [next(outs) for _ in range(3)] if v.plant == "eq2" else None
        hyp[v.key] = {"title": v.title, "idea": v.idea, "table2": cases, "missions": ms,
                      "match": _match(cases, ms)}
    res["hypotheses"] = hyp

    # stability maps
    rg = st["region"]
    regions: dict[str, Any] = {}
    maps = {}
    for key, law_name, xi in REGION_CASES:
        say(f"region map {key}: {rg['grid']}x{rg['grid']}x{rg['thetas']}, dt {rg['dt']:g} s")
        law = make_law(law_name, ControlParams(x_icr=xi))
        reg = run_region(law, grid=rg["grid"], thetas=rg["thetas"], extent=rg["extent"], dt=rg["dt"],
                         t_max=rg["t_max"], workers=workers)
        regions[key] = region_record(reg)
        maps[key] = reg
    res["regions"] = regions

    # dt check of the maps: each coarse step against dt_fine on a sub-grid
    dc = st["dt_check"]
    res["dt_check"] = {}
    for law_name in ("paper", "robust"):
        law = make_law(law_name)
        say(f"dt check {law_name}: dt {', '.join(f'{d:g}' for d in dc['dt_coarse'])} vs {dc['dt_fine']:g} s")
        a = run_region(law, grid=dc["grid"], thetas=dc["thetas"], extent=rg["extent"], dt=dc["dt_fine"],
                       t_max=dc["t_max"], workers=workers).result
        rows = []
        for d in dc["dt_coarse"]:
            b = run_region(law, grid=dc["grid"], thetas=dc["thetas"], extent=rg["extent"], dt=d,
                           t_max=dc["t_max"], workers=workers).result
            both = a.converged & b.converged
            dtau = np.abs(a.tau - b.tau)[both]
            rows.append({
                "n": a.n, "dt_fine": dc["dt_fine"], "dt_coarse": d,
                "converged_fine": float(a.converged.mean()), "converged_coarse": float(b.converged.mean()),
                "same_outcome": float(np.mean(a.converged == b.converged)),
                "tau_abs_diff_max": finite_or_none(dtau.max()) if dtau.size else None,
                "tau_abs_diff_median": finite_or_none(np.median(dtau)) if dtau.size else None,
            })
        res["dt_check"][law_name] = rows

    res["robust_targets"] = _targets(table2["robust"], mrec["robust"], res["mission_tolerance"])

    # figures
    say("figures")
    _figures(plotting, fig, res, t2_traj, m_traj, missions, maps)
    res["figures"] = figs
    res["runtime_s"] = round(time.monotonic() - t_start, 1)
    if report is not None:
        rp = Path(report)
        rp.parent.mkdir(parents=True, exist_ok=True)
        rel = os.path.relpath(out.resolve(), rp.parent.resolve())
        rp.write_text(render_report(res, rel), encoding="utf-8")
        res["report"] = str(rp)
    return res


def _match(cases: list[dict[str, Any]], ms: list[dict[str, Any]] | None) -> dict[str, Any]:
    sig = sum(1 for c in cases if c["sigma_ss"] is not None and c["sigma_ss"] < SIGMA_MATCH)
    taus = []
    for c, tp in zip(cases, PAPER["tau_sim"]):
        taus.append(None if c["tau"] is None else (c["tau"] - tp) / tp)
    tau_ok = sum(1 for t in taus if t is not None and abs(t) <= TAU_MATCH)
    return {
        "sigma_ss_cases": sig,
        "tau_cases": tau_ok,
        "tau_rel_err": taus,
        "missions_completed": None if ms is None else sum(1 for m in ms if m["completed"]),
    }


def _targets(t2: list[dict[str, Any]], ms: list[dict[str, Any]], eps: list[float]) -> dict[str, Any]:
    sig = [bool(r["converged"] and r["sigma_ss"] is not None and r["sigma_ss"] <= 1e-3) for r in t2]
    tau = [bool(r["tau"] is not None and r["tau"] <= tp) for r, tp in zip(t2, PAPER["tau_sim"])]
    mis = [bool(m["completed"] and m["reached"] == m["total"] and m["gamma_pos_max"] is not None
                and m["gamma_pos_max"] <= e) for m, e in zip(ms, eps)]
    return {"sigma_ss": sig, "tau": tau, "missions": mis, "all": all(sig) and all(tau) and all(mis)}


def _figures(plotting: Any, fig: Callable[[str], Path], res: dict[str, Any],
             t2_traj: Mapping[str, list[Trajectory]], m_traj: Mapping[str, list[Trajectory]],
             missions: list[Mission], maps: Mapping[str, Any]) -> None:
    cases = [(f"case {i + 1}: start ({s.x:g}, {s.y:g}, {s.theta:.3g})", {n: t2_traj[n][i] for n in LAW_NAMES},
              [ORIGIN]) for i, s in enumerate(TABLE2_STARTS)]
    plotting.figure_cases(fig("repro_table2_xy.png"), cases,
                          title="Table 2: point stabilisation to the origin, every law (RK4, dt = "
                          f"{res['settings']['dt']:g} s)")
    p = ControlParams()
    for i, s in enumerate(TABLE2_STARTS):
        r, q = t2_traj["robust"][i], t2_traj["paper"][i]
        plotting.figure_run(
            fig(f"repro_case{i + 1}.png"), r.t, r.x, r.y, r.theta, waypoints=[ORIGIN], v=r.v, w=r.w,
            sigma=r.sigma, tolerance=1e-3, v_max=p.v_max, w_max=p.w_max,
            reference={"t": q.t, "x": q.x, "y": q.y, "theta": q.theta, "sigma": q.sigma, "v": q.v, "w": q.w},
            labels=("robust", "paper (eq. 16-17 as printed)"),
            title=f"Table 2 case {i + 1}: from ({s.x:g}, {s.y:g}, {s.theta:.3g}) to the origin",
        )
    for i, m in enumerate(missions):
        plotting.figure_compare(fig(f"repro_mission{i + 1}.png"), {n: m_traj[n][i] for n in LAW_NAMES},
                                m.waypoints, title=f"{m.name}: every law (epsilon = {m.tolerance:g})",
                                tolerance=m.tolerance)
    groups = [f"case {i + 1}" for i in range(5)]
    series = {"paper's tau_sim": PAPER["tau_sim"]}
    series.update({n: [np.nan if r["tau"] is None else r["tau"] for r in res["table2"][n]] for n in LAW_NAMES})
    plotting.figure_bars(fig("repro_tau.png"), groups, series, ylabel=r"$\tau$ [s]",
                         title=r"Table 3: $\tau$ (first time $\Sigma \leq 0.03\,\Sigma_i$); n/a: never")
    series = {"paper's Sigma_ss (sim)": PAPER["sigma_ss_sim"]}
    series.update({n: [r["sigma_ss"] for r in res["table2"][n]] for n in LAW_NAMES})
    plotting.figure_bars(fig("repro_sigma_ss.png"), groups, series, ylabel=r"$\Sigma_{ss}$ [-]", log=True,
                         hline=1e-3, title=r"Table 2-3: $\Sigma_{ss}$ at the end of the run (dashed: 1e-3)")
    keys = list(res["hypotheses"])
    vals = [[c["sigma_ss"] if c["sigma_ss"] is not None else np.nan for c in res["hypotheses"][k]["table2"]]
            for k in keys]
    rows = [f"{k}: {res['hypotheses'][k]['title']}" for k in keys]
    plotting.figure_heatmap(fig("repro_hypotheses.png"), rows, groups, vals, cbar_label=r"$\Sigma_{ss}$",
                            good_below=SIGMA_MATCH,
                            title=r"Hypotheses: $\Sigma_{ss}$ of the paper law per variant (bold: < 2e-3, "
                                  "paper: about 1e-3 in every case)")
    series = {}
    for i, tr in enumerate(t2_traj["paper"]):
        rho = np.hypot(tr.x, tr.y)
        keep = rho > 1e-9
        series[f"case {i + 1}"] = (rho[keep], np.maximum(np.abs(np.vectorize(_wrap)(tr.theta[keep])), 1e-8))
    plotting.figure_lines(fig("repro_heading_freeze.png"), series, xlabel=r"distance to the goal $|\rho|$ [m]",
                          ylabel=r"heading error $|\tilde\theta|$ [rad]", logx=True, logy=True, invert_x=True,
                          ylim=(1e-8, 10.0),
                          title=r"eq. 16-17: $\rho \to 0$ exponentially, the heading error freezes",
                          hlines=[(math.pi, r"$\pi$")])
    tmax = max(r["tau"]["max"] or 0.0 for r in res["regions"].values())
    for key, reg in maps.items():
        plotting.figure_region(
            fig(f"repro_region_{key}.png"), reg.xs, reg.ys, reg.thetas, reg.grid("converged"), reg.grid("tau"),
            tau_max=tmax or None,
            title=f"law {reg.law}, x_ICR = {reg.params.x_icr:g} m (dt = {reg.result.dt:g} s, "
                  f"t_max = {reg.result.t_max:g} s):",
        )
    pos, sw = {}, {}
    for i, m in enumerate(missions):
        rec = res["missions"]["robust"][i]
        wp = np.arange(1, len(m.waypoints) + 1)
        pos[m.name] = (wp, np.array([np.nan if not g else g for g in rec["gamma_pos"]]))
        sw[m.name] = (wp, np.array([np.nan if g is None else g for g in rec["gamma_switch"]]))
    plotting.figure_panels(fig("repro_gamma.png"), [
        dict(series=pos, xlabel="way-point", ylabel=r"$\gamma_{pos}$ [m]", logy=True, markers=True,
             title="position reading: XY distance to the nearest path sample", hlines=[(0.1, "epsilon")]),
        dict(series=sw, xlabel="way-point", ylabel=r"$\gamma_{switch}$ [-]", logy=True, markers=True,
             title=r"switch reading: $|\epsilon - \Sigma|$ at the sample that reached it",
             hlines=[(max(PAPER["gamma_max_sim"]), "paper's largest gamma_max (sim.)")]),
    ], title=f"robust law, gamma per way-point (cf. paper Fig. 24), dt = {res['settings']['dt']:g} s")


def _wrap(a: float) -> float:
    from ssmr_control.core import wrap_angle

    return float(wrap_angle(a))


# --------------------------------------------------------------------------- text


def summary_lines(res: Mapping[str, Any]) -> list[str]:
    """A few lines for the terminal."""
    lines = [f"reproduction ({'quick' if res['settings']['quick'] else 'full'}), {res['runtime_s']} s"]
    for name in LAW_NAMES:
        t2 = res["table2"][name]
        ms = res["missions"][name]
        lines.append(
            f"  {name:13s} Table 2 converged {sum(r['converged'] for r in t2)}/5, "
            f"missions completed {sum(m['completed'] for m in ms)}/3"
        )
    tg = res["robust_targets"]
    lines.append(f"  robust targets met: {'all' if tg['all'] else 'NOT all'} "
                 f"(Sigma_ss {sum(tg['sigma_ss'])}/5, tau {sum(tg['tau'])}/5, missions {sum(tg['missions'])}/3)")
    best = max(res["hypotheses"].items(), key=lambda kv: (kv[1]["match"]["sigma_ss_cases"], kv[1]["match"]["tau_cases"]))
    lines.append(f"  closest hypothesis: {best[0]} (Sigma_ss like the paper in {best[1]['match']['sigma_ss_cases']}/5, "
                 f"tau within {int(TAU_MATCH * 100)} % in {best[1]['match']['tau_cases']}/5)")
    for key, r in res["regions"].items():
        lines.append(f"  region {key:16s} converged {100 * r['converged_fraction']:.1f} % of {r['n']}")
    return lines


def render_report(res: Mapping[str, Any], fig_dir: str) -> str:
    """``docs/reproduction.md`` from the results of :func:`reproduce`."""
    from ssmr_control.paper.report import render

    return render(res, fig_dir)
