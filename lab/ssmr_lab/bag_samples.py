"""The sample bags of ``bags/``: how each is made, and a generator to make them again.

Every sample is a real run over DDS of this package's ``fake_robot`` and ``controller``
nodes, recorded by :class:`~ssmr_control.ros.recorder.BagRecorder`:

- the clean runs are exactly ``ssmr bringup --mission FILE --law robust --record DIR --json``
  (the live metrics it printed are kept next to the bag as ``DIR.live.json``);
- ``paper_case2_noisy`` adds what a TurtleBot3 over Wi-Fi does to the controller's inputs,
  with the fake robot's own fault stages (``fault.*`` parameters): odometry and IMU 25 ms
  plus up to 30 ms late (40 +- 15 ms, order kept), Gaussian noise of 2 mm on X and Y and
  0.004 rad on the heading (of odometry and IMU alike: one sample feeds both), and the OpenCR
  bridge's ``int32(x*100)`` dead band. Its mission, ``bags/missions/paper_case2_experiment.yaml``,
  is ``paper_case2`` with ``goal_tolerance 0.01`` (the paper's experimental Sigma_ss is
  0.0075-0.0098); the controller sends plain Twist, like ``turtlebot3_node`` with
  ``enable_stamped_cmd_vel`` false. Like every bringup bag it holds the fake robot's ground
  truth, ``/ground_truth/pose``.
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

from dataclasses import dataclass
import json
import os
from pathlib import Path
import shutil
import subprocess
import sys
import tempfile
from typing import Any, Callable

from ssmr_control.io.bag import BagError
from ssmr_control.io.resources import missions_dir

__all__ = ["Sample", "SAMPLES", "WIFI", "generate", "bringup_command"]

REPO = Path(__file__).resolve().parents[2]
MISSIONS = missions_dir()
#: Missions that exist only for the samples.
SAMPLE_MISSIONS = REPO / "bags" / "missions"
#: The fake robot's fault settings of ``paper_case2_noisy`` (its ``fault.*`` parameters): a
#: TurtleBot3's odometry over Wi-Fi.
WIFI = {"odom_delay": 0.025, "odom_jitter": 0.03, "pose_noise": 0.002, "yaw_noise": 0.004}


@dataclass(frozen=True)
class Sample:
    """One sample bag: its mission and how it is recorded."""

    name: str
    mission: str
    law: str = "robust"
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
    Sample("paper_case2_noisy", "paper_case2_experiment.yaml",
           bringup_args=("--twist", "--quantize", "--fault-seed", "4",
                         *(a for k, v in WIFI.items() for a in ("--robot-param",
                                                                 f"fault.{k}:={v!r}"))),
           description="Table 4 case 2 with odometry noise, 40+-15 ms latency on odometry and "
           "IMU, the OpenCR dead band, Twist"),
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
    """The ``ssmr bringup`` command line of a sample recorded from a live run."""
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
        else:
            printed = _run(f"{s.name}: ssmr bringup", bringup_command(s, bag),
                           s.timeout + 120, say)
            live = json.loads(printed.strip().splitlines()[-1])
        if target.exists():
            shutil.rmtree(target)
        os.replace(bag, target)
        if live is not None:
            (out / f"{s.name}.live.json").write_text(json.dumps(live, indent=1) + "\n",
                                                      encoding="utf-8")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return target
