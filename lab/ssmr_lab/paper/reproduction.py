"""The paper reproduction behind ``ssmr sim reproduce`` and ``docs/reproduction.md``.

:func:`reproduce` is a list of experiments, one function and one small dataclass each:
Tables 2, 3 and 5 for every law, the heading freeze, the eq. 13-15 identities, the
hypotheses of :mod:`.hypotheses`, the stability maps and their dt check. It writes the
figures ``repro_*.png`` and returns :class:`Results`; :mod:`.report` renders the page from
them, so no number in the report is typed by hand. ``Results.as_dict()`` is the JSON.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
import math
from pathlib import Path
import time
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ssmr_control.core import (
    LAW_NAMES,
    ControlParams,
    Pose,
    Trajectory,
    make_law,
    pose_distance,
    wrap_angle,
)
from ssmr_control.core._ops import ARRAY
from ssmr_control.core.metrics import finite_or_none
from ssmr_control.core.metrics import gamma as gamma_of
from ssmr_control.core.metrics import tau as tau_of
from ssmr_control.io.mission import Mission, load_mission
from ssmr_control.io.resources import missions_dir
from ssmr_control.sim.runs import (
    ORIGIN,
    TABLE2_STARTS,
    MissionRun,
    PostureRun,
    run_mission,
    run_posture,
    to_json,
)
from ssmr_lab.paper.hypotheses import (
    VARIANTS,
    IdentityCheck,
    polar_identity_residuals,
    run_variant,
)
from ssmr_lab.pool import map_jobs
from ssmr_lab.region import Region, RegionStats, region_stats, run_region

__all__ = [
    "PAPER", "SIGMA_MATCH", "TAU_MATCH", "Results", "reproduce", "gamma_switch", "closest",
]

Log = Callable[[str], None]
#: Names a figure file and returns its path.
Fig = Callable[[str], Path]
Floats = tuple[float, ...]
MISSION_FILES = ("paper_case1.yaml", "paper_case2.yaml", "paper_case3.yaml")
#: A Table 2 run "matches" the paper's Sigma_ss when below this (the paper prints <= 1.2e-3).
SIGMA_MATCH = 2e-3
#: ... and its tau when within this fraction of the paper's tau_sim.
TAU_MATCH = 0.10


@dataclass(frozen=True)
class Residuals:
    """Steady-state residuals X_ss [m], Y_ss [m], theta_ss [rad] per Table 2 case."""

    x: Floats
    y: Floats
    theta: Floats


@dataclass(frozen=True)
class PaperValues:
    """The paper's printed values (Tables 2, 3 and 5), for comparison only."""

    table2_sim: Residuals
    sigma_i: Floats
    sigma_ss_sim: Floats
    tau_sim: Floats
    sigma_ss_exp: Floats
    tau_exp: Floats
    gamma_max_sim: Floats
    gamma_max_exp: Floats


PAPER = PaperValues(
    table2_sim=Residuals(x=(3.1e-5, 2.6e-4, 9.9e-4, 6.3e-4, -4.9e-4),
                         y=(-6.6e-4, 3.8e-5, -1.5e-5, 4.7e-5, -1.1e-4),
                         theta=(6.6e-4, -9.6e-4, 6.9e-4, -9.8e-4, -9.9e-4)),
    sigma_i=(3.7417, 3.0822, 1.8621, 2.2361, 3.8516),
    sigma_ss_sim=(9.3e-4, 9.9e-4, 0.0012, 0.0012, 0.0011),
    tau_sim=(21.56, 18.01, 7.78, 15.10, 19.24),
    sigma_ss_exp=(0.0096, 0.0098, 0.0091, 0.0075, 0.0088),
    tau_exp=(21.871, 18.319, 8.234, 15.673, 19.91),
    gamma_max_sim=(9.97e-5, 6.76e-5, 7.93e-5),
    gamma_max_exp=(8.4e-3, 9.0e-3, 13.9e-3),
)


