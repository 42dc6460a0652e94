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
from ssmr_control.sim.slip import servo_step, steady_turn  # noqa: E402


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
    # the tyres deflect a little (a smaller rolling radius): under 1.5 % of the distance
    straight = _dist(m.pose, m.ground_truth)
    assert straight < 0.015 * 0.45
    assert m.v_y == 0.0 and m.pose.theta == pytest.approx(m.ground_truth.theta, abs=1e-3)

    plant.reset()
    plant.command(0.1, 0.5, plant.t)
    m = plant.advance(plant.t + 5.0)
    assert m.ground_truth is not None
    # 0.5 m of a turn with the default COM offset: several times the straight-line error
    assert _dist(m.pose, m.ground_truth) > max(0.015, 4.0 * straight)
    # the heading is the IMU's: the true one, but for the gyro bias's slow walk
    assert m.pose.theta == pytest.approx(m.ground_truth.theta, abs=1e-3)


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
    plant = MujocoPlant(MujocoParams(wheel_rate_noise=0.0), cmd_timeout=0.0, stages=[Quantize()])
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


# -- the drive, the sensors, the contact, the ground ---------------------------------------------

#: Turns that load the tyres most: on the spot at the rhombus edge, tight, an arc (v, w).
HARD_TURNS = ((0.0, 1.32), (0.0475, 0.99), (0.1, 0.4))


@pytest.fixture(scope="module")
def report() -> dict:
    """``ssmr sim plant``'s checks, once for the tests that read them (as --json prints them)."""
    import json

    from ssmr_control.sim.slip import plant_report

    return json.loads(json.dumps(plant_report(), allow_nan=False))


@pytest.mark.xdist_group("plant_report")   # one worker computes the report
def test_wheels_stay_on_the_floor_in_steady_turns(report) -> None:
    """Every physics step of a second of each hard turn: each tyre carries load (< 1 % of the
    steps with a wheel off the floor), and the yaw rate is steady (no contact chatter)."""
    turns = {(row["v"], row["w"]) for row in report["contact"]}
    assert set(HARD_TURNS) <= turns
    for row in report["contact"]:
        assert row["off_floor"] < 0.01, row
        assert row["yaw_rate_cv"] < 0.01, row


@pytest.mark.xdist_group("plant_report")   # one worker computes the report
def test_chi_and_x_icr_converge_when_the_time_step_is_halved(report) -> None:
    """4, 2 and 1 ms: chi and x_ICR of each turn change by under 3 % at each halving."""
    for row in report["timestep"]:
        assert row["timesteps"] == [0.004, 0.002, 0.001]
        assert max(map(abs, row["chi_change"] + row["x_icr_change"])) < 0.03, row


def test_servo_torque_stays_under_the_torque_speed_line() -> None:
    """At full command the wheels turn at the datasheet's no-load speed at the battery's
    voltage (less what the load takes), never beyond; the torque stays under the line."""
    from ssmr_control.sim.drive import motor_at, torque_limit

    for volts in (9.0, 12.0):
        p = MujocoParams(battery_voltage=volts, battery_resistance=0.0)
        plant = MujocoPlant(p, cmd_timeout=0.0)
        motor = motor_at(volts, p.gear_friction)
        plant.command(0.3, 0.0, 0.0)           # 9.1 rad/s asked: beyond any no-load speed
        for k in range(1, 41):
            plant.advance(0.025 * k)
            for rate, tau in zip(plant.wheel_rates(), plant.wheel_torques()):
                assert abs(tau) <= motor.stall_torque + 1e-9
                # what reaches the wheel (torque less back-EMF less friction) is on the line
                assert tau - motor.back_emf * rate - p.gear_friction <= \
                    torque_limit(motor, rate, p.gear_friction) + 1e-6
        # 9 V: 47 rev/min, 0.16 m/s at most; 12 V: 61 rev/min (the servo's 6.38 rad/s limit)
        rates = plant.wheel_rates()
        assert all(0.99 * motor.no_load_speed < r < 1.001 * motor.no_load_speed
                   for r in rates), rates
        assert plant.body_velocity()[0] < motor.no_load_speed * 0.033


def test_servo_responds_in_tens_of_milliseconds() -> None:
    """A step of the goal velocity: the wheel reaches 63 % of it in 15-60 ms, as a PI loop of
    that bandwidth does (not in the 6 ms of an ideal servo), and settles without droop."""
    from ssmr_control.sim.drive import VELOCITY_UNIT, quantize_goal_velocity

    step = servo_step(MujocoParams(servo_time_constant=0.03), v=0.1)
    assert 0.015 <= step["wheel_t63"] <= 0.06 and step["wheel_t95"] < 0.2, step
    # the PI loop holds the goal register's value (truncated to 0.229 rev/min): no droop
    assert step["settled_rate"] == pytest.approx(quantize_goal_velocity(0.1 / 0.033),
                                                 abs=0.1 * VELOCITY_UNIT)
    slow = servo_step(MujocoParams(servo_time_constant=0.1), v=0.1)
    assert slow["wheel_t63"] > 2.0 * step["wheel_t63"]


