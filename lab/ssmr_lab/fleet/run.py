"""A fleet over DDS: N namespaced robots (fake robot + controller), a bounded number of processes.

Whatever N is, :func:`run_fleet` starts ``2 K`` children (:mod:`ssmr_control.orchestration.procs`),
``K`` from :func:`auto_hosts` (one per 50 robots, at most 4 and the number of cores) or given:

- ``K`` :mod:`~ssmr_lab.fleet.host` processes that each run their share of the
  controller nodes (:class:`~ssmr_control.ros.controller.ControllerNode`), one per
  namespace, on one executor;
- ``K`` that each run their share of the fake robots
  (:class:`~ssmr_control.ros.fake_robot.FakeRobotNode`);

and this process observes with one :class:`~ssmr_control.ros.monitor.Monitor` per robot in one
:class:`~ssmr_control.orchestration.procs.Session`. The nodes are the classes that ``ros2 run``
starts, each with its namespace and its own parameters. One rclpy context is one DDS participant,
so a fleet of any size is ``2 K + 1`` participants (at most 9), below the ~32 that a participant
finds under ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``
(:data:`~ssmr_control.orchestration.discovery.PARTICIPANT_LIMIT`). Several hosts of a kind let a
fleet use several cores (a Python process runs on one core at a time), but each host also pays its
own discovery and graph upkeep: on two cores, one host of each kind costs less CPU up to fifty
robots (``docs/fleet.md``).

Each robot's mission is written to a file in the log folder and loaded by its controller
(``mission_file``, ``autostart:=false``, ``resume:=false``: a simulated fleet always starts
afresh). In lock-step each fake robot owns ``<namespace>/clock``. Readiness needs no graph
introspection, as in :class:`~ssmr_control.orchestration.bringup.Bringup` (so it holds with
``ROS_DISCOVERY_SERVER`` set): every monitor has odometry and its controller's latched status with
the mission, and its ``<namespace>/controller/start`` is matched. Robots not ready within the
start-up timeout are named with what is missing and the likely cause
(:func:`~ssmr_control.orchestration.discovery.likely_causes`). Then every controller is started at
once.

Once every robot is up, the monitors keep only the status: the samples come from taps in
the hosts (each odometry sample and command as published, with its wall time of
publication; :mod:`~ssmr_lab.fleet.host`). An observer subscribed to every robot's
``odom`` and ``cmd_vel`` would deserialize 40 messages per robot and second and make the
nodes send each one twice, which at fifty robots costs more CPU than the controllers' own
work. Per robot: the ``ssmr sim mission`` metrics
(:func:`~ssmr_control.evaluation.report.run_metrics` on a :class:`RunRecord` of the taps and
the status), and the command latency: the wall time from the fake robot host's
publication of an odometry sample to the controller host's publication of the command
that answers it (joined on the odometry stamp; :func:`command_latencies`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
import math
import os
from pathlib import Path
import sys
import tempfile
import time
from typing import Any, Callable, Sequence

import numpy as np

from ssmr_control.control.config import law_defaults
from ssmr_control.core.params import ControlParams
from ssmr_control.evaluation.report import TERMINAL, RunRecord, run_metrics
from ssmr_control.io.mission import dump_mission
from ssmr_control.orchestration.discovery import likely_causes
from ssmr_control.orchestration.procs import (
    ChildExited,
    Session,
    start_child,
    stop_all,
)
from ssmr_lab.cputime import cpu_seconds
from ssmr_lab.fleet.config import Fleet

__all__ = [
    "FleetOptions",
    "FleetError",
    "RobotResult",
    "FleetResult",
    "run_fleet",
    "command_latencies",
    "tap_record",
    "host_commands",
    "auto_hosts",
    "JSON_KEYS",
    "READY_TIMEOUT",
]

#: The keys every ``ssmr fleet --json`` object has (more follow them).
JSON_KEYS = ("robots", "completed", "t_end", "gamma_pos_max", "wall_s", "cpu_s_per_robot")
#: How long the nodes get to come up [s] (wall time), plus :data:`READY_PER_ROBOT` each.
READY_TIMEOUT = 30.0
READY_PER_ROBOT = 0.5
#: How long the start services get to answer, together [s].
START_TIMEOUT = 20.0
_HOST = "ssmr_lab.fleet.host"
#: Automatic host count: one host of each kind per this many robots, at most
#: :data:`MAX_HOSTS` and the number of CPU cores (2 x hosts + 1 participants in all).
ROBOTS_PER_HOST = 50
MAX_HOSTS = 4
#: The fake robots' RK4 step of eq. 2 [s] (the node's default is 1 ms): a command is held
#: for a 50 ms period, over which RK4 at 10 ms stays within 1e-12 m of 1 ms, at a fifth of
#: the CPU; ``--robot-param integration_dt:=...`` overrides it.
INTEGRATION_DT = 0.01


class FleetError(RuntimeError):
    """The fleet could not be run (a host died, robots were not discovered)."""


@dataclass
class FleetOptions:
    """What to run.

    Attributes:
        fleet: the robots (namespace, start, mission).
        law: every controller's law.
        plant: the fake robots' plant, ``kinematic`` or ``mujoco``.
        lockstep: each fake robot owns ``<namespace>/clock`` and steps as fast as its
            controller answers; the controllers use simulated time.
        faults: fault profiles for every fake robot (``drop30,noise``), or ``""``.
        fault_seed: robot ``k`` draws its random faults from seed ``fault_seed + k``.
        fault_file: a YAML file of named fault profiles, or None.
        timeout: wall-time bound for the missions [s].
        ready_timeout: how long the nodes get to come up [s]; None:
            :data:`READY_TIMEOUT` + :data:`READY_PER_ROBOT` per robot.
        controller_params, robot_params: extra ``NAME:=VALUE`` for every controller / robot.
        executor: ``events`` or ``single`` for the hosts (``SSMR_EXECUTOR``); ``""``: the
            nodes' default (:func:`~ssmr_control.ros.spin.make_executor`).
        hosts: processes of each kind (controllers, fake robots), robots dealt round robin;
            0: :func:`auto_hosts`. One Python process runs on one core at a time.
        log_dir: the hosts' logs, specs, mission files and timing taps (default: temporary).
    """

    fleet: Fleet
    law: str = "robust"
    plant: str = "kinematic"
    lockstep: bool = False
    faults: str = ""
    fault_seed: int = 0
    fault_file: Path | None = None
    timeout: float = 180.0
    ready_timeout: float | None = None
    controller_params: Sequence[str] = ()
    robot_params: Sequence[str] = ()
    executor: str = ""
    hosts: int = 0
    log_dir: Path | None = None


@dataclass
class RobotResult:
    """One robot: its final state, the metrics, what its monitor received, its latencies [s]."""

    namespace: str
    state: str
    metrics: dict[str, Any]
    record: RunRecord
    latency: np.ndarray = field(default_factory=lambda: np.zeros(0))


@dataclass
class FleetResult:
    """The fleet's run.

    Attributes:
        wall_s: wall time of the whole run, start-up included [s].
        mission_wall_s: wall time from the start calls to the last robot's end [s].
        cpu_s: CPU time of each host process (start-up included) and of this observer [s].
        cpu_mission_s: the same, during the missions only [s].
    """

    robots: list[RobotResult]
    lockstep: bool
    wall_s: float
    mission_wall_s: float
    cpu_s: dict[str, float]
    cpu_mission_s: dict[str, float]
    executor: str
    log_dir: Path
    exit_codes: dict[str, int] = field(default_factory=dict)

    @property
    def completed(self) -> int:
        return sum(bool(r.metrics.get("completed")) for r in self.robots)

    def latency_ms(self) -> dict[str, float | None]:
        """Command latency percentiles over every robot's commands [ms]."""
        lat = np.concatenate([r.latency for r in self.robots]) if self.robots else np.zeros(0)
        if lat.size == 0:
            return {"p50": None, "p99": None, "max": None, "samples": 0}
        p50, p99 = np.percentile(lat, [50, 99]) * 1e3
        return {
            "p50": float(p50),
            "p99": float(p99),
            "max": float(lat.max() * 1e3),
            "samples": int(lat.size),
        }

    def summary(self) -> dict[str, Any]:
        """The ``ssmr fleet --json`` object: :data:`JSON_KEYS` first, then details."""
        n = len(self.robots)
        hosts = sum(v for k, v in self.cpu_s.items() if k != "observer")
        hosts_mission = sum(v for k, v in self.cpu_mission_s.items() if k != "observer")
        t_end = [float(r.metrics["t_end"]) for r in self.robots]
        done = [t for r, t in zip(self.robots, t_end) if r.metrics.get("completed")]
        return {
            "robots": n,
            "completed": self.completed,
            "t_end": t_end,
            "gamma_pos_max": [r.metrics.get("gamma_pos_max") for r in self.robots],
            "wall_s": self.wall_s,
            "cpu_s_per_robot": hosts / max(n, 1),
            "cpu_s_per_robot_mission": hosts_mission / max(n, 1),
            "t_end_spread": (max(done) - min(done)) if done else None,
            "mission_wall_s": self.mission_wall_s,
            "real_time_factor": (
                max(t_end) / self.mission_wall_s if t_end and self.mission_wall_s > 0 else None
            ),
            "latency_ms": self.latency_ms(),
            "lockstep": self.lockstep,
            "executor": self.executor,
            "hosts": sum(1 for k in self.cpu_s if k.startswith("controller_host")),
            "cpu_s": self.cpu_s,
            "namespaces": [r.namespace for r in self.robots],
            "states": [r.state for r in self.robots],
            "reasons": [str((r.record.last_status or {}).get("reason", "")) for r in self.robots],
        }