@dataclass(frozen=True)
class Consistency:
    """The printed Table 2 residuals combined as Sigma, XY distance and largest component."""

    sigma_from_residuals: Floats
    position_from_residuals: Floats
    max_component: Floats

    @classmethod
    def of(cls, r: Residuals) -> "Consistency":
        c = list(zip(r.x, r.y, r.theta))
        return cls(tuple(math.sqrt(x * x + y * y + t * t) for x, y, t in c),
                   tuple(math.hypot(x, y) for x, y, _ in c),
                   tuple(max(abs(x), abs(y), abs(t)) for x, y, t in c))


@dataclass(frozen=True)
class RegionSettings:
    grid: int
    thetas: int
    extent: float  # [m]
    dt: float  # [s]
    t_max: float  # [s]


@dataclass(frozen=True)
class DtCheckSettings:
    grid: int
    thetas: int
    dt_fine: float  # [s]
    dt_coarse: Floats  # [s]
    t_max: float  # [s]


@dataclass(frozen=True)
class Settings:
    quick: bool
    dt: float  # [s]
    t_max_posture: float  # [s]
    t_max_mission: float  # [s]
    region: RegionSettings
    dt_check: DtCheckSettings
    identity_n: int


FULL = Settings(False, 1e-3, 60.0, 300.0, RegionSettings(41, 8, 4.0, 1e-2, 60.0),
                DtCheckSettings(11, 4, 1e-3, (1e-2, 2e-2, 5e-2), 60.0), 100_000)
QUICK = Settings(True, 2e-2, 40.0, 120.0, RegionSettings(7, 2, 4.0, 2e-2, 40.0),
                 DtCheckSettings(3, 2, 1e-2, (2e-2,), 20.0), 2000)
REGION_CASES = (("paper", "paper", 0.045), ("paper_xicr_neg", "paper", -0.045),
                ("robust", "robust", 0.045), ("robust_xicr_neg", "robust", -0.045))


def _missions() -> list[Mission]:
    return [load_mission(missions_dir() / f) for f in MISSION_FILES]


def _max(xs: Sequence[float | None]) -> float | None:
    v = [x for x in xs if x is not None and math.isfinite(x)]
    return max(v) if v else None


def table2_runs(dt: float, t_max: float) -> tuple[dict[str, tuple[PostureRun, ...]],
                                                  dict[str, list[Trajectory]]]:
    """Tables 2-3: every law on the five cases, stop once Sigma < 1e-3."""
    runs, trajs = {}, {}
    for name in LAW_NAMES:
        law = make_law(name)
        out = [run_posture(law, s, ORIGIN, tol=1e-3, dt=dt, t_max=t_max) for s in TABLE2_STARTS]
        trajs[name] = [o[0] for o in out]
        runs[name] = tuple(o[1] for o in out)
    return runs, trajs


@dataclass(frozen=True)
class HeadingFreeze:
    """Heading when the distance first drops below ``rho_small`` vs at the end (eq. 16-17)."""

    t_small: float  # [s]
    theta_small: float  # [rad]
    theta_final: float  # [rad]
    turn_after: float  # integral of |w| after t_small [rad]
    rho_final: float  # [m]

    @classmethod
    def of(cls, traj: Trajectory, rho_small: float = 1e-2) -> "HeadingFreeze":
        rho = np.hypot(traj.x, traj.y)
        hit = np.flatnonzero(rho < rho_small)
        k = int(hit[0]) if hit.size else len(rho) - 1
        dt = traj.t[1] - traj.t[0] if len(traj.t) > 1 else 0.0
        return cls(float(traj.t[k]), float(traj.theta[k]), float(traj.theta[-1]),
                   float(np.sum(np.abs(traj.w[k:])) * dt), float(rho[-1]))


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


@dataclass(frozen=True)
class MissionRow:
    """One law on one mission (Table 5): the run, and gamma_switch per way-point."""

    run: MissionRun
    gamma_switch: tuple[float | None, ...]

    @property
    def gamma_pose_max(self) -> float | None:
        return _max(self.run.summary.gamma_pose)

    @property
    def gamma_switch_max(self) -> float | None:
        return _max(self.gamma_switch)

    def as_dict(self) -> dict[str, Any]:
        return {**self.run.as_dict(), "gamma_pose_max": finite_or_none(self.gamma_pose_max),
                "gamma_switch": to_json(self.gamma_switch),
                "gamma_switch_max": finite_or_none(self.gamma_switch_max)}


