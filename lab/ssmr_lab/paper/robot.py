"""The paper missions on the MuJoCo robot: calibrated, with the node's defaults, and with the
paper's x_ICR.

Each mission runs through the nodes' own loop (:mod:`ssmr_control.control.closedloop`:
the controller's :class:`~ssmr_control.control.step.ControllerCore` against the fake
robot's MuJoCo plant, its turtlebot3-style odometry and the OpenCR bridge's truncation),
deterministic and faster than DDS in lock-step, which runs the same code (tested).

- **calibrated**: ``chi`` from ``ssmr identify`` and ``x_icr = 0`` (the odometry point moves
  like a unicycle, ``docs/method.md`` §8);
- **defaults**: the controller's defaults, ``chi = 1`` and ``x_icr = 0``;
- **paper x_icr**: ``chi = 1`` and the paper's ``x_icr = 0.045`` (a value for a pose of the
  reference point, not for this odometry).

The node's progress check is off here: each run shows how far the law gets in ``t_max``.

Per run: completion, ``t_end``, the final Σ in the odometry frame (what the controller
sees, the mission's tolerance applies to it), the drift of odometry from the ground truth
(at the end and its maximum), and hunting: the number of sign changes of the commanded yaw
rate within 0.1 m of the goal.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
import math
from typing import Any, Sequence

import numpy as np

from ssmr_control.control.closedloop import LoopResult, node_configs, run_configs
from ssmr_control.core.mission import Mission
from ssmr_control.core.params import NODE_X_ICR, ControlParams

#: The paper's x_ICR (Table 1) [m].
PAPER_X_ICR = ControlParams().x_icr

__all__ = ["RobotRun", "run_on_mujoco", "hunting", "study", "markdown"]

#: Hunting counts yaw-rate sign changes inside this distance to the goal [m].
HUNT_RADIUS = 0.1
#: Yaw rates below this do not count as a sign (numerical zero) [rad/s].
HUNT_EPS = 1e-6


@dataclass(frozen=True)
class RobotRun:
    """One mission on the MuJoCo robot."""

    mission: str
    setting: str
    chi: float
    x_icr: float
    completed: bool
    t_end: float
    sigma_final: float
    tolerance: float
    drift_end: float
    drift_max: float
    hunting: int

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def hunting(x: np.ndarray, y: np.ndarray, w: np.ndarray, goal: tuple[float, float],
            radius: float = HUNT_RADIUS) -> int:
    """Sign changes of ``w`` [rad/s] while ``(x, y)`` [m] is within ``radius`` of ``goal``."""
    near = np.hypot(np.asarray(x) - goal[0], np.asarray(y) - goal[1]) <= radius
    s = np.sign(np.where(np.abs(w) > HUNT_EPS, w, 0.0))[near]
    s = s[s != 0]
    return int(np.count_nonzero(s[1:] != s[:-1]))


def run_on_mujoco(mission: Mission, *, chi: float, x_icr: float, setting: str,
                  t_max: float = 400.0, robot: dict[str, Any] | None = None) -> RobotRun:
    """Run ``mission`` with the robust law on the MuJoCo plant through the bridge's truncation."""
    ctl, rcfg = node_configs({"law": "robust", "chi": chi, "x_icr": x_icr,
                              "progress_timeout": 0.0},
                             {"plant": "mujoco", "quantize": True,
                              "initial_pose": list(mission.start_pose()), **(robot or {})})
    res: LoopResult = run_configs(ctl, rcfg, mission, t_max=t_max)
    tr = res.true
    odo_x, odo_y = res.seen_x, res.seen_y
    ok = np.isfinite(odo_x)
    drift = np.hypot(odo_x[ok] - tr.x[ok], odo_y[ok] - tr.y[ok])
    goal = mission.waypoints[-1]
    return RobotRun(
        mission=mission.name, setting=setting, chi=chi, x_icr=x_icr,
        completed=tr.completed, t_end=float(tr.t[-1]), sigma_final=float(tr.sigma[-1]),
        tolerance=mission.goal_tolerance, drift_end=float(drift[-1]) if drift.size else math.nan,
        drift_max=float(drift.max()) if drift.size else math.nan,
        hunting=hunting(odo_x, odo_y, tr.w, (goal.x, goal.y)),
    )


def study(missions: Sequence[Mission], chi: float, *, t_max: float = 400.0) -> list[RobotRun]:
    """Every mission, calibrated (``chi``, ``x_icr = 0``), with the controller's defaults
    (``chi`` 1, ``x_icr`` 0) and with the paper's ``x_icr``.
    """
    out = []
    for m in missions:
        out.append(run_on_mujoco(m, chi=chi, x_icr=0.0, setting="calibrated", t_max=t_max))
        out.append(run_on_mujoco(m, chi=1.0, x_icr=NODE_X_ICR, setting="defaults", t_max=t_max))
        out.append(run_on_mujoco(m, chi=1.0, x_icr=PAPER_X_ICR, setting="paper x_icr",
                                 t_max=t_max))
    return out


def markdown(runs: Sequence[RobotRun]) -> str:
    """A table of the runs for ``docs/physics.md``."""
    rows = ["| mission | parameters | completed | t_end [s] | final Σ (odom) | tolerance "
            "| drift at end [mm] | max drift [mm] | hunting |",
            "|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        rows.append(
            f"| {r.mission} | {r.setting} (χ {r.chi:.3f}, x_ICR {r.x_icr:g}) | "
            f"{'yes' if r.completed else 'no'} | {r.t_end:.1f} | {r.sigma_final:.2e} | "
            f"{r.tolerance:g} | {1e3 * r.drift_end:.1f} | {1e3 * r.drift_max:.1f} | {r.hunting} |")
    return "\n".join(rows) + "\n"
