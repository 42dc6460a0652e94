"""``ssmr sim robot``: the paper missions on the MuJoCo robot, calibrated and not.

    ssmr sim robot --chi CHI [--missions FILE ...] [--t-max S] [--json]

``--chi`` is what ``ssmr identify`` reported for the robot (``ssmr calibrate --spawn-fake-robot
--plant mujoco --lockstep`` drives the excitation). Prints a Markdown table (or JSON) of
completion, t_end, the final Sigma in the odometry frame, the odometry's drift from the ground
truth and hunting near the goal, for the calibrated parameters and the defaults.
"""

from __future__ import annotations

import argparse
import json
import sys

from ssmr_control.cli.common import check_plant, command_group

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``ssmr sim robot`` to the ``sim`` group."""
    p = command_group(sub, "sim").add_parser(
        "robot", help="the paper missions on the MuJoCo robot, calibrated and not",
        description=__doc__.splitlines()[0])
    p.add_argument("--chi", type=float, required=True, help="chi from `ssmr identify`")
    p.add_argument("--missions", nargs="+", default=None,
                   help="mission files (default: the three paper missions)")
    p.add_argument("--t-max", type=float, default=400.0, help="simulated time limit [s]")
    p.add_argument("--json", action="store_true", help="one JSON list of runs")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from ssmr_control.cli.main import CliError
    from ssmr_control.io.mission import MissionError, load_mission
    from ssmr_control.io.resources import missions_dir
    from ssmr_lab.paper.robot import markdown, study

    files = args.missions or [str(missions_dir() / f"paper_case{i}.yaml") for i in (1, 2, 3)]
    try:
        missions = [load_mission(f) for f in files]
    except MissionError as exc:
        raise CliError(str(exc)) from None
    if not 0.2 <= args.chi <= 10.0:
        raise CliError(f"--chi {args.chi} is outside [0.2, 10]")
    check_plant("mujoco", "ssmr sim robot")
    print(f"running {len(missions)} missions x 3 settings on the MuJoCo robot ...",
          file=sys.stderr)
    runs = study(missions, args.chi, t_max=args.t_max)
    if args.json:
        print(json.dumps([r.as_dict() for r in runs], indent=2))
    else:
        print(markdown(runs), end="")
    return 0