def mission_runs(missions: Sequence[Mission], dt: float, t_max: float) -> tuple[
        dict[str, tuple[MissionRow, ...]], dict[str, list[Trajectory]]]:
    """Table 5: every law on the three missions."""
    rows, trajs = {}, {}
    for name in LAW_NAMES:
        law = make_law(name)
        out = [run_mission(law, m, dt=dt, t_max=t_max) for m in missions]
        trajs[name] = [o[0] for o in out]
        rows[name] = tuple(MissionRow(r, tuple(gamma_switch(tr, m)))
                           for (tr, r), m in zip(out, missions))
    return rows, trajs


def gamma_switch_dt(missions: Sequence[Mission], dt: float,
                    t_max: float) -> dict[str, tuple[float | None, ...]]:
    """The largest gamma_switch of the robust law per mission, at ``dt`` and ``10 dt``."""
    law = make_law("robust")
    return {f"{d:g}": tuple(_max(gamma_switch(run_mission(law, m, dt=d, t_max=t_max)[0], m))
                            for m in missions) for d in (dt, 10 * dt)}


@dataclass(frozen=True)
class VariantCase:
    """One variant on one Table 2 case."""

    sigma_ss: float | None
    tau: float | None  # [s]
    converged: bool
    theta_final: float  # [rad]
    position_final: float  # [m]
    t_end: float  # [s]


@dataclass(frozen=True)
class VariantMission:
    """One variant on one mission."""

    reached: int
    total: int
    completed: bool
    t_end: float  # [s]
    gamma_pos_max: float | None  # [m]
    gamma_pose_max: float | None
    gamma_switch_max: float | None


@dataclass(frozen=True)
class Match:
    """How closely a variant matches the paper's tables."""

    sigma_ss_cases: int  # Sigma_ss < SIGMA_MATCH
    tau_cases: int  # tau within TAU_MATCH of tau_sim
    tau_rel_err: tuple[float | None, ...]
    missions_completed: int | None  # None: the plant allows no missions

    @property
    def key(self) -> tuple[int, int, int]:
        return self.sigma_ss_cases, self.tau_cases, self.missions_completed or 0

    @classmethod
    def of(cls, cases: Sequence[VariantCase],
           ms: Sequence[VariantMission] | None) -> "Match":
        taus = tuple(None if c.tau is None else (c.tau - tp) / tp
                     for c, tp in zip(cases, PAPER.tau_sim))
        return cls(
            sum(1 for c in cases if c.sigma_ss is not None and c.sigma_ss < SIGMA_MATCH),
            sum(1 for t in taus if t is not None and abs(t) <= TAU_MATCH), taus,
            None if ms is None else sum(1 for m in ms if m.completed))


@dataclass(frozen=True)
class Hypothesis:
    """A variant of :mod:`.hypotheses` on the five cases and (eq. 2 plant) the missions."""

    title: str
    idea: str
    table2: tuple[VariantCase, ...]
    missions: tuple[VariantMission, ...] | None
    match: Match


def _variant_case(key: str, i: int, dt: float, t_max: float) -> VariantCase:
    v = {x.key: x for x in VARIANTS}[key]
    tr = run_variant(v, TABLE2_STARTS[i], [ORIGIN], tolerance=1e-3, goal_tolerance=1e-3,
                     dt=dt, t_max=t_max)
    return VariantCase(finite_or_none(tr.sigma[-1]), finite_or_none(tau_of(tr.t, tr.sigma)),
                       bool(tr.completed), float(tr.theta[-1]),
                       float(math.hypot(tr.x[-1], tr.y[-1])), float(tr.t[-1]))


