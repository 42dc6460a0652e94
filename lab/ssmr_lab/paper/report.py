"""``docs/reproduction.md`` from the :class:`~.reproduction.Results` of ``ssmr sim reproduce``.

The page is ``report_template.md``: the hand-written discussion with ``{fields}`` that
are filled from the results, either directly (``{reg[robust].n}``, ``{idp.rho_rel:.1e}``;
a ``%`` format prints a fraction as a percentage, None prints as a dash) or from the
tables and lists computed here, one small function per table. The paper's values are
:data:`.reproduction.PAPER`; no number is typed by hand.
"""

from __future__ import annotations

from importlib import resources
import math
import os
from pathlib import Path
import string
from typing import Any, Iterable, Sequence

from ssmr_control.core import LAW_NAMES
from ssmr_control.core.metrics import fmt
from ssmr_lab.paper.reproduction import PAPER, SIGMA_MATCH, TAU_MATCH, Results, closest

__all__ = ["render", "write", "summary_lines"]

CASES = range(5)
CASE_HEAD = tuple(f"case {i + 1}" for i in CASES)


class _Formatter(string.Formatter):
    """``str.format`` with None or non-finite as a dash and ``{x:.1%}`` as ``12.3 %``."""

    def format_field(self, value: Any, spec: str) -> str:
        if isinstance(value, str):
            return format(value, spec)
        if spec.endswith("%"):
            pct = None if value is None else 100 * value
            return fmt(pct, spec[:-1] + "f", unit=" %", missing="—")
        return fmt(value, spec, missing="—")


_e = _Formatter().format_field


def _t(x: float | None, spec: str = ".2f") -> str:
    return fmt(x, spec, missing="never")


def _count(xs: Iterable[bool]) -> int:
    return sum(1 for x in xs if x)


def _join(xs: Iterable[Any], spec: str = "") -> str:
    return ", ".join(x if isinstance(x, str) else _e(x, spec) for x in xs) or "none"


def _table(head: Sequence[str], rows: Iterable[Sequence[str]], align: str | None = None) -> str:
    def row(cells: Sequence[str]) -> str:
        return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"

    sep = align or "|" + "|".join(["---"] + ["---:"] * (len(head) - 1)) + "|"
    return "\n".join([row(head), sep] + [row(r) for r in rows])


def _table2(r: Results) -> str:
    rows = [["paper, printed (sim.)", *(_e(x, ".2e") for x in PAPER.sigma_ss_sim), "—"]]
    for n in LAW_NAMES:
        s = [x.summary for x in r.table2[n]]
        rows.append([f"`{n}`", *(_e(x.sigma_ss, ".3e") if x.converged
                                 else f"**{_e(x.sigma_ss, '.3e')}**" for x in s),
                     f"{_count(x.converged for x in s)}/5"])
    return _table(["Σ_ss", *CASE_HEAD, "converged"], rows)


def _table2_final(r: Results) -> str:
    T = PAPER.table2_sim
    fin = [x.summary.final for x in r.table2["paper"]]
    cells = [(T.x[i], T.y[i], T.theta[i], f.x, f.y) for i, f in enumerate(fin)]
    return _table(["", "paper X_ss [m]", "paper Y_ss [m]", "paper θ_ss [rad]", "ours X [m]",
                   "ours Y [m]", "ours θ [rad]"],
                  [[f"case {i + 1}", *(_e(v, ".2e") for v in c), f"{f.theta:.4f}"]
                   for i, (c, f) in enumerate(zip(cells, fin))])


def _table3(r: Results) -> str:
    rows = [["Σ_i, paper", *(f"{x:.4f}" for x in PAPER.sigma_i)],
            ["Σ_i, ours", *(f"{x.summary.sigma_i:.4f}" for x in r.table2["paper"])],
            ["τ_sim, paper [s]", *(f"{x:.2f}" for x in PAPER.tau_sim)],
            ["τ_exp, paper [s]", *(f"{x:.2f}" for x in PAPER.tau_exp)]]
    for n in LAW_NAMES:
        rows.append([f"τ, `{n}` [s]"] + [
            _t(s.tau) if s.tau is not None and s.tau <= tp else f"**{_t(s.tau)}**"
            for s, tp in zip((x.summary for x in r.table2[n]), PAPER.tau_sim)])
    return _table(["", *CASE_HEAD], rows)


