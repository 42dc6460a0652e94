"""``ssmr sim plant``: the MuJoCo robot's own checks (servo response, top speed per battery
voltage, wheels on the floor, time-step convergence, chi and x_ICR per surface).

    ssmr sim plant [--json]

The numbers ``docs/physics.md`` quotes, from :func:`ssmr_control.sim.slip.plant_report`.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from ssmr_control.cli.common import check_plant, command_group

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``ssmr sim plant`` to the ``sim`` group."""
    q = command_group(sub, "sim").add_parser(
        "plant", help="the MuJoCo robot's own checks: servo response, top speed per battery "
        "voltage, wheels on the floor, time-step convergence, chi and x_ICR per surface",
        description="Measure the MuJoCo plant (default parameters) as docs/physics.md quotes it.")
    q.add_argument("--json", action="store_true", help="print one JSON object")
    q.set_defaults(func=cmd_plant)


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
