"""The slip sweep of ``ssmr sim slip``: the MuJoCo robot's emergent chi and x_ICR over many
steady turns (:func:`ssmr_control.sim.slip.steady_turn` each), for a centre-of-mass offset and
its mirror image; and its figure (:func:`figure_slip`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from ssmr_control.core.model import WHEEL_RADIUS, WHEELBASE
from ssmr_control.sim.mujoco_plant import TRACK, MujocoParams, MujocoPlant
from ssmr_control.sim.slip import SteadyTurn, steady_turn

__all__ = ["slip_sweep", "slip_report", "figure_slip", "SWEEP_SPEEDS", "SWEEP_CURVATURES"]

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


def figure_slip(path: str | Path, report: Mapping[str, Any]) -> Path:
    """``ssmr sim slip``: chi and x_ICR against the commanded curvature, one line per speed,
    for both centre-of-mass offsets (``report`` is that command's JSON), in the style of
    :mod:`ssmr_control.plotting`.
    """
    import matplotlib

    from ssmr_control.plotting import save, subplots

    fig, (ax_chi, ax_x) = subplots(1, 2, figsize=(10.5, 4.0))
    colors = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    for si, sweep in enumerate(report["sweeps"]):
        com = sweep["com_offset_x"]
        style = "-" if si == 0 else "--"
        turns = sweep["turns"]
        speeds = sorted({t["v_cmd"] for t in turns if t["v_cmd"] > 0})
        for ci, v in enumerate(speeds):
            rows = sorted((t["w_cmd"] / t["v_cmd"], t["chi"], t["x_icr"]) for t in turns
                          if t["v_cmd"] == v and t["chi"] is not None)
            k = [r[0] for r in rows]
            label = f"v = {v:g} m/s" if si == 0 else None
            if si == 0:
                ax_chi.plot(k, [r[1] for r in rows], style, marker="o", color=colors[ci],
                            label=label)
            ax_x.plot(k, [1e3 * r[2] for r in rows], style, marker="o", color=colors[ci],
                      label=label)
        spins = [t for t in turns if t["v_cmd"] == 0 and t["chi"] is not None]
        for t in spins:
            if si == 0:
                ax_chi.axhline(t["chi"], color="grey", lw=0.8, ls=":")
                ax_chi.annotate(f"on the spot, w = {t['w_cmd']:g} rad/s", (0.98, t["chi"]),
                                xycoords=("axes fraction", "data"), fontsize=7, color="grey",
                                va="bottom", ha="right")
        ax_x.annotate(f"COM {1e3 * com:+.0f} mm" + (" (dashed)" if si else " (solid)"),
                      (0.98, 0.56 if si == 0 else 0.40), xycoords="axes fraction", fontsize=8,
                      ha="right", va="center")
    ks = sorted({t["w_cmd"] / t["v_cmd"] for s in report["sweeps"] for t in s["turns"]
                 if t["v_cmd"] > 0})
    for ax in (ax_chi, ax_x):
        ax.set_xscale("log")
        ax.set_xticks(ks, [f"{k:g}" for k in ks])
        ax.minorticks_off()
        ax.set_xlabel("commanded curvature w/v [1/m]")
        ax.grid(True, which="both", alpha=0.3)
    ax_chi.set_ylabel("chi = (v_R - v_L) / (w S) [-]")
    ax_chi.set_title("effective track factor (emergent)")
    ax_x.set_ylabel("x_ICR = -v_y / w [mm]")
    ax_x.set_title("ICR offset from base_footprint (emergent)")
    ax_x.axhline(0.0, color="k", lw=0.6)
    ax_chi.legend(fontsize=8, loc="lower left")
    p = report["params"]
    fig.suptitle(f"MuJoCo TurtleBot3-SSMR: mu_lat {p['mu_lateral']:g}, mu_long "
                 f"{p['mu_longitudinal']:g}, torsional {p['torsional']:g} m, "
                 f"L/S = {p['wheelbase']:g}/{p['track']:g}", fontsize=10)
    return save(fig, path, tight_layout=True, dpi=110)
