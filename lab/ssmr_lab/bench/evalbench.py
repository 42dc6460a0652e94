"""``ssmr bench eval``: ``ssmr eval`` throughput against a raw rosbags read of the same bag.

The bag is generated in a temporary directory with the rosbags ``Writer`` (MCAP): ``N``
``nav_msgs/msg/Odometry`` on ``/odom`` and, interleaved, ``N`` ``geometry_msgs/msg/TwistStamped``
on ``/cmd_vel``, both at 20 Hz: a robot going round a circle of radius 1 m at 0.1 m/s, as a
recorded run would hold. ``messages`` counts every message in the bag (both topics); both
sides read all of them.

- **raw**: ``AnyReader([bag])``, iterate ``messages()``, ``deserialize`` each one and touch a
  field. This is what any rosbags-based tool pays per message.
- **eval**: ``ssmr eval BAG --json --mission FILE`` run in this process through the CLI
  entry point (:func:`ssmr_control.cli.main.main`), stdout captured: bag reading, decoding,
  the metrics and the JSON.

Each side is timed ``repeats`` times, alternating, and the best is kept (the bag is in the
page cache for both; the modules of both sides are imported before timing). The whole
command, in a fresh interpreter, is timed once as well (``cli_wall_s``): that includes
Python start-up and imports.
"""

from __future__ import annotations

import contextlib
import io
import math
from pathlib import Path
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np

__all__ = ["write_bench_bag", "raw_read", "eval_read", "bench_eval"]

#: Odometry and command rate of the generated run [Hz].
RATE = 20.0
#: The circle: radius [m], speed [m/s], first stamp [s].
RADIUS, SPEED, T0 = 1.0, 0.1, 1_700_000_000.0


def write_bench_bag(path: Path, messages: int) -> int:
    """Write the benchmark bag at ``path`` (must not exist); return the number of messages."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    Odometry = ts.types["nav_msgs/msg/Odometry"]
    TwistStamped = ts.types["geometry_msgs/msg/TwistStamped"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    g = ts.types
    Point = g["geometry_msgs/msg/Point"]
    Quaternion = g["geometry_msgs/msg/Quaternion"]
    w_rate = SPEED / RADIUS
    cov = np.zeros(36)
    n = 0
    with Writer(path, version=Writer.VERSION_LATEST, storage_plugin=StoragePlugin.MCAP) as writer:
        c_odom = writer.add_connection("/odom", Odometry.__msgtype__, typestore=ts)
        c_cmd = writer.add_connection("/cmd_vel", TwistStamped.__msgtype__, typestore=ts)
        for k in range(messages):
            t = T0 + k / RATE
            ns = int(round(t * 1e9))
            stamp = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
            a = w_rate * (k / RATE)
            th = a + math.pi / 2.0
            odom = Odometry(
                header=Header(stamp=stamp, frame_id="odom"), child_frame_id="base_footprint",
                pose=g["geometry_msgs/msg/PoseWithCovariance"](
                    pose=g["geometry_msgs/msg/Pose"](
                        position=Point(x=RADIUS * math.cos(a), y=RADIUS * math.sin(a), z=0.0),
                        orientation=Quaternion(x=0.0, y=0.0,
                                               z=math.sin(th / 2), w=math.cos(th / 2))),
                    covariance=cov),
                twist=g["geometry_msgs/msg/TwistWithCovariance"](
                    twist=g["geometry_msgs/msg/Twist"](
                        linear=g["geometry_msgs/msg/Vector3"](x=SPEED, y=0.0, z=0.0),
                        angular=g["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=w_rate)),
                    covariance=cov),
            )
            cmd = TwistStamped(
                header=Header(stamp=stamp, frame_id="base_footprint"),
                twist=g["geometry_msgs/msg/Twist"](
                    linear=g["geometry_msgs/msg/Vector3"](x=SPEED, y=0.0, z=0.0),
                    angular=g["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=w_rate)),
            )
            writer.write(c_odom, ns + 1_000_000, ts.serialize_cdr(odom, Odometry.__msgtype__))
            writer.write(c_cmd, ns + 2_000_000, ts.serialize_cdr(cmd, TwistStamped.__msgtype__))
            n += 2
    return n


def _mission_file(directory: Path) -> Path:
    """A mission on the generated circle (so ``ssmr eval`` computes the mission metrics too)."""
    from ssmr_control.core.transforms import Pose
    from ssmr_control.io.mission import Mission, dump_mission

    wps = tuple(Pose(RADIUS * math.cos(a), RADIUS * math.sin(a), a + math.pi / 2)
                for a in (0.5, 1.5, 2.5))
    path = directory / "bench_eval_mission.yaml"
    path.write_text(dump_mission(Mission(name="bench_eval", waypoints=wps)), encoding="utf-8")
    return path


def raw_read(path: Path) -> tuple[int, float]:
    """Read and deserialise every message with rosbags; ``(messages, seconds)``."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    t0 = time.perf_counter()
    n = 0
    acc = 0.0
    with AnyReader([path], default_typestore=ts) as reader:
        for conn, _t, data in reader.messages():
            msg = reader.deserialize(data, conn.msgtype)
            acc += msg.header.stamp.nanosec
            n += 1
    return n, time.perf_counter() - t0


