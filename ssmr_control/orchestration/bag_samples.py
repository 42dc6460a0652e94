"""The sample bags of ``bags/``: how each is made, and a generator to make them again.

Every sample is a real run over DDS of this package's ``fake_robot`` and ``controller``
nodes, recorded by :class:`~ssmr_control.ros.recorder.BagRecorder`:

- the clean runs are exactly ``ssmr bringup --mission FILE --law robust --record DIR --json``
  (the live metrics it printed are kept next to the bag as ``DIR.live.json``);
- ``paper_case2_noisy`` adds what a TurtleBot3 over Wi-Fi does to the controller's inputs:
  a relay node between the fake robot and the controller delays odometry and IMU by
  40 ms +- 15 ms (uniform jitter, order kept), adds Gaussian noise (2 mm on X and Y,
  0.004 rad on the odometry yaw, 0.003 rad on the IMU yaw), and the fake robot emulates
  the OpenCR bridge's ``int32(x*100)`` dead band. Its mission,
  ``bags/missions/paper_case2_experiment.yaml``, is ``paper_case2`` with
  ``goal_tolerance 0.01`` (the paper's experimental Sigma_ss is 0.0075-0.0098); the controller
  sends plain Twist, like ``turtlebot3_node`` with ``enable_stamped_cmd_vel`` false. The bag
  holds the noisy topics the controller saw and the fake robot's ground truth on ``/truth/odom``.
- ``paper_case2_experiment`` is a plain ``ssmr bringup --faults experiment`` run: the fake
  robot's own fault injection, calibrated against the paper's experiments (``faults.py``);
- ``paper_case2_sim`` is the core simulation of the noisy run's mission (``ssmr bag simulate``),
  the reference for ``ssmr eval bags/paper_case2_noisy --reference bags/paper_case2_sim``;
- ``table2_case3_sqlite3`` is ``table2_case3`` converted to sqlite3 storage with
  ``rosbags-convert`` (another tool reading our MCAP and writing sqlite3).

The generator writes into a temporary directory and renames the finished bag into place, so
an interrupted run never leaves a half-written sample. Noise comes from a seeded generator,
but DDS timing differs from run to run: regenerated bags are equivalent, not identical.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import json
import os
from pathlib import Path
import shutil
import subprocess
import sys
import tempfile
import time
from typing import Any, Callable

from ssmr_control.io.bag import BagError
from ssmr_control.io.resources import missions_dir

__all__ = ["Sample", "SAMPLES", "generate", "bringup_command", "NoiseProfile"]

REPO = Path(__file__).resolve().parents[2]
MISSIONS = missions_dir()
#: Missions that exist only for the samples.
SAMPLE_MISSIONS = REPO / "bags" / "missions"


@dataclass(frozen=True)
class NoiseProfile:
    """What the relay does to odometry and IMU on their way to the controller.

    Attributes:
        delay: mean transport delay [s].
        jitter: half-width of the uniform jitter on the delay [s].
        sigma_xy: Gaussian noise on odometry X and Y [m].
        sigma_yaw: Gaussian noise on the odometry heading [rad].
        sigma_imu_yaw: Gaussian noise on the IMU heading [rad].
        seed: random seed.
    """

    delay: float = 0.040
    jitter: float = 0.015
    sigma_xy: float = 0.002
    sigma_yaw: float = 0.004
    sigma_imu_yaw: float = 0.003
    seed: int = 4


@dataclass(frozen=True)
class Sample:
    """One sample bag: its mission and how it is recorded."""

    name: str
    mission: str
    law: str = "robust"
    noise: NoiseProfile | None = None
    stamped: bool = True
    quantize: bool = False
    goal_tolerance: float | None = None
    convert_from: str | None = None
    simulate: bool = False
    bringup_args: tuple[str, ...] = ()
    storage: str = "mcap"
    timeout: float = 240.0
    description: str = ""


SAMPLES: dict[str, Sample] = {s.name: s for s in (
    Sample("table2_case3", "table2_case3.yaml",
           description="point stabilisation, Table 2 case 3: (1, 0, pi/2) to the origin"),
    Sample("paper_case1", "paper_case1.yaml",
           description="Table 4 case 1: the circle, 10 way-points"),
    Sample("paper_case2", "paper_case2.yaml", description="Table 4 case 2"),
    Sample("paper_case3", "paper_case3.yaml", description="Table 4 case 3"),
    Sample("paper_case2_noisy", "paper_case2_experiment.yaml", noise=NoiseProfile(), stamped=False,
           quantize=True, description="Table 4 case 2 with odometry/IMU noise, 40+-15 ms latency, "
           "the OpenCR dead band, Twist"),
    Sample("paper_case2_experiment", "paper_case2.yaml",
           bringup_args=("--faults", "experiment", "--fault-seed", "4",
                         "--goal-tolerance", "0.01"),
           description="Table 4 case 2 under the fake robot's calibrated 'experiment' faults"),
    Sample("paper_case2_sim", "paper_case2_experiment.yaml", simulate=True,
           description="the core simulation of the same mission (ssmr bag simulate): the "
           "reference of paper_case2_noisy"),
    Sample("table2_case3_sqlite3", "table2_case3.yaml", convert_from="table2_case3",
           storage="sqlite3",
           description="table2_case3 converted to sqlite3 storage with rosbags-convert"),
)}


#: ``ssmr`` through this Python (the console script may not be on PATH).
_SSMR = "import sys; from ssmr_control.cli.main import main; sys.exit(main())"


def mission_path(name: str) -> Path:
    """A sample's mission file: ``config/missions/`` first, then ``bags/missions/``."""
    p = MISSIONS / name
    return p if p.exists() else SAMPLE_MISSIONS / name


