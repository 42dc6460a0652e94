"""``ssmr replay BAG --publish``: the bag goes back onto DDS as ``ros2 bag play`` would.

Checked over loopback DDS: every recorded command arrives, byte for byte and in order; the
odometry arrives on a sensor-data (best-effort) subscription as an ordered subset of the
recorded samples (best effort may lose some, never reorders or invents one); a subscriber
that joins during playback still gets the latched mission; the player's own report counts
every message, and its schedule at ``--rate 5`` takes at least a fifth of the recorded span
(it sleeps until each message's time: a lower bound that load cannot break); SIGINT with
``--loop`` ends cleanly. No assertion on wall-clock receipt times.
"""

from __future__ import annotations

from pathlib import Path
import re
import signal
import subprocess
import sys
import time
from typing import Any

import pytest

from ssmr_control.io.bag import Bag

from rosutil import spin_until

pytestmark = pytest.mark.dds

BAG = Path(__file__).resolve().parents[1] / "bags" / "table2_case3"
SSMR = [sys.executable, "-c", "import sys; from ssmr_control.cli.main import main; sys.exit(main())"]
RATE = 5.0


@pytest.fixture
def node() -> Any:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    context = rclpy.Context()
    rclpy.init(context=context)
    n = rclpy.create_node("play_test", context=context)
    n.test_executor = SingleThreadedExecutor(context=context)
    n.test_executor.add_node(n)
    yield n
    n.test_executor.shutdown()
    n.destroy_node()
    rclpy.try_shutdown(context=context)


def _spin(node: Any, until: Any, timeout: float) -> bool:
    return spin_until(node.test_executor, until, timeout, step=0.01)


def test_publish_plays_the_bag(node: Any) -> None:
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from std_msgs.msg import String

    with Bag(BAG) as b:
        raw = b.read_raw(["/cmd_vel", "/odom", "/controller/mission"])
        span = (raw["/cmd_vel"][0][-1] - raw["/cmd_vel"][0][0]) * 1e-9
    want_cmd = [bytes(d) for d in raw["/cmd_vel"][1]]
    got: dict[str, list[tuple[float, bytes]]] = {"cmd": [], "odom": [], "mission": []}
    node.create_subscription(TwistStamped, "/cmd_vel", lambda m: got["cmd"].append((time.monotonic(), m)),
                             QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE), raw=True)
    node.create_subscription(Odometry, "/odom", lambda m: got["odom"].append((time.monotonic(), m)),
                             qos_profile_sensor_data, raw=True)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(String, "/controller/mission", lambda m: None, latched)
    proc = subprocess.Popen([*SSMR, "replay", str(BAG), "--publish", "--rate", str(RATE), "--delay", "0.2",
                             "--wait-matched", "30", "--topics", "/cmd_vel", "/odom", "/controller/mission"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert _spin(node, lambda: len(got["odom"]) >= 5, 60.0), "no odometry from the player"
        # A subscriber that joins now, long after the mission was published, still gets it.
        node.create_subscription(String, "/controller/mission", lambda m: got["mission"].append((0.0, m)), latched)
        assert _spin(node, lambda: proc.poll() is not None and len(got["cmd"]) >= len(want_cmd), 60.0), (
            len(got["cmd"]), len(want_cmd), proc.poll())
        _spin(node, lambda: False, 0.3)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert [d for _, d in got["cmd"]] == want_cmd                  # all, in order, byte for byte
    # best effort: an ordered subset of the recorded odometry, every message one of them
    want_odom = [bytes(d) for d in raw["/odom"][1]]
    position = {d: i for i, d in enumerate(want_odom)}
    seen = [position.get(bytes(d)) for _, d in got["odom"]]
    assert None not in seen and seen == sorted(set(seen)) and len(seen) >= 5
    assert len(got["mission"]) == 1 and got["mission"][0][1].data == bytes(raw["/controller/mission"][1][0])[8:].rstrip(b"\x00").decode()
    # the player's report: every message of the three topics, on a schedule of span / RATE
    report = re.search(r"published (\d+) messages in ([0-9.]+) s \((\d+) pass", err)
    assert report, err
    total = len(want_cmd) + len(want_odom) + len(raw["/controller/mission"][1])
    assert int(report.group(1)) == total and int(report.group(3)) == 1
    assert float(report.group(2)) >= span / RATE


def test_publish_loop_stops_on_sigint(node: Any) -> None:
    from geometry_msgs.msg import TwistStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    n = [0]
    node.create_subscription(TwistStamped, "/cmd_vel", lambda m: n.__setitem__(0, n[0] + 1),
                             QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    with Bag(BAG) as b:
        per_pass = b.topics["/cmd_vel"].count
    proc = subprocess.Popen([*SSMR, "replay", str(BAG), "--publish", "--rate", "20", "--loop", "--delay", "0.2",
                             "--wait-matched", "30", "--topics", "/cmd_vel"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert _spin(node, lambda: n[0] > per_pass + 5, 60.0), "the player did not loop"
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0 and "interrupted" in err and "Traceback" not in err
