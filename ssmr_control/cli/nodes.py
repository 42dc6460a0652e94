"""``ssmr node NAME [--ros-args ...]`` and ``ssmr bringup --mission FILE``.

``node`` runs one of the ROS 2 nodes in this process with the ROS arguments passed through
unchanged (``ssmr node controller --ros-args -p law:=paper``). ``bringup`` runs the fake
robot and the controller as child processes over DDS and prints the metrics of
``ssmr sim mission``, computed from what travelled over DDS.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
from pathlib import Path
import sys
from typing import Any, Sequence

from ssmr_control.cli.common import (
    add_law_option,
    add_node_options,
    check_faults,
    namespace,
    node_params,
)
from ssmr_control.core.metrics import fmt

__all__ = ["register", "run_node", "NODES"]

#: Executables: name -> module with ``main(args)``.
NODES = {"controller": "ssmr_control.ros.controller", "fake_robot": "ssmr_control.ros.fake_robot"}


def run_node(name: str, argv: Sequence[str]) -> int:
    """Run node ``name`` with ``argv`` (``--ros-args ...``) handed to rclpy untouched."""
    if name in ("-h", "--help"):
        print(f"usage: ssmr node {{{','.join(NODES)}}} [--ros-args ...]")
        return 0
    if name not in NODES:
        print(f"ssmr: error: unknown node {name!r}; choose one of {', '.join(NODES)}",
              file=sys.stderr)
        return 2
    main = importlib.import_module(NODES[name]).main
    return int(main([f"ssmr-{name}", *argv]) or 0)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``node`` (for ``--help``; main.py routes it) and ``bringup``."""
    n = sub.add_parser("node", help="run a ROS 2 node: controller or fake_robot",
                       description="Run a node with ROS arguments passed through: "
                                   "ssmr node controller --ros-args -p law:=paper")
    n.add_argument("name", choices=sorted(NODES))
    n.add_argument("ros_args", nargs=argparse.REMAINDER, help="--ros-args ... (passed through)")
    n.set_defaults(func=lambda a: run_node(a.name, a.ros_args))

    b = sub.add_parser("bringup",
                       help="run fake robot + controller over DDS and report the mission metrics",
                       description="Run the fake robot and the controller as child processes "
                                   "over DDS (real time, or lock-step with --lockstep), print a "
                                   "line per way-point reached, and report the metrics of "
                                   "`ssmr sim mission` computed from what travelled over DDS.")
    b.add_argument("--mission", required=True, type=Path, help="mission YAML file")
    add_law_option(b, "posture law (default: robust)")
    b.add_argument("--start", nargs=3, type=float, metavar=("X", "Y", "THETA"),
                   help="fake robot start pose [m m rad] (default: the mission's start, else 0 0 "
                        "0)")
    b.add_argument("--timeout", type=float, default=180.0,
                   help="wall-time bound for the mission [s] (default 180)")
    b.add_argument("--plot", type=Path, metavar="FILE.png", help="write a figure of the run")
    b.add_argument("--json", action="store_true",
                   help="print one JSON object (keys of `ssmr sim mission --json`)")
    b.add_argument("--record", type=Path, metavar="DIR",
                   help="record the run into a rosbag2 (mcap) bag, with the fake robot's "
                        "ground_truth/pose")
    b.add_argument("--twist", action="store_true",
                   help="cmd_vel as geometry_msgs/Twist (default TwistStamped)")
    b.add_argument("--lockstep", action="store_true",
                   help="simulated time: the fake robot publishes /clock and steps as fast as the "
                        "controller answers")
    b.add_argument("--quantize", action="store_true",
                   help="fake robot emulates the OpenCR int32(x*100) dead band")
    b.add_argument("--goal-tolerance", type=float, help="override the mission's goal tolerance")
    b.add_argument("--faults", default="", metavar="NAME[,NAME...]",
                   help="fault profiles for the fake robot, comma-separated: "
                        + ", ".join(_fault_names()) + " (docs/reliability.md)")
    b.add_argument("--fault-seed", type=int, default=0,
                   help="seed of the random faults (default 0)")
    b.add_argument("--fault-file", type=Path, metavar="FILE.yaml",
                   help="YAML file of named fault profiles ('profiles: {name: {setting: value}}')")
    b.add_argument("--namespace", default="", metavar="NS",
                   help="run both nodes in this namespace (/tb3_0): topics /tb3_0/odom, "
                        "/tb3_0/cmd_vel, ...; in lock-step the clock is NS/clock, so several "
                        "robots run side by side")
    b.add_argument("--log-dir", type=Path,
                   help="keep the nodes' logs here (default: a temporary directory)")
    add_node_options(b, "the fake robot", "the controller")
    b.set_defaults(func=bringup)


def _fault_names() -> list[str]:
    from ssmr_control.sim.faults import PROFILES

    return [n for n in PROFILES if n != "none"]


