"""Reliability tables: missions under every fault profile, and the ``experiment`` calibration.

Runs the nodes' loop without DDS (:mod:`ssmr_control.control.closedloop`), deterministic
per seed, so the numbers in ``docs/reliability.md`` are regenerated exactly by::

    python -m ssmr_lab.paper.reliability            # the fault table (markdown)
    python -m ssmr_lab.paper.reliability --calibrate # tau lag and Sigma_ss of ``experiment``
    python -m ssmr_lab.paper.reliability --json      # both, as one JSON object
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, replace
import json
import sys
from typing import Sequence

from ssmr_control.control.closedloop import run_mission
from ssmr_control.control.config import NODE_DEADBAND, NODE_TERMINAL_RADIUS, NODE_V_MAX
from ssmr_control.core.laws import make_law
from ssmr_control.core.metrics import fmt, sigma_series, tau
from ssmr_control.core.params import ControlParams
from ssmr_control.io.mission import load_mission
from ssmr_control.io.resources import missions_dir
from ssmr_control.sim.faults import PROFILES, FaultProfile, parse_faults
from ssmr_control.sim.runs import to_json

__all__ = ["FaultRow", "CalibrationRow", "fault_table", "calibration", "main"]

FAULTS = ("none", "drop30", "delay100ms", "noise", "quantize", "quantize+lift", "xicr+30",
          "xicr-30", "lag", "slip", "imu", "experiment", "drop30,delay100ms,noise")
#: ``+lift``: the same fault with the controller's dead-band lift on (0.01 m/s, 0.01 rad/s).
LIFT = NODE_DEADBAND
#: The controller as the node runs it by default: robust law with the final alignment latch, at
#: the node's wheel speed limit.
NODE_PARAMS = ControlParams(terminal_radius=NODE_TERMINAL_RADIUS, v_max=NODE_V_MAX)
PAPER_TAU_EXP_LAG = (0.311, 0.309, 0.454, 0.573, 0.67)


@dataclass(frozen=True)
class FaultRow:
    """One paper mission under one fault profile and goal tolerance."""

    fault: str
    mission: str
    goal_tolerance: float
    completed: bool
    reached: int
    total: int
    gamma_pos_max: float  # [m]
    t_end: float  # [s]
    sigma_final_true: float  # Sigma of the true final pose to the last way-point
    stale_events: int


@dataclass(frozen=True)
class CalibrationRow:
    """A Table 2 case without faults (``sim``) and under the profile (``exp``)."""

    law: str
    case: int
    tau_sim: float | None  # [s]
    tau_exp: float | None  # [s]
    lag: float | None  # [s]
    sigma_ss_sim: float
    sigma_ss_exp: float
    paper_lag: float  # the paper's tau_exp - tau_sim [s]


def fault_table(
    faults: Sequence[str] = FAULTS, cases: Sequence[int] = (1, 2, 3),
    goal_tolerances: Sequence[float] = (1e-3, 1e-2), params: ControlParams = NODE_PARAMS,
    seed: int = 0, t_max: float = 300.0,
) -> list[FaultRow]:
    """One row per (fault, paper mission, goal tolerance) with the law ``robust``."""
    rows = []
    for spec in faults:
        lift = spec.endswith("+lift")
        profile = parse_faults(spec.removesuffix("+lift"))
        law = make_law("robust", replace(params, deadband_v=LIFT, deadband_w=LIFT)
                       if lift else params)
        for case in cases:
            m = load_mission(missions_dir() / f"paper_case{case}.yaml")
            for gtol in goal_tolerances:
                r = run_mission(law, m, faults=profile, goal_tolerance=gtol, seed=seed,
                                t_max=t_max)
                s, tr = r.summary(), r.true
                final = sigma_series(tr.x[-1:], tr.y[-1:], tr.theta[-1:], m.waypoints[-1])[0]
                rows.append(FaultRow(spec, m.name, gtol, s.completed, s.reached, s.total,
                                     s.gamma_pos_max, s.t_end, float(final), r.stale_events))
    return rows


def calibration(profile: FaultProfile | None = None, seed: int = 1) -> list[CalibrationRow]:
    """Tau lag and Sigma_ss of ``profile`` (default ``experiment``) against no fault, Table 2."""
    profile = profile or PROFILES["experiment"]
    rows = []
    for name, params in (("paper", ControlParams()), ("robust", NODE_PARAMS)):
        law = make_law(name, params)
        for case in range(1, 6):
            m = load_mission(missions_dir() / f"table2_case{case}.yaml")
            runs = [run_mission(law, m, faults=f, t_max=40.0, seed=seed)
                    for f in (FaultProfile(), profile)]
            sig = [sigma_series(r.true.x, r.true.y, r.true.theta, m.waypoints[0]) for r in runs]
            t0, t1 = (tau(r.true.t, s) for r, s in zip(runs, sig))
            lag = None if t0 is None or t1 is None else t1 - t0
            rows.append(CalibrationRow(name, case, t0, t1, lag, float(sig[0][-1]),
                                       float(sig[1][-1]), PAPER_TAU_EXP_LAG[case - 1]))
    return rows


def _markdown(head: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    return "\n".join(["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
                     + ["| " + " | ".join(r) + " |" for r in rows])


def _markdown_faults(rows: Sequence[FaultRow]) -> str:
    return _markdown(
        ["fault", "mission", "goal tol.", "completed", "reached", "gamma_pos_max [m]",
         "t_end [s]", "final Sigma (true)"],
        [[f"`{r.fault}`", r.mission, f"{r.goal_tolerance:g}", "yes" if r.completed else "**no**",
          f"{r.reached}/{r.total}", fmt(r.gamma_pos_max), fmt(r.t_end, ".1f"),
          fmt(r.sigma_final_true)] for r in rows])


def _markdown_calibration(rows: Sequence[CalibrationRow]) -> str:
    return _markdown(
        ["law", "case", "tau sim [s]", "tau exp [s]", "lag [s]", "paper lag [s]",
         "Sigma_ss sim", "Sigma_ss exp"],
        [[r.law, str(r.case), fmt(r.tau_sim, ".2f"), fmt(r.tau_exp, ".2f"), fmt(r.lag, ".2f"),
          f"{r.paper_lag:.3f}", fmt(r.sigma_ss_sim), fmt(r.sigma_ss_exp)] for r in rows])


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ssmr_lab.paper.reliability",
                                 description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--calibrate", action="store_true",
                    help="print the experiment-profile calibration")
    ap.add_argument("--json", action="store_true", help="print both tables as one JSON object")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-terminal", action="store_true",
                    help="final alignment off (terminal_radius 0)")
    ap.add_argument("--faults",
                    help="comma-separated list of profiles; ';' separates rows (default: all)")
    a = ap.parse_args(argv)
    params = replace(NODE_PARAMS, terminal_radius=0.0) if a.no_terminal else NODE_PARAMS
    faults = tuple(a.faults.split(";")) if a.faults else FAULTS
    if a.json:
        print(json.dumps(to_json({"faults": fault_table(faults, params=params, seed=a.seed),
                                  "calibration": calibration()})))
    elif a.calibrate:
        print(_markdown_calibration(calibration()))
    else:
        print(_markdown_faults(fault_table(faults, params=params, seed=a.seed)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
