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

from ssmr_control.cli.common import check_plant, command_group

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``ssmr sim slip`` to the ``sim`` group."""
    from ssmr_lab.slip import SWEEP_CURVATURES, SWEEP_SPEEDS

    p = command_group(sub, "sim").add_parser(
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


def cmd_slip(args: argparse.Namespace) -> int:
    from ssmr_control.cli.main import CliError
    from ssmr_control.sim.mujoco_plant import MujocoPlantError

    check_plant("mujoco", "ssmr sim slip")
    from ssmr_lab.slip import slip_report

    try:
        report = slip_report(args.com_offset_x, mu_lateral=args.mu_lateral,
                             mu_longitudinal=args.mu_longitudinal, torsional=args.torsional,
                             timestep=args.timestep, speeds=args.speeds,
                             curvatures=args.curvatures, progress=True)
    except MujocoPlantError as exc:
        raise CliError(str(exc)) from None
    if args.plot is not None:
        from ssmr_lab.slip import figure_slip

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
