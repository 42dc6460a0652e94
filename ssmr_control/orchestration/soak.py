"""Soak: many missions back to back over real DDS, in lock-step simulated time.

One fake robot (``lockstep:=true``) and one controller (``use_sim_time:=true``) run as child
processes for the whole soak; an in-process driver node plays the operator. For each mission:

1. ``/controller/stop``; the robot's ``initial_pose`` is set to the mission's start and
   ``/fake_robot/reset`` puts it there; the driver waits until the controller has seen the
   new pose (a few odometry samples: its jump guard confirms a relocation after 3);
2. the mission is loaded through the ``mission_file`` parameter (the paper missions) or the
   ``~/waypoints`` topic (random short missions of 1-3 way-points, 0.3-0.6 m apart);
3. ``/controller/start``, and the driver waits for ``succeeded`` or ``failed``;
4. the resident memory (``VmRSS`` in ``/proc/PID/status``) of both node processes is read.

The verdict (:func:`summarize`): every mission succeeded, and neither process grew by more
than ``max_growth_mb`` between the end of the warm-up and the end.

    python -m ssmr_control.orchestration.soak --missions 200 --json soak.json
    ssmr soak --missions 10
"""

from __future__ import annotations

import argparse
import json
import math
import random
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from ssmr_control.core.metrics import gamma
from ssmr_control.core.transforms import Pose
from ssmr_control.io.mission import Mission, load_mission
from ssmr_control.io.resources import missions_dir

__all__ = [
    "SoakError",
    "MissionRecord",
    "SoakSummary",
    "random_mission",
    "mission_plan",
    "read_rss_mb",
    "summarize",
    "run_soak",
    "main",
]

MISSIONS_DIR = missions_dir()
PAPER = ("paper_case1", "paper_case2", "paper_case3")
#: Odometry samples to see after a reset before the next mission starts (the controller's
#: guard accepts a relocation after 3 consistent samples).
SETTLE_SAMPLES = 5


class SoakError(RuntimeError):
    """The soak could not run (a node died, a service did not answer)."""


@dataclass
class MissionRecord:
    """One mission of the soak."""

    k: int
    name: str
    source: str             # "mission_file" or "~/waypoints"
    state: str
    reached: int
    total: int
    t_end: float            # simulated [s]
    wall_s: float
    gamma_pos_max: float | None
    rss_mb: dict[str, float] = field(default_factory=dict)


@dataclass
class SoakSummary:
    """What the soak measured, and its verdict."""

    missions: int
    failed: list[int]
    warmup: int
    max_growth_mb: float
    rss_start_mb: dict[str, float]
    rss_after_warmup_mb: dict[str, float]
    rss_end_mb: dict[str, float]
    rss_max_mb: dict[str, float]
    growth_after_warmup_mb: dict[str, float]
    sim_time_s: float
    wall_s: float
    by_source: dict[str, int]
    passed: bool
    reasons: list[str]


def random_mission(rng: random.Random, name: str = "random") -> Mission:
    """A short random mission: a start in [-1, 1]^2, then 1-3 way-points 0.3-0.6 m apart."""
    start = Pose(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-math.pi, math.pi))
    wps = []
    x, y = start.x, start.y
    for _ in range(rng.randint(1, 3)):
        d, bearing = rng.uniform(0.3, 0.6), rng.uniform(-math.pi, math.pi)
        x, y = x + d * math.cos(bearing), y + d * math.sin(bearing)
        wps.append(Pose(round(x, 4), round(y, 4), round(bearing + rng.uniform(-1.0, 1.0), 4)))
    return Mission(name, tuple(wps), 0.1, 1e-3, start)


