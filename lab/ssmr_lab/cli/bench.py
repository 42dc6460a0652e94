"""``ssmr bench``: benchmarks of the loop, the simulator, the laws and the evaluator.

Sub-commands::

    ssmr bench latency --rate R [--duration S] [--executor E] [--plot F] [--json]
    ssmr bench cpu [--rate R] [--duration S] [--executor E] [--json]
    ssmr bench sim [--n N] [--t-sim S] [--n-scalar M] [--rounds R] [--json]
    ssmr bench region [--grid N] [--thetas M] [--dts A,B] [--ref-dt D|none] [--json]
    ssmr bench laws [--calls N] [--repeats R] [--json]
    ssmr bench controllers [--size smoke|full] [--workers N] [--doc FILE.md] [--json]
    ssmr bench eval [--messages N] [--repeats R] [--json]
    ssmr bench lockstep --mission FILE [--realtime | --compare] [--executor E]
                        [--plant kinematic|mujoco] [--json]
    ssmr bench adapt [--mission FILE] [--friction-file FILE] [--plot F] [--json]

Every ratio is measured against a baseline in the same run (machines differ); the method
of each figure is in ``docs/benchmarks.md`` and in :mod:`ssmr_lab.bench`. ``--json``
prints exactly one JSON object (non-finite numbers as ``null``); otherwise a short table.
The DDS benchmarks use the caller's ``ROS_DOMAIN_ID`` and ``ROS_AUTOMATIC_DISCOVERY_RANGE``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import sys
from typing import Any, Callable

from ssmr_control.cli.common import ROBOT_PLANTS, add_law_option, check_plant, positive
from ssmr_control.cli.main import CliError
from ssmr_control.core.metrics import fmt
from ssmr_lab.bench.stats import machine_line

__all__ = ["register"]


def _float_list(text: str) -> list[float]:
    try:
        vals = [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated numbers, got {text!r}") from None
    if not vals or not all(math.isfinite(v) and v > 0 for v in vals):
        raise argparse.ArgumentTypeError(f"expected positive numbers, got {text!r}")
    return vals


def _emit(args: argparse.Namespace, obj: dict[str, Any],
          text: Callable[[dict[str, Any]], str]) -> int:
    from ssmr_control.sim.runs import to_json

    obj.setdefault("machine", getattr(args, "machine_at_start", None))
    if args.json:
        print(json.dumps(to_json(obj)))
    else:
        print(text(obj))
        m = obj["machine"]
        if m:
            print(machine_line(m))
    return 0


# -- latency -----------------------------------------------------------------------------------

def cmd_latency(args: argparse.Namespace) -> int:
    from ssmr_control.core.laws import LAW_NAMES
    from ssmr_lab.bench.latency import LatencyOptions, run_latency

    if args.law not in LAW_NAMES:
        raise CliError(f"--law {args.law}: the latency bench pairs each command with its "
                       "odometry by value, which takes a law of the error alone "
                       f"({', '.join(LAW_NAMES)})")
    opts = LatencyOptions(rate=args.rate, duration=args.duration, executor=args.executor,
                          law=args.law, control_rate=args.control_rate, warmup=args.warmup,
                          driver_executor=args.driver_executor)
    raw: dict[str, list[float]] = {}
    try:
        r = run_latency(opts, raw=raw)
    except RuntimeError as exc:
        raise CliError(str(exc)) from None
    if args.plot is not None:
        from ssmr_lab.bench.figures import plot_latency_cdf

        curves = {"echo (bare rclpy)": raw["echo"],
                  f"controller (control_rate {r['control_rate']:g} Hz)": raw["controller"]}
        title = f"odom -> cmd_vel over DDS at {args.rate:g} Hz, executor {args.executor}"
        plot_latency_cdf(args.plot, curves, title)

    def text(r: dict[str, Any]) -> str:
        lines = [f"odom -> cmd_vel latency at {r['rate']:g} Hz, executor {r['executor']}, "
                 f"{r['controller_node']} (control_rate {r['control_rate']:g} Hz), "
                 f"{r['duration_s']:g} s",
                 f"  {'node':<17}{'p50 ms':>9}{'p99 ms':>9}{'max ms':>9}"
                 f"{'answered':>10}{'CPU %':>8}"]
        for name in ("controller", "echo"):
            s = r[name]
            lines.append(f"  {name:<17}{fmt(s['p50_ms'], '.3f'):>9}{fmt(s['p99_ms'], '.3f'):>9}"
                         f"{fmt(s['max_ms'], '.3f'):>9}{100 * s['answered_fraction']:>9.1f}%"
                         f"{fmt(s['cpu_percent'], '.1f'):>8}")
        lines.append(f"  ratio p50 {fmt(r['ratio_p50'], '.2f')}  p99 {fmt(r['ratio_p99'], '.2f')}"
                     "  (goal p50 <= 1.25)")
        return "\n".join(lines)
    return _emit(args, r, text)


# -- cpu -------------------------------------------------------------------------------------

def cmd_cpu(args: argparse.Namespace) -> int:
    from ssmr_lab.bench.cpu import bench_cpu

    try:
        r = bench_cpu(duration=args.duration, rate=args.rate, executor=args.executor)
    except RuntimeError as exc:
        raise CliError(str(exc)) from None
    return _emit(args, r, lambda r: (
        f"CPU over {r['duration_s']:g} s at {r['rate']:g} Hz (executor {r['executor']}), "
        "% of one core:\n"
        f"  controller  {fmt(r['controller_cpu_percent'], '.2f')} %\n"
        f"  fake_robot  {fmt(r['fake_robot_cpu_percent'], '.2f')} %\n"
        f"  (controller state at the end: {r['state']})"))


# -- sim, region ---------------------------------------------------------------------------------

def cmd_sim(args: argparse.Namespace) -> int:
    from ssmr_control.core.laws import LAW_NAMES
    from ssmr_lab.bench.simbench import bench_sim

    if args.law not in LAW_NAMES:
        raise CliError(f"--law {args.law}: the batch simulator takes the pure laws only "
                       f"({', '.join(LAW_NAMES)})")
    r = bench_sim(args.n, args.t_sim, n_scalar=args.n_scalar, law=args.law, dt=args.dt,
                  workers=args.workers, rounds=args.rounds)
    return _emit(args, r, lambda r: (
        f"simulator, law {r['law']}, dt {r['dt_s']:g} s, t_sim {r['t_sim_s']:g} s "
        "(robot-control-steps per second)\n"
        f"  scalar loop  {r['scalar_steps_per_s']:>12.4g}   "
        f"({r['n_scalar']} robots, {r['scalar_wall_s']:.2f} s)\n"
        f"  batch        {r['batch_steps_per_s']:>12.4g}   "
        f"({r['n']} robots, {r['workers']} worker(s), {r['batch_wall_s']:.2f} s)\n"
        f"  ratio        {r['ratio']:>12.1f} x   "
        f"(best of {r['rounds']} rounds each; rounds: "
        f"{', '.join(f'{x:.1f}' for x in r['ratio_rounds'])}; goal >= 50; batch vs scalar on "
        f"the shared poses: max |diff| {r['max_abs_diff_vs_scalar']:.1e})"
        + (f"\n  ratio (CPU)  {r['ratio_cpu']:>12.1f} x   (process CPU time of each side)"
           if r.get("ratio_cpu") else "")))


def cmd_region(args: argparse.Namespace) -> int:
    from ssmr_lab.bench.simbench import bench_region

    ref = None if args.ref_dt.lower() == "none" else positive("--ref-dt")(args.ref_dt)
    r = bench_region(args.grid, args.thetas, args.dts, ref_dt=ref, t_max=args.t_max,
                     workers=args.workers)

    def text(r: dict[str, Any]) -> str:
        lines = [f"ssmr sim region: {r['n']} start poses ({r['grid']}^2 x {r['thetas']}), "
                 f"t_max {r['t_max_s']:g} s, {r['workers']} worker(s); "
                 f"reference dt {r['ref_dt_s']}",
                 f"  {'dt s':>8}{'wall s':>9}{'conv %':>8}{'flags differ':>14}"
                 f"{'|dtau| p99 s':>14}{'max s':>8}"]
        for row in r["runs"]:
            lines.append(f"  {row['dt_s']:>8g}{row['wall_s']:>9.1f}"
                         f"{100 * row['converged_fraction']:>8.2f}"
                         f"{fmt(row.get('converged_differ'), 'd'):>14}"
                         f"{fmt(row.get('tau_abs_diff_p99_s'), '.3g'):>14}"
                         f"{fmt(row.get('tau_abs_diff_max_s'), '.3g'):>8}")
        return "\n".join(lines)
    return _emit(args, r, text)


# -- laws ----------------------------------------------------------------------------------------

def cmd_laws(args: argparse.Namespace) -> int:
    from ssmr_lab.bench.lawbench import bench_laws, bench_stateful, profile_step

    r = bench_laws(args.calls, args.repeats)
    r["profile"] = profile_step("robust", args.calls)
    mppi = bench_stateful("mppi", steps=args.mppi_steps, repeats=min(args.repeats, 3))
    r["stateful"] = {"mppi": mppi}

    def text(r: dict[str, Any]) -> str:
        lines = [f"scalar control step, µs per call (best of {r['repeats']} x {r['calls']})",
                 f"  {'law':<14}{'law':>8}{'+eq.10+Alg.2':>14}{'Alg.1 step':>12}"]
        for name, s in r["laws"].items():
            lines.append(f"  {name:<14}{s['law_us']:>8.2f}{s['posture_us']:>14.2f}"
                         f"{s['step_us']:>12.2f}")
        lines.append(f"  parts: eq. 10 {r['parts']['target_frame_error_us']:.2f} µs, "
                     f"Algorithm 2 {r['parts']['saturate_us']:.2f} µs")
        p = r["profile"]
        lines.append("  hot spots of one robust step "
                     f"(cProfile, numpy calls: {p['numpy_calls']}):")
        for h in p["hotspots"]:
            lines.append(f"    {100 * h['own_time_fraction']:5.1f} %  {h['function']}")
        for name, m in r["stateful"].items():
            lines.append(f"  {name} (stateful, {m.get('samples')} samples, "
                         f"horizon {m.get('horizon_s')} s), closed loop, "
                         f"{m['steps_timed']} steps: wall p50 {m['p50_us']:.0f} µs, "
                         f"p99 {m['p99_us']:.0f} µs, max {m['max_us']:.0f} µs; "
                         f"CPU p50 {m['cpu_p50_us']:.0f} µs, "
                         f"p99 {m['cpu_p99_us']:.0f} µs (goal p99 <= 10000)")
        return "\n".join(lines)
    return _emit(args, r, text)


# -- eval ------------------------------------------------------------------------------------

def cmd_eval(args: argparse.Namespace) -> int:
    from ssmr_lab.bench.evalbench import bench_eval

    try:
        r = bench_eval(args.messages, args.repeats, cli=not args.no_cli)
    except (RuntimeError, OSError) as exc:
        raise CliError(str(exc)) from None
    return _emit(args, r, lambda r: (
        f"bag of {r['messages']} messages ({r['odom_messages']} odometry + as many cmd_vel, "
        f"{r['bag_bytes'] / 1e6:.1f} MB)\n"
        f"  raw rosbags read+deserialise  {r['raw_msgs_per_s']:>10.4g} msg/s  "
        f"({r['raw_s']:.2f} s)\n"
        f"  ssmr eval (in process)        {r['eval_msgs_per_s']:>10.4g} msg/s  "
        f"({r['eval_s']:.2f} s)\n"
        f"  ratio {r['ratio']:.2f} (goal >= 0.5); ssmr eval as a command: "
        f"{fmt(r['cli_wall_s'], '.2f')} s"))


# -- lockstep --------------------------------------------------------------------------------

def cmd_adapt(args: argparse.Namespace) -> int:
    import tempfile

    from ssmr_control.io.mission import MissionError, load_mission
    from ssmr_control.sim.surface import SurfaceError, load_friction_patches
    from ssmr_lab.bench.chi_adapt import DEFAULT_PATCH, figure_adapt, markdown_table, run_all

    check_plant("mujoco", "ssmr bench adapt")
    try:
        mission = load_mission(args.mission)
    except MissionError as exc:
        raise CliError(str(exc)) from None
    with tempfile.TemporaryDirectory() as tmp:
        friction = args.friction_file
        if friction is None:
            friction = Path(tmp) / "patch.yaml"
            friction.write_text(DEFAULT_PATCH)
        try:
            load_friction_patches(str(friction))
        except SurfaceError as exc:
            raise CliError(str(exc)) from None
        runs, patch_chi = run_all(mission, str(friction), progress=not args.json)
        if args.plot:
            figure_adapt(runs, mission, str(friction), patch_chi, args.plot)
    obj = {"mission": mission.name, "patch_chi": patch_chi, "runs": [r.row() for r in runs]}
    return _emit(args, obj, lambda o: f"patch chi {o['patch_chi']:.3f}\n"
                 + markdown_table(runs))


def cmd_lockstep(args: argparse.Namespace) -> int:
    from ssmr_control.io.mission import MissionError, load_mission
    from ssmr_lab.bench.lockstep import bench_lockstep

    check_plant(args.plant)
    try:
        load_mission(args.mission)
    except MissionError as exc:
        raise CliError(str(exc)) from None
    try:
        r = bench_lockstep(args.mission, law=args.law, timeout=args.timeout,
                           realtime=args.realtime, compare=args.compare,
                           executor=args.executor, plant=args.plant)
    except RuntimeError as exc:
        raise CliError(str(exc)) from None

    def text(r: dict[str, Any]) -> str:
        lines = [f"mission {r['mission']} ({r['mode']}): sim time "
                 f"{fmt(r['sim_time_s'], '.2f')} s, wall {fmt(r['wall_s'], '.2f')} s, "
                 f"RTF {fmt(r['rtf'], '.2f')}, completed {r['completed']}"]
        if "realtime" in r:
            rt = r["realtime"]
            lines.append(f"  real time: sim {fmt(rt['sim_time_s'], '.2f')} s, "
                         f"wall {fmt(rt['wall_s'], '.2f')} s")
            diffs = ", ".join(f"{k} {fmt(v, '.3g')}" for k, v in r["metric_diff"].items())
            lines.append("  |lockstep - realtime|: " + diffs)
        return "\n".join(lines)
    return _emit(args, r, text)


# -- controllers -----------------------------------------------------------------------------

def cmd_controllers(args: argparse.Namespace) -> int:
    from ssmr_lab.bench.controllers import (
        BENCH_LAWS,
        PLANTS,
        json_object,
        run_matrix,
        summarise,
        write_json,
    )

    laws = list(BENCH_LAWS)
    if args.laws:
        laws = [s.strip() for s in args.laws.split(",") if s.strip()]
    for law in laws:
        if law not in BENCH_LAWS:
            raise CliError(f"--laws: unknown law {law!r}; choose from {', '.join(BENCH_LAWS)}")
    plants = [s.strip() for s in args.plants.split(",") if s.strip()] if args.plants else None
    for p in plants or ():
        if p not in PLANTS:
            raise CliError(f"--plants: unknown plant {p!r}; choose from {', '.join(PLANTS)}")
    from tqdm import tqdm

    from ssmr_lab.bench.controllers import FAULT_SEEDS, count_cells

    seeds = FAULT_SEEDS if args.fault_seeds is None else args.fault_seeds
    n_cells = count_cells(laws, plants, args.size, seed=args.seed, fault_seeds=seeds)
    with tqdm(total=n_cells, desc="controller cells", unit="cell", file=sys.stderr,
              disable=args.no_progress) as bar:
        r = run_matrix(laws, plants, args.size, seed=args.seed, workers=args.workers,
                       progress=bar.update, fault_seeds=seeds)
    r["machine"] = args.machine_at_start
    if args.out is not None:
        write_json(r, args.out)
    if args.doc is not None:
        from ssmr_lab.bench.controllers_report import write_doc

        cmd = "ssmr bench controllers " + " ".join(sys.argv[3:]) if len(sys.argv) > 3 else ""
        write_doc(r, args.doc, command=cmd.strip() or "ssmr bench controllers",
                  machine=args.machine_at_start)
    if args.json:
        print(json.dumps(json_object(r)))
        return 0
    summary = summarise(r)

    lines = [f"controller benchmark ({r['size']}): {len(r['cells'])} cells, "
             f"{r['workers']} worker(s), {r['wall_s']:.0f} s"]
    for plant, per in summary.items():
        lines.append(f"  {plant}:  {'law':<13}{'done':>7}{'mean t/t*':>11}{'max':>7}{'hunt':>6}"
                     f"{'|dw/dt|':>9}{'p50 us':>9}{'p99 us':>9}")
        for law, s in per.items():
            lines.append(f"  {'':<{len(plant) + 3}}{law:<13}{s['completed']:>3}/{s['cells']:<3}"
                         f"{fmt(s['t_ratio_mean'], '.2f'):>11}{fmt(s['t_ratio_max'], '.2f'):>7}"
                         f"{s['hunting_max']:>6}{fmt(s['dw_dt_mean'], '.3f'):>9}"
                         f"{fmt(s['step_p50_us'], '.0f'):>9}{fmt(s['step_p99_us'], '.0f'):>9}")
    for p, why in r["skipped_plants"].items():
        lines.append(f"  plant {p} skipped: {why}")
    print("\n".join(lines))
    m = r["machine"]
    if m:
        print(machine_line(m))
    return 0


# -- registration ------------------------------------------------------------------------------

def _run(fn: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    """Note the machine (and its load average) before the benchmark starts."""
    def wrapper(args: argparse.Namespace) -> int:
        from ssmr_lab.bench.stats import machine

        args.machine_at_start = machine()
        return fn(args)
    wrapper.__doc__ = fn.__doc__
    return wrapper


def _add_latency(bs: argparse._SubParsersAction, ex_choices: tuple[str, ...]) -> None:
    """``ssmr bench latency``: odom -> cmd_vel latency over DDS against a bare rclpy echo."""
    p = bs.add_parser("latency",
                      help="odom -> cmd_vel latency of the controller vs a bare rclpy echo",
                      description="Drive the controller and a bare rclpy echo node with "
                                  "odometry at --rate and measure header stamp -> receipt of "
                                  "the resulting cmd_vel.")
    p.add_argument("--rate", type=positive("--rate", high=1000.0), required=True, metavar="HZ",
                   help="odometry rate [Hz] (e.g. 20 or 200)")
    p.add_argument("--duration", type=positive("--duration", high=3600.0), default=10.0,
                   metavar="S", help="measured window per node [s] (default 10)")
    p.add_argument("--executor", choices=ex_choices, default="default",
                   help="executor of the node under test; default: the node's own main "
                        "(SingleThreadedExecutor)")
    p.add_argument("--control-rate", type=positive("--control-rate", high=1000.0), metavar="HZ",
                   help="controller control_rate [Hz] (default: --rate)")
    add_law_option(p, "controller law (default robust)")
    p.add_argument("--warmup", type=positive("--warmup", high=60.0), default=1.0, metavar="S",
                   help="unmeasured seconds after the first answer (default 1)")
    p.add_argument("--driver-executor", choices=("single", "events"), default="single",
                   help="the driver's own executor (default single)")
    p.add_argument("--plot", type=Path, metavar="FILE.png",
                   help="write the latency CDFs of both nodes")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run(cmd_latency))


def _add_cpu(bs: argparse._SubParsersAction, ex_choices: tuple[str, ...]) -> None:
    """``ssmr bench cpu``: CPU use of the nodes during a mission."""
    p = bs.add_parser("cpu", help="CPU use of the controller and the fake robot during a mission",
                      description="CPU % of one core of each node, from /proc/PID/stat, while a "
                                  "mission runs.")
    p.add_argument("--rate", type=positive("--rate", high=1000.0), default=20.0, metavar="HZ",
                   help="control_rate and publish_rate [Hz] (default 20)")
    p.add_argument("--duration", type=positive("--duration", high=3600.0), default=20.0,
                   metavar="S", help="measured window [s] (default 20)")
    p.add_argument("--executor", choices=ex_choices, default="default",
                   help="executor of both nodes")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run(cmd_cpu))


def _add_sim(bs: argparse._SubParsersAction) -> None:
    """``ssmr bench sim``: the batch simulator against the scalar loop."""
    p = bs.add_parser("sim", help="batch simulator vs the scalar loop, robot-steps per second",
                      description="The batch simulator and the scalar closed loop on the same "
                                  "start poses.")
    p.add_argument("--n", type=positive("--n", int, high=10_000_000), default=4096,
                   help="robots (default 4096)")
    p.add_argument("--t-sim", type=positive("--t-sim", high=3600.0), default=10.0, metavar="S",
                   help="simulated time per robot [s] (default 10)")
    p.add_argument("--n-scalar", type=positive("--n-scalar", int, high=10_000), default=8,
                   metavar="M",
                   help="robots run by the scalar loop: the first M poses (default 8)")
    p.add_argument("--dt", type=positive("--dt", high=1.0), default=1e-3,
                   help="step [s] (default 1e-3)")
    add_law_option(p, "law (default robust)")
    p.add_argument("--workers", type=positive("--workers", int, high=256), default=1,
                   help="batch processes (default 1: the same single core as the scalar loop)")
    p.add_argument("--rounds", type=positive("--rounds", int, high=100), default=3,
                   help="alternating rounds of both sides; each side's best counts (default 3)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run(cmd_sim))


def _add_region(bs: argparse._SubParsersAction) -> None:
    """``ssmr bench region``: the region map's wall time per dt."""
    p = bs.add_parser("region",
                      help="`ssmr sim region` wall time per dt and agreement with a reference dt",
                      description="Time the region map at several dt and compare each start pose "
                                  "with --ref-dt.")
    p.add_argument("--grid", type=positive("--grid", int, high=2001), default=112,
                   help="N x N positions (default 112: 112^2 x 8 = 100352 starts)")
    p.add_argument("--thetas", type=positive("--thetas", int, high=360), default=8,
                   help="headings (default 8)")
    p.add_argument("--dts", type=_float_list, default=[1e-2], metavar="A,B",
                   help="dt values [s] (default 1e-2)")
    p.add_argument("--ref-dt", default="1e-3", metavar="D",
                   help="reference dt [s], or none (default 1e-3)")
    p.add_argument("--t-max", type=positive("--t-max", high=3600.0), default=60.0, metavar="S",
                   help="simulated time [s] (default 60)")
    p.add_argument("--workers", type=positive("--workers", int, high=256), default=2,
                   help="processes (default 2)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run(cmd_region))


def _add_laws(bs: argparse._SubParsersAction) -> None:
    """``ssmr bench laws``: µs per control step of each law."""
    p = bs.add_parser("laws",
                      help="µs per control step of each law on the scalar path, with hot spots")
    p.add_argument("--calls", type=positive("--calls", int, high=10_000_000), default=20000,
                   help="calls per timing loop (default 20000)")
    p.add_argument("--repeats", type=positive("--repeats", int, high=100), default=5,
                   help="timing loops; the best is kept (default 5)")
    p.add_argument("--mppi-steps", type=positive("--mppi-steps", int, high=100_000), default=400,
                   help="closed-loop steps per start pose for the mppi law's step percentiles "
                        "(default 400)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run(cmd_laws))


def _add_controllers(bs: argparse._SubParsersAction) -> None:
    """``ssmr bench controllers``: the controller benchmark matrix."""
    p = bs.add_parser("controllers",
                      help="every law x scenario x plant against the physical limit t*",
                      description="The controller benchmark matrix through the nodes' DDS-free "
                                  "closed loop; JSON and docs/controllers.md.")
    p.add_argument("--size", choices=("smoke", "full"), default="full",
                   help="seeded missions: smoke 1+1, full 4+4 (plus the 5 Table 2 poses and 3 "
                        "paper missions)")
    p.add_argument("--laws", metavar="A,B",
                   help="laws (default paper,robust,astolfi,graceful,pure_pursuit,"
                        "rotation_shim,mppi)")
    p.add_argument("--plants", metavar="A,B",
                   help="plants: kinematic, experiment, mujoco (default all that run here)")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the random missions and the first noise seed (default 0)")
    p.add_argument("--fault-seeds", type=positive("--fault-seeds", int, high=100),
                   metavar="K",
                   help="noise seeds per law and scenario on the experiment plant, a cell each "
                        "(default 3)")
    p.add_argument("--workers", type=positive("--workers", int, high=256), default=1,
                   help="processes (default 1)")
    p.add_argument("--out", type=Path, metavar="FILE.json",
                   help="write the result (no XY paths) as JSON")
    p.add_argument("--doc", type=Path, metavar="FILE.md",
                   help="write the Markdown page, its figures (figures/ beside it) and FILE.json")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run(cmd_controllers))


def _add_eval(bs: argparse._SubParsersAction) -> None:
    """``ssmr bench eval``: ``ssmr eval`` throughput against a raw rosbags read."""
    p = bs.add_parser("eval", help="`ssmr eval` throughput vs a raw rosbags read of the same bag")
    p.add_argument("--messages", type=positive("--messages", int, high=10_000_000),
                   default=100_000,
                   help="odometry messages in the generated bag (as many cmd_vel are added; "
                        "default 100000)")
    p.add_argument("--repeats", type=positive("--repeats", int, high=100), default=3,
                   help="timings of each side; the best is kept (default 3)")
    p.add_argument("--no-cli", action="store_true",
                   help="skip timing `ssmr eval` in a fresh interpreter")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run(cmd_eval))


