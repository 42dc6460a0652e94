"""``ssmr tune``: each law's gains from the benchmark's own machinery.

**What is minimised.** The mean of ``t_end / t*`` over a seeded *training* set of start
poses (point stabilisation to the origin, ``Sigma < 1e-3``, the law at 20 Hz on the
kinematic model of eq. 2), where ``t*`` is the physical limit of
:mod:`ssmr_control.evaluation.controllers` at the point the law regulates.

**Under which constraints.** A candidate is feasible only if, on every training pose, it
converges (so the final Sigma is within the tolerance), never leaves the rhombus
(``max |v| + c |w| <= v_max``) and hunts at most once (yaw-rate sign changes within 0.1 m
of the goal). Infeasible candidates are ranked after every feasible one.

**How.** Every candidate x every pose is one run of the batch simulator
(:func:`ssmr_lab.batch.simulate_batch` with per-robot ``gains``): round 1 draws
candidates log-uniformly in each gain's range (plus the Table 1 gains), the next rounds
draw around the best feasible candidate with a shrinking log-normal spread. The chosen
gains are then scored on a *held-out* set of poses drawn with another seed, against the
Table 1 gains, and on the five Table 2 poses. The batch runs the pure law; the node adds its
final alignment and dead-band lift, which high gains can destabilise at 20 Hz, so the best
batch candidates are checked in order in the nodes' closed loop on training poses and the
first that meets every constraint there too is the one chosen.

The ``mppi`` law is stateful and has no batch path: its temperature and noise are chosen
on a small grid with the closed loop of the nodes
(:func:`ssmr_lab.bench.controllers.run_cell`), on fewer training poses, and reported the
same way.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from ssmr_control.core.params import ControlParams
from ssmr_control.sim.runs import to_json
from ssmr_lab.pool import map_jobs

__all__ = ["TUNABLE", "start_poses", "t_star_poses", "evaluate", "search", "tune", "write_outputs"]

#: Gains tuned per law, with their search ranges [1/s or -].
TUNABLE: dict[str, dict[str, tuple[float, float]]] = {
    "robust": {"k_rho": (0.5, 20.0), "k_alpha": (1.0, 30.0), "k_beta": (0.2, 10.0)},
    "astolfi": {"k_rho": (0.5, 20.0), "k_alpha": (1.0, 30.0), "k_beta": (0.2, 10.0)},
    "paper": {"k1": (0.3, 20.0), "k2": (0.3, 20.0)},
    "pure_pursuit": {"k_rho": (0.5, 20.0), "k_alpha": (1.0, 30.0)},
    "rotation_shim": {"k_rho": (0.5, 20.0), "k_alpha": (1.0, 30.0)},
}
#: The MPPI grid: temperatures and noise multipliers (of the default noise_v, noise_w).
MPPI_TEMPERATURES = (0.01, 0.03, 0.1)
MPPI_NOISE_SCALES = (0.5, 1.0, 2.0)
#: ... and k_rho, which for mppi only sets the speed of the node's final alignment.
MPPI_K_RHO = (1.2, 4.0)
CONTROL_DT = 0.05
DT = 0.01
T_MAX = 60.0
TOL = 1e-3
HUNTING_RADIUS = 0.1
MAX_HUNTING = 1
#: Node parameters of the fallback when no candidate passes with the node's defaults.
NO_LIFT = {"deadband_v": 0.0, "deadband_w": 0.0}
TABLE2 = np.array(
    [
        [3.0, 2.0, 1.0],
        [-2.5, 1.5, -1.0],
        [1.0, 0.0, math.pi / 2],
        [2.0, 1.0, 0.0],
        [-1.0, -2.0, math.pi],
    ]
)


def start_poses(n: int, seed: int, extent: float = 3.0, min_dist: float = 0.3) -> np.ndarray:
    """``n`` start poses uniform in ``[-extent, extent]^2 x [-pi, pi)``, at least ``min_dist``
    [m] from the goal (the origin), from ``seed``.
    """
    rng = np.random.default_rng(seed)
    out = np.empty((0, 3))
    while out.shape[0] < n:
        xy = rng.uniform(-extent, extent, (2 * n, 2))
        th = rng.uniform(-math.pi, math.pi, 2 * n)
        ok = np.hypot(xy[:, 0], xy[:, 1]) >= min_dist
        out = np.vstack([out, np.column_stack([xy, th])[ok]])
    return out[:n]


def t_star_poses(starts: np.ndarray, law: str, p: ControlParams) -> np.ndarray:
    """``t*`` of each start pose to the origin [s]
    (:func:`~ssmr_control.evaluation.controllers.t_star`, vectorised): the regulated point's
    distance plus ``c |theta|``, over ``v_max``.
    """
    from ssmr_control.evaluation.controllers import regulated_x_icr

    off = regulated_x_icr(law, p.x_icr)
    x, y, th = starts[:, 0], starts[:, 1], starts[:, 2]
    d = np.hypot(x + off * np.cos(th) - off, y + off * np.sin(th))
    rot = np.abs(np.arctan2(np.sin(th), np.cos(th)))
    return (d + p.c * p.chi * rot) / p.v_max


def evaluate(
    law: str,
    cands: dict[str, np.ndarray],
    starts: np.ndarray,
    *,
    workers: int = 1,
    base: ControlParams | None = None,
) -> dict[str, np.ndarray]:
    """Every candidate (arrays of equal length M in ``cands``) on every pose, in one batch.

    Returns per-candidate arrays: ``mean_ratio`` (over converged poses), ``converged``
    (fraction), ``max_hunting``, ``violations`` (poses that left the rhombus), ``feasible``,
    and the per-pose ``ratio`` matrix (M, P).
    """
    from ssmr_control.core.laws import make_law
    from ssmr_lab.batch import simulate_batch

    p = base or ControlParams()
    names = list(cands)
    m = len(cands[names[0]]) if names else 1
    n_p = starts.shape[0]
    st = np.tile(starts, (m, 1))
    gains = {k: np.repeat(np.asarray(v, float), n_p) for k, v in cands.items()}
    res = simulate_batch(
        make_law(law, p),
        st,
        tol=TOL,
        dt=DT,
        control_dt=CONTROL_DT,
        t_max=T_MAX,
        gains=gains or None,
        hunting_radius=HUNTING_RADIUS,
        workers=workers,
    )
    ts = np.tile(t_star_poses(starts, law, p), m)
    ratio = (res.t_end / ts).reshape(m, n_p)
    conv = res.converged.reshape(m, n_p)
    hunt = res.hunting.reshape(m, n_p)  # type: ignore[union-attr]
    viol = (res.max_wheel_speed > p.v_max * (1.0 + 1e-9)).reshape(m, n_p)
    r_conv = np.where(conv, ratio, np.nan)
    n_conv = conv.sum(axis=1)
    mean_ratio = np.where(n_conv > 0, np.nansum(r_conv, axis=1) / np.maximum(n_conv, 1), np.nan)
    feasible = conv.all(axis=1) & (hunt.max(axis=1) <= MAX_HUNTING) & ~viol.any(axis=1)
    return {
        "mean_ratio": mean_ratio,
        "converged": conv.mean(axis=1),
        "max_hunting": hunt.max(axis=1),
        "violations": viol.sum(axis=1),
        "feasible": feasible,
        "ratio": ratio,
        "conv": conv,
        "hunting": hunt,
    }


def _score(ev: dict[str, np.ndarray]) -> np.ndarray:
    """Lower is better: the mean ratio if feasible, else 1e6 minus the converged fraction."""
    return np.where(ev["feasible"], ev["mean_ratio"], 1e6 - ev["converged"])


def search(
    law: str,
    train: np.ndarray,
    *,
    rounds: int = 3,
    per_round: int = 96,
    seed: int = 0,
    workers: int = 1,
    progress: Callable[[int], None] | None = None,
) -> dict[str, Any]:
    """Random search in log space, then ``rounds - 1`` refinements around the best."""
    ranges = TUNABLE[law]
    rng = np.random.default_rng(seed)
    p0 = ControlParams()
    lo = {k: math.log(a) for k, (a, _) in ranges.items()}
    hi = {k: math.log(b) for k, (_, b) in ranges.items()}
    tried: dict[str, list[float]] = {k: [] for k in ranges}
    scores: list[float] = []
    best: dict[str, float] = {k: float(getattr(p0, k)) for k in ranges}
    spread = 1.0
    history = []
    for r in range(rounds):
        if r == 0:
            cand = {k: np.exp(rng.uniform(lo[k], hi[k], per_round)) for k in ranges}
            for k in ranges:  # the Table 1 gains are a candidate
                cand[k][0] = getattr(p0, k)
        else:
            spread *= 0.4
            cand = {
                k: np.clip(
                    best[k] * np.exp(rng.normal(0.0, spread, per_round)),
                    math.exp(lo[k]),
                    math.exp(hi[k]),
                )
                for k in ranges
            }
            for k in ranges:
                cand[k][0] = best[k]
        ev = evaluate(law, cand, train, workers=workers)
        sc = _score(ev)
        i = int(np.argmin(sc))
        if not scores or sc[i] < min(scores):
            best = {k: float(cand[k][i]) for k in ranges}
        for k in ranges:
            tried[k] += cand[k].tolist()
        scores += sc.tolist()
        history.append(
            {
                "round": r + 1,
                "candidates": per_round,
                "feasible": int(ev["feasible"].sum()),
                "best_score": float(min(scores)),
            }
        )
        if progress is not None:
            progress(1)
    return {
        "law": law,
        "best": best,
        "best_score": float(min(scores)),
        "history": history,
        "tried": {k: v for k, v in tried.items()},
        "scores": scores,
        "feasible_found": bool(min(scores) < 1e5),
    }


def _summary(ev: dict[str, np.ndarray], i: int) -> dict[str, Any]:
    return {
        "mean_ratio": float(ev["mean_ratio"][i]),
        "converged": float(ev["converged"][i]),
        "max_hunting": int(ev["max_hunting"][i]),
        "violations": int(ev["violations"][i]),
        "feasible": bool(ev["feasible"][i]),
        "ratios": ev["ratio"][i].tolist(),
        "conv": ev["conv"][i].tolist(),
    }


def _node_check(law: str, gains: dict[str, float], poses: np.ndarray) -> dict[str, Any]:
    """The gains through the nodes' closed loop (final alignment, dead-band lift) on ``poses``,
    stopping at the first run that breaks a constraint.
    """
    cells = []
    for st in poses:
        c = _pose_cell((law, gains, tuple(map(float, st))))
        cells.append(c)
        if not c["completed"] or c["hunting"] > MAX_HUNTING or c["rhombus_violations"]:
            break
    ok = len(cells) == len(poses) and _node_summary(cells)["feasible"]
    return {
        "feasible": ok,
        "runs": len(cells),
        "mean_ratio": float(np.mean([c["t_ratio"] for c in cells])) if ok else math.nan,
    }


def _node_table2(law: str, overrides: dict[str, float]) -> list[dict[str, Any]]:
    """The five Table 2 cases through the nodes' closed loop with these gains."""
    from ssmr_lab.bench.controllers import run_cell, scenarios

    out = []
    for sc in scenarios("smoke")[:5]:
        c = run_cell(law, sc, "kinematic", controller=overrides)
        out.append(
            {
                "scenario": sc.name,
                "t_ratio": c["t_ratio"],
                "completed": c["completed"],
                "hunting": c["hunting"],
            }
        )
    return out


