"""``ssmr calibrate`` (drive an excitation, record a bag) and ``ssmr identify BAG`` (chi, x_ICR).

``calibrate`` drives whatever answers on ``cmd_vel`` with the scripted excitation of
:mod:`ssmr_control.control.excitation` and records ``joint_states``, ``imu``, ``odom``,
``cmd_vel`` and the ground truth (:mod:`ssmr_control.ros.calibrator`). With
``--spawn-fake-robot`` it starts the fake robot itself, as a child process.

``identify`` reads such a bag and estimates the track multiplier chi (wheel speeds of
``joint_states`` against the ``imu`` yaw rate) and, with ``--ground-truth``, the ICR offset
x_ICR (:mod:`ssmr_control.evaluation.identify`).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import signal
import sys
import tempfile
from typing import Any, Callable

from ssmr_control.cli.common import add_node_options, namespace, node_params
from ssmr_control.core.model import HALF_TRACK
from ssmr_control.evaluation.identify import (
    DEFAULT_WHEEL_RADIUS,
    DEFAULT_WHEEL_SEPARATION,
    POSE_SOURCES,
    Identification,
    IdentifyError,
    identified_params_yaml,
)

__all__ = ["register"]


# -- identify -----------------------------------------------------------------------------


def _summary(result: Identification, bag: Path) -> str:
    lo, hi = result.chi_ci95
    f = result.chi_fit
    lines = [
        f"identify {bag}: {result.duration:.1f} s of data",
        (
            f"  chi    {result.chi:.4f}   95 % [{lo:.4f}, {hi:.4f}]   ({f.n} samples, "
            f"{f.n_eff:.1f} effective; yaw-rate residual rms {f.residual_rms:.3g} rad/s)"
        ),
    ]
    if result.x_icr is not None and result.x_icr_ci95 is not None and result.x_icr_fit is not None:
        g = result.x_icr_fit
        lines.append(
            f"  x_icr  {result.x_icr * 1000:.2f} mm  95 % [{result.x_icr_ci95[0] * 1000:.2f}, "
            f"{result.x_icr_ci95[1] * 1000:.2f}] mm   ({g.n} samples, {g.n_eff:.1f} effective; "
            f"lateral residual rms {g.residual_rms * 1000:.3g} mm/s)"
        )
    else:
        lines.append("  x_icr  unobservable (no --ground-truth)")
    if result.chi_curve:
        lines.append("  chi by yaw rate (chi_curve):   |w| [rad/s]    chi    95 %")
        for pt in result.chi_curve:
            lines.append(f"    {pt.yaw_rate:27.3f}  {pt.chi:7.4f}  [{pt.chi_ci95[0]:.4f}, "
                         f"{pt.chi_ci95[1]:.4f}]  ({pt.samples} samples)")
    turns = result.turns()
    if turns:
        lines.append(
            "  per manoeuvre (steady turns):     t [s]    speed [m/s]  (v_R-v_L)/S [rad/s]    chi"
            + ("   x_icr [mm]" if result.x_icr is not None else "")
        )
        for m in turns:
            lines.append(
                f"    {m['t0']:7.1f} .. {m['t1']:5.1f}  {m['speed']:+12.3f}  "
                f"{m['turn_rate']:+18.3f}  "
                f"{m['chi']:8.4f}"
                + (f"  {m['x_icr'] * 1000:10.2f}" if result.x_icr is not None else "")
            )
    return "\n".join(lines)


def _positive(name: str, value: float) -> float:
    from ssmr_control.cli.main import CliError

    if not (math.isfinite(value) and value > 0.0):
        raise CliError(f"{name} must be > 0, got {value}")
    return value


def identify_cmd(args: argparse.Namespace) -> int:
    """``ssmr identify``: see the module docstring."""
    from ssmr_control.cli.main import CliError
    from ssmr_control.io.bag import BagError
    from ssmr_control.io.bag_identify import identify_bag, load_bag_data
    from ssmr_control.plotting import figure_identification
    from ssmr_control.sim.runs import to_json

    _positive("--wheel-radius", args.wheel_radius)
    _positive("--wheel-separation", args.wheel_separation)
    if args.pose_source == "ground-truth" and not args.ground_truth:
        raise CliError(
            "--pose-source ground-truth writes the identified x_icr, which needs --ground-truth"
        )
    try:
        data = load_bag_data(args.bag, joint_states=args.joint_states, imu=args.imu,
                             ground_truth=args.ground_truth or None,
                             wheel_radius=args.wheel_radius)
        result = identify_bag(data, args.bag, wheel_separation=args.wheel_separation)
    except (IdentifyError, BagError) as exc:
        raise CliError(str(exc)) from None
    if args.params_out is not None:
        args.params_out.parent.mkdir(parents=True, exist_ok=True)
        args.params_out.write_text(identified_params_yaml(
            result, wheel_separation=args.wheel_separation, source=str(args.bag),
            pose_source=args.pose_source))
    if args.plot is not None:
        figure_identification(args.plot, result, title=str(args.bag))
    for note in result.notes:
        print(f"ssmr identify: note: {note}", file=sys.stderr)
    if args.json:
        print(json.dumps(to_json(result.as_dict())))
    else:
        print(_summary(result, args.bag))
        if args.params_out is not None:
            print(f"  parameters: {args.params_out}")
        if args.plot is not None:
            print(f"  figure: {args.plot}")
    return 0


# -- calibrate ----------------------------------------------------------------------------


def calibrate_cmd(args: argparse.Namespace) -> int:
    """``ssmr calibrate``: see the module docstring. Exit 0 when the excitation completed."""
    from ssmr_control.cli.main import CliError
    from ssmr_control.io.bag import BagError
    from ssmr_control.ros.calibrator import CalibrateOptions, CalibrationError, run_calibration

    ns, robot_params = _check_calibrate(args)
    opts = CalibrateOptions(
        out=args.out,
        duration=args.duration,
        v_max=args.v_max,
        c=args.c,
        stamped=not args.twist,
        lockstep=args.lockstep,
        namespace=ns,
        ground_truth=args.ground_truth,
        odom_timeout=args.odom_timeout,
    )
    say = (lambda s: print(s, file=sys.stderr)) if not args.json else None
    child = _spawn_fake_robot(args, ns, robot_params, say) if args.spawn_fake_robot else None

    def on_term(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt  # the driver's cleanup sends the zero command and closes the bag

    previous = signal.signal(signal.SIGTERM, on_term)
    try:
        result = run_calibration(opts, progress=say, alive=child.exited if child else None,
                                 show_bar=not args.json)
    except (CalibrationError, BagError) as exc:  # a BagError from the recorder: no traceback
        raise CliError(str(exc)) from None
    finally:
        signal.signal(signal.SIGTERM, previous)
        if child is not None:
            child.stop()
    if args.json:
        print(json.dumps(result.as_dict()))
    else:
        print(_calibration_text(result))
    return 0 if result.state == "completed" else 1


def _check_calibrate(args: argparse.Namespace) -> tuple[str, list[str]]:
    """The checked options of ``ssmr calibrate``: its namespace and the fake robot's
    parameters (a :class:`~ssmr_control.cli.main.CliError` for the first bad one; a warning
    on stderr for a ``--duration`` too short to identify from).
    """
    from ssmr_control.cli.main import CliError

    _positive("--duration", args.duration)
    _positive("--v-max", args.v_max)
    _positive("--c", args.c)
    _positive("--odom-timeout", args.odom_timeout)
    if args.out.exists() and (not args.out.is_dir() or any(args.out.iterdir())):
        raise CliError(f"--out {args.out}: already exists; a bag is never overwritten")
    ns = namespace(args)
    if args.plant != "kinematic" and not args.spawn_fake_robot:
        raise CliError(
            "--plant chooses the plant of the fake robot that --spawn-fake-robot starts"
        )
    _, robot_params = node_params(args)
    if args.duration < 20.0:
        print(
            f"ssmr calibrate: warning: --duration {args.duration:g} s makes turns of "
            f"{args.duration * 3.6 / 60.0:.2f} s; below about 20 s they are too short to settle "
            "into the steady turns that `ssmr identify` fits",
            file=sys.stderr,
        )
    return ns, robot_params


def _spawn_fake_robot(args: argparse.Namespace, ns: str, robot_params: list[str],
                      say: Callable[[str], None] | None) -> Any:
    """``--spawn-fake-robot``: the fake robot as a child process (its log in ``--log-dir``)."""
    from ssmr_control.orchestration.bringup import ros_remaps
    from ssmr_control.orchestration.procs import start_node

    log_dir = args.log_dir or Path(tempfile.mkdtemp(prefix="ssmr_calibrate_"))
    log_dir.mkdir(parents=True, exist_ok=True)
    params = [f"use_stamped_cmd_vel:={'false' if args.twist else 'true'}"]
    if args.lockstep:
        params.append("lockstep:=true")
    if args.plant != "kinematic":
        params.append(f"plant:={args.plant}")
    params += robot_params
    log = log_dir / "fake_robot.log"
    child = start_node("fake_robot", params, log, ros_remaps(ns, args.lockstep))
    if say:
        say(f"started fake_robot ({args.plant}; log {log})")
    return child


def _calibration_text(result: Any) -> str:
    """The text report of ``ssmr calibrate`` (without ``--json``)."""
    lines = [
        f"calibrate: {result.state}" + (f" ({result.reason})" if result.reason else ""),
        f"  excitation {result.excitation_time:.1f} s ({result.wall_time:.1f} s wall), "
        f"max excursion {result.max_excursion:.3f} m from the start, max |v| + c|w| "
        f"{result.max_rhombus:.3f} m/s,"
        f" {result.reversals} reversals at the edge, {result.stale_ticks} stale ticks",
    ]
    lines += [f"  {name}: {n} messages" for name, n in result.counts.items()]
    gt = f" --ground-truth {result.ground_truth}" if result.ground_truth else ""
    lines.append(f"  bag: {result.bag}\n  next: ssmr identify {result.bag}{gt}")
    return "\n".join(lines)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``calibrate`` and ``identify``."""
    _add_identify(sub)
    _add_calibrate(sub)