def _variant_mission(key: str, i: int, dt: float, t_max: float) -> VariantMission:
    v = {x.key: x for x in VARIANTS}[key]
    m = _missions()[i]
    tr = run_variant(v, m.start_pose(), m.waypoints, tolerance=m.tolerance,
                     goal_tolerance=m.goal_tolerance, dt=dt, t_max=t_max)
    g = gamma_of(tr.x, tr.y, tr.theta, m.waypoints)
    return VariantMission(int(tr.reached), len(m.waypoints), bool(tr.completed),
                          float(tr.t[-1]), finite_or_none(g.pos_max),
                          finite_or_none(max(g.pose)), finite_or_none(_max(gamma_switch(tr, m))))


def _call(job: tuple[Callable[..., Any], tuple[Any, ...]]) -> Any:
    f, args = job
    return f(*args)


def _run_jobs(jobs: list[tuple[Callable[..., Any], tuple[Any, ...]]], workers: int) -> list[Any]:
    return map_jobs(_call, jobs, workers if len(jobs) >= 2 else 1)


def hypotheses(st: Settings, workers: int) -> dict[str, Hypothesis]:
    """Every variant on the five Table 2 cases and, with the eq. 2 plant, the three missions."""
    jobs: list[tuple[Callable[..., Any], tuple[Any, ...]]] = []
    for v in VARIANTS:
        jobs += [(_variant_case, (v.key, i, st.dt, st.t_max_posture)) for i in range(5)]
        if v.plant == "eq2":
            jobs += [(_variant_mission, (v.key, i, st.dt, st.t_max_mission)) for i in range(3)]
    outs = iter(_run_jobs(jobs, workers))
    res = {}
    for v in VARIANTS:
        cases = tuple(next(outs) for _ in range(5))
        ms = tuple(next(outs) for _ in range(3)) if v.plant == "eq2" else None
        res[v.key] = Hypothesis(v.title, v.idea, cases, ms, Match.of(cases, ms))
    return res


def closest(hyp: Mapping[str, Hypothesis]) -> str:
    """The variant closest to the paper: Sigma_ss cases, then tau cases, then missions."""
    return max(hyp, key=lambda k: hyp[k].match.key)


def region_maps(rg: RegionSettings, workers: int,
                say: Log) -> tuple[dict[str, RegionStats], dict[str, Region]]:
    """Stability maps of the paper and robust laws, for both signs of x_ICR."""
    maps = {}
    for key, law_name, xi in REGION_CASES:
        say(f"region map {key}: {rg.grid}x{rg.grid}x{rg.thetas}, dt {rg.dt:g} s")
        maps[key] = run_region(make_law(law_name, ControlParams(x_icr=xi)), grid=rg.grid,
                               thetas=rg.thetas, extent=rg.extent, dt=rg.dt, t_max=rg.t_max,
                               workers=workers)
    return {k: region_stats(r) for k, r in maps.items()}, maps


@dataclass(frozen=True)
class DtCheckRow:
    """A map's sub-grid at a coarse step against the fine step."""

    n: int
    dt_fine: float  # [s]
    dt_coarse: float  # [s]
    converged_fine: float
    converged_coarse: float
    same_outcome: float  # fraction of starts with the same converged / not answer
    tau_abs_diff_max: float | None  # [s]
    tau_abs_diff_median: float | None  # [s]


def dt_check(law_name: str, st: Settings, workers: int, say: Log) -> tuple[DtCheckRow, ...]:
    """Each coarse step of the maps against ``dt_fine``, on a sub-grid."""
    dc = st.dt_check
    say(f"dt check {law_name}: dt {', '.join(f'{d:g}' for d in dc.dt_coarse)} "
        f"vs {dc.dt_fine:g} s")

    def run(dt: float) -> Any:
        return run_region(make_law(law_name), grid=dc.grid, thetas=dc.thetas,
                          extent=st.region.extent, dt=dt, t_max=dc.t_max, workers=workers).result

    a = run(dc.dt_fine)
    rows = []
    for d in dc.dt_coarse:
        b = run(d)
        dtau = np.abs(a.tau - b.tau)[a.converged & b.converged]
        rows.append(DtCheckRow(
            a.n, dc.dt_fine, d, float(a.converged.mean()), float(b.converged.mean()),
            float(np.mean(a.converged == b.converged)),
            finite_or_none(dtau.max()) if dtau.size else None,
            finite_or_none(np.median(dtau)) if dtau.size else None))
    return tuple(rows)