def _mppi_grid(
    train: np.ndarray, workers: int, progress: Callable[[int], None] | None
) -> dict[str, Any]:
    """The MPPI grid through the nodes' closed loop on the training poses."""
    p0 = ControlParams()
    cands = [(t, s, k) for t in MPPI_TEMPERATURES for s in MPPI_NOISE_SCALES for k in MPPI_K_RHO]
    jobs = []
    for t, s, k in cands:
        ov = {
            "mppi_temperature": t,
            "mppi_noise_v": p0.mppi_noise_v * s,
            "mppi_noise_w": p0.mppi_noise_w * s,
            "k_rho": k,
        }
        jobs += [("mppi", ov, tuple(map(float, st))) for st in train]
    cells = map_jobs(_pose_cell, jobs, workers, progress)
    rows = []
    n = len(train)
    for ci, (t, s, k) in enumerate(cands):
        cs = cells[ci * n : (ci + 1) * n]
        ratios = [c["t_ratio"] for c in cs]
        feas = (
            all(c["completed"] for c in cs)
            and max(c["hunting"] for c in cs) <= MAX_HUNTING
            and sum(c["rhombus_violations"] for c in cs) == 0
        )
        rows.append(
            {
                "temperature": t,
                "noise_scale": s,
                "k_rho": k,
                "mean_ratio": float(np.mean(ratios)),
                "converged": float(np.mean([c["completed"] for c in cs])),
                "max_hunting": max(c["hunting"] for c in cs),
                "feasible": feas,
            }
        )
    feasible = [r for r in rows if r["feasible"]]
    pool = feasible or rows
    best = min(pool, key=lambda r: r["mean_ratio"] if r["feasible"] else 1e6 - r["converged"])
    return {"grid": rows, "best": best, "feasible_found": bool(feasible)}