def _summary(m: dict[str, Any], state: str, wall_s: float, status: dict[str, Any],
             mission_wall_s: float) -> str:
    completed = "  (completed)" if m["completed"] else ""
    lines = [
        f"mission {m['mission']} with law {m['law']} over DDS: {state}",
        f"  final Sigma         {fmt(status.get('sigma'))}   (to way-point "
        f"{status.get('index', 0) + 1}; controller: {status.get('reason', '-')})",
        f"  way-points reached  {m['reached']}/{m['total']}" + completed,
        f"  gamma_pos_max       {fmt(m['gamma_pos_max'])} m   (nearest path sample to each "
        "way-point)",
        f"  t_end               {m['t_end']:.2f} s   (controller time, start to end)",
        f"  wall time           {mission_wall_s:.2f} s for the mission (real-time factor "
        f"{m['t_end'] / mission_wall_s if mission_wall_s > 0 else float('nan'):.1f}), "
        f"{wall_s:.1f} s in all",
        f"  path length         {m['path_length']:.3f} m",
        f"  max wheel speed     {m['max_wheel_speed']:.4f} m/s",
        "  gamma_pos per way-point [m]: " + " ".join(fmt(g) for g in m["gamma_pos"]),
    ]
    return "\n".join(lines)


def bringup(args: argparse.Namespace) -> int:
    """``ssmr bringup``: see the module docstring. Exit 0 when the mission completed, else 1."""
    from ssmr_control.cli.main import CliError
    from ssmr_control.core.transforms import Pose

    mission = _checked_mission(args)
    start = mission.start_pose(Pose(*args.start) if args.start is not None else None)
    if args.record is not None and args.record.exists() and any(args.record.iterdir()):
        raise CliError(f"--record {args.record}: already exists; a bag is never overwritten")
    cparams, rparams = _bringup_params(args)
    check_faults(args.faults, args.fault_file)
    if not 0 <= args.fault_seed < 2 ** 31:
        raise CliError(f"--fault-seed must be in [0, 2^31), got {args.fault_seed}")
    ns = namespace(args)

    from ssmr_control.evaluation.report import run_metrics
    from ssmr_control.orchestration.bringup import BringupError, BringupOptions, run_bringup

    opts = BringupOptions(
        mission_file=args.mission, mission=mission, law=args.law, start=start,
        timeout=args.timeout,
        stamped=not args.twist, controller_params=cparams, robot_params=rparams,
        record=args.record,
        lockstep=args.lockstep, log_dir=args.log_dir, namespace=ns,
        faults=args.faults.strip(),
        fault_seed=args.fault_seed, fault_file=args.fault_file,
    )
    progress = (lambda s: print(s, file=sys.stderr)) if not args.json else None
    from ssmr_control.io.bag import BagError

    try:
        result = run_bringup(opts, progress)
    except (BringupError, BagError) as exc:   # a child died, a node was not discovered, the bag
        raise CliError(str(exc)) from None
    metrics = run_metrics(result.record, law=args.law, mission=mission.name,
                          waypoints=mission.waypoints, c=_half_track(cparams))
    if args.plot is not None:
        from ssmr_control.orchestration.figure import plot_run

        plot_run(args.plot, result.record, mission, law=args.law, start=start)
    _report(args, metrics, result)
    return 0 if metrics["completed"] else 1


def _checked_mission(args: argparse.Namespace) -> Any:
    """The mission of ``--mission``, with ``--timeout`` and ``--start`` checked."""
    from ssmr_control.cli.main import CliError
    from ssmr_control.io.mission import MissionError, load_mission

    try:
        mission = load_mission(args.mission)
    except MissionError as exc:
        raise CliError(str(exc)) from None
    if args.timeout <= 0 or not math.isfinite(args.timeout):
        raise CliError(f"--timeout must be > 0, got {args.timeout}")
    if args.start is not None and not all(math.isfinite(v) for v in args.start):
        raise CliError("--start must be three finite numbers")
    return mission


def _bringup_params(args: argparse.Namespace) -> tuple[list[str], list[str]]:
    """The controller's and the fake robot's parameters: ``-p``/``--robot-param`` and what
    ``--goal-tolerance``, ``--quantize`` and ``--plant`` add.
    """
    from ssmr_control.cli.main import CliError

    cparams, rparams = node_params(args)
    if args.goal_tolerance is not None:
        if not args.goal_tolerance > 0:
            raise CliError(f"--goal-tolerance must be > 0, got {args.goal_tolerance}")
        cparams.append(f"goal_tolerance:={float(args.goal_tolerance)!r}")
    if args.quantize:
        rparams.append("quantize:=true")
    if args.plant != "kinematic":
        rparams.append(f"plant:={args.plant}")
    return cparams, rparams


def _half_track(cparams: list[str]) -> float:
    """The controller's half track c: the last ``c:=`` given, else the default."""
    from ssmr_control.core.params import ControlParams

    c = ControlParams().c
    for p in cparams:
        if p.startswith("c:="):
            c = float(p.split(":=", 1)[1])
    return c


def _report(args: argparse.Namespace, metrics: dict[str, Any], result: Any) -> None:
    """The JSON object or the text summary on stdout; a mission that did not succeed also
    names the node logs on stderr.
    """
    if args.json:
        print(json.dumps(metrics))
    else:
        print(_summary(metrics, result.state, result.wall_s, result.record.last_status or {},
                       result.mission_wall_s))
        if args.plot is not None:
            print(f"  figure: {args.plot}")
        if args.record is not None:
            print(f"  bag: {args.record}")
    if result.state != "succeeded":
        print(f"ssmr bringup: mission ended as {result.state}; node logs in {result.log_dir}",
              file=sys.stderr)