@dataclass(frozen=True)
class Targets:
    """The robust law's targets: Sigma_ss <= 1e-3, tau <= tau_sim, missions with gamma <= eps."""

    sigma_ss: tuple[bool, ...]
    tau: tuple[bool, ...]
    missions: tuple[bool, ...]
    all: bool

    @classmethod
    def of(cls, t2: Sequence[PostureRun], ms: Sequence[MissionRow],
           eps: Sequence[float]) -> "Targets":
        s = [r.summary for r in t2]
        sig = tuple(bool(r.converged and r.sigma_ss <= 1e-3) for r in s)
        tau = tuple(bool(r.tau is not None and r.tau <= tp) for r, tp in zip(s, PAPER.tau_sim))
        mis = tuple(bool(m.completed and m.reached == m.total and m.gamma_pos_max <= e)
                    for m, e in ((r.run.summary, e) for r, e in zip(ms, eps)))
        return cls(sig, tau, mis, all(sig) and all(tau) and all(mis))


@dataclass(frozen=True)
class Results:
    """Every number of the report; :meth:`as_dict` is the JSON of ``ssmr sim reproduce``."""

    settings: Settings
    paper: PaperValues
    paper_consistency: Consistency
    table2: dict[str, tuple[PostureRun, ...]]
    heading_freeze: tuple[HeadingFreeze, ...]
    mission_names: tuple[str, ...]
    mission_tolerance: Floats
    mission_starts: tuple[Floats, ...]
    missions: dict[str, tuple[MissionRow, ...]]
    gamma_switch_dt: dict[str, tuple[float | None, ...]]
    identity: dict[str, IdentityCheck]
    hypotheses: dict[str, Hypothesis]
    regions: dict[str, RegionStats]
    dt_check: dict[str, tuple[DtCheckRow, ...]]
    robust_targets: Targets
    figures: tuple[str, ...] = ()
    runtime_s: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        return {f.name: to_json(getattr(self, f.name)) for f in fields(self)}


def reproduce(out_dir: str | Path, *, quick: bool = False, workers: int = 1,
              log: Log | None = None) -> Results:
    """Run the whole reproduction, write ``out_dir/repro_*.png``; return the numbers."""
    say = log or (lambda _msg: None)
    t_start = time.monotonic()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    st = QUICK if quick else FULL
    missions = _missions()
    say("Table 2-3: five cases x five laws")
    table2, t2_traj = table2_runs(st.dt, st.t_max_posture)
    say("Table 5: three missions x five laws")
    mrows, m_traj = mission_runs(missions, st.dt, st.t_max_mission)
    say("gamma_switch vs dt (robust)")
    gdt = gamma_switch_dt(missions, st.dt, st.t_max_mission)
    say("eq. 13-15 identities")
    identity = {"pos": polar_identity_residuals(st.identity_n, seed=1, x_icr=0.045),
                "neg": polar_identity_residuals(st.identity_n, seed=1, x_icr=-0.045)}
    say(f"hypotheses: {len(VARIANTS)} variants x (5 cases + 3 missions), {workers} worker(s)")
    hyp = hypotheses(st, workers)
    regions, maps = region_maps(st.region, workers, say)
    dtc = {n: dt_check(n, st, workers, say) for n in ("paper", "robust")}
    eps = tuple(m.tolerance for m in missions)
    res = Results(
        settings=st, paper=PAPER, paper_consistency=Consistency.of(PAPER.table2_sim),
        table2=table2, heading_freeze=tuple(HeadingFreeze.of(t) for t in t2_traj["paper"]),
        mission_names=tuple(m.name for m in missions), mission_tolerance=eps,
        mission_starts=tuple(tuple(map(float, m.start_pose())) for m in missions),
        missions=mrows, gamma_switch_dt=gdt, identity=identity, hypotheses=hyp,
        regions=regions, dt_check=dtc,
        robust_targets=Targets.of(table2["robust"], mrows["robust"], eps))
    say("figures")
    figs = _figures(out, res, t2_traj, m_traj, missions, maps)
    return replace(res, figures=figs, runtime_s=round(time.monotonic() - t_start, 1))