def _table5(r: Results) -> str:
    out = []
    for j, name in enumerate(r.mission_names):
        rows = []
        for n in LAW_NAMES:
            m = r.missions[n][j]
            s = m.run.summary
            rows.append([f"`{n}`", f"{s.reached}/{s.total}", "yes" if s.completed else "**no**",
                         f"{s.t_end:.1f}", *(_e(g, ".2e") for g in (
                             s.gamma_pos_max, m.gamma_pose_max, m.gamma_switch_max)),
                         f"{s.path_length:.2f}"])
        out.append(f"**{name}** (ε = {r.mission_tolerance[j]:g}; paper γ_max: sim. "
                   f"{PAPER.gamma_max_sim[j]:.2e}, exp. {PAPER.gamma_max_exp[j]:.2e}). "
                   f"`ssmr sim compare config/missions/{name}.yaml`\n\n" + _table(
                       ["law", "reached", "completed", "t_end [s]", "γ_pos_max [m]",
                        "γ_pose_max [-]", "γ_switch_max [-]", "path [m]"], rows))
    return "\n\n".join(out)


def _hypotheses(r: Results) -> str:
    rows = []
    for k, h in r.hypotheses.items():
        m = h.match
        rows.append([f"`{k}`", h.idea, *(_e(c.sigma_ss, ".1e") for c in h.table2),
                     f"{m.sigma_ss_cases}/5",
                     ", ".join("—" if x is None else f"{100 * x:+.0f}%" for x in m.tau_rel_err),
                     "—" if m.missions_completed is None else f"{m.missions_completed}/3"])
    return _table(["variant", "what changes", *(f"Σ_ss {i + 1}" for i in CASES),
                   "Σ_ss like paper", "τ vs paper (1..5)", "missions done"], rows,
                  align="|---|---|" + "---:|" * 5 + "---:|---|---:|")


def _matches(r: Results) -> str:
    def keys(ok: Any) -> list[str]:
        return [k for k, h in r.hypotheses.items() if ok(h.match)]

    five = keys(lambda m: m.sigma_ss_cases == 5)
    taus = keys(lambda m: m.tau_cases == 5)
    done = keys(lambda m: m.missions_completed == 3)
    every = [k for k in five if k in taus and k in done]
    return _table(["what matches the paper", "variants"], [
        [lab, _join(f"`{k}`" for k in ks)] for lab, ks in (
            ("Σ_ss in all five cases", five), ("τ in all five cases", taus),
            ("all three missions completed", done), ("all three", every))], align="|---|---|")


def _robust_targets(r: Results) -> tuple[str, str]:
    tg = r.robust_targets
    rt = [x.summary for x in r.table2["robust"]]
    ms = [m.run.summary for m in r.missions["robust"]]

    def ok(b: bool) -> str:
        return "ok" if b else "MISSED"

    return _table(["target", *CASE_HEAD], [
        ["Σ_ss ≤ 1e-3", *(f"{_e(s.sigma_ss, '.3e')} ({ok(b)})" for s, b in zip(rt, tg.sigma_ss))],
        ["τ ≤ paper τ_sim [s]", *(f"{_t(s.tau)} ≤ {tp:.2f} ({ok(b)})"
                                  for s, tp, b in zip(rt, PAPER.tau_sim, tg.tau))]]), _table(
        ["mission", "way-points reached", "γ_pos_max [m] ≤ ε", "target"],
        [[n, f"{s.reached}/{s.total}", f"{_e(s.gamma_pos_max, '.2e')} ≤ {e:g}", ok(b)]
         for n, s, e, b in zip(r.mission_names, ms, r.mission_tolerance, tg.missions)])


def _baselines(r: Results) -> str:
    rows = []
    for n in LAW_NAMES:
        if n not in ("paper", "robust"):
            s = [x.summary for x in r.table2[n]]
            fast = _count(x.tau is not None and x.tau <= tp for x, tp in zip(s, PAPER.tau_sim))
            rows.append([f"`{n}`", f"{_count(x.converged for x in s)}/5", f"{fast}/5",
                         f"{_count(m.run.summary.completed for m in r.missions[n])}/3"])
    return _table(["law", "Table 2 converged", "τ no worse than the paper's",
                   "missions completed"], rows)


