"""``ssmr sim slip``: the emergent chi and x_ICR of the MuJoCo robot in steady turns.

    ssmr sim slip [--com-offset-x M] [--mu-lateral MU] [--mu-longitudinal MU]
                  [--torsional M] [--timestep S] [--speeds V ...] [--curvatures K ...]
                  [--plot FILE.png] [--json]

Each command ``(v, w = v k)`` is held until the turn is steady (2 s) and averaged over 1 s;
turns on the spot (v = 0) are added. The sweep runs for the centre-of-mass offset given and
for its mirror image (``-com_offset_x``), which flips the sign of x_ICR. chi is defined by
``w = (v_R - v_L) / (chi S)`` from the wheel joints, x_ICR by eq. 2's ``v_y = -x_ICR w`` of
the reference point (``base_footprint``). See ``docs/physics.md``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any, Sequence

__all__ = ["register", "slip_figure", "slip_report"]


def _sim_group(sub: argparse._SubParsersAction) -> argparse._SubParsersAction:
    """The sub-command action of ``ssmr sim`` (registered by :mod:`.sim` before this module)."""
    sim = sub.choices["sim"]
    for action in sim._actions:   # noqa: SLF001 - argparse keeps sub-parsers only here
        if isinstance(action, argparse._SubParsersAction):
            return action
    raise RuntimeError("ssmr sim has no sub-commands to add 'slip' to")


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``ssmr sim slip`` to the ``sim`` group."""
    from ssmr_control.sim.slip import SWEEP_CURVATURES, SWEEP_SPEEDS

    p = _sim_group(sub).add_parser(
        "slip", help="emergent chi and x_ICR of the MuJoCo robot in steady turns",
        description=__doc__.splitlines()[0])
    d = _defaults()
    p.add_argument("--com-offset-x", type=float, default=d.com_offset_x, metavar="M",
                   help=f"centre of mass ahead of base_footprint [m] (default {d.com_offset_x:g})")
    p.add_argument("--mu-lateral", type=float, default=d.mu_lateral, metavar="MU",
                   help=f"friction across the wheels (default {d.mu_lateral:g})")
    p.add_argument("--mu-longitudinal", type=float, default=d.mu_longitudinal, metavar="MU",
                   help=f"friction along the wheels (default {d.mu_longitudinal:g})")
    p.add_argument("--torsional", type=float, default=d.torsional, metavar="M",
                   help=f"torsional friction per contact [m] (default {d.torsional:g})")
    p.add_argument("--timestep", type=float, default=d.timestep, metavar="S",
                   help=f"physics step [s] (default {d.timestep:g})")
    speeds = " ".join(f"{v:g}" for v in SWEEP_SPEEDS)
    curvatures = " ".join(f"{k:g}" for k in SWEEP_CURVATURES)
    p.add_argument("--speeds", type=float, nargs="+", default=list(SWEEP_SPEEDS), metavar="V",
                   help=f"body speeds [m/s] (default {speeds})")
    p.add_argument("--curvatures", type=float, nargs="+", default=list(SWEEP_CURVATURES),
                   metavar="K", help=f"path curvatures w/v [1/m] (default {curvatures})")
    p.add_argument("--plot", type=Path, metavar="FILE.png", help="write the figure")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_slip)


def _defaults() -> Any:
    from ssmr_control.sim.mujoco_plant import MujocoParams

    return MujocoParams()


def slip_report(com_offset_x: float, *, mu_lateral: float, mu_longitudinal: float,
                torsional: float, timestep: float, speeds: Sequence[float],
                curvatures: Sequence[float], progress: bool = False) -> dict[str, Any]:
    """Both sweeps (``com_offset_x`` and its mirror) as the JSON of ``ssmr sim slip``."""
    from ssmr_control.sim.mujoco_plant import MujocoParams
    from ssmr_control.sim.slip import slip_sweep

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
                   "wheelbase": 0.11, "track": 0.287, "wheel_radius": 0.033},
        "sweeps": [{"com_offset_x": com, "turns": turns} for com, turns in sweeps.items()],
    }
    for s in out["sweeps"]:
        chis = [t["chi"] for t in s["turns"] if t["chi"] is not None]
        xs = [t["x_icr"] for t in s["turns"] if t["x_icr"] is not None]
        s["chi_range"] = [min(chis), max(chis)] if chis else None
        s["x_icr_range"] = [min(xs), max(xs)] if xs else None
    return out


def slip_figure(report: dict[str, Any], path: Path) -> Path:
    """Chi and x_ICR against commanded curvature, one line per speed, both COM offsets."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_chi, ax_x) = plt.subplots(1, 2, figsize=(10.5, 4.0))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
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
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def cmd_slip(args: argparse.Namespace) -> int:
    from ssmr_control.cli.main import CliError

    try:
        import mujoco  # noqa: F401
    except ImportError:
        raise CliError("ssmr sim slip needs MuJoCo: pip install mujoco") from None
    from ssmr_control.sim.mujoco_plant import MujocoPlantError

    try:
        report = slip_report(args.com_offset_x, mu_lateral=args.mu_lateral,
                             mu_longitudinal=args.mu_longitudinal, torsional=args.torsional,
                             timestep=args.timestep, speeds=args.speeds,
                             curvatures=args.curvatures, progress=True)
    except MujocoPlantError as exc:
        raise CliError(str(exc)) from None
    if args.plot is not None:
        report["plot"] = str(slip_figure(report, args.plot))
    if args.json:
        print(json.dumps(report, allow_nan=False))
        return 0
    for s in report["sweeps"]:
        print(f"com_offset_x = {s['com_offset_x']:+.4f} m")
        print("   v [m/s]  w [rad/s]   chi    x_ICR [mm]   w_true [rad/s]")
        for t in s["turns"]:
            chi = t["chi"] if t["chi"] is not None else math.nan
            x = 1e3 * t["x_icr"] if t["x_icr"] is not None else math.nan
            print(f"   {t['v_cmd']:6.3f}  {t['w_cmd']:8.3f}  {chi:6.3f}  {x:9.1f}   {t['w']:8.3f}")
    if args.plot is not None:
        print(f"figure: {report['plot']}")
    return 0