def _figures(out: Path, res: Results, t2_traj: Mapping[str, list[Trajectory]],
             m_traj: Mapping[str, list[Trajectory]], missions: Sequence[Mission],
             maps: Mapping[str, Region]) -> tuple[str, ...]:
    """Write every ``repro_*.png`` into ``out``; returns their names in order."""
    names: list[str] = []

    def fig(name: str) -> Path:
        names.append(name)
        return out / name

    _table2_figures(fig, res, t2_traj)
    _mission_figures(fig, m_traj, missions)
    _table_figures(fig, res)
    _heading_freeze_figure(fig, t2_traj["paper"])
    _region_figures(fig, res, maps)
    _gamma_figure(fig, res, missions)
    return tuple(names)


def _table2_figures(fig: Fig, res: Results, t2_traj: Mapping[str, list[Trajectory]]) -> None:
    """The Table 2 paths of every law, and each case's run of robust against paper."""
    from ssmr_control import plotting

    dt = res.settings.dt
    cases = [(f"case {i + 1}: start ({s.x:g}, {s.y:g}, {s.theta:.3g})",
              {n: t2_traj[n][i] for n in LAW_NAMES}, [ORIGIN])
             for i, s in enumerate(TABLE2_STARTS)]
    plotting.figure_cases(fig("repro_table2_xy.png"), cases, title="Table 2: point "
                          f"stabilisation to the origin, every law (RK4, dt = {dt:g} s)")
    p = ControlParams()
    for i, s in enumerate(TABLE2_STARTS):
        r, q = t2_traj["robust"][i], t2_traj["paper"][i]
        plotting.figure_run(
            fig(f"repro_case{i + 1}.png"), r.t, r.x, r.y, r.theta, waypoints=[ORIGIN], v=r.v,
            w=r.w, sigma=r.sigma, tolerance=1e-3, v_max=p.v_max, w_max=p.w_max,
            reference={"t": q.t, "x": q.x, "y": q.y, "theta": q.theta, "sigma": q.sigma,
                       "v": q.v, "w": q.w},
            labels=("robust", "paper (eq. 16-17 as printed)"),
            title=f"Table 2 case {i + 1}: from ({s.x:g}, {s.y:g}, {s.theta:.3g}) to the origin",
        )


def _mission_figures(fig: Fig, m_traj: Mapping[str, list[Trajectory]],
                     missions: Sequence[Mission]) -> None:
    """Every law on each paper mission."""
    from ssmr_control import plotting

    for i, m in enumerate(missions):
        plotting.figure_compare(fig(f"repro_mission{i + 1}.png"),
                                {n: m_traj[n][i] for n in LAW_NAMES}, m.waypoints,
                                title=f"{m.name}: every law (epsilon = {m.tolerance:g})",
                                tolerance=m.tolerance)


