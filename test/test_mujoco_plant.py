"""The MuJoCo plant: skid steering that emerges from contact, turtlebot3-style odometry.

No DDS here (the node test is in test_fake_robot_mujoco.py). Every MuJoCo run is a few
seconds of simulated time; together they take a few seconds of wall time.
"""

from __future__ import annotations

import math
import subprocess
import sys

import pytest

pytest.importorskip("mujoco")

from ssmr_control.core.transforms import Pose  # noqa: E402
from ssmr_control.io.resources import package_file  # noqa: E402
from ssmr_control.sim.mujoco_plant import (  # noqa: E402
    MODEL_FILE,
    MujocoParams,
    MujocoPlant,
    MujocoPlantError,
)
from ssmr_control.sim.plant import Quantize  # noqa: E402
from ssmr_control.sim.slip import steady_turn  # noqa: E402


def _dist(a: Pose, b: Pose) -> float:
    return math.hypot(a.x - b.x, a.y - b.y)


def test_model_is_package_data() -> None:
    p = package_file(*MODEL_FILE)
    assert MujocoPlant().model_path == p
    text = p.read_text()
    assert 'cone="elliptic"' in text and 'integrator="implicitfast"' in text


def test_emergent_chi_is_a_real_skid_steer_value() -> None:
    """Nobody sets chi: it comes out of the contacts, above the geometric 1, in 1.5-2.6."""
    for v, w in ((0.1, 0.2), (0.0, 1.0)):
        turn = steady_turn(v, w, settle=1.5, window=0.5)
        assert 1.5 <= turn.chi <= 2.6, turn
        # the robot turns slower than the geometric track says
        assert abs(turn.w) < abs(w)


def test_equal_friction_gives_the_geometric_limit() -> None:
    """Isotropic Coulomb friction: chi = 1 + (L/S)^2 (L = 0.11 m, S = 0.287 m) within 5 %."""
    iso = MujocoParams(mu_lateral=0.8, mu_longitudinal=0.8, com_offset_x=0.0)
    turn = steady_turn(0.0, 1.0, params=iso, settle=1.5, window=0.5)
    assert turn.chi == pytest.approx(1.0 + (0.11 / 0.287) ** 2, rel=0.05)


def test_x_icr_follows_the_centre_of_mass() -> None:
    """x_ICR has the sign of the COM offset (eq. 2's sign: v_y = -x_ICR w)."""
    out = {}
    for com in (0.015, -0.015):
        turn = steady_turn(0.1, 0.4, params=MujocoParams(com_offset_x=com), settle=1.5, window=0.5)
        out[com] = turn.x_icr
        assert turn.v_y == pytest.approx(-turn.x_icr * turn.w)
    assert out[0.015] > 0.005 and out[-0.015] < -0.005, out


def test_odometry_agrees_straight_and_drifts_in_a_turn() -> None:
    """Wheel travel along the IMU heading: right on a line, blind to the slide in a turn."""
    plant = MujocoPlant(cmd_timeout=0.0)
    plant.command(0.15, 0.0, 0.0)
    m = plant.advance(3.0)
    assert m.ground_truth is not None
    assert m.pose.x == pytest.approx(0.45, abs=0.02)
    # the wheels sink a little into the soft contact: under 1.5 % of the distance
    straight = _dist(m.pose, m.ground_truth)
    assert straight < 0.015 * 0.45
    assert m.v_y == 0.0 and m.pose.theta == pytest.approx(m.ground_truth.theta, abs=1e-9)

    plant.reset()
    plant.command(0.1, 0.5, plant.t)
    m = plant.advance(plant.t + 5.0)
    assert m.ground_truth is not None
    # 0.5 m of a turn with the default COM offset: several times the straight-line error
    assert _dist(m.pose, m.ground_truth) > max(0.015, 4.0 * straight)
    # the heading is the IMU's, which is true
    assert m.pose.theta == pytest.approx(m.ground_truth.theta, abs=1e-9)


def test_stops_on_command_timeout() -> None:
    plant = MujocoPlant(cmd_timeout=0.5)
    plant.command(0.1, 0.3, 0.0)
    moving = plant.advance(0.4)
    assert moving.v > 0.05
    plant.advance(1.5)
    still = plant.advance(2.0)
    assert abs(still.v) < 1e-3 and abs(still.w) < 1e-3
    assert abs(still.wheel_rate_left or 0.0) < 0.05 and abs(still.wheel_rate_right or 0.0) < 0.05