def test_battery_sags_under_load() -> None:
    """Reversing a fast spin, the servos draw more than the electronics' idle current; the
    supply sags by the battery's resistance times it, and the stall torque follows."""
    def reverse(resistance: float) -> list[tuple[float, float, float]]:
        plant = MujocoPlant(MujocoParams(battery_resistance=resistance), cmd_timeout=0.0)
        plant.command(0.0, 1.3, 0.0)
        plant.advance(1.0)
        plant.command(0.0, -1.3, plant.t)
        out = []
        for k in range(1, 11):
            plant.advance(1.0 + 0.01 * k)
            out.append((plant.voltage, plant.supply_current, plant.motor.stall_torque))
        return out

    sagging = reverse(0.5)
    for volts, amps, _ in sagging:
        assert volts == pytest.approx(11.1 - 0.5 * amps)
    volts, amps, stall = min(sagging)
    assert amps > 1.2 and volts < 10.5 and stall < 1.4 - 0.05
    assert {v for v, _, _ in reverse(0.0)} == {11.1}     # an ideal supply does not sag


def test_joint_states_are_encoder_ticks_and_velocity_units() -> None:
    """Positions in whole ticks (4096 per revolution; the mean of a side's two wheels: half
    ticks), rates in 0.229 rev/min (half units), with noise that is seeded."""
    from ssmr_control.sim.drive import TICK, VELOCITY_UNIT

    plant = MujocoPlant(cmd_timeout=0.0)
    plant.command(0.07, 0.3, 0.0)
    seen = []
    for k in range(1, 21):
        m = plant.advance(0.05 * k)
        for angle in (m.wheel_angle_left, m.wheel_angle_right):
            assert (2.0 * angle / TICK) == pytest.approx(round(2.0 * angle / TICK), abs=1e-6)
        for rate in (m.wheel_rate_left, m.wheel_rate_right):
            assert rate is not None
            assert 2.0 * rate / VELOCITY_UNIT == pytest.approx(round(2.0 * rate / VELOCITY_UNIT),
                                                               abs=1e-6)
        seen.append((m.wheel_rate_left, m.wheel_rate_right))
    # the noise moves the readings around the true rate, the same way for the same seed
    again = MujocoPlant(cmd_timeout=0.0)
    again.command(0.07, 0.3, 0.0)
    assert [(m.wheel_rate_left, m.wheel_rate_right)
            for m in (again.advance(0.05 * k) for k in range(1, 21))] == seen
    assert len(set(seen[10:])) > 1


def test_gyro_bias_bends_the_odometry() -> None:
    """turtlebot3_node integrates the wheel travel along the IMU heading: a gyro bias turns the
    odometry's heading and so its path, while the robot drives straight."""
    bias = 0.02
    plant = MujocoPlant(MujocoParams(gyro_bias=bias, gyro_bias_walk=0.0), cmd_timeout=0.0)
    plant.command(0.15, 0.0, 0.0)
    m = plant.advance(5.0)
    assert m.ground_truth is not None and abs(m.ground_truth.theta) < 1e-3
    assert m.pose.theta == pytest.approx(bias * 5.0, rel=0.02)
    assert m.gyro_z == pytest.approx(bias, abs=1e-3)
    # the odometry's path curves left: y of about v bias t^2 / 2
    assert m.pose.y == pytest.approx(0.5 * 0.15 * bias * 25.0, rel=0.1)
    assert abs(m.ground_truth.y) < 2e-3


def test_same_seed_same_run_with_every_noise_on() -> None:
    p = MujocoParams(imu_yaw_noise=0.01, imu_gyro_noise=0.02, gyro_bias_walk=1e-3,
                     terrain_height=0.005, seed=11)

    def run() -> list:
        plant = MujocoPlant(p, cmd_timeout=0.0)
        plant.command(0.1, 0.4, 0.0)
        return [plant.advance(0.05 * k) for k in range(1, 31)]

    assert run() == run()


def test_friction_patch_changes_the_turn(tmp_path) -> None:
    """Inside a patch of lower longitudinal friction the robot skids more (a larger chi); the
    wheels carry the patch's coefficients there and the floor's elsewhere."""
    from ssmr_control.sim.surface import load_friction_patches

    f = tmp_path / "floor.yaml"
    f.write_text("patches:\n  - {x: [-1, 1], y: [-1, 1], mu_lateral: 1.0, mu_longitudinal: 0.3}\n")
    patches = load_friction_patches(f)
    inside = MujocoPlant(MujocoParams(friction_patches=patches), cmd_timeout=0.0)
    outside = MujocoPlant(MujocoParams(friction_patches=patches), cmd_timeout=0.0,
                          initial_pose=Pose(3.0, 0.0, 0.0))
    a = steady_turn(0.0, 1.0, plant=inside, settle=1.0, window=0.5)
    b = steady_turn(0.0, 1.0, plant=outside, settle=1.0, window=0.5)
    assert inside.friction == ((1.0, 0.3),) * 4 and outside.friction == ((1.0, 0.4),) * 4
    assert a.chi > 1.2 * b.chi


