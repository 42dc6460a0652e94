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

    python -m ssmr_lab.soak --missions 200 --json soak.json
    ssmr soak --missions 10
"""

from __future__ import annotations

import argparse
from dataclasses import asdict, dataclass, field
import json
import math
from pathlib import Path
import random
import sys
import time
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np

from ssmr_control.core.metrics import gamma
from ssmr_control.core.transforms import Pose
from ssmr_control.evaluation.report import TERMINAL
from ssmr_control.io.mission import Mission, load_mission
from ssmr_control.io.resources import missions_dir
from ssmr_control.orchestration.procs import ChildExited, check_node_params

if TYPE_CHECKING:   # rclpy is loaded when a soak runs, not when its options are parsed
    from ssmr_control.orchestration.bringup import Bringup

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
    base = records[min(warmup, len(records)) - 1].rss_mb if warmup > 0 and records else rss_start
    end = records[-1].rss_mb if records else rss_start
    growth = {p: end[p] - base[p] for p in names}
    rmax = {p: max([rss_start[p], *(r.rss_mb[p] for r in records)]) for p in names}
    reasons = []
    if failed:
        reasons.append(f"{len(failed)} mission(s) did not succeed: {failed[:10]}")
    for p in names:
        if growth[p] > max_growth_mb:
            reasons.append(f"{p} grew by {growth[p]:.1f} MB after warm-up "
                           f"(bound {max_growth_mb:g} MB)")
    if len(records) <= warmup:
        reasons.append(f"only {len(records)} missions: not more than the warm-up ({warmup})")
    by_source: dict[str, int] = {}
    for r in records:
        by_source[r.source] = by_source.get(r.source, 0) + 1
    return SoakSummary(
        missions=len(records), failed=failed, warmup=warmup, max_growth_mb=max_growth_mb,
        rss_start_mb=dict(rss_start), rss_after_warmup_mb=dict(base), rss_end_mb=dict(end),
        rss_max_mb=rmax, growth_after_warmup_mb=growth, sim_time_s=sum(r.t_end for r in records),
        wall_s=wall_s,
        by_source=by_source, passed=not reasons, reasons=reasons,
    )


# -- the DDS part ---------------------------------------------------------------------------
def _wait(b: Bringup, cond: Callable[[], bool], timeout: float, what: str) -> None:
    if not b.spin_until(cond, timeout, what):
        raise SoakError(f"timed out after {timeout:g} s {what}")


def _set_param(b: Bringup, node: str, name: str, value: Any) -> None:
    (res,) = b.session.set_params(node, 30.0, **{name: value})
    if not res.successful:
        raise SoakError(f"{node}: {name} := {value!r} refused: {res.reason}")


def _trigger(b: Bringup, name: str) -> None:
    res = b.session.trigger(name, 30.0)
    if not res.success:
        raise SoakError(f"{name} refused: {res.message}")


def _run_one(b: Bringup, path_pub: Any, k: int, mission: Mission, timeout: float,
             start_tolerance: float) -> MissionRecord:
    """One mission: stop, reset to its start, load it, start it, wait for its end."""
    from ssmr_control.ros.conversions import path_msg, sec_to_stamp

    t0 = time.monotonic()
    rec = b.record

    def status() -> dict[str, Any]:
        return rec.last_status or {}

    def ran() -> list[dict[str, Any]]:
        return [s for s in rec.status[i_status:] if s.get("state") == "running"]

    _trigger(b, "/controller/stop")
    start = mission.start_pose()
    _set_param(b, "/fake_robot", "initial_pose", [float(v) for v in start])
    _trigger(b, "/fake_robot/reset")
    n0 = len(rec.odom)
    _wait(b, lambda: len(rec.odom) >= n0 + SETTLE_SAMPLES
          and math.hypot(rec.odom[-1][1] - start.x, rec.odom[-1][2] - start.y) < start_tolerance,
          30.0, "waiting for odometry at the start")
    accepted = int(status().get("counters", {}).get("missions_accepted", 0))
    if mission.name in PAPER:
        source, name = "mission_file", mission.name
        # Cleared first, so that the same file again is a change of the parameter.
        _set_param(b, "/controller", "mission_file", "")
        _set_param(b, "/controller", "mission_file", str(MISSIONS_DIR / f"{mission.name}.yaml"))
    else:
        source, name = "~/waypoints", "waypoints_topic"
        path_pub.publish(path_msg(mission.waypoints, "odom", sec_to_stamp(0.0)))
    _wait(b, lambda: status().get("counters", {}).get("missions_accepted", 0) > accepted
          and status().get("mission") == name and status().get("state") == "idle", 30.0,
          f"for mission {k} ({mission.name}) to load")
    if status().get("total") != len(mission.waypoints):
        raise SoakError(f"mission {k}: controller has {status().get('total')} way-points, sent "
                        f"{len(mission.waypoints)}")
    i_odom, i_status = len(rec.odom), len(rec.status)
    _trigger(b, "/controller/start")
    _wait(b, lambda: bool(ran()) and status().get("state") in TERMINAL, timeout,
          f"for mission {k} ({mission.name}) to end")
    st, t_run = status(), float(ran()[0]["t"])
    _, x, y, th = np.asarray(rec.odom[i_odom:], float).reshape(-1, 4).T
    g = gamma(x, y, th, mission.waypoints).pos_max if len(x) else math.nan
    out = MissionRecord(
        k=k, name=mission.name, source=source, state=str(st.get("state")),
        reached=int(st.get("reached", 0)), total=int(st.get("total", 0)),
        t_end=float(st["t"]) - t_run,
        wall_s=time.monotonic() - t0, gamma_pos_max=float(g) if math.isfinite(g) else None,
        rss_mb={c.name: read_rss_mb(c.pid) for c in b.children},
    )
    del rec.odom[:], rec.cmd[:], rec.status[:-1]      # the driver keeps no history
    return out


def run_soak(
    missions: Sequence[Mission], *, faults: str = "", goal_tolerance: float = 0.0,
    warmup: int = 10, max_growth_mb: float = 10.0, mission_timeout: float = 120.0,
    log_dir: Path | None = None, controller_params: Sequence[str] = (),
    progress: Callable[[MissionRecord], None] | None = None,
) -> tuple[SoakSummary, list[MissionRecord]]:
    """Run ``missions`` back to back over DDS (see the module docstring).

    Args:
        goal_tolerance: the controller's override (0: each mission's own).
        mission_timeout: wall-time bound per mission [s]; the controller's own
            ``mission_timeout`` (simulated) is 300 s.
        controller_params: extra ``NAME:=VALUE`` for the controller (``terminal_radius:=0.0``).
    """
    from nav_msgs.msg import Path as PathMsg

    from ssmr_control.orchestration.bringup import Bringup, BringupError, BringupOptions
    from ssmr_control.ros.qos import PLAN_QOS

    controller = ["mission_timeout:=300.0"]
    if goal_tolerance > 0.0:
        controller.append(f"goal_tolerance:={float(goal_tolerance)!r}")
    opts = BringupOptions(None, None, lockstep=True, faults=faults, log_dir=log_dir,
                          controller_params=[*controller, *controller_params])
    records: list[MissionRecord] = []
    t0 = time.monotonic()
    try:
        with Bringup(opts) as b:
            path_pub = b.monitor.create_publisher(PathMsg, "/controller/waypoints", PLAN_QOS)
            b.wait_ready(need_mission=False)
            _wait(b, lambda: path_pub.get_subscription_count() > 0, 30.0,
                  "for the controller to subscribe /controller/waypoints")
            rss_start = {c.name: read_rss_mb(c.pid) for c in b.children}
            for k, m in enumerate(missions):
                # With noise or delay the reported start is only near the true one.
                r = _run_one(b, path_pub, k, m, mission_timeout, 0.05 if faults else 1e-6)
                records.append(r)
                if progress is not None:
                    progress(r)
    except (BringupError, ChildExited, TimeoutError) as exc:
        raise SoakError(str(exc)) from None
    summary = summarize(records, rss_start, warmup=warmup, max_growth_mb=max_growth_mb,
                        wall_s=time.monotonic() - t0)
    return summary, records


def _text(s: SoakSummary) -> str:
    sources = ", ".join(f"{n} via {k}" for k, n in s.by_source.items())
    lines = [
        f"soak: {s.missions} missions ({sources}): "
        + ("PASSED" if s.passed else "FAILED: " + "; ".join(s.reasons)),
        f"  simulated {s.sim_time_s:.0f} s in {s.wall_s:.0f} s of wall time",
        f"  failed missions: {s.failed or 'none'}",
    ]
    for p in s.rss_start_mb:
        lines.append(f"  {p:<10} RSS start {s.rss_start_mb[p]:.1f} MB, after warm-up ({s.warmup}) "
                     f"{s.rss_after_warmup_mb[p]:.1f} MB, end {s.rss_end_mb[p]:.1f} MB, "
                     f"max {s.rss_max_mb[p]:.1f} MB: growth {s.growth_after_warmup_mb[p]:+.2f} MB "
                     f"(bound {s.max_growth_mb:g})")
    return "\n".join(lines)


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """The soak's options (``ssmr soak`` and ``python -m ssmr_lab.soak``)."""
    arg = ap.add_argument
    arg("--missions", type=int, default=200, help="number of missions (default 200)")
    arg("--seed", type=int, default=0, help="seed of the random missions (default 0)")
    arg("--paper-every", type=int, default=4, help="every N-th mission is a paper mission, "
        "loaded by mission_file (default 4; 0: none)")
    arg("--faults", default="", help="fake robot fault profiles (see ssmr bringup --faults)")
    arg("--goal-tolerance", type=float, default=0.0,
        help="controller goal tolerance (default: each mission's)")
    arg("--warmup", type=int, default=None,
        help="missions before memory growth is measured (default: a tenth, at least 1)")
    arg("--max-growth-mb", type=float, default=10.0,
        help="RSS growth bound after warm-up [MB] (default 10)")
    arg("--mission-timeout", type=float, default=120.0, help="wall-time bound per mission [s]")
    arg("--controller-param", action="append", default=[], metavar="NAME:=VALUE",
        help="extra controller parameter (repeatable), e.g. terminal_radius:=0.0")
    arg("--json", type=Path, metavar="FILE",
        help="write the summary and every mission here ('-': stdout)")
    arg("--log-dir", type=Path, help="keep the nodes' logs here")
    arg("--quiet", action="store_true", help="no line per mission")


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
    try:
        check_node_params("--controller-param", a.controller_param)
    except ValueError as exc:
        raise error(str(exc)) from None
    warmup = a.warmup if a.warmup is not None else max(1, a.missions // 10)
    if not 0 <= warmup < a.missions:
        raise error(f"--warmup must be in [0, {a.missions}), got {warmup}")
    plan = mission_plan(a.missions, a.seed, a.paper_every)
    to_stdout = a.json is not None and str(a.json) == "-"

    def progress(r: MissionRecord) -> None:
        if not a.quiet and not to_stdout:
            rss = " ".join(f"{p} {v:.1f} MB" for p, v in r.rss_mb.items())
            print(f"[{r.k + 1}/{a.missions}] {r.name:<12} {r.state:<9} {r.reached}/{r.total} "
                  f"t_end {r.t_end:6.2f} s wall {r.wall_s:5.2f} s  RSS {rss}",
                  file=sys.stderr, flush=True)

    try:
        summary, records = run_soak(
            plan, faults=a.faults, goal_tolerance=a.goal_tolerance, warmup=warmup,
            max_growth_mb=a.max_growth_mb, mission_timeout=a.mission_timeout, log_dir=a.log_dir,
            controller_params=a.controller_param, progress=progress)
    except SoakError as exc:
        raise error(str(exc)) from None
    doc = {"summary": asdict(summary), "missions": [asdict(r) for r in records],
           "settings": {"missions": a.missions, "seed": a.seed, "paper_every": a.paper_every,
                        "faults": a.faults, "goal_tolerance": a.goal_tolerance,
                        "controller_params": a.controller_param}}
    if to_stdout:
        print(json.dumps(doc))
    else:
        if a.json is not None:
            a.json.write_text(json.dumps(doc, indent=1) + "\n")
        print(_text(summary))
    return 0 if summary.passed else 1


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ssmr_lab.soak",
                                 description=__doc__.splitlines()[0])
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
