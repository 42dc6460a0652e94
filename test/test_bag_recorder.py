"""BagRecorder and ``ssmr record`` over real DDS (loopback, bounded waits).

- the bytes in the bag are the bytes that were published (raw subscription, no re-serialising);
- odometry from a reliable and from a best-effort publisher is recorded (sensor-data QoS);
- a latched mission published *before* the recorder starts is in the bag (transient local);
- a topic that appears after the recorder started is picked up;
- MCAP and sqlite3 round-trip the same values; metadata.yaml is what ros2 bag info reads;
- SIGINT on ``ssmr record`` right after the last reliable message was acknowledged: every
  message is in the bag.
"""

from __future__ import annotations

from pathlib import Path
import subprocess
import sys
import time
from typing import Any, Callable

import numpy as np
import pytest
import yaml

from ssmr_control.io.bag import Bag, BagError
from ssmr_control.io.bag_run import load_run
from ssmr_control.orchestration.procs import Session, start_child

pytestmark = pytest.mark.dds

N = 40
SSMR = [sys.executable, "-c", "import sys; from ssmr_control.cli.main import main; sys.exit(main())"]


class Dds(Session):
    """One rclpy context with a publisher node and a recorder node, spun by the test."""

    def __init__(self) -> None:
        super().__init__("bag_test_pub")
        self.pub_node = self.node
        self.rec_node = self.add_node("bag_test_rec")

    def spin_until(self, cond: Callable[[], bool], timeout: float = 10.0) -> bool:  # type: ignore[override]
        return super().spin_until(cond, timeout, step=0.01)


@pytest.fixture
def dds() -> Any:
    d = Dds()
    yield d
    d.close()


def _qos(kind: str) -> Any:
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    if kind == "latched":
        return QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    return QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE if kind == "reliable" else ReliabilityPolicy.BEST_EFFORT)


def _odom(k: int) -> Any:
    from nav_msgs.msg import Odometry

    m = Odometry()
    m.header.frame_id, m.child_frame_id = "odom", "base_footprint"
    m.header.stamp.sec, m.header.stamp.nanosec = 100 + k // 20, (k % 20) * 50_000_000
    m.pose.pose.position.x = 0.01 * k
    m.pose.pose.position.y = -0.002 * k
    m.pose.pose.orientation.z, m.pose.pose.orientation.w = np.sin(0.01 * k), np.cos(0.01 * k)
    m.twist.twist.linear.x = 0.1
    return m