def _param(name: str, value: Any) -> list[str]:
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, str):
        text = f"'{value}'"
    else:
        text = repr(value)
    return ["-p", f"{name}:={text}"]


def _extra(params: Sequence[str]) -> list[str]:
    return [a for p in params for a in ("-p", p)]


def auto_hosts(n: int) -> int:
    """Hosts of each kind for ``n`` robots: ``ceil(n / ROBOTS_PER_HOST)``, at most
    :data:`MAX_HOSTS` and the CPU cores; so the processes stay bounded whatever ``n``.
    """
    return max(1, min(math.ceil(n / ROBOTS_PER_HOST), MAX_HOSTS, os.cpu_count() or 1))


def host_commands(opts: FleetOptions, log_dir: Path) -> dict[str, list[str]]:
    """Write the mission files and the hosts' specs into ``log_dir``; the hosts' command
    lines by name (``controller_host_0``, ..., ``fake_robot_host_0``, ...), controller hosts
    first (they are stopped first, so that their final zeros reach the robots).
    """
    missions = log_dir / "missions"
    missions.mkdir(parents=True, exist_ok=True)
    ctrl, robot = [], []
    for k, r in enumerate(opts.fleet.robots):
        ns = r.namespace
        mfile = missions / f"{ns.strip('/').replace('/', '__')}.yaml"
        mfile.write_text(dump_mission(r.mission), encoding="utf-8")
        clock = ["-r", f"/clock:={ns}/clock"] if opts.lockstep else []
        law_ctl, law_robot = law_defaults(opts.law)     # before the user's: those win
        c = [
            *_param("mission_file", str(mfile.resolve())),
            *_param("law", opts.law),
            *_param("autostart", False),
            *_param("resume", False),
            *(a for k2, v in law_ctl.items() for a in _param(k2, v)),
            *clock,
        ]
        if opts.lockstep:
            c += _param("use_sim_time", True)
        f = [
            *_param("initial_pose", [float(r.start.x), float(r.start.y), float(r.start.theta)]),
            *_param("integration_dt", INTEGRATION_DT),
            *(a for k2, v in law_robot.items() for a in _param(k2, v)),
            *clock,
        ]
        if opts.lockstep:
            f += _param("lockstep", True)
        if opts.plant != "kinematic":
            f += _param("plant", opts.plant)
        if opts.faults:
            f += _param("faults", opts.faults) + _param("fault_seed", int(opts.fault_seed) + k)
        if opts.fault_file is not None:
            f += _param("fault_file", str(Path(opts.fault_file).resolve()))
        ctrl.append({"namespace": ns, "ros_args": c + _extra(opts.controller_params)})
        robot.append({"namespace": ns, "ros_args": f + _extra(opts.robot_params)})
    k_hosts = max(1, min(opts.hosts or auto_hosts(len(ctrl)), len(ctrl)))
    out = {}
    for kind, robots in (("controller", ctrl), ("fake_robot", robot)):
        for h in range(k_hosts):
            spec = log_dir / f"{kind}_spec_{h}.json"
            spec.write_text(json.dumps({"robots": robots[h::k_hosts]}, indent=1), encoding="utf-8")
            out[f"{kind}_host_{h}"] = [
                sys.executable,
                "-m",
                _HOST,
                kind,
                "--spec",
                str(spec),
                "--results",
                str(log_dir / f"{kind}_taps_{h}.json"),
            ]
    return out