def _pose_cell(job: tuple[str, dict[str, float], tuple[float, float, float]]) -> dict[str, Any]:
    """One point-stabilisation run to the origin through the nodes' closed loop."""
    from ssmr_control.core.mission import Mission
    from ssmr_control.core.transforms import Pose
    from ssmr_lab.bench.controllers import Scenario, run_cell

    law, ov, st = job
    m = Mission("pose", (Pose(0.0, 0.0, 0.0),), TOL, TOL, Pose(*map(float, st)))
    c = run_cell(law, Scenario(m.name, "pose", m), "kinematic", controller=ov)
    c.pop("path", None)
    return c


def _node_summary(cells: Sequence[dict[str, Any]]) -> dict[str, Any]:
    ratios = [c["t_ratio"] for c in cells]
    conv = [bool(c["completed"]) for c in cells]
    done = [r for r, ok in zip(ratios, conv) if ok]
    hunt = [c["hunting"] for c in cells]
    viol = sum(1 for c in cells if c["rhombus_violations"])
    return {
        "mean_ratio": float(np.mean(done)) if done else math.nan,
        "converged": float(np.mean(conv)),
        "max_hunting": int(max(hunt)),
        "violations": viol,
        "feasible": all(conv) and max(hunt) <= MAX_HUNTING and viol == 0,
        "ratios": ratios,
        "conv": conv,
    }


