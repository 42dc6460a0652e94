"""The error paths of reading a run from a bag, recording one and playing one back.

Every case ends in a :class:`BagError` whose message says what is wrong and where (the bag,
the topic, the option to use), and nothing is left half-written. The bags are written
here, with rosbags directly or with ``write_run_bag``, each with exactly the defect named.

Reading (``io/bag_run``) needs no ROS. Recording and playing (``ros/recorder``,
``ros/player``) need an rclpy node, so those tests are marked ``dds``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pytest

from ssmr_control.io.bag import BagError
from ssmr_control.io.bag_run import control_params, load_run, params_from_status
from ssmr_control.io.bag_write import write_run_bag

MISSION = "name: m\nwaypoints:\n  - {x: 0.5, y: 0.0, theta: 0.0}\n"


def _line(n: int = 20) -> tuple[np.ndarray, ...]:
    t = np.arange(n) * 0.05
    return t, 0.1 * t, np.zeros(n), np.zeros(n)


def _raw_bag(
    path: Path, topics: Sequence[tuple[str, str]], messages: Sequence[tuple[str, int, Any]]
) -> Path:
    """A bag with the given connections and ``(topic, receive time [ns], message)`` entries."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    with Writer(path, version=Writer.VERSION_LATEST, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {name: (w.add_connection(name, kind, typestore=ts), kind) for name, kind in topics}
        for name, ns, msg in messages:
            conn, kind = conns[name]
            w.write(conn, ns, ts.serialize_cdr(msg, kind))
    return path


def _odom(ts_types: Any, ns: int, x: float) -> Any:
    T = ts_types
    stamp = T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
    z36 = np.zeros(36)
    return T["nav_msgs/msg/Odometry"](
        header=T["std_msgs/msg/Header"](stamp=stamp, frame_id="odom"),
        child_frame_id="base_footprint",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](
            pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=x, y=0.0, z=0.0),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            ),
            covariance=z36,
        ),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](
            twist=T["geometry_msgs/msg/Twist"](
                linear=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
            ),
            covariance=z36,
        ),
    )


def _types() -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY).types


# -- io/bag_run --------------------------------------------------------------------------


def test_two_odometry_topics_and_none_named_odom_asks_for_one(tmp_path: Path) -> None:
    T = _types()
    odom = "nav_msgs/msg/Odometry"
    bag = _raw_bag(
        tmp_path / "two",
        [("/a/odom", odom), ("/b/odom", odom)],
        [
            (n, 1_000_000_000 + k, _odom(T, 1_000_000_000 + k, 0.0))
            for k in range(3)
            for n in ("/a/odom", "/b/odom")
        ],
    )
    with pytest.raises(BagError) as err:
        load_run(bag)
    msg = str(err.value)
    assert (
        "several odometry topics" in msg
        and "--odom-topic" in msg
        and "/a/odom" in msg
        and "/b/odom" in msg
    )
    assert load_run(bag, odom_topic="/b/odom").run.topics["odom"] == "/b/odom"  # naming one works


def test_imu_heading_without_an_imu_topic_says_so(tmp_path: Path) -> None:
    bag = write_run_bag(tmp_path / "noimu", *_line(), imu_topic=None)
    assert load_run(bag).run.t.size == 20  # fine without the IMU heading
    with pytest.raises(
        BagError, match=r"--use-imu-yaw needs an IMU topic; name one with --imu-topic"
    ):
        load_run(bag, use_imu_yaw=True)


def test_an_imu_topic_without_messages_is_refused_for_the_imu_heading(tmp_path: Path) -> None:
    T = _types()
    bag = _raw_bag(
        tmp_path / "emptyimu",
        [("/odom", "nav_msgs/msg/Odometry"), ("/imu", "sensor_msgs/msg/Imu")],
        [
            (
                "/odom",
                1_000_000_000 + k * 50_000_000,
                _odom(T, 1_000_000_000 + k * 50_000_000, 0.01 * k),
            )
            for k in range(5)
        ],
    )
    assert load_run(bag).run.t.size == 5
    with pytest.raises(BagError, match=r"--use-imu-yaw: IMU topic /imu has no messages"):
        load_run(bag, use_imu_yaw=True)


def test_an_odometry_topic_without_messages(tmp_path: Path) -> None:
    z = np.zeros(0)
    bag = write_run_bag(tmp_path / "noodom", z, z, z, z, mission_yaml=MISSION)  # only the mission
    with pytest.raises(BagError, match=r"odometry topic /odom has no messages"):
        load_run(bag)


