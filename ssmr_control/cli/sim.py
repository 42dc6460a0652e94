"""``ssmr sim``: closed-loop simulation.

Sub-commands::

    ssmr sim posture --start X Y THETA [--goal X Y THETA] [--law NAME] [params] [--plot F] [--json]
    ssmr sim mission FILE.yaml [--law NAME] [--start X Y THETA] [--t-max S] [--plot F] [--json]
    ssmr sim compare FILE.yaml | --table2 [--laws a,b] [--plot F] [--json]

The lab adds ``ssmr sim region`` (stability maps over start poses, the batch simulator, with
this module's options), ``sim reproduce`` (the paper reproduction), ``sim robot`` and
``sim slip``.

Defaults are the paper's Table 1 parameters (:class:`ControlParams`), RK4 and dt = 1e-3 s.
``--json`` prints exactly one JSON object on stdout. Bad input (a non-finite number, a
malformed mission, a law the command cannot run) is a :class:`CliError`: one line, exit
status 2. ``--law`` takes the names of every ``ssmr`` command and of the controller node
(:data:`~ssmr_control.core.laws.ALL_LAW_NAMES`); another name is a usage error (exit 2).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import re
from typing import Any, Sequence

from ssmr_control.cli.common import add_law_option
from ssmr_control.cli.main import CliError
from ssmr_control.core import LAW_NAMES, ControlParams, ParamError, Pose, make_law
from ssmr_control.core.laws import ALL_LAW_NAMES
from ssmr_control.core.metrics import fmt
from ssmr_control.core.sim import n_samples
from ssmr_control.io.mission import MissionError, load_mission

__all__ = ["register"]

#: Longest run the scalar simulator is allowed to allocate, in control samples.
MAX_SAMPLES = 5_000_000
#: Plausibility bound on positions given on the command line [m] (as for missions).
MAX_COORD = 1e4

_PARAMS = (
    ("--x-icr", "x_icr", "ICR offset x_ICR of eq. 2 [m] (Table 1: 0.045)"),
    ("--k1", "k1", "distance gain k1 of eq. 14 (paper law) [1/s] (1.2)"),
    ("--k2", "k2", "angle gain k2 of eq. 15 (paper law) [1/s] (1.5)"),
    ("--k-rho", "k_rho", "distance gain of the Lyapunov polar laws [1/s] (1.2)"),
    ("--k-alpha", "k_alpha", "bearing gain of the Lyapunov polar laws [1/s] (3.0)"),
    ("--k-beta", "k_beta", "approach-angle weight of the Lyapunov polar laws [-] (2.0)"),
    ("--c", "c", "half track width c of eq. 20 [m] (0.1435)"),
    ("--v-max", "v_max", "wheel speed limit of Algorithm 2 [m/s] (0.2)"),
    ("--deadband-v", "deadband_v", "lift commands past this speed dead band [m/s] (0: off)"),
    ("--deadband-w", "deadband_w", "lift commands past this yaw-rate dead band [rad/s] (0: off)"),
)


# --------------------------------------------------------------------------- validation


def _number(opt: str, text: Any, *, positive: bool = False, nonneg: bool = False,
            max_abs: float | None = None) -> float:
    """Parse a command-line number; a non-finite or out-of-range value is a CliError."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise CliError(f"{opt}: expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise CliError(f"{opt}: must be finite, got {text!r}")
    if positive and value <= 0.0:
        raise CliError(f"{opt}: must be > 0, got {text!r}")
    if nonneg and value < 0.0:
        raise CliError(f"{opt}: must be >= 0, got {text!r}")
    if max_abs is not None and abs(value) > max_abs:
        raise CliError(f"{opt}: |{text}| exceeds {max_abs:g}")
    return value


def _pose(opt: str, values: Sequence[str] | None) -> Pose | None:
    if values is None:
        return None
    x, y, th = (
        _number(f"{opt} {name}", v, max_abs=lim)
        for name, v, lim in zip(("X", "Y", "THETA"), values, (MAX_COORD, MAX_COORD, 100.0))
    )
    return Pose(x, y, th)