def command_latencies(
    controller_rows: Sequence[Sequence[float]], robot_rows: Sequence[Sequence[float]]
) -> np.ndarray:
    """Command latency [s] of each command sent while the mission ran: its publication
    (wall) minus the publication (wall) of the odometry sample it answers, matched on that
    sample's stamp.

    ``controller_rows``: ``[odom_stamp, wall, running, ...]`` per command; ``robot_rows``:
    ``[stamp, wall, ...]`` per odometry sample (the host taps). Commands answering no
    published sample are skipped.
    """
    published: dict[int, float] = {}
    for row in robot_rows:
        published.setdefault(int(round(row[0] * 1e6)), row[1])
    out = []
    for row in controller_rows:
        stamp, wall = row[0], row[1]
        if (len(row) > 2 and not row[2]) or not math.isfinite(stamp):
            continue
        t = published.get(int(round(stamp * 1e6)))
        if t is not None:
            out.append(wall - t)
    return np.asarray(out, float)


def tap_record(
    status: Sequence[dict[str, Any]],
    controller_rows: Sequence[Sequence[float]],
    robot_rows: Sequence[Sequence[float]],
) -> RunRecord:
    """A robot's :class:`RunRecord` from the hosts' taps (odometry and commands as
    published) and the status its monitor received.
    """
    return RunRecord(
        odom=[(r[0], r[2], r[3], r[4]) for r in robot_rows],
        cmd=[(r[3], r[4], r[5]) for r in controller_rows],
        status=list(status),
    )