def test_every_odometry_sample_non_finite(tmp_path: Path) -> None:
    t, x, y, th = _line()
    bag = write_run_bag(tmp_path / "nan", t, np.full_like(x, math.nan), y, th)
    with pytest.raises(BagError, match=r"every odometry sample on /odom is non-finite"):
        load_run(bag)


def test_some_non_finite_samples_are_dropped_and_noted(tmp_path: Path) -> None:
    t, x, y, th = _line()
    x = x.copy()
    x[[3, 7]] = math.nan
    run = load_run(write_run_bag(tmp_path / "some", t, x, y, th))
    assert run.run.t.size == 18 and "2 non-finite odometry sample(s) ignored" in run.notes
    assert np.all(np.isfinite(run.run.x))


def test_an_invalid_recorded_mission_names_the_bag_and_the_field(tmp_path: Path) -> None:
    bag = write_run_bag(tmp_path / "badm", *_line(), mission_yaml="name: m\nwaypoints: []\n")
    with pytest.raises(BagError) as err:
        load_run(bag)
    msg = str(err.value)
    assert msg.startswith("the mission recorded in the bag is invalid:")
    assert str(bag) in msg and "/controller/mission" in msg and "'waypoints' is empty" in msg


def test_an_unknown_time_source(tmp_path: Path) -> None:
    bag = write_run_bag(tmp_path / "ok", *_line())
    with pytest.raises(BagError, match=r"unknown time source 'wall'; use receive or header"):
        load_run(bag, time_source="wall")


def test_recorded_controller_parameters_that_are_invalid_name_the_source() -> None:
    params = params_from_status({"params": {"v_max": -1.0, "law": "robust", "unrelated": 3}})
    assert params == {"v_max": -1.0, "law": "robust"}
    with pytest.raises(BagError) as err:
        control_params(params, "bags/x")
    assert str(err.value).startswith("bags/x: controller parameters:") and "v_max" in str(
        err.value
    )


def test_status_parameters_are_read_leniently() -> None:
    assert params_from_status(None) == {} and params_from_status("text") == {}  # type: ignore[arg-type]
    assert params_from_status({"k_rho": 2.0, "params": "nope"}) == {"k_rho": 2.0}
    p = control_params(
        {"k_rho": 2.0, "law": "robust", "v_max": True}, "s"
    )  # bools are not numbers
    assert p.k_rho == 2.0 and p.v_max == control_params({}, "s").v_max


# -- ros/recorder and ros/player ---------------------------------------------------------------


@pytest.fixture
def node() -> Any:
    from rosutil import Harness

    h = Harness("test_bag_error_paths")
    yield h.node
    h.close()


@pytest.mark.parametrize(
    "topics, needle",
    [
        ([42], "expected a name or a (name, type) pair"),
        ([("", "std_msgs/msg/String")], "empty name"),
        (["/x:std_msgs/String"], "is not of the form pkg/msg/Name"),
        ([("/x", "std_msgs", "extra")], "expected a name or a (name, type) pair"),
    ],
)
def test_recorder_topic_specs_are_checked(topics: list, needle: str) -> None:
    from ssmr_control.ros.recorder import parse_topic_specs

    with pytest.raises(BagError) as err:
        parse_topic_specs(topics)
    assert needle in str(err.value)


def test_recorder_topic_specs_keep_order_and_drop_duplicates() -> None:
    from ssmr_control.ros.recorder import parse_topic_specs

    got = parse_topic_specs(
        ["/odom", ("/cmd_vel", "geometry_msgs/msg/Twist"), "/imu:sensor_msgs/msg/Imu", "/odom"]
    )
    assert got == [
        ("/odom", None),
        ("/cmd_vel", "geometry_msgs/msg/Twist"),
        ("/imu", "sensor_msgs/msg/Imu"),
    ]


def test_message_class_of_an_unavailable_type() -> None:
    from ssmr_control.ros.recorder import message_class

    assert message_class("std_msgs/msg/String").__name__ == "String"
    with pytest.raises(BagError, match=r"message type 'nope_msgs/msg/Thing' is not available"):
        message_class("nope_msgs/msg/Thing")