def mission_plan(n: int, seed: int = 0, paper_every: int = 4) -> list[Mission]:
    """``n`` missions: every ``paper_every``-th a paper mission (in turn), the others random."""
    rng = random.Random(seed)
    paper = [load_mission(MISSIONS_DIR / f"{p}.yaml") for p in PAPER]
    out = []
    for k in range(n):
        if paper_every > 0 and k % paper_every == 0:
            out.append(paper[(k // paper_every) % len(paper)])
        else:
            out.append(random_mission(rng, f"random_{k}"))
    return out


def read_rss_mb(pid: int) -> float:
    """Resident set size of process ``pid`` [MB] (``VmRSS`` of ``/proc/PID/status``)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise SoakError(f"no VmRSS for pid {pid}")


def summarize(records: Sequence[MissionRecord], rss_start: dict[str, float], *, warmup: int,
              max_growth_mb: float, wall_s: float = 0.0) -> SoakSummary:
    """The verdict: no mission failed, and no process grew by ``max_growth_mb`` after warm-up.

    Growth is measured from the RSS after mission ``warmup`` (1-based; 0: from the start) to
    the RSS after the last mission.
    """
    failed = [r.k for r in records if r.state != "succeeded"]
    names = list(rss_start)
    base = rss_start if warmup <= 0 or not records else records[min(warmup, len(records)) - 1].rss_mb
    end = records[-1].rss_mb if records else rss_start
    growth = {p: end[p] - base[p] for p in names}
    rmax = {p: max([rss_start[p], *(r.rss_mb[p] for r in records)]) for p in names}
    reasons = []
    if failed:
        reasons.append(f"{len(failed)} mission(s) did not succeed: {failed[:10]}")
    for p in names:
        if growth[p] > max_growth_mb:
            reasons.append(f"{p} grew by {growth[p]:.1f} MB after warm-up (bound {max_growth_mb:g} MB)")
    if len(records) <= warmup:
        reasons.append(f"only {len(records)} missions: not more than the warm-up ({warmup})")
    by_source: dict[str, int] = {}
    for r in records:
        by_source[r.source] = by_source.get(r.source, 0) + 1
    return SoakSummary(
        missions=len(records), failed=failed, warmup=warmup, max_growth_mb=max_growth_mb,
        rss_start_mb=dict(rss_start), rss_after_warmup_mb=dict(base), rss_end_mb=dict(end), rss_max_mb=rmax,
        growth_after_warmup_mb=growth, sim_time_s=sum(r.t_end for r in records), wall_s=wall_s,
        by_source=by_source, passed=not reasons, reasons=reasons,
    )


# -- the DDS part ----------------------------------------------------------------------------------
def _path_msg(mission: Mission, frame: str = "odom") -> Any:
    from ssmr_control.ros.conversions import path_msg, sec_to_stamp

    return path_msg(mission.waypoints, frame, sec_to_stamp(0.0))


class _Driver:
    """The operator: services, parameters, ~/waypoints, and what the controller reports."""

    def __init__(self, context: Any) -> None:
        from nav_msgs.msg import Odometry
        from nav_msgs.msg import Path as PathMsg
        from rcl_interfaces.srv import SetParameters
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import String
        from std_srvs.srv import Trigger

        self.node = Node("ssmr_soak", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.status: dict[str, Any] = {}
        self.odom_count = 0
        self.odom_pose: Pose | None = None
        self.recording: list[tuple[float, float, float]] | None = None
        self.mission_file = ""
        status_qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.node.create_subscription(String, "/controller/status", self._on_status, status_qos)
        self.node.create_subscription(Odometry, "/odom", self._on_odom,
                                      QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.path_pub = self.node.create_publisher(PathMsg, "/controller/waypoints",
                                                   QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE))
        self._triggers = {n: self.node.create_client(Trigger, n)
                          for n in ("/controller/start", "/controller/stop", "/fake_robot/reset")}
        self.setp = {n: self.node.create_client(SetParameters, f"{n}/set_parameters")
                     for n in ("/controller", "/fake_robot")}
        self._trigger_type, self._setp_type = Trigger, SetParameters

    def _on_status(self, msg: Any) -> None:
        try:
            self.status = json.loads(msg.data)
        except ValueError:
            pass

    def _on_odom(self, msg: Any) -> None:
        from ssmr_control.ros.conversions import odom_sample

        s = odom_sample(msg)
        if s.problem:
            return
        self.odom_count += 1
        self.odom_pose = s.pose
        if self.recording is not None:
            self.recording.append((s.pose.x, s.pose.y, s.pose.theta))

    def spin_until(self, cond: Callable[[], bool], timeout: float, what: str,
                   alive: Callable[[], None] = lambda: None) -> None:
        end = time.monotonic() + timeout
        while not cond():
            alive()
            if time.monotonic() > end:
                raise SoakError(f"timed out after {timeout:g} s {what}")
            self.executor.spin_once(timeout_sec=0.02)

    def call(self, client: Any, request: Any, what: str, alive: Callable[[], None]) -> Any:
        self.spin_until(client.service_is_ready, 30.0, f"waiting for {client.srv_name}", alive)
        fut = client.call_async(request)
        self.spin_until(fut.done, 30.0, what, alive)
        return fut.result()

    def trigger(self, name: str, alive: Callable[[], None]) -> tuple[bool, str]:
        res = self.call(self._triggers[name], self._trigger_type.Request(), f"calling {name}", alive)
        return bool(res.success), str(res.message)

    def set_param(self, node: str, name: str, value: Any, alive: Callable[[], None]) -> None:
        from rclpy.parameter import Parameter

        req = self._setp_type.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        (res,) = self.call(self.setp[node], req, f"setting {node} {name}", alive).results
        if not res.successful:
            raise SoakError(f"{node}: {name} := {value!r} refused: {res.reason}")

    def close(self) -> None:
        self.node.destroy_node()


def _run_one(drv: _Driver, k: int, mission: Mission, pids: dict[str, int], alive: Callable[[], None],
             timeout: float, start_tolerance: float) -> MissionRecord:
    t0 = time.monotonic()
    drv.trigger("/controller/stop", alive)
    start = mission.start_pose()
    drv.set_param("/fake_robot", "initial_pose", [float(start.x), float(start.y), float(start.theta)], alive)
    ok, msg = drv.trigger("/fake_robot/reset", alive)
    if not ok:
        raise SoakError(f"/fake_robot/reset refused: {msg}")
    n0 = drv.odom_count
    at_start = (lambda: drv.odom_pose is not None and math.hypot(drv.odom_pose.x - start.x,
                                                                 drv.odom_pose.y - start.y) < start_tolerance)
    drv.spin_until(lambda: drv.odom_count >= n0 + SETTLE_SAMPLES and at_start(), 30.0,
                   "waiting for odometry at the start", alive)
    accepted = int(drv.status.get("counters", {}).get("missions_accepted", 0))
    file_name = MISSIONS_DIR / f"{mission.name}.yaml"
    if mission.name in PAPER:
        source, name = "mission_file", mission.name
        if drv.mission_file == str(file_name):    # the same value again: make it a change
            drv.set_param("/controller", "mission_file", "", alive)
        drv.set_param("/controller", "mission_file", str(file_name), alive)
        drv.mission_file = str(file_name)
    else:
        source, name = "~/waypoints", "waypoints_topic"
        drv.path_pub.publish(_path_msg(mission))
    drv.spin_until(lambda: drv.status.get("counters", {}).get("missions_accepted", 0) > accepted
                   and drv.status.get("mission") == name and drv.status.get("state") == "idle", 30.0,
                   f"mission {k} ({mission.name}) to load", alive)
    if drv.status.get("total") != len(mission.waypoints):
        raise SoakError(f"mission {k}: controller has {drv.status.get('total')} way-points, sent "
                        f"{len(mission.waypoints)}")
    drv.recording = []
    ok, msg = drv.trigger("/controller/start", alive)
    if not ok:
        raise SoakError(f"/controller/start refused: {msg}")
    t_run: list[float] = []

    def ended() -> bool:
        st = drv.status
        if st.get("state") == "running" and not t_run:
            t_run.append(float(st["t"]))
        return bool(t_run) and st.get("state") in ("succeeded", "failed")

    drv.spin_until(ended, timeout, f"mission {k} ({mission.name}) to end", alive)
    st = drv.status
    rec = drv.recording
    drv.recording = None
    g = None
    if rec:
        a = np.asarray(rec, float)
        gm = gamma(a[:, 0], a[:, 1], a[:, 2], mission.waypoints).pos_max
        g = float(gm) if math.isfinite(gm) else None
    return MissionRecord(
        k=k, name=mission.name, source=source, state=str(st.get("state")), reached=int(st.get("reached", 0)),
        total=int(st.get("total", 0)), t_end=float(st["t"]) - t_run[0], wall_s=time.monotonic() - t0,
        gamma_pos_max=g, rss_mb={p: read_rss_mb(pid) for p, pid in pids.items()},
    )


def run_soak(
    missions: Sequence[Mission], *, faults: str = "", goal_tolerance: float = 0.0, warmup: int = 10,
    max_growth_mb: float = 10.0, mission_timeout: float = 120.0, log_dir: Path | None = None,
    controller_params: Sequence[str] = (), progress: Callable[[MissionRecord], None] | None = None,
) -> tuple[SoakSummary, list[MissionRecord]]:
    """Run ``missions`` back to back over DDS (see the module docstring).

    Args:
        goal_tolerance: the controller's override (0: each mission's own).
        mission_timeout: wall-time bound per mission [s]; the controller's own
            ``mission_timeout`` (simulated) is 300 s.
        controller_params: extra ``NAME:=VALUE`` for the controller (``terminal_radius:=0.0``).
    """
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from ssmr_control.orchestration.bringup import EXIT_GRACE, node_command, popen_node, tail

    log_dir = log_dir or Path(tempfile.mkdtemp(prefix="ssmr_soak_"))
    log_dir.mkdir(parents=True, exist_ok=True)
    robot = ["lockstep:=true"] + ([f"faults:='{faults}'"] if faults else [])
    controller = ["use_sim_time:=true", "autostart:=false", "mission_timeout:=300.0"]
    if goal_tolerance > 0.0:
        controller.append(f"goal_tolerance:={float(goal_tolerance)!r}")
    controller += list(controller_params)
    procs: dict[str, subprocess.Popen[bytes]] = {}
    context = rclpy.Context()
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)  # not sys.argv
    drv: _Driver | None = None
    records: list[MissionRecord] = []
    t0 = time.monotonic()
    try:
        for name, params in (("fake_robot", robot), ("controller", controller)):
            procs[name] = popen_node(node_command(name, params), log_dir / f"{name}.log")
        pids = {name: p.pid for name, p in procs.items()}

        def alive() -> None:
            for name, p in procs.items():
                if p.poll() is not None:
                    raise SoakError(f"{name} exited with code {p.returncode}:\n{tail(log_dir / f'{name}.log')}")

        drv = _Driver(context)
        drv.spin_until(lambda: bool(drv.status) and drv.odom_count > 0 and drv.path_pub.get_subscription_count() > 0,
                       30.0, "for the nodes to come up", alive)
        rss_start = {p: read_rss_mb(pid) for p, pid in pids.items()}
        for k, m in enumerate(missions):
            # With noise or delay the reported start is only near the true one.
            r = _run_one(drv, k, m, pids, alive, mission_timeout, 0.05 if faults else 1e-6)
            records.append(r)
            if progress is not None:
                progress(r)
    finally:
        if drv is not None:
            drv.close()
        rclpy.try_shutdown(context=context)
        for name in ("controller", "fake_robot"):
            p = procs.get(name)
            if p is None:
                continue
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
            try:
                p.wait(EXIT_GRACE)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
    summary = summarize(records, rss_start, warmup=warmup, max_growth_mb=max_growth_mb,
                        wall_s=time.monotonic() - t0)
    return summary, records


def _text(s: SoakSummary) -> str:
    lines = [
        f"soak: {s.missions} missions ({', '.join(f'{n} via {k}' for k, n in s.by_source.items())}): "
        + ("PASSED" if s.passed else "FAILED: " + "; ".join(s.reasons)),
        f"  simulated {s.sim_time_s:.0f} s in {s.wall_s:.0f} s of wall time",
        f"  failed missions: {s.failed or 'none'}",
    ]
    for p in s.rss_start_mb:
        lines.append(f"  {p:<10} RSS start {s.rss_start_mb[p]:.1f} MB, after warm-up ({s.warmup}) "
                     f"{s.rss_after_warmup_mb[p]:.1f} MB, end {s.rss_end_mb[p]:.1f} MB, max {s.rss_max_mb[p]:.1f} MB: "
                     f"growth {s.growth_after_warmup_mb[p]:+.2f} MB (bound {s.max_growth_mb:g})")
    return "\n".join(lines)


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """The soak's options (shared by ``ssmr soak`` and ``python -m ssmr_control.orchestration.soak``)."""
    ap.add_argument("--missions", type=int, default=200, help="number of missions (default 200)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the random missions (default 0)")
    ap.add_argument("--paper-every", type=int, default=4,
                    help="every N-th mission is a paper mission, loaded by mission_file (default 4; 0: none)")
    ap.add_argument("--faults", default="", help="fault profiles for the fake robot (see ssmr bringup --faults)")
    ap.add_argument("--goal-tolerance", type=float, default=0.0, help="controller goal tolerance (default: each mission's)")
    ap.add_argument("--warmup", type=int, default=None, help="missions before memory growth is measured "
                    "(default: a tenth, at least 1)")
    ap.add_argument("--max-growth-mb", type=float, default=10.0, help="RSS growth bound after warm-up [MB] (default 10)")
    ap.add_argument("--mission-timeout", type=float, default=120.0, help="wall-time bound per mission [s]")
    ap.add_argument("--controller-param", action="append", default=[], metavar="NAME:=VALUE",
                    help="extra controller parameter (repeatable), e.g. terminal_radius:=0.0")
    ap.add_argument("--json", type=Path, metavar="FILE", help="write the summary and every mission here ('-': stdout)")
    ap.add_argument("--log-dir", type=Path, help="keep the nodes' logs here")
    ap.add_argument("--quiet", action="store_true", help="no line per mission")


def run_from_args(a: argparse.Namespace, error: Callable[[str], Exception]) -> int:
    """Validate ``a``, run, print; exit 0 when the soak passed, 1 when it did not."""
    from ssmr_control.sim.faults import FaultError, parse_faults

    if a.missions < 1:
        raise error(f"--missions must be >= 1, got {a.missions}")
    if a.paper_every < 0:
        raise error(f"--paper-every must be >= 0, got {a.paper_every}")
    if not (a.max_growth_mb > 0 and a.mission_timeout > 0) or a.goal_tolerance < 0:
        raise error("--max-growth-mb and --mission-timeout must be > 0, --goal-tolerance >= 0")
    try:
        parse_faults(a.faults)
    except FaultError as exc:
        raise error(f"--faults: {exc}") from None
    for spec in a.controller_param:
        if ":=" not in spec or not spec.split(":=", 1)[0].strip():
            raise error(f"--controller-param {spec!r}: expected NAME:=VALUE")
    warmup = a.warmup if a.warmup is not None else max(1, a.missions // 10)
    if not 0 <= warmup < a.missions:
        raise error(f"--warmup must be in [0, {a.missions}), got {warmup}")
    plan = mission_plan(a.missions, a.seed, a.paper_every)
    to_stdout = a.json is not None and str(a.json) == "-"

    def progress(r: MissionRecord) -> None:
        if not a.quiet and not to_stdout:
            rss = " ".join(f"{p} {v:.1f} MB" for p, v in r.rss_mb.items())
            print(f"[{r.k + 1}/{a.missions}] {r.name:<12} {r.state:<9} {r.reached}/{r.total} t_end {r.t_end:6.2f} s "
                  f"wall {r.wall_s:5.2f} s  RSS {rss}", file=sys.stderr, flush=True)

    try:
        summary, records = run_soak(plan, faults=a.faults, goal_tolerance=a.goal_tolerance, warmup=warmup,
                                    max_growth_mb=a.max_growth_mb, mission_timeout=a.mission_timeout,
                                    log_dir=a.log_dir, controller_params=a.controller_param, progress=progress)
    except SoakError as exc:
        raise error(str(exc)) from None
    doc = {"summary": asdict(summary), "missions": [asdict(r) for r in records],
           "settings": {"missions": a.missions, "seed": a.seed, "paper_every": a.paper_every, "faults": a.faults,
                        "goal_tolerance": a.goal_tolerance, "controller_params": a.controller_param}}
    if to_stdout:
        print(json.dumps(doc))
    else:
        if a.json is not None:
            a.json.write_text(json.dumps(doc, indent=1) + "\n")
        print(_text(summary))
    return 0 if summary.passed else 1


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ssmr_control.orchestration.soak", description=__doc__.splitlines()[0])
    add_arguments(ap)
    a = ap.parse_args(argv)

    class _Err(Exception):
        pass

    try:
        return run_from_args(a, _Err)
    except _Err as exc:
        print(f"soak: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
