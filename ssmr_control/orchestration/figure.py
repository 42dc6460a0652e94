"""The ``ssmr bringup --plot`` figure: the DDS run against the core simulation of its mission."""

from __future__ import annotations

from pathlib import Path

from ssmr_control.core.laws import make_law
from ssmr_control.core.sim import simulate
from ssmr_control.core.transforms import Pose
from ssmr_control.evaluation.report import RunRecord, run_series
from ssmr_control.io.mission import Mission

__all__ = ["plot_run"]


def plot_run(path: str | Path, rec: RunRecord, mission: Mission, *, law: str, start: Pose,
             control_dt: float = 0.05) -> Path:
    """XY, X/Y/theta, Sigma and commands of the DDS run, with the simulation dashed.

    The reference is :func:`~ssmr_control.core.sim.simulate` with the same law, start and
    way-points, the command held for ``control_dt`` [s] (20 Hz, as the controller).
    """
    from ssmr_control.plotting import figure_run

    s = run_series(rec, mission.waypoints)
    params = make_law(law).params
    ref = simulate(make_law(law), start, mission.waypoints, tolerance=mission.tolerance,
                   goal_tolerance=mission.goal_tolerance, dt=1e-3, control_dt=control_dt,
                   t_max=max(60.0, float(s.t[-1]) + 5.0) if s.t.size else 60.0)
    reference = {"t": ref.t, "x": ref.x, "y": ref.y, "theta": ref.theta, "sigma": ref.sigma,
                 "v": ref.v, "w": ref.w}
    return figure_run(
        path, s.t, s.x, s.y, s.theta, waypoints=mission.waypoints, v=s.v, w=s.w, sigma=s.sigma,
        reference=reference, title=f"{mission.name}, law {law}: fake robot + controller over DDS",
        labels=("DDS run", "core simulation"), tolerance=mission.tolerance,
        v_max=params.v_max, w_max=params.w_max,
    )