@pytest.mark.dds
def test_recorder_refuses_an_existing_bag_and_keeps_it(node: Any, tmp_path: Path) -> None:
    from ssmr_control.ros.recorder import BagRecorder

    bag = write_run_bag(tmp_path / "old", *_line())
    before = sorted((p.name, p.stat().st_size) for p in bag.iterdir())
    with pytest.raises(BagError, match=r"already exists; a bag is never overwritten"):
        BagRecorder(node, bag, ["/odom:nav_msgs/msg/Odometry"], wait=0.0)
    assert sorted((p.name, p.stat().st_size) for p in bag.iterdir()) == before
    assert load_run(bag).run.t.size == 20
    empty = tmp_path / "empty"
    empty.mkdir()  # an empty directory is taken
    rec = BagRecorder(node, empty, ["/odom:nav_msgs/msg/Odometry"], wait=0.0)
    rec.close()
    assert (empty / "metadata.yaml").exists()


@pytest.mark.dds
@pytest.mark.parametrize(
    "kw, needle",
    [
        (dict(storage="hdf5"), "unknown storage 'hdf5'; use one of: mcap, sqlite3"),
        (dict(compression="lz4"), "unknown compression 'lz4'; use zstd or none"),
        (dict(topics=["/bad topic name"]), "topic '/bad topic name': invalid name"),
    ],
)
def test_recorder_arguments_are_checked_before_anything_is_written(
    node: Any, tmp_path: Path, kw: dict, needle: str
) -> None:
    from ssmr_control.ros.recorder import BagRecorder

    kw.setdefault("topics", ["/odom:nav_msgs/msg/Odometry"])
    with pytest.raises(BagError) as err:
        BagRecorder(node, tmp_path / "new", wait=0.0, **kw)
    assert needle in str(err.value)
    assert not (tmp_path / "new").exists()


@pytest.mark.dds
def test_recorder_that_cannot_create_its_directory(node: Any, tmp_path: Path) -> None:
    from ssmr_control.ros.recorder import BagRecorder

    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    with pytest.raises(BagError, match=r"cannot create the bag"):
        BagRecorder(node, blocker / "bag", ["/odom:nav_msgs/msg/Odometry"], wait=0.0)


@pytest.mark.dds
def test_recorder_records_an_unknown_type_as_not_recorded(node: Any, tmp_path: Path) -> None:
    """A type this Python cannot import is reported in the summary; the rest is recorded."""
    from ssmr_control.ros.recorder import BagRecorder

    rec = BagRecorder(
        node, tmp_path / "b", ["/odom:nav_msgs/msg/Odometry", "/x:nope_msgs/msg/Thing"], wait=0.0
    )
    rec.close()
    summary = rec.summary()
    assert "/x: not recorded (" in summary and "nope_msgs/msg/Thing" in summary
    assert "/odom [nav_msgs/msg/Odometry] 0 messages" in summary


@pytest.mark.dds
def test_recorder_that_cannot_finish_says_so(node: Any, tmp_path: Path) -> None:
    import shutil

    from ssmr_control.ros.recorder import BagRecorder

    bag = tmp_path / "gone"
    rec = BagRecorder(node, bag, ["/odom:nav_msgs/msg/Odometry"], wait=0.0)
    shutil.rmtree(bag)  # the directory disappears under the recorder
    with pytest.raises(BagError, match=r"could not finish the bag"):
        rec.close()
    rec.close()  # a second close is a no-op


@pytest.mark.dds
@pytest.mark.parametrize("rate", [0.0, -1.0, math.nan])
def test_player_refuses_a_rate_that_is_not_positive(
    node: Any, tmp_path: Path, rate: float
) -> None:
    from ssmr_control.ros.player import play_bag

    bag = write_run_bag(tmp_path / "b", *_line())
    with pytest.raises(BagError, match=r"--rate must be > 0"):
        play_bag(node, bag, rate=rate)


@pytest.mark.dds
def test_player_refuses_a_bad_bag_and_a_missing_topic(node: Any, tmp_path: Path) -> None:
    from ssmr_control.ros.player import play_bag

    with pytest.raises(BagError, match=r"no such bag"):
        play_bag(node, tmp_path / "nope")
    z = np.zeros(0)
    with pytest.raises(BagError, match=r"the bag is empty: no messages"):
        play_bag(node, write_run_bag(tmp_path / "empty", z, z, z, z))
    bag = write_run_bag(tmp_path / "b", *_line())
    with pytest.raises(BagError, match=r"no topic '/tf'"):
        play_bag(node, bag, topics=["/tf"])