def _cmd(k: int) -> Any:
    from geometry_msgs.msg import TwistStamped

    c = TwistStamped()
    c.header.frame_id = "base_footprint"
    c.twist.linear.x, c.twist.angular.z = 0.001 * k, -0.01 * k
    return c


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
@pytest.mark.parametrize("odom_qos", ["reliable", "best_effort"])
def test_record_round_trip(dds: Dds, tmp_path: Path, storage: str, odom_qos: str) -> None:
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import Imu
    from std_msgs.msg import String

    from ssmr_control.ros.recorder import BagRecorder

    mission_text = "name: rec\nwaypoints:\n  - {x: 1.0, y: 0.0, theta: 0.0}\n"
    p_mission = dds.pub_node.create_publisher(String, "/controller/mission", _qos("latched"))
    p_mission.publish(String(data=mission_text))             # before the recorder exists
    p_odom = dds.pub_node.create_publisher(Odometry, "/odom", _qos(odom_qos))
    p_imu = dds.pub_node.create_publisher(Imu, "/imu", _qos("best_effort"))
    p_cmd = dds.pub_node.create_publisher(TwistStamped, "/cmd_vel", _qos("reliable"))
    p_status = dds.pub_node.create_publisher(String, "/controller/status", _qos("latched"))
    bag = tmp_path / "bag"
    rec = BagRecorder(dds.rec_node, bag, storage=storage, wait=5.0)
    assert rec.pending == []
    assert dds.spin_until(lambda: rec.counts["/controller/mission"] == 1
                          and p_odom.get_subscription_count() >= 1 and p_cmd.get_subscription_count() >= 1)
    sent_odom, sent_cmd = [], []
    for k in range(N):
        o, c = _odom(k), _cmd(k)
        p_odom.publish(o)
        p_imu.publish(Imu())
        p_cmd.publish(c)
        sent_odom.append(serialize_message(o))
        sent_cmd.append(serialize_message(c))
        if k == N // 2:
            p_status.publish(String(data='{"state": "running", "law": "robust"}'))
        dds.spin_for(0.005)
    assert dds.spin_until(lambda: rec.counts["/odom"] == N and rec.counts["/cmd_vel"] == N)
    rec.close()
    rec.close()                                              # idempotent

    with Bag(bag) as b:
        assert b.storage == storage
        assert {n: i.count for n, i in b.topics.items()} == {
            "/cmd_vel": N, "/controller/mission": 1, "/controller/status": 1, "/imu": rec.counts["/imu"], "/odom": N}
        raw = b.read_raw(["/odom", "/cmd_vel", "/controller/mission"])
    # The recorded bytes are the wire bytes: the same messages (CDR padding bytes may differ
    # from a local serialisation, so compare the messages and the lengths).
    assert [len(d) for d in raw["/odom"][1]] == [len(d) for d in sent_odom]
    assert [deserialize_message(bytes(d), Odometry) for d in raw["/odom"][1]] == [deserialize_message(d, Odometry) for d in sent_odom]
    assert [deserialize_message(bytes(d), TwistStamped) for d in raw["/cmd_vel"][1]] == [deserialize_message(d, TwistStamped) for d in sent_cmd]
    run = load_run(bag)
    assert run.mission is not None and run.mission.name == "rec"
    assert np.allclose(run.odom.x, 0.01 * np.arange(N)) and np.allclose(run.cmd.wz, -0.01 * np.arange(N))
    assert run.odom.stamp_ns[1] - run.odom.stamp_ns[0] == 50_000_000

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == storage
    assert meta["message_count"] == sum(t["message_count"] for t in meta["topics_with_message_count"])
    assert all((bag / f).exists() for f in meta["relative_file_paths"])
    tm = {t["topic_metadata"]["name"]: t["topic_metadata"] for t in meta["topics_with_message_count"]}
    assert tm["/controller/mission"]["offered_qos_profiles"][0]["durability"] == "transient_local"
    assert tm["/odom"]["type_description_hash"].startswith("RIHS01_")
    assert tm["/odom"]["serialization_format"] == "cdr"


def test_late_topic_and_given_types(dds: Dds, tmp_path: Path) -> None:
    from geometry_msgs.msg import Twist

    from ssmr_control.ros.recorder import BagRecorder

    rec = BagRecorder(dds.rec_node, tmp_path / "late", ["/cmd_vel", ("/odom", "nav_msgs/msg/Odometry")], wait=0.2)
    assert rec.pending == ["/cmd_vel"]                      # not on the graph yet; /odom typed
    pub = dds.pub_node.create_publisher(Twist, "/cmd_vel", _qos("reliable"))
    assert dds.spin_until(lambda: not rec.pending and pub.get_subscription_count() >= 1)
    for k in range(5):
        pub.publish(Twist())
        dds.spin_for(0.01)
    assert dds.spin_until(lambda: rec.counts["/cmd_vel"] == 5)
    rec.close()
    with Bag(tmp_path / "late") as b:
        assert b.topics["/cmd_vel"].msgtype == "geometry_msgs/msg/Twist"
        assert b.topics["/odom"].count == 0


def test_existing_path_and_bad_arguments(dds: Dds, tmp_path: Path) -> None:
    from ssmr_control.ros.recorder import BagRecorder

    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("keep me")
    with pytest.raises(BagError, match="already exists"):
        BagRecorder(dds.rec_node, tmp_path / "full", wait=0.0)
    assert (tmp_path / "full" / "x").read_text() == "keep me"
    with pytest.raises(BagError, match="unknown storage"):
        BagRecorder(dds.rec_node, tmp_path / "a", storage="rosbag1", wait=0.0)
    with pytest.raises(BagError, match="pkg/msg/Name"):
        BagRecorder(dds.rec_node, tmp_path / "b", [("/odom", "Odometry")], wait=0.0)