def eval_read(path: Path, mission: Path) -> tuple[dict[str, Any], float]:
    """``ssmr eval PATH --json --mission FILE`` in this process; ``(its JSON, seconds)``."""
    import json

    from ssmr_control.cli.main import main

    buf = io.StringIO()
    t0 = time.perf_counter()
    with contextlib.redirect_stdout(buf):
        rc = main(["eval", str(path), "--json", "--mission", str(mission)])
    dt = time.perf_counter() - t0
    if rc != 0:
        raise RuntimeError(f"ssmr eval exited with {rc}")
    return json.loads(buf.getvalue()), dt


def bench_eval(messages: int = 100_000, repeats: int = 3, workdir: Path | None = None,
               cli: bool = True) -> dict[str, Any]:
    """The JSON of ``ssmr bench eval`` (see the module docstring)."""
    if messages < 1 or repeats < 1:
        raise ValueError("messages and repeats must be >= 1")
    # Import both sides' modules before timing: the one-time import cost belongs to
    # ``cli_wall_s``, not to the per-message throughput.
    import rosbags.highlevel  # noqa: F401

    from ssmr_control.cli import bags  # noqa: F401
    from ssmr_control.evaluation import run as evaluation  # noqa: F401
    from ssmr_control.io import bag_run  # noqa: F401
    with tempfile.TemporaryDirectory(prefix="ssmr_bench_eval_", dir=workdir) as tmp:
        d = Path(tmp)
        bag = d / "bench_bag"
        t0 = time.perf_counter()
        total = write_bench_bag(bag, messages)
        write_s = time.perf_counter() - t0
        mission = _mission_file(d)
        raw_s = math.inf
        eval_s = math.inf
        ev: dict[str, Any] = {}
        for _ in range(repeats):   # alternate, so that neither side gets a warmer machine
            n_raw, s = raw_read(bag)
            raw_s = min(raw_s, s)
            ev, s = eval_read(bag, mission)
            eval_s = min(eval_s, s)
        if n_raw != total:
            raise RuntimeError(f"raw read saw {n_raw} messages, the bag holds {total}")
        cli_s = None
        if cli:
            t0 = time.perf_counter()
            cmd = [sys.executable, "-m", "ssmr_control.cli.main", "eval", str(bag), "--json",
                   "--mission", str(mission)]
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
            cli_s = time.perf_counter() - t0
        bag_bytes = sum(f.stat().st_size for f in bag.iterdir())
    return {
        "messages": total,
        "odom_messages": messages,
        "bag_bytes": bag_bytes,
        "write_s": write_s,
        "raw_s": raw_s,
        "eval_s": eval_s,
        "cli_wall_s": cli_s,
        "raw_msgs_per_s": total / raw_s,
        "eval_msgs_per_s": total / eval_s,
        "ratio": raw_s / eval_s,
        "eval_reached": ev.get("reached"),
    }