def _dt_check(r: Results) -> str:
    return _table(["law", "starts", "dt [s] coarse / fine", "converged [%] coarse / fine",
                   "same outcome [%]", "median |Δτ| [s]", "max |Δτ| [s]"],
                  [[f"`{n}`", str(d.n), f"{d.dt_coarse:g} / {d.dt_fine:g}",
                    f"{100 * d.converged_coarse:.1f} / {100 * d.converged_fine:.1f}",
                    f"{100 * d.same_outcome:.1f}", _t(d.tau_abs_diff_median, ".3f"),
                    _t(d.tau_abs_diff_max, ".3f")] for n, ds in r.dt_check.items() for d in ds])


def _fields(r: Results, fig: str) -> dict[str, Any]:
    """Everything the template refers to."""
    paper = [x.summary for x in r.table2["paper"]]
    hyp, tg = r.hypotheses, r.robust_targets
    best = closest(hyp)
    got = [(s.tau, tp) for s, tp in zip(paper, PAPER.tau_sim) if s.tau is not None]
    ta = [x.summary.tau or math.inf for x in r.table2["astolfi"]]
    tr = [x.summary.tau or math.inf for x in r.table2["robust"]]
    checks = [d for ds in r.dt_check.values() for d in ds]
    bad = {d.dt_coarse for d in checks
           if d.same_outcome != 1.0 or (d.tau_abs_diff_max or 0) > 0.05}
    stall = [m.run.summary for m in r.missions["paper"]]
    targets, target_missions = _robust_targets(r)
    return dict(
        r=r, st=r.settings, rg=r.settings.region, fig=fig, paper=paper, reg=r.regions,
        idp=r.identity["pos"], neg=hyp["xicr_neg"].table2, best=best, hb=hyp[best],
        kind="**quick settings, not the report's numbers**" if r.settings.quick
        else "full settings",
        pos_final=max(abs(s.final.x) + abs(s.final.y) for s in paper),
        freeze=", ".join(f"case {i + 1} ends with θ = {s.final.theta:.4f} rad"
                         for i, s in enumerate(paper)),
        conv=_count(s.converged for s in paper), n_variants=len(hyp),
        full_match=_join(f"`{k}`" for k, h in hyp.items() if h.match.sigma_ss_cases == 5
                         and h.match.tau_cases == 5 and h.match.missions_completed in (None, 3)),
        tau_pct=int(100 * TAU_MATCH), sigma_match=SIGMA_MATCH,
        switch=_join((m.gamma_switch_max for m in r.missions["robust"]), ".2e"),
        paper_gamma=_join(PAPER.gamma_max_sim, ".2e"), met="all" if tg.all else "**not all**",
        tg_sigma=_count(tg.sigma_ss), tg_tau=_count(tg.tau), tg_missions=_count(tg.missions),
        d5=abs(paper[4].sigma_i - PAPER.sigma_i[4]),
        theta5=math.sqrt(max(PAPER.sigma_i[4] ** 2 - 5.0, 0.0)),
        never=_join(str(i + 1) for i, s in enumerate(paper) if s.tau is None),
        shorter=f"{_count(t < tp for t, tp in got)}/{len(got)}",
        s0=r.mission_starts[0], s1=r.mission_starts[1],
        stall_gamma=stall[1].gamma_pos[1],
        stall=", ".join(f"{n} {s.reached}/{s.total}" for n, s in zip(r.mission_names, stall)),
        sigma_from_residuals=_join(r.paper_consistency.sigma_from_residuals, ".2e"),
        sigma_ss_sim=_join(PAPER.sigma_ss_sim, ".1e"),
        over=_join((x for x in PAPER.sigma_ss_sim if x > 1e-3), ".1e"),
        max_component=_join(r.paper_consistency.max_component, ".1e"),
        slower=_join(str(i + 1) for i in CASES if ta[i] > tr[i] + 1e-9),
        good=_join(f"{d:g} s" for d in sorted({d.dt_coarse for d in checks} - bad)),
        table2=_table2(r), table2_final=_table2_final(r), table3=_table3(r), table5=_table5(r),
        gamma_dt=_table(["dt [s]", *r.mission_names],
                        [[k, *(_e(x, ".2e") for x in v)] for k, v in r.gamma_switch_dt.items()]),
        identity=_table(["x_ICR [m]", "max |ρ' + k1·ρ| / |ρ|", "max |φ' + k2·φ| [rad/s]",
                         "max |ω/ρ| [1/(m·s)]", "bound (k2·π/2 + k1)/|x_ICR|"],
                        [[f"{d.x_icr:+g}", f"{d.rho_rel:.1e}", f"{d.phi_abs:.1e}",
                          f"{d.w_over_rho_max:.1f}", f"{d.w_over_rho_bound:.1f}"]
                         for d in r.identity.values()]),
        heading_freeze=_table(["", "t when |ρ| < 1 cm [s]", "θ then [rad]", "θ at the end [rad]",
                               "∫|ω|dt after [rad]"],
                              [[f"case {i + 1}", f"{h.t_small:.2f}", f"{h.theta_small:.4f}",
                                f"{h.theta_final:.4f}", f"{h.turn_after:.1e}"]
                               for i, h in enumerate(r.heading_freeze)]),
        half_planes=_table(["Σ_ss (final θ)", *CASE_HEAD], [
            [lab, *(f"{_e(c.sigma_ss, '.2e')} (θ {c.theta_final:+.3f})" for c in hyp[k].table2)]
            for lab, k in (("x_ICR = +0.045 (literal)", "literal"),
                           ("x_ICR = -0.045", "xicr_neg"))]),
        paper_maps=_table(["x_ICR [m]", "converged", "ended backwards", "converged, X0 > 0",
                           "converged, X0 < 0"],
                          [[lab, *(_e(x, ".1%") for x in (
                              g.converged_fraction, g.heading_flipped_fraction,
                              g.half_plane["x_pos"], g.half_plane["x_neg"]))]
                           for lab, g in (("+0.045", r.regions["paper"]),
                                          ("-0.045", r.regions["paper_xicr_neg"]))]),
        hypotheses=_hypotheses(r), matches=_matches(r), targets=targets,
        target_missions=target_missions, baselines=_baselines(r), dt_check=_dt_check(r),
    )


