"""``ssmr replay BAG``: the recorded commands are recomputed from the recorded odometry.

Tolerance: |recomputed - recorded| <= 1e-6 on v [m/s] and w [rad/s] for every command
(bag_replay.DEFAULT_TOLERANCE). The controller and the replay run the same float64 core,
so the differences seen are rounding, ~1e-14; a wrong law, gain or mission misses by
1e-3 or more, which the negative tests check.

The bags replayed here are written by the test from the DDS-free closed loop of the nodes
(``control.closedloop.run_mission``: the controller's core, its guard, timing rule and
saturation, with the nodes' default parameters): what the controller saw on ``/odom`` and
``/imu``, what it sent on ``cmd_vel``, and a status carrying its settings, as the
controller publishes them. No expected value comes from the sample bags in ``bags/``
(written by the code under test); they are only checked to replay at all.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ssmr_control.cli.main import main
from ssmr_control.control.closedloop import run_mission
from ssmr_control.control.config import NODE_DEADBAND, NODE_TERMINAL_RADIUS
from ssmr_control.core.laws import make_law
from ssmr_control.core.mission import Mission
from ssmr_control.core.params import ControlParams
from ssmr_control.core.transforms import wrap_angle
from ssmr_control.io.mission import dump_mission, load_mission
from ssmr_control.sim.faults import FaultProfile

REPO = Path(__file__).resolve().parents[1]
BAGS = REPO / "bags"
MISSIONS = REPO / "config" / "missions"
SAMPLES = sorted(p.parent.name for p in BAGS.glob("*/metadata.yaml"))
NODE_PARAMS = ControlParams(
    terminal_radius=NODE_TERMINAL_RADIUS, deadband_v=NODE_DEADBAND, deadband_w=NODE_DEADBAND
)
T0_NS = 1_700_000_000_000_000_000


def _exact_quaternion(yaw: float) -> tuple[float, float]:
    """``(z, w)`` of a rotation about z that the bag reader decodes to exactly ``yaw``.

    The controller in the loop saw the heading as a float, a bag holds a quaternion, and the
    replay matches a command fastest when it is bit-identical: a few ulp of z do it."""
    from ssmr_control.core._ops import ARRAY
    from ssmr_control.core.transforms import yaw_from_quaternion

    z0, w0 = math.sin(yaw / 2), math.cos(yaw / 2)
    zero = np.zeros(1)
    for k in range(41):
        z = z0 + (k + 1) // 2 * (1 if k % 2 else -1) * float(np.spacing(z0))
        if float(yaw_from_quaternion(zero, zero, np.array([z]), np.array([w0]), ARRAY)[0]) == yaw:
            return z, w0
    return z0, w0


def _loop_bag(
    path: Path,
    mission: Mission,
    *,
    law: str = "robust",
    params: ControlParams = NODE_PARAMS,
    faults: FaultProfile = FaultProfile(),
    use_imu_yaw: bool = True,
    rate: float = 20.0,
    stamped: bool = True,
) -> Path:
    """Run ``mission`` in the nodes' closed loop and write what the controller saw and sent.

    The IMU heading is the odometry heading plus ``faults.imu_bias`` and ``faults.imu_drift``
    times the time (with no heading noise or delay, that is what the loop's IMU reported)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    assert faults.yaw_noise == faults.odom_delay == 0.0
    loop = run_mission(
        make_law(law, params),
        mission,
        faults=faults,
        control_rate=rate,
        seed=1,
        controller={"use_imu_yaw": use_imu_yaw},
    )
    tr = loop.true
    settings: dict[str, Any] = dataclasses.asdict(params)
    settings.update(
        law=law,
        use_imu_yaw=use_imu_yaw,
        control_rate=rate,
        tolerance=mission.tolerance,
        goal_tolerance=mission.goal_tolerance,
    )
    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types

    def stamp(ns: int) -> Any:
        return T["builtin_interfaces/msg/Time"](
            sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000
        )

    def quat(yaw: float) -> Any:
        z, w = _exact_quaternion(yaw)
        return T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=z, w=w)

    def vec(x: float = 0.0, z: float = 0.0) -> Any:
        return T["geometry_msgs/msg/Vector3"](x=x, y=0.0, z=z)

    def text(data: str) -> bytes:
        return ts.serialize_cdr(T["std_msgs/msg/String"](data=data), "std_msgs/msg/String")

    z36, z9 = np.zeros(36), np.zeros(9)
    cmd_type = "geometry_msgs/msg/TwistStamped" if stamped else "geometry_msgs/msg/Twist"
    with Writer(path, version=Writer.VERSION_LATEST, storage_plugin=StoragePlugin.MCAP) as w:
        c_odom = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=ts)
        c_imu = w.add_connection("/imu", "sensor_msgs/msg/Imu", typestore=ts)
        c_cmd = w.add_connection("/cmd_vel", cmd_type, typestore=ts)
        c_st = w.add_connection("/controller/status", "std_msgs/msg/String", typestore=ts)
        c_m = w.add_connection("/controller/mission", "std_msgs/msg/String", typestore=ts)
        base = {
            "law": law,
            "mission": mission.name,
            "total": len(mission.waypoints),
            "params": settings,
        }
        w.write(c_m, T0_NS - 2000, text(dump_mission(mission)))
        w.write(
            c_st,
            T0_NS - 1000,
            text(json.dumps({**base, "state": "running", "index": 0, "t": 0.0})),
        )
        for k, t in enumerate(tr.t):
            ns = T0_NS + int(round(t * 1e9))
            x, y, th = float(loop.seen_x[k]), float(loop.seen_y[k]), float(loop.seen_theta[k])
            imu = T["sensor_msgs/msg/Imu"](
                header=T["std_msgs/msg/Header"](stamp=stamp(ns), frame_id="imu_link"),
                orientation=quat(wrap_angle(th + faults.imu_bias + faults.imu_drift * t)),
                orientation_covariance=z9,
                angular_velocity=vec(),
                angular_velocity_covariance=z9,
                linear_acceleration=vec(z=9.80665),
                linear_acceleration_covariance=z9,
            )
            w.write(
                c_imu, ns, ts.serialize_cdr(imu, "sensor_msgs/msg/Imu")
            )  # the IMU first, as the robot
            od = T["nav_msgs/msg/Odometry"](
                header=T["std_msgs/msg/Header"](stamp=stamp(ns), frame_id="odom"),
                child_frame_id="base_footprint",
                pose=T["geometry_msgs/msg/PoseWithCovariance"](
                    pose=T["geometry_msgs/msg/Pose"](
                        position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
                        orientation=quat(th),
                    ),
                    covariance=z36,
                ),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](
                    twist=T["geometry_msgs/msg/Twist"](linear=vec(), angular=vec()), covariance=z36
                ),
            )
            w.write(c_odom, ns + 1000, ts.serialize_cdr(od, "nav_msgs/msg/Odometry"))
            tw = T["geometry_msgs/msg/Twist"](
                linear=vec(x=float(tr.v[k])), angular=vec(z=float(tr.w[k]))
            )
            cmd = (
                T["geometry_msgs/msg/TwistStamped"](
                    header=T["std_msgs/msg/Header"](stamp=stamp(ns), frame_id="base_footprint"),
                    twist=tw,
                )
                if stamped
                else tw
            )
            w.write(c_cmd, ns + 2000, ts.serialize_cdr(cmd, cmd_type))
        end = T0_NS + int(round(tr.t[-1] * 1e9)) + 3000
        w.write(
            c_st,
            end,
            text(
                json.dumps(
                    {
                        **base,
                        "state": loop.state.value,
                        "index": len(mission.waypoints) - 1,
                        "t": float(tr.t[-1]),
                    }
                )
            ),
        )
    return path