def _choose(
    law: str, s: dict[str, Any], poses: np.ndarray, n_check: int
) -> tuple[dict[str, float] | None, dict[str, float], list[dict[str, Any]]]:
    """The first of the best ``n_check`` batch candidates of search ``s`` that meets every
    constraint in the nodes' closed loop on ``poses``: its gains (``None`` if none does), the
    node overrides it needs, and every check made.

    The batch runs the pure law; the node adds its final alignment and dead-band lift, so the
    best batch candidates are checked in the nodes' loop and the first that passes wins.
    """
    names = list(TUNABLE[law])
    order = np.argsort(np.asarray(s["scores"]))
    checks = []
    # first with the node's defaults; if no candidate passes, without the dead-band lift
    # (the final alignment and the lift can lock into a limit cycle at higher gains)
    for variant in ({}, NO_LIFT):
        seen: list[dict[str, float]] = []
        for i in order[:n_check]:
            if s["scores"][i] >= 1e5:
                break
            g = {k: float(s["tried"][k][i]) for k in names}
            if any(all(abs(g[k] - c[k]) < 1e-12 for k in names) for c in seen):
                continue
            seen.append(g)
            chk = _node_check(law, {**g, **variant}, poses)
            checks.append(
                {
                    "gains": g,
                    "overrides": dict(variant),
                    "batch_score": float(s["scores"][i]),
                    **chk,
                }
            )
            if chk["feasible"]:
                return g, dict(variant), checks
    return None, {}, checks


