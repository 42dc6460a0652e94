"""Steady-turn characterisation of the MuJoCo robot: the emergent chi and x_ICR.

A constant command ``(v, w)`` is held until the robot turns steadily; then, from the wheel
joints and the true body velocity:

- **chi**, the effective track factor, defined by ``w = (v_R - v_L) / (chi S)`` with the
  measured wheel speeds ``v_L, v_R`` (joint rate x radius) and ``S = 2 c = 0.287 m``;
- **x_ICR** with eq. 2's sign: the body-frame lateral velocity of the reference point is
  ``v_y = -x_ICR w``.

x_ICR is measured from the pose source's reference point; here that is the ground truth at
``base_footprint``, the geometric centre of the wheel contacts.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
import math
from typing import Any, Iterable, Sequence

from ssmr_control.core.metrics import finite_or_none
from ssmr_control.core.model import WHEEL_RADIUS, WHEELBASE
from ssmr_control.sim.mujoco_plant import TRACK, MujocoParams, MujocoPlant

__all__ = ["SteadyTurn", "steady_turn", "slip_sweep", "slip_report", "SWEEP_SPEEDS",
           "SWEEP_CURVATURES"]

#: Default sweep: body speeds [m/s] and path curvatures w / v [1/m].
SWEEP_SPEEDS = (0.03, 0.06, 0.1)
SWEEP_CURVATURES = (0.5, 1.0, 2.0, 4.0, 8.0)


@dataclass(frozen=True)
class SteadyTurn:
    """One steady turn.

    Attributes:
        v_cmd, w_cmd: the command [m/s, rad/s].
        v, v_y, w: true body velocity of the reference point, body frame [m/s, m/s, rad/s].
        v_left, v_right: measured wheel speeds [m/s].
        chi: effective track factor, ``(v_R - v_L) / (w S)`` [-] (NaN when not turning).
        x_icr: ICR offset, ``-v_y / w`` [m] (NaN when not turning).
        curvature: ``w / v`` of the true motion [1/m] (inf on the spot).
        com_offset_x, mu_lateral, mu_longitudinal: the model parameters.
    """

    v_cmd: float
    w_cmd: float
    v: float
    v_y: float
    w: float
    v_left: float
    v_right: float
    chi: float
    x_icr: float
    curvature: float
    com_offset_x: float
    mu_lateral: float
    mu_longitudinal: float

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly (NaN and inf become ``None``)."""
        return {k: finite_or_none(x) if isinstance(x, float) else x
                for k, x in asdict(self).items()}


def steady_turn(
    v: float,
    w: float,
    *,
    params: MujocoParams = MujocoParams(),
    settle: float = 2.0,
    window: float = 1.0,
    plant: MujocoPlant | None = None,
) -> SteadyTurn:
    """Hold ``(v [m/s], w [rad/s])`` for ``settle`` [s], then average over ``window`` [s].

    ``plant`` lets a sweep reuse one compiled model (it is reset first; its stages are used).
    """
    if settle < 0.0 or window <= 0.0:
        raise ValueError(f"settle must be >= 0 and window > 0, got {settle}, {window}")
    p = plant if plant is not None else MujocoPlant(params, cmd_timeout=0.0)
    p.reset()
    t0 = p.t
    p.command(v, w, t0)
    p.advance(t0 + settle)
    n = max(1, int(round(window / 0.01)))
    acc = [0.0] * 5
    for k in range(1, n + 1):
        p.advance(t0 + settle + k * window / n)
        bx, by, bw = p.body_velocity()
        vl, vr = p.wheel_speeds()
        for i, x in enumerate((bx, by, bw, vl, vr)):
            acc[i] += x / n
    bx, by, bw, vl, vr = acc
    turning = abs(bw) > 1e-4
    chi = (vr - vl) / (bw * TRACK) if turning else math.nan
    x_icr = -by / bw if turning else math.nan
    curvature = bw / bx if abs(bx) > 1e-6 else (math.inf if turning else math.nan)
    pp = p.params
    return SteadyTurn(v_cmd=float(v), w_cmd=float(w), v=bx, v_y=by, w=bw, v_left=vl, v_right=vr,
                      chi=chi, x_icr=x_icr, curvature=curvature, com_offset_x=pp.com_offset_x,
                      mu_lateral=pp.mu_lateral, mu_longitudinal=pp.mu_longitudinal)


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
