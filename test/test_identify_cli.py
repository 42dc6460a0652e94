"""``ssmr identify BAG``: JSON keys, the figure, the parameter YAML and the error messages,
on bags written from synthetic runs (no DDS)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from test_identify import synthetic_run
import yaml

from ssmr_control.cli.main import main
from ssmr_control.evaluation.identify import RESULT_KEYS
from ssmr_control.io.bag import Bag

R = 0.033
TWO = ["wheel_left_joint", "wheel_right_joint"]
FOUR = [
    "wheel_front_left_joint",
    "wheel_rear_left_joint",
    "wheel_front_right_joint",
    "wheel_rear_right_joint",
]


def write_bag(
    path: Path,
    d: dict[str, np.ndarray],
    *,
    joints: list[str] = TWO,
    gt: str | None = "/ground_truth/pose",
    gt_type: str = "geometry_msgs/msg/PoseStamped",
    imu: str | None = "/imu",
    js: str | None = "/joint_states",
    t0_ns: int = 1_000_000_000,
) -> Path:
    """A bag like a calibration run: joint_states (velocity and position), imu, ground truth."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types

    def header(ns: int, frame: str) -> object:
        return T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
            frame_id=frame,
        )

    def quat(th: float) -> object:
        return T["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=math.sin(th / 2), w=math.cos(th / 2)
        )

    z9, z36 = np.zeros(9), np.zeros(36)
    pos_l = np.cumsum(d["vl"]) * 0.05 / R
    pos_r = np.cumsum(d["vr"]) * 0.05 / R
    with Writer(path, version=Writer.VERSION_LATEST, storage_plugin=StoragePlugin.MCAP) as w:
        c_js = w.add_connection(js, "sensor_msgs/msg/JointState", typestore=ts) if js else None
        c_imu = w.add_connection(imu, "sensor_msgs/msg/Imu", typestore=ts) if imu else None
        c_gt = w.add_connection(gt, gt_type, typestore=ts) if gt else None
        half = len(joints) // 2
        for k in range(d["t"].size):
            ns = t0_ns + int(round(d["t"][k] * 1e9))
            if c_js is not None:
                vel = np.array([d["vl"][k] / R] * half + [d["vr"][k] / R] * half)
                pos = np.array([pos_l[k]] * half + [pos_r[k]] * half)
                m = T["sensor_msgs/msg/JointState"](
                    header=header(ns, ""),
                    name=list(joints),
                    position=pos,
                    velocity=vel,
                    effort=np.zeros(0),
                )
                w.write(c_js, ns, ts.serialize_cdr(m, "sensor_msgs/msg/JointState"))
            if c_imu is not None:
                m = T["sensor_msgs/msg/Imu"](
                    header=header(ns, "imu_link"),
                    orientation=quat(d["yaw"][k]),
                    orientation_covariance=z9,
                    angular_velocity=T["geometry_msgs/msg/Vector3"](
                        x=0.0, y=0.0, z=float(d["gyro"][k])
                    ),
                    angular_velocity_covariance=z9,
                    linear_acceleration=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=9.8),
                    linear_acceleration_covariance=z9,
                )
                w.write(c_imu, ns + 1000, ts.serialize_cdr(m, "sensor_msgs/msg/Imu"))
            if c_gt is not None:
                pose = T["geometry_msgs/msg/Pose"](
                    position=T["geometry_msgs/msg/Point"](
                        x=float(d["x"][k]), y=float(d["y"][k]), z=0.0
                    ),
                    orientation=quat(d["yaw"][k]),
                )
                if gt_type.endswith("PoseStamped"):
                    m = T["geometry_msgs/msg/PoseStamped"](header=header(ns, "world"), pose=pose)
                else:
                    zero = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
                    m = T["nav_msgs/msg/Odometry"](
                        header=header(ns, "world"),
                        child_frame_id="base_footprint",
                        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=z36),
                        twist=T["geometry_msgs/msg/TwistWithCovariance"](
                            twist=T["geometry_msgs/msg/Twist"](linear=zero, angular=zero),
                            covariance=z36,
                        ),
                    )
                w.write(c_gt, ns + 2000, ts.serialize_cdr(m, gt_type))
    return path


