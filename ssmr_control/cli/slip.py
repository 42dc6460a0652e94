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
from typing import Any

from ssmr_control.cli.common import check_plant

__all__ = ["register"]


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

    q = _sim_group(sub).add_parser(
        "plant", help="the MuJoCo robot's own checks: servo response, top speed per battery "
        "voltage, wheels on the floor, time-step convergence, chi and x_ICR per surface",
        description="Measure the MuJoCo plant (default parameters) as docs/physics.md quotes it.")
    q.add_argument("--json", action="store_true", help="print one JSON object")
    q.set_defaults(func=cmd_plant)


def _defaults() -> Any:
    from ssmr_control.sim.mujoco_plant import MujocoParams

    return MujocoParams()


def cmd_slip(args: argparse.Namespace) -> int:
    from ssmr_control.cli.main import CliError
    from ssmr_control.sim.mujoco_plant import MujocoPlantError

    check_plant("mujoco", "ssmr sim slip")
    from ssmr_control.sim.slip import slip_report

    try:
        report = slip_report(args.com_offset_x, mu_lateral=args.mu_lateral,
                             mu_longitudinal=args.mu_longitudinal, torsional=args.torsional,
                             timestep=args.timestep, speeds=args.speeds,
                             curvatures=args.curvatures, progress=True)
    except MujocoPlantError as exc:
        raise CliError(str(exc)) from None
    if args.plot is not None:
        from ssmr_control.plotting import figure_slip

        report["plot"] = str(figure_slip(args.plot, report))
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


def cmd_plant(args: argparse.Namespace) -> int:
    """``ssmr sim plant``: the checks of :func:`ssmr_control.sim.slip.plant_report`."""
    check_plant("mujoco", "ssmr sim plant")
    from ssmr_control.sim.slip import plant_report

    r = plant_report(progress=not args.json)
    if args.json:
        print(json.dumps(r, allow_nan=False))
    else:
        print_plant_report(r)
    return 0


def print_plant_report(r: dict[str, Any]) -> None:
    """The tables of ``ssmr sim plant`` from :func:`~ssmr_control.sim.slip.plant_report`."""
    s = r["servo_step"]
    print(f"servo step to {s['goal_rate']:.3f} rad/s: wheel 63 % at "
          f"{s['wheel_t63'] * 1e3:.0f} ms, 95 % at {s['wheel_t95'] * 1e3:.0f} ms; body 63 % "
          f"at {s['body_t63'] * 1e3:.0f} ms; "
          f"settles at {s['settled_rate']:.4f} rad/s")
    print("battery [V]  supply [V]  no-load [rad/s]  wheel [rad/s]  speed [m/s]")
    for t in r["top_speed"]:
        print(f"  {t['battery_voltage']:9.1f}  {t['supply_voltage']:10.3f}  "
              f"{t['no_load_speed']:15.3f}  {t['wheel_rate']:13.3f}  {t['speed']:11.4f}")
    print("turn (v, w)        off the floor   yaw-rate CV")
    for c in r["contact"]:
        print(f"  ({c['v']:.4g}, {c['w']:.4g})   {c['off_floor']:12.4f}   {c['yaw_rate_cv']:.2e}")
    print("turn (v, w)        chi at " + ", ".join(f"{h * 1e3:g}" for h in
                                                    r["timestep"][0]["timesteps"]) + " ms")
    for row in r["timestep"]:
        print(f"  ({row['v']:.4g}, {row['w']:.4g})   "
              + ", ".join(f"{c:.4f}" for c in row["chi"]) + "   x_icr "
              + ", ".join(f"{x * 1e3:.2f}" for x in row["x_icr"]) + " mm")
    print("surface                           mu_lat  mu_long  chi (1+r^2(L/S)^2)  chi spin  "
          "x_icr spin [mm]  chi arc  x_icr arc [mm]")
    for row in r["surfaces"]:
        print(f"  {row['surface']:32s} {row['mu_lateral']:6.2f}  {row['mu_longitudinal']:7.2f}  "
              f"{row['coulomb_chi']:18.3f}  {row['chi_spin']:8.3f}  "
              f"{row['x_icr_spin'] * 1e3:15.1f}  {row['chi_arc']:7.3f}  "
              f"{row['x_icr_arc'] * 1e3:14.1f}")
    for row in r["chi_by_yaw_rate"]:
        print(f"COM {row['com_offset_x'] * 1e3:+.0f} mm, on the spot: "
              + ", ".join(f"chi {c:.3f} at {w:.3f}" for c, w in zip(row["chi"], row["w"])))