def render(r: Results, fig: str) -> str:
    """The whole report; ``fig`` is the figure folder relative to the report."""
    text = resources.files("ssmr_lab.paper").joinpath("report_template.md").read_text(
        encoding="utf-8")
    return _Formatter().vformat(text, (), _fields(r, fig))


def write(r: Results, path: str | Path, fig_dir: str | Path) -> Path:
    """Write the report to ``path``, linking the figures in ``fig_dir``."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(render(r, os.path.relpath(Path(fig_dir).resolve(), p.parent.resolve())),
                 encoding="utf-8")
    return p


def summary_lines(r: Results) -> list[str]:
    """A few lines for the terminal."""
    lines = [f"reproduction ({'quick' if r.settings.quick else 'full'}), {r.runtime_s} s"]
    for n in LAW_NAMES:
        lines.append(f"  {n:13s} Table 2 converged "
                     f"{_count(x.summary.converged for x in r.table2[n])}/5, missions completed "
                     f"{_count(m.run.summary.completed for m in r.missions[n])}/3")
    tg = r.robust_targets
    lines.append(f"  robust targets met: {'all' if tg.all else 'NOT all'} (Sigma_ss "
                 f"{_count(tg.sigma_ss)}/5, tau {_count(tg.tau)}/5, "
                 f"missions {_count(tg.missions)}/3)")
    best = closest(r.hypotheses)
    m = r.hypotheses[best].match
    lines.append(f"  closest hypothesis: {best} (Sigma_ss like the paper in "
                 f"{m.sigma_ss_cases}/5, tau within {int(TAU_MATCH * 100)} % in "
                 f"{m.tau_cases}/5)")
    lines += [f"  region {k:16s} converged {100 * g.converged_fraction:.1f} % of {g.n}"
              for k, g in r.regions.items()]
    return lines