def _executor_factory() -> Callable[[Any], Any]:
    def make(context: Any) -> Any:
        try:
            from rclpy.experimental import EventsExecutor

            return EventsExecutor(context=context)
        except (ImportError, RuntimeError):  # pragma: no cover - older rclpy
            from rclpy.executors import SingleThreadedExecutor

            return SingleThreadedExecutor(context=context)

    return make


class _Observer:
    """One monitor per robot in one session; readiness and the start calls."""

    def __init__(self, fleet: Fleet) -> None:
        from ssmr_control.ros.monitor import Monitor

        self.fleet = fleet
        self.monitors: dict[str, Any] = {}
        robots = list(fleet.robots)

        def factory(ns: str) -> Callable[[Any], Any]:
            return lambda ctx: Monitor(
                context=ctx,
                namespace=ns,
                controller=f"{ns}/controller",
                start_parameter_services=False,
            )

        self.session = Session(factory(robots[0].namespace), executor=_executor_factory())
        try:
            self.monitors[robots[0].namespace] = self.session.node
            for r in robots[1:]:
                self.monitors[r.namespace] = self.session.add_node(factory(r.namespace))
        except BaseException:
            self.session.close()
            raise

    def missing(self, ns: str) -> list[str]:
        """What readiness of robot ``ns`` still lacks (topics and services not seen)."""
        m = self.monitors[ns]
        rec = m.record
        out = []
        if not rec.odom:
            out.append(f"fake_robot: no odometry on {ns}/odom")
        st = rec.last_status
        if st is None:
            out.append(f"controller: no status on {ns}/controller/status")
        elif int(st.get("total", 0)) <= 0:
            out.append(f"controller: no mission loaded ({st.get('reason')})")
        if not m.start_client.service_is_ready():
            out.append(f"controller: service {ns}/controller/start not available")
        return out

    def not_ready(self) -> dict[str, list[str]]:
        return {ns: w for ns in self.monitors if (w := self.missing(ns))}

    def state(self, ns: str) -> str:
        return str((self.monitors[ns].record.last_status or {}).get("state", "unknown"))

    def drop_samples(self) -> None:
        """Unsubscribe every monitor from ``odom`` and ``cmd_vel`` (their status stays):
        once the robots are up, the hosts' taps record the samples, so that neither this
        process deserializes every robot's messages nor the nodes send each one twice.
        """
        for m in self.monitors.values():
            for sub in list(m.subscriptions):
                if sub.topic_name.rsplit("/", 1)[-1] in ("odom", "cmd_vel"):
                    m.destroy_subscription(sub)

    def close(self) -> None:
        self.session.close()