def bringup_command(s: Sample, bag_dir: Path) -> list[str]:
    """The ``ssmr bringup`` command line of a clean sample."""
    return [sys.executable, "-c", _SSMR, "bringup", "--mission", str(mission_path(s.mission)),
            "--law", s.law, "--record", str(bag_dir), "--timeout", f"{s.timeout:g}", "--json",
            *s.bringup_args]


def _run(what: str, cmd: list[str], timeout: float, say: Callable[[str], None]) -> str:
    """Run ``cmd``; its stdout, or BagError naming ``what`` with the end of its stderr."""
    say(" ".join(cmd))
    done = subprocess.run(cmd, check=False, capture_output=True, text=True, timeout=timeout)
    if done.returncode != 0:
        raise BagError(f"{what} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return done.stdout


def generate(name: str, out_dir: str | Path, *, force: bool = False,
             progress: Callable[[str], None] | None = None) -> Path:
    """Make sample ``name`` in ``out_dir`` (see the module docstring); returns the bag path."""
    say = progress or (lambda s: None)
    s = SAMPLES[name]
    out = Path(out_dir)
    target = out / s.name
    if target.exists() and not force:
        raise BagError(f"{target}: exists; use --force to regenerate it")
    out.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".{s.name}.", dir=out))
    try:
        bag = work / s.name
        live: dict[str, Any] | None = None
        if s.convert_from is not None:
            src = out / s.convert_from
            if not src.exists():
                raise BagError(f"{s.name} is converted from {src}, which does not exist: "
                               f"generate {s.convert_from} first")
            convert = str(Path(sys.executable).parent / "rosbags-convert")
            _run(f"{s.name}: rosbags-convert", [convert, "--src", str(src), "--dst", str(bag),
                                                "--dst-storage", s.storage], 600.0, say)
        elif s.simulate:
            _run(f"{s.name}: ssmr bag simulate", [sys.executable, "-c", _SSMR, "bag", "simulate",
                 str(mission_path(s.mission)), str(bag), "--law", s.law], 600.0, say)
        elif s.noise is None:
            printed = _run(f"{s.name}: ssmr bringup", bringup_command(s, bag),
                           s.timeout + 120, say)
            live = json.loads(printed.strip().splitlines()[-1])
        else:
            say(f"{s.name}: fake_robot -> noise/latency relay -> controller, recorded")
            live = _run_noisy(s, bag, say)
        if target.exists():
            shutil.rmtree(target)
        os.replace(bag, target)
        if live is not None:
            (out / f"{s.name}.live.json").write_text(json.dumps(live, indent=1) + "\n",
                                                      encoding="utf-8")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return target