def _scored(
    law: str,
    s: dict[str, Any],
    test: np.ndarray,
    workers: int,
    extra: dict[str, float],
    checks: list[dict[str, Any]],
    passed: bool,
) -> dict[str, Any]:
    """The chosen gains ``s["best"]`` (with the node overrides ``extra``) against the Table 1
    gains: held out and on the Table 2 poses, in the batch and through the nodes' loop; with
    the node ``checks`` that chose them and whether one ``passed``.
    """
    p0 = ControlParams()
    names = list(TUNABLE[law])
    default = {k: float(getattr(p0, k)) for k in names}
    both = {k: np.array([default[k], s["best"][k]]) for k in names}
    held = evaluate(law, both, test, workers=workers)
    t2 = evaluate(law, both, TABLE2, workers=1)
    node_held = {}
    for which, g in (("default", default), ("tuned", {**s["best"], **extra})):
        node_held[which] = _node_summary(
            map_jobs(_pose_cell, [(law, g, tuple(map(float, st))) for st in test], workers)
        )
    return {
        "gains": s["best"],
        "default_gains": default,
        "search": {k: v for k, v in s.items() if k != "tried"},
        "node_checks": checks,
        "node_check_passed": passed,
        "held_out": {"default": _summary(held, 0), "tuned": _summary(held, 1)},
        "table2": {"default": _summary(t2, 0), "tuned": _summary(t2, 1)},
        "table2_node": {
            "default": _node_table2(law, {}),
            "tuned": _node_table2(law, {**s["best"], **extra}),
        },
        "node_overrides": extra,
        "held_out_node": node_held,
        "improvement": 1.0 - held["mean_ratio"][1] / held["mean_ratio"][0],
        "improvement_node": 1.0
        - node_held["tuned"]["mean_ratio"] / node_held["default"]["mean_ratio"],
    }


def _mppi_result(
    train: np.ndarray, workers: int, progress: Callable[[int], None] | None
) -> dict[str, Any]:
    """The MPPI grid on ``train``, its best cell as node parameters, and Table 2 with them."""
    p0 = ControlParams()
    g = _mppi_grid(train, workers, progress)
    b = g["best"]
    ov = {
        "mppi_temperature": b["temperature"],
        "mppi_noise_v": p0.mppi_noise_v * b["noise_scale"],
        "mppi_noise_w": p0.mppi_noise_w * b["noise_scale"],
        "k_rho": b["k_rho"],
    }
    return {
        **g,
        "gains": ov,
        "table2_node": {
            "default": _node_table2("mppi", {}),
            "tuned": _node_table2("mppi", ov),
        },
    }


def tune(
    laws: Sequence[str] = ("robust",),
    *,
    n_train: int = 48,
    n_test: int = 64,
    seed: int = 0,
    rounds: int = 3,
    per_round: int = 96,
    mppi: bool = False,
    n_mppi: int = 6,
    n_check: int = 24,
    n_node: int = 24,
    workers: int = 1,
    progress: Callable[[int], None] | None = None,
) -> dict[str, Any]:
    """Tune ``laws`` (of :data:`TUNABLE`, and ``mppi`` if asked) and score them held out.

    The training poses come from ``seed``, the held-out ones from ``seed + 1000``. The best
    ``n_check`` batch candidates are checked, in order, in the nodes' closed loop on the first
    ``n_node`` training poses; the first that meets every constraint there is chosen.
    """
    for law in laws:
        if law not in TUNABLE:
            raise ValueError(f"law {law!r} cannot be tuned here; choose from {', '.join(TUNABLE)}")
    train = start_poses(n_train, seed)
    test = start_poses(n_test, seed + 1000)
    out: dict[str, Any] = {
        "seed": seed,
        "n_train": n_train,
        "n_test": n_test,
        "rounds": rounds,
        "per_round": per_round,
        "control_dt_s": CONTROL_DT,
        "dt_s": DT,
        "tol": TOL,
        "t_max_s": T_MAX,
        "laws": {},
        "test_poses": test.tolist(),
        "train_poses": train.tolist(),
    }
    for law in laws:
        s = search(
            law,
            train,
            rounds=rounds,
            per_round=per_round,
            seed=seed,
            workers=workers,
            progress=progress,
        )
        chosen, extra, checks = _choose(law, s, train[:n_node], n_check)
        if chosen is not None:
            s["best"] = chosen
        out["laws"][law] = _scored(law, s, test, workers, extra, checks, chosen is not None)
    if mppi:
        out["n_mppi"] = n_mppi
        out["mppi"] = _mppi_result(train[:n_mppi], workers, progress)
    return out