def test_ssmr_record_sigint_loses_nothing(dds: Dds, tmp_path: Path) -> None:
    """Publish N reliable messages, wait until the recorder acknowledged them all, SIGINT at once."""
    from geometry_msgs.msg import Twist
    from rclpy.duration import Duration
    from std_msgs.msg import String

    bag = tmp_path / "rec"
    p_mission = dds.pub_node.create_publisher(String, "/controller/mission", _qos("latched"))
    p_mission.publish(String(data="name: m\nwaypoints: [{x: 0, y: 0, theta: 0}]\n"))
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    pub = dds.pub_node.create_publisher(Twist, "/cmd_vel", QoSProfile(
        history=HistoryPolicy.KEEP_ALL, depth=1, reliability=ReliabilityPolicy.RELIABLE))
    rec = start_child("record", [*SSMR, "record", str(bag), "--topics", "/cmd_vel:geometry_msgs/msg/Twist",
                                 "/controller/mission", "--storage", "sqlite3"], tmp_path / "record.log")
    try:
        assert dds.spin_until(lambda: pub.get_subscription_count() >= 1, 30.0), "the recorder never subscribed"
        for k in range(500):                              # a burst larger than any queue depth
            m = Twist()
            m.linear.x = float(k)
            pub.publish(m)
        assert pub.wait_for_all_acked(Duration(seconds=10.0))
    finally:
        code = rec.stop()                                 # SIGINT at once
    err = rec.log.read_text()
    assert code == 0, err
    assert "Traceback" not in err
    with Bag(bag) as b:
        assert b.topics["/cmd_vel"].count == 500 and b.topics["/controller/mission"].count == 1
        t = b.series("/cmd_vel")
    assert list(t.vx) == [float(k) for k in range(500)]


def test_ssmr_record_duration_with_nothing_to_record(tmp_path: Path) -> None:
    p = subprocess.run([*SSMR, "record", str(tmp_path / "quiet"), "--duration", "0.5", "--wait", "0.1"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert "never appeared on the graph" in p.stderr
    with Bag(tmp_path / "quiet") as b:
        assert b.message_count == 0


def test_concurrent_callbacks_multithreaded_executor(tmp_path: Path) -> None:
    """Writes from several executor threads at once: every message lands, the bag is valid."""
    import threading

    import rclpy
    from rclpy.executors import MultiThreadedExecutor
    from std_msgs.msg import String

    from ssmr_control.ros.recorder import BagRecorder

    context = rclpy.Context()
    rclpy.init(context=context)
    pub_node = rclpy.create_node("mt_pub", context=context)
    rec_node = rclpy.create_node("mt_rec", context=context)
    topics = [f"/mt/t{i}" for i in range(4)]
    pubs = [pub_node.create_publisher(String, t, _qos("reliable")) for t in topics]
    executor = MultiThreadedExecutor(num_threads=4, context=context)
    executor.add_node(rec_node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    try:
        rec = BagRecorder(rec_node, tmp_path / "mt", [(t, "std_msgs/msg/String") for t in topics], wait=0.0)
        spinner.start()
        deadline = time.monotonic() + 15
        while not all(p.get_subscription_count() for p in pubs) and time.monotonic() < deadline:
            time.sleep(0.02)
        for k in range(100):
            for p in pubs:
                p.publish(String(data=str(k)))
        deadline = time.monotonic() + 15
        while sum(rec.counts.values()) < 400 and time.monotonic() < deadline:
            time.sleep(0.02)
        rec.close()
    finally:
        executor.shutdown()
        pub_node.destroy_node()
        rec_node.destroy_node()
        rclpy.try_shutdown(context=context)
    with Bag(tmp_path / "mt") as b:
        for t in topics:
            assert b.topics[t].count == 100
            assert b.series(t).texts == [str(k) for k in range(100)]
