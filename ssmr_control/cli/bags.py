"""``ssmr record``, ``ssmr eval``, ``ssmr replay`` and ``ssmr bag``: runs in rosbag2 bags.

- ``ssmr record DIR [--topics T ...] [--storage mcap|sqlite3] [--duration S]``: record a live
  system until SIGINT/SIGTERM or the duration (:class:`~ssmr_control.ros.recorder.BagRecorder`).
- ``ssmr eval BAG [--mission FILE] [--reference BAG2] [--plot-dir DIR] [--json] ...``: the
  paper's metrics of a recorded run (:mod:`ssmr_control.evaluation.run`), figures, TUM/CSV export;
  with ``--coverage FIELD.yaml --swath W`` also the sweep of a field (coverage, overlap, ...).
- ``ssmr replay BAG``: recompute the commands offline from the recorded odometry and
  compare (a regression check); ``--publish [--rate R] [--loop]`` republishes the bag on DDS.
- ``ssmr bag info BAG`` lists a bag's topics (no ROS needed); ``ssmr bag simulate`` writes a
  simulated run as a bag (the lab adds ``ssmr bag samples DIR``, which regenerates the sample
  bags of ``bags/``).

Bad input (a missing, empty, truncated or corrupt bag, a missing topic, an invalid mission)
ends with ``ssmr: error: ...`` and exit status 2, no traceback, nothing written.
"""

from __future__ import annotations

import argparse
from dataclasses import fields
import json
import math
import os
from pathlib import Path
import shutil
import signal
import sys
import tempfile
import threading
from typing import Any, Callable, Sequence

import numpy as np