def _table_figures(fig: Fig, res: Results) -> None:
    """The tau and Sigma_ss per Table 2 case and law against the paper's, and the hypotheses'
    Sigma_ss per variant and case.
    """
    from ssmr_lab import figures

    P = res.paper
    groups = [f"case {i + 1}" for i in range(5)]

    def per_law(get: Callable[[Any], float | None]) -> dict[str, list[float]]:
        return {n: [np.nan if (x := get(r.summary)) is None else x for r in res.table2[n]]
                for n in LAW_NAMES}

    figures.figure_bars(fig("repro_tau.png"), groups,
                        {"paper's tau_sim": list(P.tau_sim), **per_law(lambda s: s.tau)},
                        ylabel=r"$\tau$ [s]", title=r"Table 3: $\tau$ (first time "
                        r"$\Sigma \leq 0.03\,\Sigma_i$); n/a: never")
    figures.figure_bars(fig("repro_sigma_ss.png"), groups,
                        {"paper's Sigma_ss (sim)": list(P.sigma_ss_sim),
                         **per_law(lambda s: finite_or_none(s.sigma_ss))},
                        ylabel=r"$\Sigma_{ss}$ [-]", log=True, hline=1e-3,
                        title=r"Table 2-3: $\Sigma_{ss}$ at the end of the run (dashed: 1e-3)")
    hyp = res.hypotheses
    figures.figure_heatmap(
        fig("repro_hypotheses.png"), [f"{k}: {h.title}" for k, h in hyp.items()], groups,
        [[np.nan if c.sigma_ss is None else c.sigma_ss for c in h.table2] for h in hyp.values()],
        cbar_label=r"$\Sigma_{ss}$", good_below=SIGMA_MATCH,
        title=r"Hypotheses: $\Sigma_{ss}$ of the paper law per variant (bold: < 2e-3, "
              "paper: about 1e-3 in every case)")


def _heading_freeze_figure(fig: Fig, paper_traj: Sequence[Trajectory]) -> None:
    """The paper law's heading error against the distance to the goal, per Table 2 case."""
    from ssmr_lab import figures

    series = {}
    for i, tr in enumerate(paper_traj):
        rho = np.hypot(tr.x, tr.y)
        keep = rho > 1e-9
        series[f"case {i + 1}"] = (rho[keep],
                                   np.maximum(np.abs(wrap_angle(tr.theta[keep], ARRAY)), 1e-8))
    figures.figure_lines(
        fig("repro_heading_freeze.png"), series, xlabel=r"distance to the goal $|\rho|$ [m]",
        ylabel=r"heading error $|\tilde\theta|$ [rad]", logx=True, logy=True, invert_x=True,
        ylim=(1e-8, 10.0), hlines=[(math.pi, r"$\pi$")],
        title=r"eq. 16-17: $\rho \to 0$ exponentially, the heading error freezes")


def _region_figures(fig: Fig, res: Results, maps: Mapping[str, Region]) -> None:
    """Each stability map, on one tau colour scale."""
    from ssmr_lab import figures

    tmax = max(r.tau.max or 0.0 for r in res.regions.values())
    for key, reg in maps.items():
        figures.figure_region(
            fig(f"repro_region_{key}.png"), reg.xs, reg.ys, reg.thetas, reg.grid("converged"),
            reg.grid("tau"), tau_max=tmax or None,
            title=f"law {reg.law}, x_ICR = {reg.params.x_icr:g} m (dt = {reg.result.dt:g} s, "
                  f"t_max = {reg.result.t_max:g} s):")


def _gamma_figure(fig: Fig, res: Results, missions: Sequence[Mission]) -> None:
    """The robust law's gamma_pos and gamma_switch per way-point of each mission."""
    from ssmr_lab import figures

    dt, P = res.settings.dt, res.paper
    pos, sw = {}, {}
    for m, row in zip(missions, res.missions["robust"]):
        wp = np.arange(1, len(m.waypoints) + 1)
        g = [finite_or_none(x) for x in row.run.summary.gamma_pos]
        pos[m.name] = (wp, np.array([np.nan if not x else x for x in g]))
        sw[m.name] = (wp, np.array([np.nan if x is None else x for x in row.gamma_switch]))
    figures.figure_panels(fig("repro_gamma.png"), [
        dict(series=pos, xlabel="way-point", ylabel=r"$\gamma_{pos}$ [m]", logy=True,
             markers=True, title="position reading: XY distance to the nearest path sample",
             hlines=[(0.1, "epsilon")]),
        dict(series=sw, xlabel="way-point", ylabel=r"$\gamma_{switch}$ [-]", logy=True,
             markers=True, title=r"switch reading: $|\epsilon - \Sigma|$ at the sample that "
             "reached it", hlines=[(max(P.gamma_max_sim), "paper's largest gamma_max (sim.)")]),
    ], title=f"robust law, gamma per way-point (cf. paper Fig. 24), dt = {dt:g} s")
