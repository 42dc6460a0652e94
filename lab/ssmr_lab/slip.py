"""The slip sweep of ``ssmr sim slip``: the MuJoCo robot's emergent chi and x_ICR over many
steady turns (:func:`ssmr_control.sim.slip.steady_turn` each), for a centre-of-mass offset and
its mirror image.
"""

from __future__ import annotations

from typing import Any, Iterable, Sequence

from ssmr_control.core.model import WHEEL_RADIUS, WHEELBASE
from ssmr_control.sim.mujoco_plant import TRACK, MujocoParams, MujocoPlant
from ssmr_control.sim.slip import SteadyTurn, steady_turn

__all__ = ["slip_sweep", "slip_report", "SWEEP_SPEEDS", "SWEEP_CURVATURES"]

#: Default sweep: body speeds [m/s] and path curvatures w / v [1/m].
SWEEP_SPEEDS = (0.03, 0.06, 0.1)
SWEEP_CURVATURES = (0.5, 1.0, 2.0, 4.0, 8.0)


def slip_sweep(
    params: MujocoParams = MujocoParams(),
    *,
    speeds: Sequence[float] = SWEEP_SPEEDS,
    curvatures: Sequence[float] = SWEEP_CURVATURES,
    spin_rates: Iterable[float] = (0.5, 1.0),
    wheel_limit: float = 0.2,
    settle: float = 2.0,
    window: float = 1.0,
    progress: bool = False,
) -> list[SteadyTurn]:
    """Steady turns over commanded curvature ``w/v`` and speed, plus turns on the spot.

    Commands whose geometric wheel speeds ``|v +- c w|`` exceed ``wheel_limit`` [m/s] are
    skipped (the servos would saturate and the turn would not be the one commanded).
    """
    c = 0.5 * TRACK
    cmds = [(v, v * k) for v in speeds for k in curvatures
            if abs(v) + c * abs(v * k) <= wheel_limit]
    cmds += [(0.0, w) for w in spin_rates if c * abs(w) <= wheel_limit]
    plant = MujocoPlant(params, cmd_timeout=0.0)
    it: Iterable[tuple[float, float]] = cmds
    if progress:
        from tqdm import tqdm

        it = tqdm(cmds, desc="steady turns", unit="turn", leave=False)
    return [steady_turn(v, w, settle=settle, window=window, plant=plant) for v, w in it]


def slip_report(com_offset_x: float, *, mu_lateral: float, mu_longitudinal: float,
                torsional: float, timestep: float, speeds: Sequence[float],
                curvatures: Sequence[float], progress: bool = False) -> dict[str, Any]:
    """Both sweeps (``com_offset_x`` and its mirror) as the JSON of ``ssmr sim slip``, with
    the ranges of chi and x_ICR over each sweep's turns.
    """
    sweeps = {}
    for com in (com_offset_x, -com_offset_x) if com_offset_x else (0.0,):
        params = MujocoParams(com_offset_x=com, mu_lateral=mu_lateral,
                              mu_longitudinal=mu_longitudinal, torsional=torsional,
                              timestep=timestep)
        sweeps[com] = [t.as_dict() for t in slip_sweep(params, speeds=speeds,
                                                       curvatures=curvatures, progress=progress)]
    out: dict[str, Any] = {
        "params": {"mu_lateral": mu_lateral, "mu_longitudinal": mu_longitudinal,
                   "torsional": torsional, "timestep": timestep,
                   "wheelbase": WHEELBASE, "track": TRACK,
                   "wheel_radius": WHEEL_RADIUS},
        "sweeps": [{"com_offset_x": com, "turns": turns} for com, turns in sweeps.items()],
    }
    for s in out["sweeps"]:
        chis = [t["chi"] for t in s["turns"] if t["chi"] is not None]
        xs = [t["x_icr"] for t in s["turns"] if t["x_icr"] is not None]
        s["chi_range"] = [min(chis), max(chis)] if chis else None
        s["x_icr_range"] = [min(xs), max(xs)] if xs else None
    return out