def _fail_ready(obs: _Observer, timeout: float, log_dir: Path) -> FleetError:
    """The robots not ready, what each lacks, and the likely cause: which nodes this
    observer sees tells a participant not discovered at all from endpoints still being
    matched (a loaded machine).
    """
    missing = obs.not_ready()
    shown = list(missing.items())[:5]
    more = f"; and {len(missing) - len(shown)} more robot(s)" if len(missing) > len(shown) else ""
    what = "; ".join(f"{ns}: {', '.join(items)}" for ns, items in shown)
    n = len(obs.monitors)
    cause = likely_causes(None).removeprefix("likely cause: ")
    if not os.environ.get("ROS_DISCOVERY_SERVER"):
        monitor = next(iter(obs.monitors.values()))
        try:
            seen = {
                ns.rstrip("/") + "/" + name for name, ns in monitor.get_node_names_and_namespaces()
            }
        except Exception:  # a context already shut down: no count
            seen = set()
        lost = [ns for ns in missing if not {f"{ns}/controller", f"{ns}/fake_robot"} <= seen]
        try:
            load = open("/proc/loadavg", encoding="ascii").read().split()[0]
        except OSError:
            load = "?"
        if lost:
            cause = (
                f"the nodes of {len(lost)} robot(s) are not seen at all ({', '.join(lost[:3])}"
                f"{', ...' if len(lost) > 3 else ''}): a host did not come up (see its log), or "
                + cause
            )
        else:
            cause = (
                f"every node is seen but endpoints are still being matched: discovery is slow "
                f"on a loaded machine (load average {load} on {os.cpu_count()} cores); raise "
                f"--ready-timeout. Else " + cause
            )
    return FleetError(
        f"{len(missing)} of {n} robot(s) not ready within {timeout:g} s: {what}{more}. "
        f"Likely cause: {cause}. This fleet is {len(obs.session.children) + 1} DDS participants "
        f"(the hosts and this observer), below the participant limit; host logs in {log_dir}"
    )


def _cpu(children: Sequence[Any]) -> dict[str, float]:
    out = {}
    for c in children:
        try:
            out[c.name] = cpu_seconds(c.pid)
        except OSError:
            out[c.name] = float("nan")
    out["observer"] = time.process_time()
    return out


def _load_taps(paths: Sequence[Path]) -> dict[str, list[list[float]]]:
    """The hosts' taps by namespace, merged over their result files."""
    out: dict[str, list[list[float]]] = {}
    for p in paths:
        try:
            out.update(json.loads(p.read_text(encoding="utf-8")).get("taps", {}))
        except (OSError, ValueError):
            continue
    return out


def _start_missions(obs: _Observer) -> None:
    """Call every robot's ``controller/start`` at once; FleetError if one does not answer in
    :data:`START_TIMEOUT` or refuses.
    """
    from std_srvs.srv import Trigger

    futures = {
        ns: m.start_client.call_async(Trigger.Request()) for ns, m in obs.monitors.items()
    }
    if not obs.session.spin_until(
        lambda: all(f.done() for f in futures.values()),
        START_TIMEOUT,
        "starting the missions",
    ):
        late = [ns for ns, f in futures.items() if not f.done()]
        raise FleetError(
            f"{len(late)} start service(s) did not answer within "
            f"{START_TIMEOUT:g} s: {', '.join(late[:5])}"
        )
    refused = {
        ns: (f.result().message if f.result() else "no answer")
        for ns, f in futures.items()
        if not (f.result() and f.result().success)
    }
    if refused:
        raise FleetError(
            "start refused: "
            + "; ".join(f"{ns}/controller/start: {why}" for ns, why in refused.items())
        )