def _yaml(law: str, gains: dict[str, float], note: str) -> str:
    lines = [
        f"# {note}",
        "# Use: ros2 run ssmr_control controller --ros-args --params-file THIS_FILE",
        "controller:",
        "  ros__parameters:",
        f"    law: {law}",
    ]
    for k, v in gains.items():
        lines.append(f"    {k}: {float(v)!r}")
    return "\n".join(lines) + "\n"


def write_outputs(
    result: dict[str, Any],
    out_dir: str | Path,
    *,
    command: str = "",
    machine: dict[str, Any] | None = None,
) -> dict[str, Path]:
    """The parameter YAML of each tuned law, the JSON, and the report with its figures."""
    import json

    from ssmr_control.plotting import save, subplots
    from ssmr_lab.bench.tune_report import render_markdown

    out = Path(out_dir)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    note = f"Generated by `{command or 'ssmr tune'}` (seed {result['seed']})"
    for law, r in result["laws"].items():
        f = out / f"{law}.yaml"
        ov = r.get("node_overrides") or {}
        n2 = note
        if ov:
            n2 += (
                "\n# deadband_v/w 0: with the dead-band lift on, no tuned candidate met the "
                "constraints "
                "in the node's\n# final alignment (see tuning.md); on a bridge that truncates "
                "commands "
                "(TurtleBot3) keep the lift\n# and the Table 1 gains"
            )
        f.write_text(_yaml(law, {**r["gains"], **ov}, n2))
        files[law] = f
    if "mppi" in result:
        f = out / "mppi.yaml"
        f.write_text(_yaml("mppi", result["mppi"]["gains"], note))
        files["mppi"] = f

    (out / "tuning.json").write_text(json.dumps(to_json(result), indent=1) + "\n")
    test = np.asarray(result["test_poses"])
    figs = []
    for law, r in result["laws"].items():
        d = np.asarray(r["held_out"]["default"]["ratios"], float)
        t = np.asarray(r["held_out"]["tuned"]["ratios"], float)
        fig, ax = subplots(1, 2, figsize=(10, 4))
        ax[0].scatter(d, t, s=14)
        lim = [1.0, max(np.nanmax(d), np.nanmax(t)) * 1.05]
        ax[0].plot(lim, lim, "k:", lw=0.8)
        ax[0].set_xlabel("t_end/t*, Table 1 gains")
        ax[0].set_ylabel("t_end/t*, tuned gains")
        ax[0].set_title(f"{law}: held-out poses (below the diagonal: tuned faster)", fontsize=9)
        sc = ax[1].scatter(test[:, 0], test[:, 1], c=t / d, cmap="coolwarm", vmin=0.5, vmax=1.5,
                           s=18)
        ax[1].quiver(test[:, 0], test[:, 1], np.cos(test[:, 2]), np.sin(test[:, 2]), scale=25,
                     width=0.003)
        ax[1].plot(0, 0, "k+", ms=10)
        ax[1].set_aspect("equal")
        ax[1].set_title("held-out start poses, coloured by tuned / Table 1 time", fontsize=9)
        fig.colorbar(sc, ax=ax[1])
        name = f"tuning_{law}_held_out.png"
        save(fig, out / "figures" / name, tight_layout=True, dpi=100)
        figs.append((law, name))
    md = render_markdown(result, figs, command, machine)
    (out / "tuning.md").write_text(md)
    files["report"] = out / "tuning.md"
    return files