def _params(args: argparse.Namespace) -> ControlParams:
    overrides: dict[str, float] = {}
    fields = {f: opt for opt, f, _ in _PARAMS}
    for spec in getattr(args, "param", None) or []:
        name, sep, text = spec.partition(":=")
        name = name.strip().replace("-", "_")
        if not sep or name not in fields:
            raise CliError(f"-p {spec!r}: expected NAME:=VALUE with NAME one of "
                           f"{', '.join(fields)}")
        overrides[name] = _number(f"-p {name}", text)
    for opt, field, _ in _PARAMS:
        text = getattr(args, field, None)
        if text is not None:
            overrides[field] = _number(opt, text)
    try:
        return ControlParams(**overrides)
    except ParamError as exc:
        raise CliError(f"invalid parameters: {exc}") from None


def _sim_kwargs(args: argparse.Namespace, t_max_default: float) -> dict[str, Any]:
    """dt, control_dt, t_max, integrator, x_icr_plant, checked and bounded."""
    dt = _number("--dt", args.dt, positive=True)
    if dt > 1.0:
        raise CliError(f"--dt: {dt} s is too coarse (at most 1 s)")
    t_max = _number("--t-max", args.t_max if args.t_max is not None else t_max_default,
                    positive=True)
    control_dt = None
    if getattr(args, "control_dt", None) is not None:
        control_dt = _number("--control-dt", args.control_dt, positive=True)
        if control_dt < dt * (1 - 1e-9):
            raise CliError(f"--control-dt: {control_dt} s is shorter than --dt {dt} s")
    n_max, n_sub = n_samples(t_max, dt, control_dt)
    if n_max * n_sub > MAX_SAMPLES * 10 or n_max > MAX_SAMPLES:
        raise CliError(f"--t-max / --dt: {n_max} samples is too many (at most {MAX_SAMPLES})")
    plant = getattr(args, "x_icr_plant", None)
    return {
        "dt": dt,
        "control_dt": control_dt,
        "t_max": t_max,
        "integrator": args.integrator,
        "x_icr_plant": None if plant is None else _number("--x-icr-plant", plant),
    }


def _plot_path(args: argparse.Namespace) -> Path | None:
    if getattr(args, "plot", None) is None:
        return None
    p = Path(args.plot)
    if p.suffix.lower() != ".png":
        raise CliError(f"--plot: {p} must end in .png")
    if p.exists() and p.is_dir():
        raise CliError(f"--plot: {p} is a directory")
    return p


def _emit(obj: Any) -> None:
    """Print exactly one JSON object (records through ``to_json``; strict JSON: no NaN)."""
    from ssmr_control.sim.runs import to_json

    print(json.dumps(to_json(obj), allow_nan=False, indent=None, separators=(", ", ": ")))


# --------------------------------------------------------------------------- parser


def _add_params(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("controller and robot parameters (defaults: paper Table 1)")
    g.add_argument("-p", "--param", action="append", default=[], metavar="NAME:=VALUE",
                   help="a parameter as ROS writes it, NAME one of "
                        + ", ".join(f for _, f, _ in _PARAMS) + " (the same as --NAME V)")
    for opt, field, text in _PARAMS:
        g.add_argument(opt, dest=field, metavar="V", help=text)


def _add_sim(p: argparse.ArgumentParser, *, dt: str, t_max: str, tol: bool = True) -> None:
    g = p.add_argument_group("simulation")
    g.add_argument("--dt", default=dt, metavar="S", help=f"integration step [s] (default {dt})")
    g.add_argument("--control-dt", metavar="S",
                   help="command period [s], a multiple of --dt (default --dt)")
    g.add_argument("--t-max", metavar="S", help=f"time limit [s] (default {t_max})")
    if tol:
        g.add_argument("--tol", default="1e-3", metavar="SIGMA",
                       help="stop once Sigma < SIGMA (default 1e-3)")
    g.add_argument("--integrator", choices=("rk4", "euler"), default="rk4", help="default rk4")
    g.add_argument("--x-icr-plant", metavar="M",
                   help="plant x_ICR [m] if it differs from the law's")


def _add_out(p: argparse.ArgumentParser) -> None:
    p.add_argument("--plot", metavar="FILE.png", help="write a paper-style figure")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")


#: argparse takes ``-1e-3`` for an option unless told that it is a number.
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|nan)$", re.IGNORECASE)