def _wait_finished(obs: _Observer, n: int, timeout: float, bar: bool) -> None:
    """Spin until the controllers of all ``n`` robots are in a terminal state, or ``timeout``
    [s]; with ``bar``, a tqdm bar of finished robots on stderr.
    """
    done: set[str] = set()
    tq = None
    if bar:
        from tqdm import tqdm

        tq = tqdm(
            total=n, desc="robots finished", unit="robot", file=sys.stderr, leave=False
        )

    def all_done() -> bool:
        for ns in obs.monitors:
            if ns not in done and obs.state(ns) in TERMINAL:
                done.add(ns)
                if tq is not None:
                    tq.update(1)
        return len(done) == n

    try:
        obs.session.spin_until(all_done, timeout, "running", step=0.1)
    finally:
        if tq is not None:
            tq.close()


def _robot_results(opts: FleetOptions, obs: _Observer, log_dir: Path) -> list[RobotResult]:
    """Per robot: its final state, the metrics of its run from the hosts' taps and its
    status, and its command latencies.
    """
    ctrl_taps = _load_taps(sorted(log_dir.glob("controller_taps_*.json")))
    robot_taps = _load_taps(sorted(log_dir.glob("fake_robot_taps_*.json")))
    c = ControlParams().c
    for p in opts.controller_params:
        if p.startswith("c:="):
            c = float(p.split(":=", 1)[1])
    results = []
    for r in opts.fleet.robots:
        ns = r.namespace
        ctrl_rows, robot_rows = ctrl_taps.get(ns, []), robot_taps.get(ns, [])
        rec = tap_record(obs.monitors[ns].record.status, ctrl_rows, robot_rows)
        st = obs.state(ns)
        results.append(
            RobotResult(
                ns,
                st if st in TERMINAL else "timeout",
                run_metrics(
                    rec, law=opts.law, mission=r.mission.name, waypoints=r.mission.waypoints, c=c
                ),
                rec,
                command_latencies(ctrl_rows, robot_rows),
            )
        )
    return results


def run_fleet(
    opts: FleetOptions, progress: Callable[[str], None] | None = None, bar: bool = False
) -> FleetResult:
    """Run the fleet over DDS (see the module docstring); FleetError if it cannot start.

    ``progress``: one-line messages; ``bar``: a tqdm bar of finished robots on stderr.
    """
    say = progress or (lambda msg: None)
    t0 = time.monotonic()
    log_dir = opts.log_dir or Path(tempfile.mkdtemp(prefix="ssmr_fleet_"))
    log_dir.mkdir(parents=True, exist_ok=True)
    n = len(opts.fleet.robots)
    env = dict(os.environ)
    if opts.executor:
        env["SSMR_EXECUTOR"] = opts.executor
    executor = opts.executor or env.get("SSMR_EXECUTOR", "events")
    ready_timeout = (
        opts.ready_timeout
        if opts.ready_timeout is not None
        else READY_TIMEOUT + READY_PER_ROBOT * n
    )
    obs = _Observer(opts.fleet)
    session = obs.session
    children = session.children
    exit_codes: dict[str, int] = {}
    try:
        for name, argv in host_commands(opts, log_dir).items():
            children.append(start_child(name, argv, log_dir / f"{name}.log", env=env))
        say(f"{n} robot(s) in {len(children)} host processes (logs in {log_dir})")
        try:
            if not session.spin_until(lambda: not obs.not_ready(), ready_timeout, "coming up"):
                raise _fail_ready(obs, ready_timeout, log_dir)
            say(f"all {n} robot(s) up after {time.monotonic() - t0:.1f} s; starting")
            obs.drop_samples()
            cpu0 = _cpu(children)
            t_run = time.monotonic()
            _start_missions(obs)
            _wait_finished(obs, n, opts.timeout, bar)
            mission_wall = time.monotonic() - t_run
            session.spin_for(0.3)  # the last samples in flight
            cpu1 = _cpu(children)
        except ChildExited as exc:
            raise FleetError(str(exc)) from None
        exit_codes = stop_all(children)
        children.clear()
    finally:
        if children:
            exit_codes = stop_all(children)
            children.clear()
        obs.close()
    return FleetResult(
        _robot_results(opts, obs, log_dir),
        opts.lockstep,
        time.monotonic() - t0,
        mission_wall,
        cpu1,
        {k: cpu1[k] - cpu0.get(k, 0.0) for k in cpu1},
        executor,
        log_dir,
        exit_codes,
    )