def test_quantize_stage_applies_before_the_wheels() -> None:
    plant = MujocoPlant(cmd_timeout=0.0, stages=[Quantize()])
    plant.command(0.0099, 0.0099, 0.0)
    m = plant.advance(1.0)
    assert plant.applied == (0.0, 0.0)
    assert abs(m.v) < 1e-4 and m.ground_truth is not None
    assert _dist(m.ground_truth, Pose(0, 0, 0)) < 1e-4
    plant.command(0.0299, 0.0, plant.t)
    m = plant.advance(plant.t + 1.0)
    assert plant.applied == (0.02, 0.0)
    assert m.v == pytest.approx(0.02, abs=1e-3)


def test_no_nan_under_hostile_commands() -> None:
    plant = MujocoPlant(cmd_timeout=0.0, initial_pose=Pose(1.0, -2.0, 3.0))
    t = 0.0
    for v, w in ((5.0, 50.0), (math.nan, 1.0), (-5.0, -50.0), (0.2, math.inf), (0.0, 0.0)):
        plant.command(v, w, t)
        t += 0.5
        m = plant.advance(t)
        values = [m.v, m.v_y, m.w, m.v_left, m.v_right, m.wheel_angle_left, *m.pose]
        assert m.ground_truth is not None
        assert all(math.isfinite(x) for x in values + list(m.ground_truth))
    # the servos' no-load speed bounds the wheels (6.4 rad/s)
    plant.command(5.0, 0.0, t)
    m = plant.advance(t + 1.0)
    assert m.wheel_rate_left is not None and abs(m.wheel_rate_left) <= 6.4 + 1e-3


def test_reset_and_clock_jump_back() -> None:
    plant = MujocoPlant(cmd_timeout=0.0, t0=10.0)
    plant.command(0.1, 0.0, 10.0)
    plant.advance(11.0)
    m = plant.advance(10.5)          # a clock jump back: no simulation
    assert plant.t == 10.5 and m.pose.x > 0.05
    plant.reset(Pose(0.5, 0.5, 1.0))
    m = plant.measure()
    assert m.pose == Pose(0.5, 0.5, 1.0)
    assert m.ground_truth is not None and _dist(m.ground_truth, m.pose) < 1e-4


def test_imu_noise_is_seeded() -> None:
    p = MujocoParams(imu_yaw_noise=0.01, imu_gyro_noise=0.02, seed=7)
    a, b = MujocoPlant(p), MujocoPlant(p)
    ya = [a.advance(0.1 * k).pose.theta for k in range(1, 6)]
    yb = [b.advance(0.1 * k).pose.theta for k in range(1, 6)]
    assert ya == yb and len(set(ya)) == 5


def test_bad_parameters_are_named() -> None:
    with pytest.raises(MujocoPlantError, match="com_offset_x"):
        MujocoParams(com_offset_x=0.2)
    with pytest.raises(MujocoPlantError, match="model_file"):
        MujocoPlant(MujocoParams(model_file="/nonexistent/x.xml"))


def test_mujoco_is_not_imported_by_the_kinematic_path() -> None:
    code = ("import sys; import ssmr_control.sim.plant, ssmr_control.sim.mujoco_plant, "
            "ssmr_control.sim.slip, ssmr_control.sim.faults, ssmr_control.sim.runs, "
            "ssmr_control.control.config; "
            "print('mujoco' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_cli_slip_json_and_figure(tmp_path, capsys) -> None:
    import json

    from ssmr_control.cli.main import main

    png = tmp_path / "slip.png"
    assert main(["sim", "slip", "--speeds", "0.1", "--curvatures", "2", "--plot", str(png),
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    coms = [s["com_offset_x"] for s in out["sweeps"]]
    assert coms == [pytest.approx(0.01), pytest.approx(-0.01)]
    # one curving turn and two turns on the spot per sweep; x_ICR flips with the COM
    for s in out["sweeps"]:
        assert len(s["turns"]) == 3
        assert all(1.0 < t["chi"] < 2.6 for t in s["turns"])
        assert all(t["x_icr"] * s["com_offset_x"] > 0 for t in s["turns"])
    assert png.stat().st_size > 10_000


def test_mujoco_is_not_imported_by_the_node_or_the_cli() -> None:
    code = ("import sys; import ssmr_control.ros.fake_robot; "
            "from ssmr_control.cli.main import build_parser; build_parser(); "
            "print('mujoco' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