def _accept_negative_numbers(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Let values such as ``-1e-3`` or ``-inf`` through to our own validation."""
    if hasattr(p, "_negative_number_matcher"):
        p._negative_number_matcher = _NEGATIVE_NUMBER  # type: ignore[attr-defined]
    return p


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``ssmr sim`` and its sub-commands."""
    sim = sub.add_parser("sim", help="closed-loop simulation, stability maps, paper reproduction",
                         description="Closed-loop simulation (eq. 2 under Algorithm 1, the law "
                                     "and Algorithm 2), "
                         "stability maps and the paper reproduction. Defaults: paper Table 1, "
                         "RK4, dt = 1e-3 s.")
    s = sim.add_subparsers(dest="sim_command", metavar="SUBCOMMAND", required=True)
    for add in (_add_posture, _add_mission, _add_compare):
        _accept_negative_numbers(add(s))


def _add_posture(s: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = s.add_parser("posture", help="point stabilisation from one start pose (Tables 2-3)",
                     description="Point stabilisation (paper Section 5.2): drive the robot from "
                     "--start to --goal and report Sigma_i, Sigma_ss, tau (Tables 2-3).")
    p.add_argument("--start", nargs=3, required=True, metavar=("X", "Y", "THETA"),
                   help="start pose [m m rad]")
    p.add_argument("--goal", nargs=3, metavar=("X", "Y", "THETA"),
                   help="goal pose (default 0 0 0)")
    add_law_option(p, "default robust")
    _add_params(p)
    _add_sim(p, dt="1e-3", t_max="60")
    _add_out(p)
    p.set_defaults(func=cmd_posture)
    return p


def _add_mission(s: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = s.add_parser("mission",
                     help="way-point following over a mission file (Algorithm 1, Table 5)",
                     description="Run Algorithm 1 over a mission YAML file and report the "
                     "way-points reached and gamma (Table 5) in both readings.")
    p.add_argument("file", metavar="FILE.yaml", help="mission file (config/missions/*.yaml)")
    add_law_option(p, "default robust")
    p.add_argument("--start", nargs=3, metavar=("X", "Y", "THETA"),
                   help="start pose (default: the file's start, else the origin)")
    _add_params(p)
    _add_sim(p, dt="1e-3", t_max="300", tol=False)
    _add_out(p)
    p.set_defaults(func=cmd_mission)
    return p


def _add_compare(s: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = s.add_parser("compare", help="all laws on one mission, or on the five Table 2 cases",
                     description="Run several laws on the same mission file, or on the five "
                     "Table 2 point-stabilisation cases (--table2).")
    p.add_argument("file", nargs="?", metavar="FILE.yaml", help="mission file")
    p.add_argument("--table2", action="store_true",
                   help="the five Table 2 cases instead of a file")
    p.add_argument("--laws", default=",".join(LAW_NAMES), metavar="A,B",
                   help=f"comma-separated laws of {','.join(ALL_LAW_NAMES)} "
                        f"(default {','.join(LAW_NAMES)})")
    _add_params(p)
    _add_sim(p, dt="1e-3", t_max="60 (Table 2) or 300 (mission)")
    _add_out(p)
    p.set_defaults(func=cmd_compare)
    return p


# --------------------------------------------------------------------------- commands


def cmd_posture(args: argparse.Namespace) -> int:
    """``ssmr sim posture``."""
    from ssmr_control.sim.runs import ORIGIN, run_posture

    law = make_law(args.law, _params(args))
    start = _pose("--start", args.start)
    goal = _pose("--goal", args.goal) or ORIGIN
    tol = _number("--tol", args.tol, positive=True)
    kw = _sim_kwargs(args, 60.0)
    plot = _plot_path(args)
    assert start is not None
    traj, run = run_posture(law, start, goal, tol=tol, **kw)
    rec = run.summary
    if plot is not None:
        from ssmr_control import plotting

        plotting.figure_run(
            plot, traj.t, traj.x, traj.y, traj.theta, waypoints=[goal], v=traj.v, w=traj.w,
            sigma=traj.sigma, tolerance=tol, v_max=law.params.v_max, w_max=law.params.w_max,
            labels=(law.name, "reference"),
            title=f"{law.name}: ({start.x:g}, {start.y:g}, {start.theta:.3g}) to "
                  f"({goal.x:g}, {goal.y:g}, {goal.theta:.3g})",
        )
    if args.json:
        _emit(run)
        return 0
    f = rec.final
    print(f"law {run.law}: start ({start.x:g}, {start.y:g}, {start.theta:g}) -> "
          f"goal ({goal.x:g}, {goal.y:g}, {goal.theta:g})")
    status = (f"yes, at t = {rec.t_end:.3f} s" if rec.converged
              else f"no (Sigma >= {tol:g} at t_max)")
    print(f"  converged (Sigma < {tol:g}): {status}")
    tau = (f"{rec.tau:.3f} s" if rec.tau is not None
           else "never (Sigma stayed above 3 % of Sigma_i)")
    print(f"  Sigma_i = {fmt(rec.sigma_i)}, Sigma_ss = {fmt(rec.sigma_ss, '.3e')}, tau = {tau}")
    print(f"  final pose: X = {fmt(f.x, '.3e')} m, Y = {fmt(f.y, '.3e')} m, "
          f"theta = {fmt(f.theta, '.4f')} rad")
    print(f"  path length {rec.path_length:.3f} m, "
          f"max wheel speed {rec.max_wheel_speed:.4f} m/s")
    if plot is not None:
        print(f"  figure: {plot}")
    return 0


def _load(path: str) -> Any:
    try:
        return load_mission(path)
    except MissionError as exc:
        raise CliError(str(exc)) from None


def cmd_mission(args: argparse.Namespace) -> int:
    """``ssmr sim mission``."""
    from ssmr_control.sim.runs import run_mission

    law = make_law(args.law, _params(args))
    mission = _load(args.file)
    start = _pose("--start", args.start)
    kw = _sim_kwargs(args, 300.0)
    plot = _plot_path(args)
    traj, run = run_mission(law, mission, start=start, **kw)
    rec = run.summary
    if plot is not None:
        from ssmr_control import plotting

        plotting.figure_run(
            plot, traj.t, traj.x, traj.y, traj.theta, waypoints=mission.waypoints, v=traj.v,
            w=traj.w, sigma=traj.sigma, tolerance=mission.tolerance, v_max=law.params.v_max,
            w_max=law.params.w_max, labels=(law.name, "reference"),
            title=f"{mission.name}, law {law.name}: {rec.reached}/{rec.total} way-points",
        )
    if args.json:
        _emit(run)
        return 0
    s0 = mission.start_pose(start)
    print(f"mission {mission.name} ({len(mission.waypoints)} way-points, "
          f"epsilon {mission.tolerance:g}, goal tolerance {mission.goal_tolerance:g}), "
          f"law {law.name}, start ({s0.x:g}, {s0.y:g}, {s0.theta:g})")
    state = "completed" if rec.completed else "NOT completed"
    print(f"  {state}: {rec.reached}/{rec.total} way-points reached, t_end = {rec.t_end:.3f} s")
    print("  gamma_pos_max (XY distance to the nearest path sample) = "
          f"{fmt(rec.gamma_pos_max, '.3e', missing='never')} m")
    print("  gamma per way-point, position [m] / full pose [-]:")
    for i, (gp, gq) in enumerate(zip(rec.gamma_pos, rec.gamma_pose), start=1):
        print(f"    {i:3d}: {fmt(gp, '.3e', missing='never')} / "
              f"{fmt(gq, '.3e', missing='never')}")
    print(f"  path length {rec.path_length:.3f} m, "
          f"max wheel speed {rec.max_wheel_speed:.4f} m/s")
    if plot is not None:
        print(f"  figure: {plot}")
    return 0


def _laws(text: str) -> list[str]:
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise CliError("--laws: give at least one law")
    for n in names:
        if n not in ALL_LAW_NAMES:
            raise CliError(f"--laws: unknown law {n!r}; choose from {', '.join(ALL_LAW_NAMES)}")
    return list(dict.fromkeys(names))


def cmd_compare(args: argparse.Namespace) -> int:
    """``ssmr sim compare``."""
    if args.table2 == (args.file is not None):
        raise CliError("compare: give either a mission FILE.yaml or --table2")
    names = _laws(args.laws)
    params = _params(args)
    plot = _plot_path(args)
    if args.table2:
        return _compare_table2(args, names, params, plot)
    return _compare_mission(args, names, params, plot)


def _compare_table2(args: argparse.Namespace, names: list[str], params: ControlParams,
                    plot: Path | None) -> int:
    """``ssmr sim compare --table2``: every law from the five Table 2 starts."""
    from ssmr_control.sim.runs import ORIGIN, TABLE2_STARTS, PostureRun, run_posture

    tol = _number("--tol", args.tol, positive=True)
    kw = _sim_kwargs(args, 60.0)
    per_law: dict[str, list[PostureRun]] = {}
    trajs: dict[str, list[Any]] = {}
    for name in names:
        # a law per run: a stateful one (mppi) starts each case afresh
        out = [run_posture(make_law(name, params), s, ORIGIN, tol=tol, **kw)
               for s in TABLE2_STARTS]
        trajs[name] = [o[0] for o in out]
        per_law[name] = [o[1] for o in out]
    if plot is not None:
        from ssmr_control import plotting

        cases = [(f"Table 2 case {i + 1}: ({s.x:g}, {s.y:g}, {s.theta:.3g})",
                  {n: trajs[n][i] for n in names}, [ORIGIN])
                 for i, s in enumerate(TABLE2_STARTS)]
        plotting.figure_cases(plot, cases, title="point stabilisation to the origin, all laws")
    if args.json:
        _emit({"table2": {"starts": [list(s) for s in TABLE2_STARTS], "laws": per_law}})
        return 0
    print("Table 2 cases, Sigma_ss / tau [s] / converged "
          f"(Sigma < {tol:g} within {kw['t_max']:g} s):")
    print("  " + "law".ljust(13) + "".join(f"case {i + 1}".ljust(27) for i in range(5)))
    for name in names:
        cells = [f"{r.sigma_ss:.2e} / {fmt(r.tau, '.2f', missing='never')} / "
                 f"{'yes' if r.converged else 'no'}"
                 for r in (p.summary for p in per_law[name])]
        print("  " + name.ljust(13) + "".join(c.ljust(27) for c in cells))
    if plot is not None:
        print(f"  figure: {plot}")
    return 0


def _compare_mission(args: argparse.Namespace, names: list[str], params: ControlParams,
                     plot: Path | None) -> int:
    """``ssmr sim compare FILE.yaml``: every law over one mission."""
    from ssmr_control.sim.runs import run_mission

    mission = _load(args.file)
    kw = _sim_kwargs(args, 300.0)
    recs = {}
    runs = {}
    for name in names:
        traj, rec = run_mission(make_law(name, params), mission, **kw)
        runs[name] = traj
        recs[name] = rec
    if plot is not None:
        from ssmr_control import plotting

        plotting.figure_compare(plot, runs, mission.waypoints, title=f"{mission.name}: all laws",
                                tolerance=mission.tolerance)
    if args.json:
        _emit({"mission": mission.name, "laws": recs})
        return 0
    print(f"mission {mission.name}: {len(mission.waypoints)} way-points")
    print("  " + "law".ljust(13) + "reached   completed  t_end [s]  gamma_pos_max [m]  path [m]")
    for name, m in recs.items():
        r = m.summary
        print("  " + name.ljust(13) + f"{r.reached:>3}/{r.total:<3}   "
              f"{'yes' if r.completed else 'no ':<9}  {r.t_end:9.2f}  "
              f"{fmt(r.gamma_pos_max, '.3e', missing='never'):>17}  {r.path_length:8.3f}")
    if plot is not None:
        print(f"  figure: {plot}")
    return 0