@pytest.fixture(scope="module")
def case2(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Table 2 case 3 in the closed loop, the controller steering on an IMU heading 0.02 rad
    off the odometry's and drifting away from it at 0.01 rad/s. The controller aligns the IMU
    to the odometry (the offset is gone) and follows the drift with a lag (its heading is off
    the odometry's by about drift x time constant): the replay must align the IMU heading as
    the controller does to match."""
    return _loop_bag(
        tmp_path_factory.mktemp("case2") / "case2",
        load_mission(MISSIONS / "table2_case3.yaml"),
        faults=FaultProfile(imu_bias=0.02, imu_drift=0.01),
    )


def _replay(capsys: pytest.CaptureFixture[str], *args: object) -> tuple[int, dict]:
    rc = main(["replay", *map(str, args), "--json"])
    out = capsys.readouterr()
    return rc, (json.loads(out.out) if out.out else {"err": out.err})


def test_there_are_samples() -> None:
    assert {
        "paper_case1",
        "paper_case2",
        "paper_case3",
        "paper_case2_noisy",
        "table2_case3",
    } <= set(SAMPLES)


@pytest.mark.parametrize(
    "mission, kw",
    [
        ("paper_case2.yaml", {}),
        ("table2_case3.yaml", {"stamped": False}),
        ("table2_case1.yaml", {"law": "astolfi"}),
        (
            "table2_case3.yaml",
            {"faults": FaultProfile(pose_noise=0.003, odom_drop=0.2), "use_imu_yaw": False},
        ),
        ("table2_case4.yaml", {"faults": FaultProfile(quantize=True), "rate": 10.0}),
    ],
    ids=["case2", "table2_case3_twist", "table2_case1_astolfi", "noise_drop", "quantize_10hz"],
)
def test_a_closed_loop_run_replays_exactly(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, mission: str, kw: dict
) -> None:
    bag = _loop_bag(tmp_path / "b", load_mission(MISSIONS / mission), **kw)
    rc, d = _replay(capsys, bag)
    assert rc == 0, d
    # the replay's follower against the node's core: rounding only (the chi product, the rhombus)
    assert d["passed"] and d["mismatches"] == 0 and d["max_diff"] < 1e-9
    assert d["compared"] >= 0.95 * d["commands"] > 100


@pytest.mark.parametrize("name", SAMPLES)
def test_every_sample_bag_replays(capsys: pytest.CaptureFixture[str], name: str) -> None:
    """The samples are for users: ``ssmr replay`` runs on each (its verdict is the bag's own
    recorded commands, so it is not a test of the controller)."""
    rc, d = _replay(capsys, BAGS / name)
    assert rc in (0, 1) and d["commands"] > 100 and d["compared"] > 0, d


def test_the_imu_heading_is_needed_when_the_controller_steered_on_it(
    capsys: pytest.CaptureFixture[str], case2: Path
) -> None:
    """The controller steered on the aligned IMU yaw, which lags the odometry yaw under the
    drift: the odometry heading alone does not reproduce its commands."""
    rc, d = _replay(capsys, case2, "--use-imu-yaw", "on")
    assert rc == 0 and d["use_imu_yaw"] is True and d["max_diff"] < 1e-9
    rc, d = _replay(capsys, case2, "--use-imu-yaw", "off")
    assert rc == 1 and d["max_diff"] > 1e-3


@pytest.mark.parametrize(
    "change",
    [
        ("--law", "graceful"),
        ("-p", "k_alpha:=2.5"),
        ("-p", "v_max=0.18"),
        ("--mission", str(MISSIONS / "paper_case3.yaml")),
    ],
)
def test_a_different_controller_does_not_pass(
    capsys: pytest.CaptureFixture[str], case2: Path, change: tuple
) -> None:
    rc, d = _replay(capsys, case2, *change)  # (astolfi = robust when always forward)
    assert rc == 1 and not d["passed"] and d["max_diff"] > 1e-3
    assert d["first_mismatch"] is not None


def test_simulated_bag_replays_exactly(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    sim = tmp_path / "sim"
    assert (
        main(
            [
                "bag",
                "simulate",
                str(MISSIONS / "table2_case1.yaml"),
                str(sim),
                "--law",
                "robust",
                "--storage",
                "sqlite3",
            ]
        )
        == 0
    )
    capsys.readouterr()
    rc, d = _replay(capsys, sim)
    assert rc == 0 and d["max_diff"] < 1e-12 and d["law"] == "robust"


def test_text_report(capsys: pytest.CaptureFixture[str], case2: Path) -> None:
    assert main(["replay", str(case2)]) == 0
    out = capsys.readouterr().out
    assert "largest difference" in out and "PASS" in out and "tolerance 1e-06" in out


def test_a_bag_without_mission_or_law_is_an_error(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    import numpy as np

    from ssmr_control.io.bag_write import write_run_bag

    t = np.arange(20) * 0.05
    write_run_bag(tmp_path / "b", t, t, 0 * t, 0 * t)
    rc, d = _replay(capsys, tmp_path / "b")
    assert rc == 2 and "no mission recorded" in d["err"]
    rc, d = _replay(capsys, tmp_path / "b", "--mission", MISSIONS / "table2_case3.yaml")
    assert rc == 2 and "no law recorded" in d["err"]


def test_recorded_parameters_are_used(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """The status carries the controller's settings: a run with k_alpha = 2.5 replays as is,
    and fails when the command line forces the default gain back."""
    sim = tmp_path / "gains"
    assert (
        main(
            ["bag", "simulate", str(MISSIONS / "table2_case4.yaml"), str(sim), "-p", "k_alpha=2.5"]
        )
        == 0
    )
    capsys.readouterr()
    rc, d = _replay(capsys, sim)
    assert rc == 0 and d["max_diff"] < 1e-12
    rc, d = _replay(capsys, sim, "-p", "k_alpha=3.0")
    assert rc == 1 and d["max_diff"] > 1e-3