def _add_lockstep(bs: argparse._SubParsersAction, ex_choices: tuple[str, ...]) -> None:
    """``ssmr bench lockstep``: a mission over DDS in lock-step sim time."""
    p = bs.add_parser("lockstep",
                      help="a mission over DDS in lock-step sim time: wall time and RTF",
                      description="Run a mission over DDS with the fake robot stepping the "
                                  "simulation as fast as the controller answers (needs the "
                                  "fake robot's lock-step mode).")
    p.add_argument("--mission", type=Path, required=True, help="mission YAML")
    add_law_option(p, "controller law (default robust)")
    p.add_argument("--timeout", type=positive("--timeout", high=36000.0), default=300.0,
                   metavar="S", help="wall-time bound per run [s] (default 300)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--realtime", action="store_true",
                   help="only the real-time run (no lock-step needed)")
    g.add_argument("--compare", action="store_true",
                   help="lock-step and real time, with metric differences")
    p.add_argument("--executor", choices=ex_choices, default="default",
                   help="executor of both nodes")
    p.add_argument("--plant", choices=ROBOT_PLANTS, default="kinematic",
                   help="fake robot plant (default kinematic; mujoco: physics, docs/physics.md)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run(cmd_lockstep))


def _add_adapt(bs: argparse._SubParsersAction) -> None:
    """``ssmr bench adapt``: chi on the MuJoCo robot across a friction patch."""
    p = bs.add_parser("adapt",
                      help="a mission on the MuJoCo robot across a friction patch: chi = 1, "
                           "identified, chi_curve, online (chi_adapt)",
                      description="The nodes' loop without DDS, in lock-step time, on the "
                                  "MuJoCo robot with a patch of another surface: completion, "
                                  "t_end/t*, gamma_pos_max and the yaw-rate tracking error on "
                                  "and off the patch for four ways to set chi "
                                  "(docs/physics.md, 'Chi on the move').")
    p.add_argument("--mission", type=Path, default=Path("config/missions/paper_case2.yaml"),
                   help="mission YAML (default config/missions/paper_case2.yaml)")
    p.add_argument("--friction-file", type=Path, default=None, metavar="FILE",
                   help="friction patches (the fake robot's mujoco.friction_file format; "
                        "default: mu_longitudinal 0.3 over x in [2.25, 8] m)")
    p.add_argument("--plot", type=Path, default=None, metavar="F.png",
                   help="write the figure (paths, chi, yaw-rate error)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run(cmd_adapt))


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``bench`` and its sub-commands."""
    from ssmr_lab.bench.host import EXECUTORS

    b = sub.add_parser("bench",
                       help="benchmarks (latency over DDS, CPU, simulator, laws, eval, lock-step)",
                       description="Benchmarks of the loop, the simulator, the laws and the "
                                   "evaluator; every ratio against a baseline measured in the "
                                   "same run.")
    bs = b.add_subparsers(dest="bench", metavar="BENCH", required=True)
    ex_choices = ("default", *EXECUTORS)
    _add_latency(bs, ex_choices)
    _add_cpu(bs, ex_choices)
    _add_sim(bs)
    _add_region(bs)
    _add_laws(bs)
    _add_controllers(bs)
    _add_eval(bs)
    _add_lockstep(bs, ex_choices)
    _add_adapt(bs)
