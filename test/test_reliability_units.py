"""The fake robot's fault settings without DDS: parameters and YAML -> profile, sensors, plant."""

from __future__ import annotations

import math

import pytest

from ssmr_control.control.config import ConfigError
from ssmr_control.control.robot_config import FAKE_ROBOT_PARAMS, build_plant, fake_robot_config
from ssmr_control.core.transforms import Pose
from ssmr_control.orchestration.bringup import check_namespace, ros_remaps
from ssmr_control.sim.fault_config import (
    FAULT_SETTINGS,
    NEUTRAL,
    FaultConfigError,
    Sensors,
    describe,
    fault_profile,
    load_fault_file,
)
from ssmr_control.sim.faults import PROFILES, FaultProfile, build_stages, parse_faults
from ssmr_control.sim.plant import Measurement, Quantize

DEFAULTS = {s.name: s.default for s in FAKE_ROBOT_PARAMS}


def _m(t: float, x: float = 0.0, theta: float = 0.0) -> Measurement:
    return Measurement(t, Pose(x, 0.0, theta), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def test_every_profile_setting_is_a_fake_robot_parameter():
    names = {s.name for s in FAKE_ROBOT_PARAMS}
    assert {f"fault.{k}" for k in FAULT_SETTINGS} <= names
    assert {"faults", "fault_seed", "fault_file"} <= names
    for k in FAULT_SETTINGS:
        assert DEFAULTS[f"fault.{k}"] == NEUTRAL[k]
    assert fake_robot_config(DEFAULTS).faults == FaultProfile()


@pytest.mark.parametrize("names", ["drop30", "delay100ms", "noise", "quantize", "xicr+30", "xicr-30", "experiment",
                                   "drop30,noise", " drop30 , xicr-30 "])
def test_names_give_the_profiles_of_faults_py(names):
    assert fault_profile(names) == parse_faults(names)
    assert fake_robot_config({**DEFAULTS, "faults": names}).faults == parse_faults(names)


def test_unknown_name_is_rejected_with_the_known_names():
    with pytest.raises(FaultConfigError) as e:
        fault_profile("drop30,drop3O")
    assert "unknown fault profile 'drop3O'" in str(e.value) and "experiment" in str(e.value)
    with pytest.raises(ConfigError, match="unknown fault profile 'nope'"):
        fake_robot_config({**DEFAULTS, "faults": "nope"})


def test_settings_replace_the_profiles_values_unless_neutral():
    p = fault_profile("experiment", {"odom_delay": 0.1, "pose_noise": 0.0, "x_icr_scale": 1.0, "imu_bias": -0.02})
    assert p.odom_delay == 0.1                      # replaced
    assert p.pose_noise == PROFILES["experiment"].pose_noise   # neutral: kept
    assert p.imu_bias == -0.02                      # a negative bias survives (no max())
    assert p.quantize
    assert fault_profile("", {"x_icr_scale": 0.7}) == parse_faults("xicr-30")
    assert fault_profile("", quantize=True) == parse_faults("quantize")
    assert describe(parse_faults("drop30,quantize")) == "odom_drop=0.3 quantize"
    assert describe(FaultProfile()) == "none"


@pytest.mark.parametrize("settings, words", [
    ({"odom_drop": 1.0}, "fault.odom_drop must be in [0, 1)"),
    ({"slip": 1.0}, "fault.slip"),
    ({"lag": math.nan}, "fault.lag: must be finite"),
    ({"bogus": 1.0}, "fault.bogus: unknown setting"),
])
def test_bad_settings_are_rejected_naming_the_parameter(settings, words):
    with pytest.raises(FaultConfigError) as e:
        fault_profile("", settings)
    assert words in str(e.value)


def test_fault_file_profiles_are_named_validated_and_combine(tmp_path):
    f = tmp_path / "faults.yaml"
    f.write_text("profiles:\n  wifi: {odom_delay: 0.05, odom_jitter: 0.03, odom_drop: 0.1}\n"
                 "  worn: {slip: 0.15, quantize: true}\n")
    assert load_fault_file(f)["wifi"] == FaultProfile(odom_delay=0.05, odom_jitter=0.03, odom_drop=0.1)
    p = fault_profile("wifi,worn,xicr+30", fault_file=str(f))
    assert (p.odom_drop, p.slip, p.quantize, p.x_icr_scale) == (0.1, 0.15, True, pytest.approx(1.3))
    with pytest.raises(FaultConfigError, match="unknown fault profile 'wif'.*wifi"):
        fault_profile("wif", fault_file=str(f))


@pytest.mark.parametrize("text, words", [
    ("profiles:\n  a: {odom_drp: 0.1}\n", "profile 'a': unknown setting 'odom_drp'"),
    ("profiles:\n  a: {odom_drop: 2.0}\n", "profile 'a': odom_drop must be in [0, 1)"),
    ("profiles:\n  a: {odom_drop: high}\n", "setting 'odom_drop' must be a number"),
    ("profiles:\n  a: {quantize: 1}\n", "'quantize' must be true or false"),
    ("profiles:\n  drop30: {odom_drop: 0.1}\n", "'drop30' is built in"),
    ("profiles:\n  'a,b': {odom_drop: 0.1}\n", "without commas"),
    ("profiles:\n  a: 3\n", "expected a mapping"),
    ("wifi: {odom_drop: 0.1}\n", "single key 'profiles'"),
    ("profiles: [a\n", "not valid YAML"),
])
def test_bad_fault_files_name_the_file_profile_and_setting(tmp_path, text, words):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(FaultConfigError) as e:
        load_fault_file(f)
    assert str(f) in str(e.value) and words in str(e.value)
    with pytest.raises(ConfigError, match="bad.yaml"):
        fake_robot_config({**DEFAULTS, "fault_file": str(f)})
    with pytest.raises(FaultConfigError, match="cannot read"):
        load_fault_file(tmp_path / "missing.yaml")


def test_sensors_drop_publish_nothing_and_delay_keeps_the_original_stamp():
    _, meas = build_stages(FaultProfile(odom_delay=0.1, odom_drop=0.3), seed=3)
    sensors = Sensors(meas)
    out = [sensors(_m(0.05 * k, x=0.01 * k)) for k in range(400)]
    sent = [o for o in out if o is not None]
    assert 0.6 < len(sent) / len(out) < 0.8                      # about 70 % kept
    assert sensors.silent == len(out) - len(sent)
    for k, o in enumerate(out):
        if o is not None:
            m, _ = o
            assert m.t == pytest.approx(0.05 * k - 0.1)          # two steps old, its own time
            assert m.pose.x == pytest.approx(m.t / 0.05 * 0.01)  # the pose of that time


def test_imu_bias_and_drift_go_to_the_imu_heading_only():
    _, meas = build_stages(FaultProfile(imu_bias=0.01, imu_drift=0.001), seed=0)
    m, imu_theta = Sensors(meas)(_m(10.0, theta=0.2))
    assert m.pose.theta == 0.2
    assert imu_theta == pytest.approx(0.2 + 0.01 + 0.001 * 10.0)
    m, imu_theta = Sensors(meas, t0=9.0)(_m(10.0, theta=0.2))      # drift from t0
    assert imu_theta == pytest.approx(0.2 + 0.01 + 0.001 * 1.0) and m.t == 10.0
    m, imu_theta = Sensors([])(_m(1.0, theta=-0.3))
    assert imu_theta == m.pose.theta == -0.3


def test_build_plant_applies_the_mismatch_and_the_stages():
    cfg = fake_robot_config({**DEFAULTS, "faults": "xicr-30,quantize,lag", "x_icr": 0.05,
                             "odom_point": "cog"})
    plant, sensors = build_plant(cfg, 0.0)
    assert plant.x_icr == pytest.approx(0.035)
    # the default odometry reports the ICR point, which moves like a unicycle: x_icr 0 for it
    icr, _ = build_plant(fake_robot_config({**DEFAULTS, "faults": "xicr-30", "x_icr": 0.05}), 0.0)
    assert icr.x_icr == 0.0 and icr.measure().v_y == 0.0
    assert any(isinstance(s, Quantize) for s in plant.stages)
    assert sensors.odom_stages == [] and sensors.imu_stages == []
    plant.command(0.005, 0.005, 0.0)      # inside the dead band: no motion
    assert plant.advance(1.0).pose == cfg.initial_pose
    plant, _ = build_plant(fake_robot_config({**DEFAULTS, "quantize": True}), 0.0)
    assert any(isinstance(s, Quantize) for s in plant.stages)


def test_namespaces_are_checked_and_lockstep_clocks_move_into_them():
    assert check_namespace("tb3_0") == check_namespace("/tb3_0") == "/tb3_0"
    assert check_namespace("") == check_namespace("/") == ""
    assert check_namespace("/fleet/tb3_1") == "/fleet/tb3_1"
    for bad in ("0tb3", "/tb3-0", "tb3 0", "/a//b", "a/"):
        with pytest.raises(ValueError, match="not a valid ROS name"):
            check_namespace(bad)
    assert ros_remaps("/tb3_0", lockstep=True) == ["-r", "__ns:=/tb3_0", "-r", "/clock:=/tb3_0/clock"]
    assert ros_remaps("/tb3_0", lockstep=False) == ["-r", "__ns:=/tb3_0"]
    assert ros_remaps("", lockstep=True) == []


@pytest.mark.parametrize("args, words", [
    (["--faults", "drop30,bogus"], "--faults: unknown fault profile 'bogus'; choose from"),
    (["--faults", "wifi", "--fault-file", "/nonexistent/faults.yaml"], "cannot read"),
    (["--fault-seed", "-1"], "--fault-seed must be in"),
    (["--namespace", "tb3-0"], "--namespace: namespace 'tb3-0' is not a valid ROS name"),
])
def test_bringup_rejects_bad_fault_and_namespace_options_before_starting_anything(capsys, args, words):
    from conftest import MISSIONS

    from ssmr_control.cli.main import main

    assert main(["bringup", "--mission", str(MISSIONS / "paper_case2.yaml"), *args]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err


@pytest.mark.parametrize("args, words", [
    (["--missions", "0"], "--missions must be >= 1"),
    (["--faults", "bogus"], "unknown fault profile 'bogus'"),
    (["--controller-param", "k1"], "expected NAME:=VALUE"),
    (["--missions", "5", "--warmup", "5"], "--warmup must be in [0, 5)"),
])
def test_soak_rejects_bad_options(capsys, args, words):
    from ssmr_control.cli.main import main

    assert main(["soak", *args]) == 2
    assert words in capsys.readouterr().err