def _add_identify(sub: argparse._SubParsersAction) -> None:
    i = sub.add_parser(
        "identify",
        help="estimate chi and x_ICR from a calibration bag",
        description="Estimate the track multiplier chi (w = (v_R - v_L) / (chi S)) from the wheel "
        "speeds and the IMU yaw rate, and with --ground-truth the ICR offset x_ICR "
        "(v_y = -x_ICR w), with 95 % intervals.",
    )
    i.add_argument(
        "bag", type=Path, help="bag directory or .mcap/.db3 file (ssmr calibrate --out)"
    )
    i.add_argument(
        "--ground-truth",
        metavar="TOPIC",
        default="",
        help="ground-truth poses (geometry_msgs/PoseStamped or nav_msgs/Odometry); without it "
        "x_icr is unobservable (null)",
    )
    i.add_argument(
        "--joint-states", metavar="TOPIC", default="/joint_states", help="default /joint_states"
    )
    i.add_argument("--imu", metavar="TOPIC", default="/imu", help="default /imu")
    i.add_argument(
        "--wheel-radius",
        type=float,
        default=DEFAULT_WHEEL_RADIUS,
        metavar="M",
        help=f"[m] (default {DEFAULT_WHEEL_RADIUS:g})",
    )
    i.add_argument(
        "--wheel-separation",
        type=float,
        default=DEFAULT_WHEEL_SEPARATION,
        metavar="M",
        help=f"geometric track S = 2c [m] (default {DEFAULT_WHEEL_SEPARATION:g})",
    )
    i.add_argument(
        "--params-out",
        type=Path,
        metavar="FILE.yaml",
        help="write the controller parameters implied (chi, chi_curve_yaw_rate, chi_curve_chi, "
        "c, x_icr for --pose-source)",
    )
    i.add_argument(
        "--pose-source",
        choices=POSE_SOURCES,
        default="odom",
        help="the pose the controller runs on, for --params-out: odom (turtlebot3_node wheel "
        "odometry along the IMU heading: it tracks the ICR point, x_icr 0.0; the default) or "
        "ground-truth (motion capture at the reference point: the identified x_icr)",
    )
    i.add_argument("--plot", type=Path, metavar="FILE.png", help="write the residual figure")
    i.add_argument(
        "--json",
        action="store_true",
        help="print one JSON object: chi, chi_ci95, x_icr, x_icr_ci95, samples, duration, "
        "residual_rms, chi_curve (a list of yaw_rate, chi, chi_ci95, samples)",
    )
    i.set_defaults(func=identify_cmd)