from ssmr_control.cli.common import add_law_option
from ssmr_control.cli.main import CliError
from ssmr_control.core.laws import ALL_LAW_NAMES
from ssmr_control.core.metrics import fmt
from ssmr_control.core.params import ControlParams

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``record``, ``eval``, ``replay`` and ``bag`` to the ``ssmr`` parser."""
    _add_record(sub)
    _add_eval(sub)
    _add_replay(sub)
    _add_bag(sub)


def _add_record(sub: argparse._SubParsersAction) -> None:
    r = sub.add_parser("record", help="record a live system into a rosbag2 bag",
                       description="Record topics into a new rosbag2 bag until SIGINT/SIGTERM or "
                                   "--duration.")
    r.add_argument("dir", type=Path, help="bag directory to create (must not exist)")
    r.add_argument("--topics", nargs="+", metavar="T",
                   help="topics, each NAME or NAME:pkg/msg/Type (default: /odom /imu /cmd_vel "
                        "/controller/status /controller/mission)")
    r.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap",
                   help="storage plugin (default mcap)")
    r.add_argument("--compress", choices=("zstd", "none"),
                   help="compression (default: zstd chunks for mcap, none for sqlite3)")
    r.add_argument("--duration", type=float, metavar="S",
                   help="stop after S seconds (default: until SIGINT)")
    r.add_argument("--wait", type=float, default=2.0, metavar="S",
                   help="wait this long for topic types before starting; later topics are added "
                        "as they appear (default 2)")
    r.set_defaults(func=cmd_record)


def _add_eval(sub: argparse._SubParsersAction) -> None:
    e = sub.add_parser("eval", help="evaluate a recorded run (metrics, figures, export)",
                       description="The paper's metrics of a run recorded in a rosbag2 bag.")
    e.add_argument("bag", type=Path, help="bag directory, .mcap or .db3 file")
    e.add_argument("--mission", type=Path, metavar="FILE",
                   help="mission YAML (default: the one recorded in the bag)")
    e.add_argument("--reference", type=Path, metavar="BAG2",
                   help="reference run (e.g. a simulation, see `ssmr bag simulate`): Drift_max "
                        "and delay; "
                        "its topics are found by their default names or types")
    _topic_args(e)
    e.add_argument("--use-imu-yaw", action="store_true",
                   help="heading from the IMU orientation, position from odometry")
    e.add_argument("--time", dest="time_source", choices=("receive", "header"), default="receive",
                   help="clock: the recorder's receive times (default) or the header stamps")
    e.add_argument("--plot-dir", type=Path, metavar="DIR", help="write the figures here")
    e.add_argument("--json", action="store_true", help="print one JSON object")
    e.add_argument("--export-tum", type=Path, metavar="FILE",
                   help="write the run's trajectory as TUM text (evo)")
    e.add_argument("--export-csv", type=Path, metavar="FILE",
                   help="write the run's samples as CSV")
    e.add_argument("--coverage", type=Path, metavar="FIELD.yaml",
                   help="measure the sweep of this field (config/fields/): coverage, overlap, "
                        "missed_area_m2, keep_out_path_m; needs --swath")
    e.add_argument("--swath", type=float, metavar="W",
                   help="with --coverage: the sensor's width across the robot [m]")
    _param_args(e)
    e.set_defaults(func=cmd_eval)


def _add_replay(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("replay",
                       help="replay a bag: recompute its commands offline, or republish it on DDS",
                       description="Offline: feed the recorded odometry (and IMU yaw) through the "
                                   "controller "
                                   "core and compare with the recorded commands. --publish: play "
                                   "on DDS.")
    p.add_argument("bag", type=Path, help="bag directory, .mcap or .db3 file")
    add_law_option(p, "posture law (default: the one in the recorded status)", default=None)
    p.add_argument("--mission", type=Path, metavar="FILE",
                   help="mission YAML (default: the one recorded in the bag)")
    _topic_args(p)
    p.add_argument("--use-imu-yaw", choices=("auto", "on", "off"), default="auto",
                   help="heading source of the replayed controller (auto: the recorded setting, "
                        "else whichever reproduces the commands)")
    p.add_argument("--odom-timeout", type=float, default=0.5, metavar="S",
                   help="IMU freshness bound [s] (default 0.5)")
    p.add_argument("--tolerance", type=float, metavar="X",
                   help="accepted |difference| on v [m/s] and w [rad/s] (default 1e-6)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--publish", action="store_true",
                   help="republish the recorded topics on DDS instead")
    p.add_argument("--rate", type=float, default=1.0, metavar="R",
                   help="with --publish: speed factor (default 1)")
    p.add_argument("--loop", action="store_true",
                   help="with --publish: start over at the end, until SIGINT")
    p.add_argument("--topics", nargs="+", metavar="T", help="with --publish: only these topics")
    p.add_argument("--clock", type=float, default=0.0, metavar="HZ",
                   help="with --publish: also publish /clock at HZ")
    p.add_argument("--delay", type=float, default=0.5, metavar="S",
                   help="with --publish: wait S seconds for subscribers to match before playing "
                        "(default 0.5)")
    p.add_argument("--wait-matched", type=float, default=0.0, metavar="S",
                   help="with --publish: then wait up to S seconds until every topic has a "
                        "subscriber")
    _param_args(p)
    p.set_defaults(func=cmd_replay)


def _add_bag(sub: argparse._SubParsersAction) -> None:
    b = sub.add_parser("bag", help="bag utilities: info, samples")
    bsub = b.add_subparsers(dest="bag_command", metavar="ACTION", required=True)
    bi = bsub.add_parser("info",
                         help="list a bag's topics, counts and duration (like ros2 bag info)")
    bi.add_argument("bag", type=Path)
    bi.add_argument("--json", action="store_true")
    bi.set_defaults(func=cmd_bag_info)
    _add_bag_simulate(bsub)


def _add_bag_simulate(bsub: argparse._SubParsersAction) -> None:
    bm = bsub.add_parser("simulate",
                         help="simulate a mission with the core and write it as a bag (a "
                              "--reference)",
                         description="Closed-loop simulation (eq. 2, Algorithm 1-2) sampled at "
                                     "the control rate, "
                                     "written with the topics of a robot bag, the mission and a "
                                     "status.")
    bm.add_argument("mission", type=Path, help="mission YAML")
    bm.add_argument("dir", type=Path, help="bag directory to create")
    add_law_option(bm, "posture law (default robust)")
    bm.add_argument("--rate", type=float, default=20.0, metavar="HZ",
                    help="control and odometry rate (default 20)")
    bm.add_argument("--t-max", type=float, default=120.0, metavar="S",
                    help="time limit [s] (default 120)")
    bm.add_argument("--start", nargs=3, type=float, metavar=("X", "Y", "THETA"),
                    help="start pose (default: the mission's start, else 0 0 0)")
    bm.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap")
    bm.add_argument("--twist", action="store_true", help="cmd_vel as Twist (default TwistStamped)")
    _param_args(bm)
    bm.set_defaults(func=cmd_bag_simulate)


def _topic_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--odom-topic", metavar="T",
                   help="odometry topic (default /odom, or the only Odometry topic); a named one "
                        "may be a PoseStamped ground truth (/ground_truth/pose)")
    p.add_argument("--imu-topic", metavar="T",
                   help="IMU topic (default /imu, or the only Imu topic)")
    p.add_argument("--cmd-topic", metavar="T",
                   help="command topic, Twist or TwistStamped (default /cmd_vel)")
    p.add_argument("--status-topic", metavar="T",
                   help="controller status (default /controller/status)")
    p.add_argument("--mission-topic", metavar="T",
                   help="recorded mission (default /controller/mission)")


def _param_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("-p", "--param", action="append", default=[], metavar="NAME:=VALUE",
                   help="controller parameter, as ROS writes it (x_icr, k1, k2, k_rho, k_alpha, "
                        "k_beta, c, v_max, deadband_v, deadband_w, tolerance, goal_tolerance; "
                        "NAME=VALUE is read too); overrides the recorded status")


# -- helpers --------------------------------------------------------------------------------

def _errors() -> tuple[type[BaseException], ...]:
    from ssmr_control.coverage.field import FieldError
    from ssmr_control.evaluation.run import EvaluationError
    from ssmr_control.io.bag import BagError
    from ssmr_control.io.export import ExportError
    from ssmr_control.io.mission import MissionError

    return (BagError, MissionError, EvaluationError, ExportError, FieldError)


def _user_errors(fn: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    def wrapped(args: argparse.Namespace) -> int:
        try:
            return fn(args)
        except _errors() as exc:
            raise CliError(str(exc)) from None

    wrapped.__name__ = fn.__name__
    wrapped.__doc__ = fn.__doc__
    return wrapped


_NUMERIC = ({f.name for f in fields(ControlParams)} - {"chi_curve"}) | {"tolerance",
                                                                         "goal_tolerance"}


def _parse_params(specs: Sequence[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    for spec in specs:
        name, sep, value = spec.partition(":=") if ":=" in spec else spec.partition("=")
        name = name.strip().replace("-", "_")
        if not sep or name not in _NUMERIC:
            raise CliError(f"--param {spec!r}: expected NAME:=VALUE with NAME one of "
                           f"{', '.join(sorted(_NUMERIC))}")
        try:
            out[name] = float(value)
        except ValueError:
            raise CliError(f"--param {spec!r}: {value!r} is not a number") from None
        if not math.isfinite(out[name]):
            raise CliError(f"--param {spec!r}: must be finite")
    return out


def _settings(loaded: Any, cli: dict[str, float]) -> dict[str, Any]:
    """Recorded status settings, updated by the command line."""
    from ssmr_control.io.bag_run import params_from_status

    found: dict[str, Any] = {}
    for _, st in loaded.status:
        found.update(params_from_status(st))
    found.update(cli)
    return found


def _imu_alignment(settings: dict[str, Any]) -> dict[str, float]:
    """The recorded IMU alignment settings (``imu_yaw_tolerance``, ``imu_yaw_time_constant``);
    a bag without them was made with the defaults.
    """
    out = {}
    for name in ("imu_yaw_tolerance", "imu_yaw_time_constant"):
        v = settings.get(name)
        if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
            out[name] = float(v)
    return out


def _mission(args: argparse.Namespace, loaded: Any) -> Any:
    from ssmr_control.io.mission import load_mission

    if args.mission is not None:
        return load_mission(args.mission)
    return loaded.mission


def _load(args: argparse.Namespace, path: Path, **kw: Any) -> Any:
    from ssmr_control.io.bag_run import load_run

    return load_run(
        path, odom_topic=args.odom_topic, imu_topic=args.imu_topic, cmd_topic=args.cmd_topic,
        status_topic=args.status_topic, mission_topic=args.mission_topic, **kw,
    )


def _load_reference(args: argparse.Namespace) -> Any:
    """The reference run: its topics by the default names or types (a simulation bag need not
    use the experiment's names); the IMU heading only if it has an IMU topic.
    """
    from ssmr_control.io.bag import IMU, Bag
    from ssmr_control.io.bag_run import load_run

    use_imu = args.use_imu_yaw
    if use_imu:
        with Bag(args.reference) as b:
            use_imu = bool(b.find([IMU]))
    return load_run(args.reference, use_imu_yaw=use_imu, time_source=args.time_source)


# -- record ---------------------------------------------------------------------------------

def _stop_event() -> threading.Event:
    stop = threading.Event()

    def on_signal(signum: int, frame: Any) -> None:
        stop.set()

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)
    return stop


@_user_errors
def cmd_record(args: argparse.Namespace) -> int:
    """Record until SIGINT/SIGTERM or ``--duration``; close the bag cleanly either way."""
    from ssmr_control.orchestration.procs import Session
    from ssmr_control.ros.recorder import BagRecorder

    if args.duration is not None and not args.duration > 0:
        raise CliError(f"--duration must be > 0, got {args.duration}")
    stop = _stop_event()
    recorder = None
    with Session("ssmr_record") as s:
        try:
            recorder = BagRecorder(s.node, args.dir, args.topics, args.storage,
                                   compression=args.compress,
                                   wait=args.wait, on_event=lambda m: print(m, file=sys.stderr))
            print(f"recording into {args.dir} ({args.storage}); Ctrl-C to stop", file=sys.stderr)
            s.spin_until(lambda: stop.is_set() or not s.context.ok(), args.duration or math.inf,
                         step=0.05)
            s.spin_for(0.3)   # drain what DDS has already delivered: nothing received is lost
        finally:
            if recorder is not None:
                recorder.close()
    print(f"bag {args.dir}:\n{recorder.summary()}", file=sys.stderr)
    return 0


# -- eval -----------------------------------------------------------------------------------

@_user_errors
def cmd_eval(args: argparse.Namespace) -> int:
    """Metrics, then exports and figures (written only once everything has been computed)."""
    from ssmr_control.evaluation.run import evaluate
    from ssmr_control.io.bag_run import control_params

    cli = _parse_params(args.param)
    sweep = _sweep_spec(args)   # a bad field fails before the bag is read
    loaded = _load(args, args.bag, use_imu_yaw=args.use_imu_yaw, time_source=args.time_source)
    mission = _mission(args, loaded)
    settings = _settings(loaded, cli)
    params = control_params(settings, str(args.bag))
    reference = None
    if args.reference is not None:
        reference = _load_reference(args).run
    tol = float(settings.get("tolerance", mission.tolerance if mission else 0.1))
    gtol = float(settings.get("goal_tolerance", mission.goal_tolerance if mission else 1e-3))
    ev = evaluate(loaded.run, mission.waypoints if mission else None, tolerance=tol,
                  goal_tolerance=gtol,
                  params=params, reference=reference, sweep=sweep)
    out = ev.as_dict()

    from ssmr_control.io.export import csv_text, tum_text, write_atomic

    texts: list[tuple[Path, str]] = []
    w = ev.run
    assert w is not None
    if args.export_tum is not None:
        stamps = w.t_origin_ns * 1e-9 + w.t
        texts.append((args.export_tum, tum_text(stamps, w.x, w.y, w.theta,
                                                comment=f"ssmr eval {args.bag}: "
                                                        f"{w.topics.get('odom')}")))
    if args.export_csv is not None:
        texts.append((args.export_csv, csv_text(_csv_columns(ev))))
    figures = _figures(args, ev, mission, params) if args.plot_dir is not None else {}
    for path, text in texts:
        write_atomic(path, text)
    written = _commit_figures(figures, args.plot_dir) if figures else []

    if args.json:
        print(json.dumps(out))
    else:
        print(_eval_text(args.bag, loaded, ev, mission, params))
        for path, _ in texts:
            print(f"  wrote {path}")
        for path in written:
            print(f"  wrote {path}")
    for note in loaded.notes:
        print(f"note: {note}", file=sys.stderr)
    if mission is None and not args.json:
        print("note: no mission (none recorded, no --mission): mission metrics are null",
              file=sys.stderr)
    return 0


def _sweep_spec(args: argparse.Namespace) -> Any:
    """``--coverage FIELD --swath W`` as a :class:`~ssmr_control.coverage.sweep.SweepSpec`."""
    if args.coverage is None:
        if args.swath is not None:
            raise CliError("--swath needs --coverage FIELD.yaml")
        return None
    if args.swath is None:
        raise CliError("--coverage needs --swath W (the sensor's width [m])")
    if not (math.isfinite(args.swath) and args.swath > 0):
        raise CliError(f"--swath must be a finite number > 0 [m], got {args.swath}")
    from ssmr_control.coverage.sweep import SweepSpec
    from ssmr_control.io.field import load_field

    return SweepSpec(load_field(args.coverage), float(args.swath))


def _csv_columns(ev: Any) -> dict[str, np.ndarray]:
    from ssmr_control.evaluation.run import hold

    w = ev.run
    n = len(w.t)
    cols: dict[str, np.ndarray] = {
        "t": w.t, "stamp": w.t_origin_ns * 1e-9 + w.t, "x": w.x, "y": w.y, "theta": w.theta,
        "v_odom": w.v_odom if w.v_odom is not None else np.full(n, np.nan),
        "w_odom": w.w_odom if w.w_odom is not None else np.full(n, np.nan),
        "v_cmd": hold(w.t, w.t_cmd, w.v_cmd, before=np.nan),
        "w_cmd": hold(w.t, w.t_cmd, w.w_cmd, before=np.nan),
    }
    if ev.sigma is not None:
        cols["sigma"] = ev.sigma
        cols["waypoint"] = ev.index.astype(float)
    return cols


def _eval_text(path: Path, loaded: Any, ev: Any, mission: Any, params: ControlParams) -> str:
    d = ev.as_dict()
    topics = ", ".join(f"{k}={v}" for k, v in d["topics"].items() if v)
    lines = [
        f"{path} ({loaded.storage}): {topics}",
        f"  run: {d['duration']:.3f} s of odometry ({len(ev.run.t)} samples), {len(ev.run.t_cmd)} "
        f"commands",
    ]
    if mission is not None:
        lines += [
            f"  mission {mission.name}: reached {d['reached']}/{d['total']}",
            f"  Sigma_i = {fmt(d['sigma_i'])}, Sigma_ss = {fmt(d['sigma_ss'])}, tau = "
            f"{fmt(d['tau'], unit=' s')}",
            f"  gamma_pos_max = {fmt(d['gamma_pos_max'], unit=' m')}; gamma_pos [m] = "
            + ", ".join(fmt(g, '.3g') for g in d["gamma_pos"]),
            "  gamma_pose [-] = " + ", ".join(fmt(g, '.3g') for g in d["gamma_pose"]),
        ]
    lines.append(
        f"  commands: max wheel speed {fmt(d['max_wheel_speed'], unit=' m/s')} (v_max "
        f"{params.v_max:g}), "
        f"saturated {fmt(d['saturated_fraction'])}, rate {fmt(d['cmd_rate'], unit=' Hz')}"
    )
    if "drift_max" in d:
        lines.append(f"  against the reference: Drift_max = {fmt(d['drift_max'], unit=' m')}, "
                     f"delay = {fmt(d['delay'], unit=' s')}")
    if ev.sweep is not None:
        sw = ev.sweep
        lines.append(f"  sweep at swath {sw.swath:g} m: coverage {fmt(d['coverage'], '.4f')}, "
                     f"overlap {fmt(d['overlap'], '.4f')}, missed "
                     f"{fmt(d['missed_area_m2'], '.3f', unit=' m²')} of {sw.area_m2:.2f} m², "
                     f"path in keep-outs {fmt(d['keep_out_path_m'], '.3f', unit=' m')}")
    return "\n".join(lines)


def _figures(args: argparse.Namespace, ev: Any, mission: Any,
             params: ControlParams) -> dict[str, Callable[[Path], Any]]:
    """Figure writers by file name, to run into a temporary directory."""
    from ssmr_control import plotting
    from ssmr_control.evaluation.run import hold

    w = ev.run
    v = hold(w.t, w.t_cmd, w.v_cmd) if len(w.t_cmd) else None
    om = hold(w.t, w.t_cmd, w.w_cmd) if len(w.t_cmd) else None
    ref = None
    if ev.reference is not None:
        r = ev.reference.run
        ref = {"t": r.t, "x": r.x, "y": r.y, "theta": r.theta, "sigma": ev.reference.sigma,
               "v": hold(r.t, r.t_cmd, r.v_cmd) if len(r.t_cmd) else None,
               "w": hold(r.t, r.t_cmd, r.w_cmd) if len(r.t_cmd) else None}
    wps = mission.waypoints if mission else ()
    stem = args.bag.name.removesuffix(".mcap").removesuffix(".db3") or "run"
    title = f"{stem}" + (f": mission {mission.name}" if mission else "")
    labels = ("run", f"reference ({args.reference.name})" if args.reference else "reference")
    figures: dict[str, Callable[[Path], Any]] = {
        f"bag_{stem}_run.png": lambda p: plotting.figure_run(
            p, w.t, w.x, w.y, w.theta, waypoints=wps, v=v, w=om, sigma=ev.sigma, reference=ref,
            title=title, labels=labels, tolerance=mission.goal_tolerance if mission else None,
            v_max=params.v_max, w_max=params.w_max),
    }
    if ev.sweep is not None:
        fld = _sweep_spec(args).field
        figures[f"bag_{stem}_coverage.png"] = lambda p: plotting.figure_coverage(
            p, ev.sweep, fld, w.x, w.y, title=f"{title}: sweep of {fld.name} at swath "
            f"{ev.sweep.swath:g} m ({w.topics.get('odom')}); path in keep-outs "
            f"{ev.sweep.keep_out_path_m:.3f} m")
    return figures


def _commit_figures(figures: dict[str, Callable[[Path], Any]], out_dir: Path) -> list[Path]:
    """Draw every figure into a temporary directory, then move them all into ``out_dir``."""
    from ssmr_control.io.export import ExportError

    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".ssmr_eval_", dir=out_dir))
    except OSError as exc:
        raise ExportError(f"--plot-dir {out_dir}: cannot create: {exc.strerror or exc}") from None
    try:
        for name, draw in figures.items():
            draw(tmp / name)
        written = []
        for name in figures:
            os.replace(tmp / name, out_dir / name)
            written.append(out_dir / name)
        return written
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


# -- replay ---------------------------------------------------------------------------------

@_user_errors
def cmd_replay(args: argparse.Namespace) -> int:
    """Offline regression check (exit 0 when every command is reproduced, 1 otherwise), or
    --publish.
    """
    if args.publish:
        return _publish(args)
    from ssmr_control.io.bag_replay import DEFAULT_TOLERANCE, replay_offline
    from ssmr_control.io.bag_run import control_params

    cli = _parse_params(args.param)
    loaded = _load(args, args.bag, use_imu_yaw=False, time_source="receive")
    mission = _mission(args, loaded)
    if mission is None:
        raise CliError(f"{args.bag}: no mission recorded in the bag; give --mission FILE")
    if loaded.cmd is None or len(loaded.run.t_cmd) == 0:
        raise CliError(f"{args.bag}: no commands to compare (no cmd_vel topic); the bag has: "
                       + ", ".join(loaded.bag_topics))
    settings = _settings(loaded, cli)
    law = args.law or settings.get("law")
    if law not in ALL_LAW_NAMES:
        raise CliError(f"{args.bag}: no law recorded in the controller status; give --law "
                       f"({', '.join(ALL_LAW_NAMES)})")
    params = control_params(settings, str(args.bag))
    tol = float(settings.get("tolerance", mission.tolerance))
    gtol = float(settings.get("goal_tolerance", mission.goal_tolerance))
    max_diff = DEFAULT_TOLERANCE if args.tolerance is None else args.tolerance
    if not max_diff >= 0:
        raise CliError(f"--tolerance must be >= 0, got {max_diff}")
    if args.use_imu_yaw == "on":
        modes = [True]
    elif args.use_imu_yaw == "off":
        modes = [False]
    elif isinstance(settings.get("use_imu_yaw"), bool):
        modes = [bool(settings["use_imu_yaw"])]
    else:
        modes = [True, False] if loaded.imu is not None and len(loaded.imu) else [False]
    if True in modes and (loaded.imu is None or len(loaded.imu) == 0):
        raise CliError(f"{args.bag}: --use-imu-yaw on needs an IMU topic; the bag has: "
                       + ", ".join(loaded.bag_topics))
    results = [replay_offline(loaded, mission.waypoints, law=law, params=params, tolerance=tol,
                              goal_tolerance=gtol, use_imu_yaw=m, odom_timeout=args.odom_timeout,
                              **_imu_alignment(settings),
                              max_diff=max_diff, mission_name=mission.name) for m in modes]
    res = min(results, key=lambda r: (r.mismatches, r.max_diff))
    from ssmr_control.sim.runs import to_json

    d = to_json(res)
    if args.json:
        print(json.dumps(d))
    else:
        verdict = "PASS" if res.passed else "FAIL"
        print(f"{args.bag}: replayed {d['compared']} of {d['commands']} commands through law "
              f"{law} "
              f"(mission {mission.name}, heading from {'IMU' if res.use_imu_yaw else 'odometry'})")
        print(f"  largest difference: |dv| = {fmt(d['max_dv'], '.3g', unit=' m/s')}, |dw| = "
              f"{fmt(d['max_dw'], '.3g', unit=' rad/s')}"
              f" (tolerance {max_diff:g}): {verdict}")
        if d["held_zero"]:
            print(f"  {d['held_zero']} zero command(s) while the controller reported "
                  f"waiting/stale/paused: not compared")
        if d["first_mismatch"]:
            print(f"  first mismatch: {d['first_mismatch']}")
    return 0 if res.passed else 1


def _publish(args: argparse.Namespace) -> int:
    from ssmr_control.orchestration.procs import Session
    from ssmr_control.ros.player import play_bag

    if not args.rate > 0:
        raise CliError(f"--rate must be > 0, got {args.rate}")
    from ssmr_control.io.bag import Bag

    with Bag(args.bag) as bag:  # fail early, before DDS comes up
        bag.require_messages()
    stop = _stop_event()
    with Session("ssmr_play") as s:   # play_bag spins nothing: the session only owns the node
        res = play_bag(s.node, args.bag, rate=args.rate, loop=args.loop, topics=args.topics,
                       clock_hz=args.clock, delay=args.delay, wait_matched=args.wait_matched,
                       stop=stop,
                       on_event=lambda m: print(m, file=sys.stderr))
    total = sum(res.counts.values())
    print(f"published {total} messages in {res.wall_s:.2f} s ({res.loops} pass(es)"
          f"{', interrupted' if res.interrupted else ''})", file=sys.stderr)
    return 0


# -- bag utilities ----------------------------------------------------------------------------

@_user_errors
def cmd_bag_info(args: argparse.Namespace) -> int:
    """Topics, types, counts, duration."""
    from ssmr_control.io.bag import Bag

    with Bag(args.bag) as bag:
        info = {
            "path": str(args.bag), "storage": bag.storage, "messages": bag.message_count,
            "duration": bag.duration, "start": bag.start_ns * 1e-9,
            "topics": [{"name": t.name, "type": t.msgtype,
                        "count": t.count} for t in bag.topics.values()],
        }
    if args.json:
        print(json.dumps(info))
        return 0
    print(f"{info['path']}: {info['storage']}, {info['messages']} messages, "
          f"{info['duration']:.3f} s")
    width = max((len(t["name"]) for t in info["topics"]), default=0)
    for t in info["topics"]:
        print(f"  {t['name']:<{width}}  {t['count']:>7}  {t['type']}")
    return 0


@_user_errors
def cmd_bag_simulate(args: argparse.Namespace) -> int:
    """Simulate a mission and write the run as a bag."""
    from ssmr_control.core.laws import make_law
    from ssmr_control.core.sim import simulate
    from ssmr_control.core.transforms import Pose
    from ssmr_control.io.bag_run import control_params
    from ssmr_control.io.bag_write import write_simulation_bag
    from ssmr_control.io.mission import load_mission

    mission = load_mission(args.mission)
    cli = _parse_params(args.param)
    params = control_params(cli, "--param")
    if not args.rate > 0:
        raise CliError(f"--rate must be > 0, got {args.rate}")
    start = mission.start_pose(Pose(*args.start) if args.start else None)
    tol = cli.get("tolerance", mission.tolerance)
    gtol = cli.get("goal_tolerance", mission.goal_tolerance)
    traj = simulate(make_law(args.law, params), start, mission.waypoints, tolerance=tol,
                    goal_tolerance=gtol,
                    dt=1e-3, control_dt=1.0 / args.rate, t_max=args.t_max)
    write_simulation_bag(args.dir, traj, mission, law=args.law, params=params, tolerance=tol,
                         goal_tolerance=gtol, storage=args.storage, stamped=not args.twist)
    print(f"{args.dir}: {args.law} on {mission.name}, {traj.t.size} samples, {traj.t_end:.2f} s, "
          f"{'completed' if traj.completed else 'not completed'} "
          f"({traj.reached}/{len(mission.waypoints)})")
    return 0