def run(capsys: pytest.CaptureFixture[str], *args: object) -> tuple[int, str, str]:
    rc = main(["identify", *map(str, args)])
    out = capsys.readouterr()
    return rc, out.out, out.err


@pytest.fixture(scope="module")
def run_data() -> dict[str, np.ndarray]:
    return synthetic_run(1.7, -0.025, gt_sd=0.0002, repeat=1)


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory, run_data: dict[str, np.ndarray]) -> Path:
    return write_bag(tmp_path_factory.mktemp("id") / "run", run_data)


def test_json_keys_and_values(bag: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, err = run(capsys, bag, "--ground-truth", "/ground_truth/pose", "--json")
    assert rc == 0, err
    d = json.loads(out)
    assert tuple(d) == RESULT_KEYS
    assert d["chi"] == pytest.approx(1.7, rel=0.01) and d["x_icr"] == pytest.approx(
        -0.025, abs=0.001
    )
    for key in ("chi_ci95", "x_icr_ci95"):
        lo, hi = d[key]
        assert lo < d[key.replace("_ci95", "")] < hi
    assert d["samples"]["chi"] > 100 and d["samples"]["x_icr"] > 100
    assert d["duration"] == pytest.approx(29.95, abs=0.01)
    assert d["residual_rms"]["yaw_rate"] > 0 and d["residual_rms"]["lateral_velocity"] > 0


def test_without_ground_truth_x_icr_is_null_and_the_topic_is_suggested(
    bag: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc, out, err = run(capsys, bag, "--json")
    assert rc == 0, err
    d = json.loads(out)
    assert (
        d["x_icr"] is None and d["x_icr_ci95"] is None and d["chi"] == pytest.approx(1.7, rel=0.01)
    )
    assert "--ground-truth /ground_truth/pose" in err


def test_four_wheel_joints_and_an_odometry_ground_truth(
    tmp_path: Path, run_data: dict[str, np.ndarray], capsys: pytest.CaptureFixture[str]
) -> None:
    b = write_bag(
        tmp_path / "four", run_data, joints=FOUR, gt="/mocap/odom", gt_type="nav_msgs/msg/Odometry"
    )
    rc, out, err = run(capsys, b, "--ground-truth", "mocap/odom", "--json")
    assert rc == 0, err
    d = json.loads(out)
    assert d["chi"] == pytest.approx(1.7, rel=0.01) and d["x_icr"] == pytest.approx(
        -0.025, abs=0.001
    )


def test_wheel_geometry_options_scale_chi(bag: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """chi is relative to the geometric track: a track twice as wide halves it."""
    rc, out, _ = run(capsys, bag, "--json", "--wheel-separation", str(2 * 0.287))
    assert rc == 0 and json.loads(out)["chi"] == pytest.approx(0.85, rel=0.01)
    rc, out, _ = run(capsys, bag, "--json", "--wheel-radius", "0.066")
    assert rc == 0 and json.loads(out)["chi"] == pytest.approx(3.4, rel=0.01)


def test_params_out_and_plot(
    bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    params, fig = tmp_path / "calib.yaml", tmp_path / "res.png"
    gt = ("--ground-truth", "/ground_truth/pose")
    rc, out, err = run(
        capsys, bag, *gt, "--params-out", params, "--plot", fig, "--pose-source", "ground-truth"
    )
    assert rc == 0, err
    assert "chi" in out and "x_icr" in out
    p = yaml.safe_load(params.read_text())["controller"]["ros__parameters"]
    assert p["chi"] == pytest.approx(1.7, rel=0.01) and p["x_icr"] == pytest.approx(
        -0.025, abs=0.001
    )
    assert p["c"] == pytest.approx(0.1435)
    curve = p.pop("chi_curve_yaw_rate"), p.pop("chi_curve_chi")
    assert all(isinstance(v, float) for v in p.values())
    # the curve as two double arrays of one length, each chi near the run's 1.7
    assert len(curve[0]) == len(curve[1]) >= 3 and all(isinstance(v, float) for v in curve[0])
    assert curve[0] == sorted(curve[0]) and curve[1] == pytest.approx([1.7] * len(curve[1]),
                                                                      rel=0.05)
    from ssmr_control.control.closedloop import node_configs
    ctl, _ = node_configs({**p, "chi_curve_yaw_rate": curve[0], "chi_curve_chi": curve[1]})
    assert ctl.control.chi_curve == tuple(zip(*curve))    # the controller takes the file
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # on turtlebot3_node-style odometry the tracked point is the ICR point: x_icr 0
    for extra in (gt, ()):
        rc, _, _ = run(capsys, bag, *extra, "--params-out", params)
        p = yaml.safe_load(params.read_text())["controller"]["ros__parameters"]
        assert rc == 0 and p["chi"] == pytest.approx(1.7, rel=0.01) and p["x_icr"] == 0.0
    # the identified x_icr needs a ground truth: never guessed
    rc, _, err = run(capsys, bag, "--params-out", params, "--pose-source", "ground-truth")
    assert rc == 2 and "needs --ground-truth" in err


def test_missing_topics_are_all_named(
    tmp_path: Path, run_data: dict[str, np.ndarray], capsys: pytest.CaptureFixture[str]
) -> None:
    b = write_bag(tmp_path / "noimu", run_data, imu=None, js="/tb3/joint_states", gt=None)
    rc, out, err = run(capsys, b, "--ground-truth", "/ground_truth/pose")
    assert rc == 2 and out == ""
    assert "no joint_states topic '/joint_states'" in err and "--joint-states" in err
    assert "no imu topic '/imu'" in err and "--imu" in err
    assert "no ground_truth topic '/ground_truth/pose'" in err and "--ground-truth" in err
    assert "/tb3/joint_states [sensor_msgs/msg/JointState]" in err  # what the bag has


def test_wrong_type_is_named(bag: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, _, err = run(capsys, bag, "--imu", "/joint_states")
    assert (
        rc == 2
        and "/joint_states has type sensor_msgs/msg/JointState, expected sensor_msgs/msg/Imu"
        in err
    )


def test_straight_only_bag_says_not_enough_turning(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = synthetic_run(segments=[(0.15, 0.0), (-0.15, 0.0)], repeat=2)
    b = write_bag(tmp_path / "straight", d)
    rc, out, err = run(capsys, b, "--ground-truth", "/ground_truth/pose", "--json")
    assert rc == 2 and out == ""
    assert "not enough turning to identify chi" in err and str(b) in err


def test_missing_bag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, _, err = run(capsys, tmp_path / "nope")
    assert rc == 2 and "no such bag" in err


def test_bad_geometry(bag: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, _, err = run(capsys, bag, "--wheel-radius", "0")
    assert rc == 2 and "--wheel-radius must be > 0" in err


def test_pose_stamped_fast_decoding_matches_rosbags(bag: Path) -> None:
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    with Bag(bag) as b:
        t_ns, datas = b.read_raw(["/ground_truth/pose"])["/ground_truth/pose"]
        s = b.decode("/ground_truth/pose", t_ns, datas)
        js = b.series("/joint_states")
    msgs = [ts.deserialize_cdr(bytes(d), "geometry_msgs/msg/PoseStamped") for d in datas]
    assert np.array_equal(s.x, [m.pose.position.x for m in msgs])
    assert np.array_equal(s.qz, [m.pose.orientation.z for m in msgs])
    assert s.frame_id == "world" and s.has_stamps
    assert js.names == TWO and js.velocity.shape == (len(t_ns), 2)
