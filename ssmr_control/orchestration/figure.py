"""The ``ssmr bringup --plot`` figure: the DDS run against the nodes' loop without DDS."""

from __future__ import annotations

from pathlib import Path

from ssmr_control.control.closedloop import node_configs, run_configs
from ssmr_control.control.config import law_defaults
from ssmr_control.core.transforms import Pose
from ssmr_control.evaluation.report import RunRecord, run_series
from ssmr_control.io.mission import Mission

__all__ = ["plot_run"]


def plot_run(path: str | Path, rec: RunRecord, mission: Mission, *, law: str, start: Pose,
             control_dt: float = 0.05) -> Path:
    """XY, X/Y/theta, Sigma and commands of the DDS run, with the simulation dashed.

    The reference is the nodes' own loop without DDS (:mod:`ssmr_control.control.closedloop`)
    with the same law, start and way-points and the nodes' default parameters (and those the
    law needs, :func:`~ssmr_control.control.config.law_defaults`, as ``ssmr bringup`` passes
    them): what the run would be without transport.
    """
    from ssmr_control.plotting import figure_run

    s = run_series(rec, mission.waypoints)
    law_ctl, law_robot = law_defaults(law)
    ctl, robot = node_configs({"law": law, "control_rate": 1.0 / control_dt, **law_ctl},
                              {"initial_pose": list(start), "lockstep_dt": control_dt,
                               **law_robot})
    params = ctl.control
    t_max = max(60.0, float(s.t[-1]) + 5.0) if s.t.size else 60.0
    ref = run_configs(ctl, robot, mission, t_max=t_max).true
    reference = {"t": ref.t, "x": ref.x, "y": ref.y, "theta": ref.theta, "sigma": ref.sigma,
                 "v": ref.v, "w": ref.w}
    return figure_run(
        path, s.t, s.x, s.y, s.theta, waypoints=mission.waypoints, v=s.v, w=s.w, sigma=s.sigma,
        reference=reference, title=f"{mission.name}, law {law}: fake robot + controller over DDS",
        labels=("DDS run", "simulation, no DDS"), tolerance=mission.tolerance,
        v_max=params.v_max, w_max=params.w_max,
    )