# -- the noisy run: the runner with an in-process relay ----------------------------------------

def _relay(node: Any, noise: NoiseProfile) -> None:
    """On ``node``: ``/truth/odom`` and ``/truth/imu`` in, delayed and noisy ``/odom`` and
    ``/imu`` out (see the module docstring).
    """
    from nav_msgs.msg import Odometry
    import numpy as np
    from sensor_msgs.msg import Imu

    from ssmr_control.ros.conversions import quaternion_from_yaw, yaw_from_quaternion
    from ssmr_control.ros.qos import SENSOR_PUB_QOS, SENSOR_QOS

    rng = np.random.default_rng(noise.seed)
    odom_pub = node.create_publisher(Odometry, "/odom", SENSOR_PUB_QOS)
    imu_pub = node.create_publisher(Imu, "/imu", SENSOR_PUB_QOS)
    queue: deque[tuple[float, Any, Any]] = deque()
    last_release = [0.0]

    def push(pub: Any, msg: Any) -> None:
        release = time.monotonic() + noise.delay + rng.uniform(-noise.jitter, noise.jitter)
        release = max(release, last_release[0])          # a link keeps the order
        last_release[0] = release
        queue.append((release, pub, msg))

    def set_yaw(q: Any, sigma: float) -> None:
        yaw = yaw_from_quaternion(q.x, q.y, q.z, q.w) + float(rng.normal(0.0, sigma))
        n = quaternion_from_yaw(yaw)
        q.x, q.y, q.z, q.w = n.x, n.y, n.z, n.w

    def on_odom(msg: Odometry) -> None:
        msg.pose.pose.position.x += float(rng.normal(0.0, noise.sigma_xy))
        msg.pose.pose.position.y += float(rng.normal(0.0, noise.sigma_xy))
        set_yaw(msg.pose.pose.orientation, noise.sigma_yaw)
        push(odom_pub, msg)

    def on_imu(msg: Imu) -> None:
        set_yaw(msg.orientation, noise.sigma_imu_yaw)
        push(imu_pub, msg)

    def release() -> None:
        t = time.monotonic()
        while queue and queue[0][0] <= t:
            _, pub, msg = queue.popleft()
            pub.publish(msg)

    node.create_subscription(Odometry, "/truth/odom", on_odom, SENSOR_QOS)
    node.create_subscription(Imu, "/truth/imu", on_imu, SENSOR_QOS)
    node.create_timer(0.002, release)


def _run_noisy(s: Sample, bag: Path, say: Callable[[str], None]) -> dict[str, Any]:
    from ssmr_control.io.mission import load_mission
    from ssmr_control.orchestration.bringup import BringupError, BringupOptions, run_bringup

    assert s.noise is not None
    mission = load_mission(mission_path(s.mission))
    controller = [f"goal_tolerance:={s.goal_tolerance!r}"] if s.goal_tolerance is not None else []
    opts = BringupOptions(
        mission_path(s.mission), mission, law=s.law, timeout=s.timeout, stamped=s.stamped,
        controller_params=controller, robot_params=[f"quantize:={str(s.quantize).lower()}"],
        robot_ros_args=["-r", "odom:=/truth/odom", "-r", "imu:=/truth/imu"], record=bag,
        record_topics=[("/truth/odom", "nav_msgs/msg/Odometry")])
    noise = s.noise
    try:
        res = run_bringup(opts, say, setup=lambda node: _relay(node, noise))
    except BringupError as exc:
        raise BagError(f"{s.name}: {exc}") from None
    last = res.record.last_status or {}
    if res.state != "succeeded":
        raise BagError(f"{s.name}: the mission did not succeed ({res.state}): {last}; "
                       f"logs in {res.log_dir}")
    return {"law": s.law, "mission": mission.name, "reached": last.get("reached"),
            "total": last.get("total"), "completed": True, "noise": noise.__dict__,
            "quantize": s.quantize, "goal_tolerance": s.goal_tolerance}
