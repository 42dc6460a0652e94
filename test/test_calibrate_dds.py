"""``ssmr calibrate`` over real DDS, then ``ssmr identify`` on the bag it wrote.

- the kinematic fake robot in lock-step: its odometry is the eq. 2 COG pose (usable as the
  ground truth), chi = 1 and x_ICR = its ``x_icr`` parameter, both recovered;
- stale odometry: zero commands while it is stale, the excitation resumes when it returns,
  the run is aborted when it stays away;
- the MuJoCo robot (the identification-accuracy goal): one 60 s (simulated) run per
  centre-of-mass offset, of opposite signs (the two side by side, in two namespaces); chi within 2 % and x_ICR within 3 mm of the
  values MuJoCo shows in steady turns at the commands that were driven, and intervals that
  contain them.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import threading
import time
from typing import Any

import numpy as np
import pytest

from ssmr_control.cli.main import main
from ssmr_control.evaluation.identify import IdentifyOptions
from ssmr_control.io.bag import Bag

pytestmark = pytest.mark.dds

C = 0.1435


def _calibrate(
    capsys: pytest.CaptureFixture[str], *args: object
) -> tuple[int, dict[str, Any], str]:
    rc = main(["calibrate", "--json", *map(str, args)])
    out = capsys.readouterr()
    return rc, (json.loads(out.out) if out.out.strip() else {}), out.err


def _identify(
    capsys: pytest.CaptureFixture[str], *args: object
) -> tuple[int, dict[str, Any], str]:
    rc = main(["identify", "--json", *map(str, args)])
    out = capsys.readouterr()
    return rc, (json.loads(out.out) if out.out.strip() else {}), out.err


def _commands(bag: Path, ns: str = "") -> tuple[np.ndarray, np.ndarray]:
    with Bag(bag) as b:
        s = b.series(b.resolve(f"{ns}/cmd_vel"))
    return np.asarray(s.vx), np.asarray(s.wz)


@pytest.mark.slow
def test_kinematic_robot_in_lockstep(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "kin"
    rc, run, err = _calibrate(
        capsys,
        "--spawn-fake-robot",
        "--lockstep",
        "--duration",
        "20",
        "--ground-truth",
        "",
        "--robot-param",
        "x_icr:=-0.03",
        "--robot-param",        # eq. 2's reference point: its odometry shows the lateral slide
        "odom_point:=cog",
        "--out",
        bag,
        "--log-dir",
        tmp_path,
    )
    assert rc == 0, err
    assert run["state"] == "completed" and run["excitation_time"] == pytest.approx(20.0, abs=0.06)
    assert run["max_excursion"] <= 0.75 and run["stale_ticks"] == 0
    for topic in ("/joint_states", "/imu", "/odom", "/cmd_vel"):
        assert run["counts"][topic] >= 390, run["counts"]  # 20 Hz of simulated time
    v, w = _commands(bag)
    assert np.all(np.abs(v) + C * np.abs(w) <= 0.2 + 1e-9)  # the wheel rhombus
    assert (w > 0.5).any() and (w < -0.5).any() and (v > 0.1).any() and (v < -0.1).any()
    rc, d, err = _identify(capsys, bag, "--ground-truth", "/odom")
    assert rc == 0, err
    assert d["chi"] == pytest.approx(1.0, abs=1e-6)
    assert d["x_icr"] == pytest.approx(-0.03, abs=1e-5)
    assert d["chi_ci95"][0] - 1e-6 <= 1.0 <= d["chi_ci95"][1] + 1e-6
    assert d["x_icr_ci95"][0] - 1e-6 <= -0.03 <= d["x_icr_ci95"][1] + 1e-6
    rc, d, _ = _identify(capsys, bag)  # wheel odometry only: unobservable
    assert rc == 0 and d["x_icr"] is None


def test_a_spawned_robot_that_dies_is_named_with_its_code_and_log(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rc, run, err = _calibrate(capsys, "--spawn-fake-robot", "--robot-param", "publish_rate:=-1.0",
                              "--duration", "20", "--out", tmp_path / "bag", "--log-dir", tmp_path)
    assert rc == 2 and run == {}
    # a bad start-up parameter: the robot's one line, exit status 2 (ros/parameters.py)
    assert f"fake_robot exited with code 2 (log {tmp_path / 'fake_robot.log'})" in err
    assert "publish_rate := -1.0 is out of range" in err and "Traceback" not in err


def test_stale_odometry_stops_and_aborts(tmp_path: Path) -> None:
    """Odometry for 1 s, gone for 1 s, back for 1 s, then gone for good: zero while it is
    gone (after odom_timeout), moving again when it returns, aborted after stale_abort."""
    from ssmr_control.ros.calibrator import CalibrateOptions, run_calibration

    from rosutil import CmdWatch, Harness, OdomSource

    h = Harness("test_calibrate_stale")
    odom = OdomSource(h)
    cmds = CmdWatch(h)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            h.executor.spin_once(timeout_sec=0.02)

    def script() -> None:
        while not stop.is_set() and not cmds.samples:
            time.sleep(0.01)
        events["start"] = time.monotonic()
        time.sleep(1.0)
        odom.enabled = False
        events["off1"] = time.monotonic()
        time.sleep(1.0)
        odom.enabled = True
        events["on"] = time.monotonic()
        time.sleep(1.0)
        odom.enabled = False
        events["off2"] = time.monotonic()

    events: dict[str, float] = {}
    spinner = threading.Thread(target=spin, daemon=True)
    scripter = threading.Thread(target=script, daemon=True)
    spinner.start()
    scripter.start()
    try:
        opts = CalibrateOptions(
            out=tmp_path / "stale",
            duration=30.0,
            ground_truth="",
            odom_timeout=0.3,
            stale_abort=1.5,
            ready_timeout=20.0,
        )
        result = run_calibration(opts)
    finally:
        stop.set()
        spinner.join(5.0)
        scripter.join(5.0)
        h.close()
    assert result.state == "aborted" and "no odometry" in result.reason
    assert result.stale_ticks > 10

    def window(a: float, b: float) -> list[tuple[float, float, float]]:
        return [s for s in cmds.samples if a <= s[0] <= b]

    moving = lambda s: abs(s[1]) + abs(s[2]) > 1e-9  # noqa: E731
    # the excitation starts with a 0.5 s rest, then turns on the spot
    assert any(moving(s) for s in window(events["start"] + 0.6, events["off1"]))
    gone = window(events["off1"] + 0.6, events["on"] - 0.05)
    assert gone and not any(moving(s) for s in gone)
    assert any(moving(s) for s in window(events["on"] + 0.3, events["off2"]))
    gone = window(events["off2"] + 0.6, events["off2"] + 1.4)
    assert gone and not any(moving(s) for s in gone)
    last = cmds.samples[-1]
    assert not moving(last)  # it ended on a zero command
    assert (tmp_path / "stale" / "metadata.yaml").is_file()  # the bag was closed


# -- the MuJoCo robot: identification accuracy ------------------------------------------------

#: Two centre-of-mass offsets of opposite sign [m].
COM_OFFSETS = (0.02, -0.02)


def _steady_reference(
    com: float, v: np.ndarray, w: np.ndarray
) -> tuple[float, float, dict[str, float]]:
    """chi and x_ICR as MuJoCo shows them in steady turns, at the commands of the run.

    Each distinct turning command of the bag is held in the characterisation of the MuJoCo
    plant (``steady_turn``: 2 s to settle, 1 s averaged); the values are combined as the
    estimator's least squares combine samples (weighted by the time each command was held):
    ``1/chi = sum n d w / sum n d^2`` with ``d = (v_R - v_L)/S``, ``x_ICR = -sum n w v_y /
    sum n w^2``. Also the spread of the per-turn values.
    """
    from ssmr_control.sim.mujoco_plant import MujocoParams, MujocoPlant
    from ssmr_control.sim.slip import steady_turn

    # A left and a right turn are mirror images (the centre of mass is on the body x axis):
    # each |w| is run once; d*w, d^2, w*v_y and w^2 are the same for both.
    cmds = np.round(np.stack([v, np.abs(w)], axis=1), 9)
    keys, counts = np.unique(cmds, axis=0, return_counts=True)
    plant = MujocoPlant(MujocoParams(com_offset_x=com), cmd_timeout=0.0)
    num_k = den_k = num_x = den_x = 0.0
    chis, xs = [], []
    for (vc, wc), n in zip(keys, counts):
        if abs(wc) < IdentifyOptions().min_turn_rate:  # (v_R - v_L)/S of the command is w
            continue
        st = steady_turn(float(vc), float(wc), plant=plant)
        d = (st.v_right - st.v_left) / 0.287
        num_k += n * d * st.w
        den_k += n * d * d
        num_x += n * st.w * st.v_y
        den_x += n * st.w * st.w
        chis.append(st.chi)
        xs.append(st.x_icr)
    spread = {
        "chi_min": min(chis),
        "chi_max": max(chis),
        "x_icr_min": min(xs),
        "x_icr_max": max(xs),
    }
    return den_k / num_k, -num_x / den_x, spread


#: ``ssmr`` in a child interpreter.
SSMR = "import sys; from ssmr_control.cli.main import main; sys.exit(main())"


def _namespace(com: float) -> str:
    return f"/mj{'p' if com > 0 else 'm'}{abs(com) * 100:.0f}"


@pytest.fixture(scope="module")
def mujoco_calibrations(tmp_path_factory: pytest.TempPathFactory) -> dict[float, Any]:
    """One ``ssmr calibrate`` of 60 s (simulated, lock-step) on the MuJoCo robot per centre-of-
    mass offset, side by side (each robot and its clock in its own namespace), so that their
    start-ups overlap. ``{com: (run JSON, bag, namespace)}``.
    """
    pytest.importorskip("mujoco")
    import subprocess
    import sys

    from rosutil import REPO

    procs = {}
    for com in COM_OFFSETS:
        tmp = tmp_path_factory.mktemp(f"mj{com:+.2f}")
        bag, ns = tmp / "bag", _namespace(com)
        cmd = [sys.executable, "-c", SSMR, "calibrate", "--json", "--spawn-fake-robot",
               "--plant", "mujoco", "--lockstep", "--namespace", ns,
               "--robot-param", f"mujoco.com_offset_x:={com!r}", "--out", str(bag),
               "--log-dir", str(tmp)]
        procs[com] = (subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                       text=True, cwd=REPO), bag, ns)
    out: dict[float, Any] = {}
    try:
        for com, (proc, bag, ns) in procs.items():
            stdout, stderr = proc.communicate(timeout=240)
            assert proc.returncode == 0, stderr
            out[com] = (json.loads(stdout), bag, ns)
    finally:
        for proc, _, _ in procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    return out


@pytest.fixture(scope="module", params=COM_OFFSETS, ids=lambda c: f"com{c:+.2f}")
def mujoco_run(request: pytest.FixtureRequest, mujoco_calibrations: dict[float, Any]
               ) -> dict[str, Any]:
    """The calibration run at one centre-of-mass offset, identified."""
    com = float(request.param)
    run, bag, ns = mujoco_calibrations[com]
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(
            [
                "identify",
                "--json",
                str(bag),
                "--ground-truth",
                run["ground_truth"] or f"{ns}/ground_truth/pose",
                "--joint-states",
                f"{ns}/joint_states",
                "--imu",
                f"{ns}/imu",
            ]
        )
    assert rc == 0, err.getvalue()
    ident = json.loads(out.getvalue())
    v, w = _commands(bag, ns)
    chi_ref, x_ref, spread = _steady_reference(com, v, w)
    return {
        "com": com,
        "ns": ns,
        "run": run,
        "id": ident,
        "chi_ref": chi_ref,
        "x_ref": x_ref,
        "spread": spread,
        "v": v,
        "w": w,
    }


@pytest.mark.slow
def test_mujoco_identification_accuracy(mujoco_run: dict[str, Any]) -> None:
    run, d = mujoco_run["run"], mujoco_run["id"]
    chi_ref, x_ref = mujoco_run["chi_ref"], mujoco_run["x_ref"]
    print(
        f"com {mujoco_run['com']:+.3f} m: chi {d['chi']:.4f} {d['chi_ci95']} (steady turns "
        f"{chi_ref:.4f}), "
        f"x_icr {d['x_icr'] * 1e3:.2f} mm [{d['x_icr_ci95'][0] * 1e3:.2f}, "
        f"{d['x_icr_ci95'][1] * 1e3:.2f}] "
        f"(steady turns {x_ref * 1e3:.2f} mm); spread {mujoco_run['spread']}"
    )
    assert run["state"] == "completed" and run["sim_time"] <= 61.0
    assert run["ground_truth"] == f"{mujoco_run['ns']}/ground_truth/pose"
    assert run["max_excursion"] <= 0.75
    v, w = mujoco_run["v"], mujoco_run["w"]
    assert np.all(np.abs(v) + C * np.abs(w) <= 0.2 + 1e-9)
    assert abs(d["chi"] - chi_ref) <= 0.02 * chi_ref
    assert abs(d["x_icr"] - x_ref) <= 0.003
    assert d["chi_ci95"][0] <= chi_ref <= d["chi_ci95"][1]
    assert d["x_icr_ci95"][0] <= x_ref <= d["x_icr_ci95"][1]
    # skid steering emerged: a wider effective track, and the ICR on the side of the COM
    assert d["chi"] > 1.1
    assert math.copysign(1.0, d["x_icr"]) == math.copysign(1.0, mujoco_run["com"])


@pytest.mark.slow
def test_mujoco_chi_curve_matches_steady_turns(mujoco_run: dict[str, Any]) -> None:
    """Each band of ``chi_curve`` has the plant's chi in a steady turn at the band's yaw rate
    (on the spot, commanded to turn at it) within 3 %, and the bands span the excitation: from
    its gentle arcs to its spins at the rhombus edge."""
    from ssmr_control.sim.mujoco_plant import MujocoParams, MujocoPlant
    from ssmr_control.sim.slip import steady_turn

    curve = mujoco_run["id"]["chi_curve"]
    print(f"com {mujoco_run['com']:+.3f} m: chi_curve "
          + ", ".join(f"{p['chi']:.4f} at {p['yaw_rate']:.3f}" for p in curve))
    assert len(curve) >= 4
    plant = MujocoPlant(MujocoParams(com_offset_x=mujoco_run["com"]), cmd_timeout=0.0)
    # the plant's chi against its yaw rate: turns on the spot on a fine grid of commands
    # spanning the bands (chi is steep where the wheels near the ICR creep)
    lo_cmd = 0.8 * curve[0]["yaw_rate"] * curve[0]["chi"]
    hi_cmd = 1.2 * curve[-1]["yaw_rate"] * curve[-1]["chi"]
    turns = [steady_turn(0.0, float(w), plant=plant)
             for w in np.geomspace(lo_cmd, hi_cmd, 12)]
    rate = np.array([t.w for t in turns])
    chi = np.array([t.chi for t in turns])
    assert np.all(np.diff(rate) > 0)
    for point in curve:
        ref = float(np.interp(point["yaw_rate"], rate, chi))
        assert point["chi"] == pytest.approx(ref, rel=0.03), (point, ref)
        lo, hi = point["chi_ci95"]
        assert lo < point["chi"] < hi
    rates = [p["yaw_rate"] for p in curve]
    fastest = float(np.max(np.abs(mujoco_run["w"]))) / mujoco_run["id"]["chi"]
    slowest = float(np.min(np.abs(mujoco_run["w"][np.abs(mujoco_run["w"]) > 0.05]))) / \
        mujoco_run["id"]["chi"]
    assert rates[0] < 1.5 * slowest and rates[-1] > 0.8 * fastest, (rates, slowest, fastest)