@pytest.mark.parametrize("text, match", [
    ("patches:\n  - {x: [1, 0], y: [0, 1], mu_lateral: 1, mu_longitudinal: 1}\n",
     r"patch 0: field 'x' must be \[min, max\] with min < max"),
    ("patches:\n  - {x: [0, 1], y: [0, 1], mu_lateral: 1}\n", "patch 0: missing field "
     "'mu_longitudinal'"),
    ("- {x: [0, 1], y: [0, 1], mu_lateral: 1, mu_longitudinal: 1}\n"
     "- {x: [0, 1], y: [0, 1], mu_lateral: 1, mu_longitudinal: 1, mu: 2}\n",
     "patch 1: unknown field 'mu'"),
    ("patches:\n  - {x: [0, 1], y: [0, 1], mu_lateral: -1, mu_longitudinal: 1}\n",
     r"patch 0: field 'mu_lateral' must be in \(0, 5\]"),
    ("patches: [\n", "not valid YAML"),
])
def test_bad_friction_files_name_the_file_and_the_field(tmp_path, text, match) -> None:
    from ssmr_control.control.closedloop import node_configs
    from ssmr_control.control.config import ConfigError

    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(ConfigError, match=match) as err:
        node_configs(robot={"plant": "mujoco", "mujoco.friction_file": str(f)})
    assert str(f) in str(err.value) and "mujoco.friction_file" in str(err.value)


def test_rough_ground_lifts_and_tilts_the_robot() -> None:
    """Bumps of 10 mm: the robot rides up and down (the tyres follow the ground), it keeps
    going where it is steered, and without them the ground is flat."""
    plant = MujocoPlant(MujocoParams(terrain_height=0.01), cmd_timeout=0.0)
    plant.command(0.15, 0.0, 0.0)
    z = []
    for k in range(1, 61):
        plant.advance(0.05 * k)
        z.append(float(plant.data.qpos[2]))
    assert max(z) - min(z) > 0.002
    gt = plant.ground_truth
    assert 0.35 < gt.x < 0.5 and abs(gt.y) < 0.03
    flat = MujocoPlant(cmd_timeout=0.0)
    assert flat.terrain.height_and_slope(0.3, 0.2) == (0.0, 0.0, 0.0)


@pytest.mark.xdist_group("plant_report")   # one worker computes the report
def test_cli_plant_report(report, capsys) -> None:
    """``ssmr sim plant``: the checks docs/physics.md quotes, as tables and as JSON."""
    from ssmr_control.cli.plant import print_plant_report

    print_plant_report(report)
    text = capsys.readouterr().out
    assert "servo step to 3.030 rad/s: wheel 63 % at" in text
    assert "COM +20 mm, on the spot: chi" in text and "low traction patch" in text
    r = report
    assert set(r) == {"servo_step", "top_speed", "contact", "timestep", "surfaces",
                      "chi_by_yaw_rate"}
    iso = next(row for row in r["surfaces"] if row["mu_lateral"] == row["mu_longitudinal"])
    assert iso["chi_spin"] < 1.2 < r["surfaces"][0]["chi_spin"]
    # the top speed follows the battery: 47, 57, 61 rev/min at 9, 11.1, 12 V
    speeds = [row["wheel_rate"] for row in r["top_speed"]]
    assert speeds == sorted(speeds) and speeds[0] < 0.9 * speeds[2]


def _yaw_rate_at(v: float, w: float) -> float:
    """The MuJoCo robot's true yaw rate [rad/s] held at the command (v, w), defaults (11.1 V)."""
    plant = MujocoPlant(MujocoParams(), cmd_timeout=0.0)
    plant.command(v, w, 0.0)
    plant.advance(2.0)
    th0 = plant.ground_truth.theta
    plant.advance(5.0)
    return (plant.ground_truth.theta - th0) / 3.0


def test_the_node_v_max_leaves_the_drive_room_to_steer() -> None:
    """At the controller node's default v_max a small steering command turns the robot; at the
    paper's 0.2 m/s, above what the drive delivers at 11.1 V, both wheels are at their limit
    and the same command does not."""
    from ssmr_control.control.config import CONTROLLER_PARAMS
    from ssmr_control.core.params import ControlParams

    v_node = next(s.default for s in CONTROLLER_PARAMS if s.name == "v_max")
    w = 0.02
    # the robot's chi (about 1.8) turns it at about w / chi when nothing saturates
    assert _yaw_rate_at(v_node, w) > 0.35 * w
    assert abs(_yaw_rate_at(ControlParams().v_max, w)) < 0.1 * w
