"""``ssmr mission coverage FIELD.yaml --swath W --out MISSION.yaml``: plan the sweep of a field.

The field file (``config/fields/``, :mod:`ssmr_control.io.field`) becomes an ordinary mission
file (:mod:`ssmr_control.io.mission`) that every command and the nodes run unchanged
(:mod:`ssmr_control.coverage.plan` says how it is planned). The command also reports the
route's physical limit ``t*`` (its length over ``v_max`` plus ``c |dtheta| / v_max``,
:func:`~ssmr_control.evaluation.controllers.t_star`) and the controller's geofence for the
field; ``--params-out`` writes those parameters as a ``--params-file`` for the controller.

A field that cannot be covered (a self-intersecting boundary, a field narrower than the
swath, a keep-out that splits it) ends with ``ssmr: error: ...`` naming the file, the field
and why, exit status 2, and nothing written.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from ssmr_control.cli.common import positive
from ssmr_control.cli.main import CliError

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``mission`` (with ``mission coverage``)."""
    m = sub.add_parser("mission", help="make missions: the coverage sweep of a field",
                       description="Make way-point missions.")
    msub = m.add_subparsers(dest="mission_command", metavar="ACTION", required=True)
    c = msub.add_parser(
        "coverage", help="plan the sweep of a field at a swath width as a mission",
        description="Contours along the boundary and the keep-outs, parallel lanes, turns on "
                    "the spot: a mission that sweeps the field with a sensor of width W "
                    "(docs/coverage.md).")
    c.add_argument("field", type=Path, metavar="FIELD.yaml", help="field file (config/fields/)")
    c.add_argument("--swath", type=positive("--swath"), required=True, metavar="W",
                   help="sensor width across the robot [m]")
    c.add_argument("--out", type=Path, required=True, metavar="MISSION.yaml",
                   help="mission file to write")
    c.add_argument("--x-icr", type=float, default=None, metavar="M",
                   help="the controller's x_icr [m] (default 0, the controller's default, for "
                        "wheel odometry as turtlebot3_node's and the fake robots'; 0.045 for a "
                        "pose of eq. 2's reference point): the robot turns about the ICR point "
                        "this far ahead")
    c.add_argument("--tolerance", type=positive("--tolerance"), default=None, metavar="E",
                   help="pass-through tolerance epsilon (default 0.02)")
    c.add_argument("--goal-tolerance", type=positive("--goal-tolerance"), default=None,
                   metavar="E", help="goal tolerance at the last way-point (default 0.001)")
    c.add_argument("--heading", type=float, default=None, metavar="RAD",
                   help="lane direction [rad] (default: the field's, else along its longest "
                        "extent)")
    c.add_argument("--lane-overlap", type=float, default=None, metavar="F",
                   help="least overlap of neighbouring lanes, a fraction of the swath "
                        "(default 0.05)")
    c.add_argument("--reverse", action="store_true",
                   help="drive legs backwards where that needs less rotation (off by default: "
                        "unstable with wheel odometry and a mismatched x_icr, docs/coverage.md)")
    c.add_argument("--no-contours", action="store_true",
                   help="lanes only, no passes along the boundary and the keep-outs")
    c.add_argument("--geofence-margin", type=float, default=None, metavar="M",
                   help="with --params-out: also set geofence_margin [m] (default: the "
                        "controller's, 0.2)")
    c.add_argument("--params-out", type=Path, metavar="FILE.yaml",
                   help="write the controller's parameters for this mission (mission_file, "
                        "x_icr, geofence_*) as a ros__parameters file")
    c.add_argument("--plot", type=Path, metavar="FILE.png", help="draw the planned sweep")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(func=cmd_coverage)


def _settings(args: argparse.Namespace) -> Any:
    from ssmr_control.coverage.plan import PlanSettings

    kw: dict[str, Any] = {"reverse": bool(args.reverse), "contours": not args.no_contours}
    for opt, name in (("x_icr", "x_icr"), ("tolerance", "tolerance"),
                      ("goal_tolerance", "goal_tolerance"), ("heading", "heading"),
                      ("lane_overlap", "lane_overlap")):
        if getattr(args, opt) is not None:
            kw[name] = getattr(args, opt)
    return PlanSettings(**kw)


def cmd_coverage(args: argparse.Namespace) -> int:
    """Plan, then write the mission (and the parameters, the figure) once all is computed."""
    from ssmr_control.core.mission import MissionError
    from ssmr_control.core.params import ControlParams
    from ssmr_control.coverage.field import FieldError
    from ssmr_control.coverage.plan import plan_coverage
    from ssmr_control.evaluation.controllers import t_star
    from ssmr_control.io.export import ExportError, write_atomic
    from ssmr_control.io.field import controller_params_yaml, load_field
    from ssmr_control.io.mission import dump_mission, mission_from_text

    if args.geofence_margin is not None and not args.geofence_margin >= 0.0:
        raise CliError(f"--geofence-margin must be >= 0, got {args.geofence_margin}")
    try:
        fld = load_field(args.field)
        plan = plan_coverage(fld, args.swath, _settings(args))
        text = dump_mission(plan.mission)
        mission_from_text(text, str(args.out))   # what is written reads back as a mission
    except (FieldError, MissionError) as exc:
        raise CliError(str(exc)) from None
    p = ControlParams(x_icr=plan.settings.x_icr)
    limit = t_star(plan.mission.start_pose(), plan.ideal, p.c, p.v_max, p.x_icr)
    fence = plan.geofence(args.geofence_margin)
    params_text = (controller_params_yaml(plan, args.out.resolve()) if args.params_out
                   else None)
    try:
        if args.plot is not None:
            from ssmr_control import plotting

            plotting.figure_plan(args.plot, plan)
        write_atomic(args.out, text)
        if params_text is not None:
            write_atomic(args.params_out, params_text)
    except ExportError as exc:
        raise CliError(str(exc)) from None
    out = {**plan.summary(), "mission": str(args.out), "x_icr": plan.settings.x_icr,
           "t_star": limit, "v_max": p.v_max, "c": p.c, "geofence": fence}
    if args.json:
        print(json.dumps(out))
        return 0
    s = plan.summary()
    print(f"{args.out}: {s['waypoints']} way-points sweeping {fld.name} at swath "
          f"{args.swath:g} m ({s['contours']} contour(s), {s['lanes']} lane(s) at heading "
          f"{s['heading']:.4g} rad)")
    print(f"  route {s['route_length_m']:.2f} m (lanes {s['lane_length_m']:.2f}, contours "
          f"{s['contour_length_m']:.2f}, transit {s['transit_length_m']:.2f}), rotation "
          f"{s['rotation_rad']:.2f} rad; ideal sweep {100 * s['planned_coverage']:.2f} % of "
          f"{s['area_m2']:.2f} m²")
    print(f"  physical limit t* = {limit:.1f} s (v_max {p.v_max:g} m/s, c {p.c:g} m, x_icr "
          f"{p.x_icr:g} m); tolerance {s['tolerance']:g}, goal tolerance "
          f"{s['goal_tolerance']:g}")
    flags = " ".join(f"--controller-param {k}:={'true' if v is True else repr(float(v))}"
                     for k, v in fence.items())
    print(f"  geofence: {flags}")
    if params_text is not None:
        print(f"  controller parameters: {args.params_out}")
    if args.plot is not None:
        print(f"  figure: {args.plot}")
    return 0