def _add_calibrate(sub: argparse._SubParsersAction) -> None:
    c = sub.add_parser(
        "calibrate",
        help="drive a calibration excitation on cmd_vel and record a bag",
        description="Drive turns at several curvatures and speeds both ways and straight segments "
        "(at most --duration s) inside a 1.5 m square and the wheel rhombus, and record "
        "joint_states, imu, odom, cmd_vel and the ground truth for `ssmr identify`.",
    )
    c.add_argument(
        "--out", type=Path, required=True, metavar="BAG", help="bag directory to create"
    )
    c.add_argument(
        "--duration", type=float, default=60.0, help="excitation length [s] (default 60)"
    )
    c.add_argument(
        "--v-max",
        type=float,
        default=0.2,
        help="wheel speed bound |v| + c|w| <= v_max [m/s] (default 0.2)",
    )
    c.add_argument("--c", type=float, default=HALF_TRACK,
                   help=f"half the geometric track [m] (default {HALF_TRACK:g})")
    c.add_argument("--namespace", default="", metavar="NS", help="the robot's namespace (/tb3_0)")
    g = c.add_mutually_exclusive_group()
    g.add_argument("--stamped", action="store_true", help="cmd_vel as TwistStamped (the default)")
    g.add_argument("--twist", action="store_true", help="cmd_vel as geometry_msgs/Twist")
    c.add_argument(
        "--lockstep",
        action="store_true",
        help="simulated time: answer each /clock tick with a command stamped at it (a fake robot "
        "with lockstep:=true)",
    )
    c.add_argument(
        "--ground-truth",
        default="ground_truth/pose",
        metavar="TOPIC",
        help="record this ground-truth topic if it appears (default ground_truth/pose; '' = none)",
    )
    c.add_argument(
        "--odom-timeout",
        type=float,
        default=0.5,
        help="odometry older than this stops the robot [s]",
    )
    c.add_argument(
        "--spawn-fake-robot", action="store_true", help="start the fake robot as a child process"
    )
    add_node_options(c, "the spawned fake robot")
    c.add_argument("--log-dir", type=Path, help="the spawned fake robot's log goes here")
    c.add_argument("--json", action="store_true", help="print one JSON object summarising the run")
    c.set_defaults(func=calibrate_cmd)
