"""``ssmr eval`` on bags: JSON keys, the sample runs against their missions' closed loop,
TurtleBot3-style bags, references, exports and figures.

No expected value comes from the sample bags or their ``*.live.json`` (both are made by the
code under test). The sample runs are compared with the DDS-free closed loop of the same
mission with the nodes' default parameters (``control.closedloop.run_mission``): the same
controller and plant, stepped in lock-step instead of over DDS at 20 Hz of wall time, so
the two runs sample the path at different instants. Tolerances:

- ``reached`` and ``total``: equal to the mission file's way-point count;
- ``gamma_pos`` per way-point: within half the travel of one odometry period,
  v_max / 20 Hz / 2 = 5 mm (the nearest sample to a way-point moves by up to that);
  1 cm for the noisy runs (2 mm position noise, and odometry delayed by 20-55 ms);
- ``gamma_pose`` (Sigma, with the heading) per way-point: within 0.01, 0.025 for the noisy
  runs (measured: at most 0.007 and 0.017; the heading turns by up to 0.07 rad in one
  period, so this is not a bound from first principles). The values of neighbouring
  way-points differ by 0.03 or more, so a way-point mix-up does not pass;
- ``max_wheel_speed``: both runs saturate, at exactly v_max (within 1e-9 m/s);
- ``duration``: the window from the start to the end plus the evaluation's 0.5 s settle; the
  live run also counts the wait for the first odometry after the start (under 1 s), so it
  lies between the closed loop's end time and that plus 1.5 s.

The other tests evaluate bags written here from the core simulation, against the
simulation's own numbers or closed forms (a time shift, a parallel offset).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ssmr_control.cli.main import main
from ssmr_control.control.closedloop import run_mission
from ssmr_control.control.config import NODE_DEADBAND, NODE_TERMINAL_RADIUS
from ssmr_control.core.laws import make_law
from ssmr_control.core.params import ControlParams
from ssmr_control.core.sim import MissionSummary, simulate
from ssmr_control.evaluation.run import JSON_KEYS, REFERENCE_KEYS
from ssmr_control.io.bag_write import write_run_bag
from ssmr_control.io.export import read_tum
from ssmr_control.io.mission import load_mission
from ssmr_control.sim.fault_config import fault_profile
from ssmr_control.sim.faults import FaultProfile, parse_faults
from ssmr_lab.bag_samples import WIFI

REPO = Path(__file__).resolve().parents[1]
BAGS = REPO / "bags"
MISSIONS = REPO / "config" / "missions"
SAMPLE_MISSIONS = BAGS / "missions"
#: The nodes' robust law as the samples ran it (node defaults: final alignment, dead-band lift).
NODE_LAW = make_law(
    "robust",
    ControlParams(
        terminal_radius=NODE_TERMINAL_RADIUS, deadband_v=NODE_DEADBAND, deadband_w=NODE_DEADBAND
    ),
)
V_MAX = NODE_LAW.params.v_max
CLEAN, NOISY = (V_MAX / 20 / 2, 0.01), (0.01, 0.025)
#: sample -> (mission file, fault profile of its closed loop, goal tolerance,
#: (gamma_pos [m], gamma_pose [-]) tolerances)
SAMPLE_RUNS = {
    "table2_case3": (MISSIONS / "table2_case3.yaml", FaultProfile(), 0.0, CLEAN),
    "paper_case1": (MISSIONS / "paper_case1.yaml", FaultProfile(), 0.0, CLEAN),
    "paper_case2": (MISSIONS / "paper_case2.yaml", FaultProfile(), 0.0, CLEAN),
    "paper_case3": (MISSIONS / "paper_case3.yaml", FaultProfile(), 0.0, CLEAN),
    "paper_case2_experiment": (
        MISSIONS / "paper_case2.yaml",
        parse_faults("experiment"),
        0.01,
        NOISY,
    ),
    "paper_case2_noisy": (  # the sample's own fault settings, seed 4 as in the bag
        SAMPLE_MISSIONS / "paper_case2_experiment.yaml",
        fault_profile("", WIFI, quantize=True),
        0.0,
        NOISY,
    ),
}
MISSION_KEYS = (
    "sigma_i",
    "sigma_ss",
    "tau",
    "reached",
    "total",
    "gamma_pos",
    "gamma_pose",
    "gamma_pos_max",
)


def _json(capsys: pytest.CaptureFixture[str], *args: object) -> dict:
    rc = main(["eval", *map(str, args), "--json"])
    out = capsys.readouterr()
    assert rc == 0, out.err
    return json.loads(out.out)


@pytest.fixture(scope="module")
def tb3_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, object, object]:
    """A TurtleBot3-style bag: odom, imu, cmd_vel as plain Twist, no status, no mission."""
    m = load_mission(MISSIONS / "paper_case2.yaml")
    tr = simulate(
        make_law("robust", ControlParams()),
        m.start,
        m.waypoints,
        tolerance=m.tolerance,
        goal_tolerance=m.goal_tolerance,
        control_dt=0.05,
        t_max=60,
    )
    path = tmp_path_factory.mktemp("tb3") / "tb3"
    write_run_bag(path, tr.t, tr.x, tr.y, tr.theta, v=tr.v, w=tr.w, stamped=False)
    return path, tr, m


@pytest.mark.parametrize("name", sorted(SAMPLE_RUNS))
def test_sample_bags_agree_with_the_closed_loop_of_their_mission(
    capsys: pytest.CaptureFixture[str], name: str
) -> None:
    mission_file, faults, goal, (pos_tol, pose_tol) = SAMPLE_RUNS[name]
    m = load_mission(mission_file)
    loop = run_mission(NODE_LAW, m, faults=faults, goal_tolerance=goal, seed=4)
    ref = MissionSummary.of(loop.true)
    assert ref.completed and ref.reached == ref.total == len(m.waypoints)
    d = _json(capsys, BAGS / name, "--use-imu-yaw")  # the controller's own heading source
    assert list(d) == list(JSON_KEYS)
    assert (d["reached"], d["total"]) == (len(m.waypoints), len(m.waypoints))
    for k, (got, want) in enumerate(zip(d["gamma_pos"], ref.gamma_pos, strict=True)):
        assert got == pytest.approx(want, abs=pos_tol), f"way-point {k}"
    for k, (got, want) in enumerate(zip(d["gamma_pose"], ref.gamma_pose, strict=True)):
        assert got == pytest.approx(want, abs=pose_tol), f"way-point {k}"
    assert d["max_wheel_speed"] == pytest.approx(ref.max_wheel_speed, abs=1e-9)
    assert d["max_wheel_speed"] == pytest.approx(V_MAX, abs=1e-9)
    assert ref.t_end - 0.1 <= d["duration"] <= ref.t_end + 1.5
    assert d["tau"] is not None and 0 < d["tau"] <= d["duration"]
    assert d["cmd_rate"] == pytest.approx(20.0, rel=0.1)  # the 20 Hz timer, on a loaded machine


def test_mcap_and_sqlite3_samples_agree(capsys: pytest.CaptureFixture[str]) -> None:
    a = _json(capsys, BAGS / "table2_case3")
    b = _json(capsys, BAGS / "table2_case3_sqlite3")
    assert a == b


def test_turtlebot3_bag_with_twist_and_a_mission_file(
    capsys: pytest.CaptureFixture[str], tb3_bag: tuple
) -> None:
    path, tr, m = tb3_bag
    d = _json(capsys, path, "--mission", MISSIONS / "paper_case2.yaml")
    g = tr.gamma()
    assert d["topics"]["cmd"] == "/cmd_vel" and d["topics"]["status"] is None
    assert (d["reached"], d["total"]) == (10, 10)
    assert d["gamma_pos"] == list(g.pos) and d["gamma_pos_max"] == g.pos_max
    assert d["duration"] == pytest.approx(tr.t[-1], abs=1e-5)


def test_without_mission_the_mission_keys_are_null(
    capsys: pytest.CaptureFixture[str], tb3_bag: tuple
) -> None:
    d = _json(capsys, tb3_bag[0])
    assert list(d) == list(JSON_KEYS)
    assert all(d[k] is None for k in MISSION_KEYS)
    assert d["max_wheel_speed"] == pytest.approx(0.2, abs=1e-9) and d["saturated_fraction"] > 0


def test_bag_carrying_its_mission_needs_no_file(capsys: pytest.CaptureFixture[str]) -> None:
    d = _json(capsys, BAGS / "paper_case2")
    assert d["topics"]["mission"] == "/controller/mission"
    with_file = _json(capsys, BAGS / "paper_case2", "--mission", MISSIONS / "paper_case2.yaml")
    assert d["total"] == len(load_mission(MISSIONS / "paper_case2.yaml").waypoints)
    assert d == with_file  # the recorded mission is the file's


def test_namespaced_topics_are_found_or_named(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], tb3_bag: tuple
) -> None:
    _, tr, m = tb3_bag
    path = write_run_bag(
        tmp_path / "ns",
        tr.t,
        tr.x,
        tr.y,
        tr.theta,
        v=tr.v,
        w=tr.w,
        odom_topic="/tb3_0/odom",
        imu_topic="/tb3_0/imu",
        cmd_topic="/tb3_0/cmd_vel",
    )
    auto = _json(capsys, path, "--mission", MISSIONS / "paper_case2.yaml")
    named = _json(
        capsys,
        path,
        "--mission",
        MISSIONS / "paper_case2.yaml",
        "--odom-topic",
        "tb3_0/odom",
        "--cmd-topic",
        "/tb3_0/cmd_vel",
        "--imu-topic",
        "/tb3_0/imu",
    )
    assert auto["topics"]["odom"] == named["topics"]["odom"] == "/tb3_0/odom"
    assert auto == named and auto["reached"] == 10


def test_reference_gives_drift_and_delay_of_a_known_shift(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, tb3_bag: tuple
) -> None:
    """Closed forms: the same run started ``lag`` seconds later (standing still at the start
    meanwhile) is ``lag`` behind its reference; the same path moved by ``offset`` drifts by
    at most ``offset``, and by all of it where the path runs across the offset."""
    _, tr, m = tb3_bag
    lag, offset, dt = 1.5, 0.05, 0.05
    n = int(round(lag / dt))
    t = np.concatenate([np.arange(n) * dt, tr.t + lag])
    late = write_run_bag(
        tmp_path / "late",
        t,
        np.r_[np.full(n, tr.x[0]), tr.x],
        np.r_[np.full(n, tr.y[0]), tr.y],
        np.r_[np.full(n, tr.theta[0]), tr.theta],
        v=np.r_[np.zeros(n), tr.v],
        w=np.r_[np.zeros(n), tr.w],
        stamped=False,
    )
    d = _json(capsys, late, "--reference", tb3_bag[0], "--mission", MISSIONS / "paper_case2.yaml")
    assert list(d) == list(JSON_KEYS + REFERENCE_KEYS)
    assert d["delay"] == pytest.approx(lag, abs=1e-6) and d["drift_max"] == pytest.approx(
        0.0, abs=1e-9
    )
    moved = write_run_bag(
        tmp_path / "moved", tr.t, tr.x, tr.y + offset, tr.theta, v=tr.v, w=tr.w, stamped=False
    )
    d = _json(capsys, moved, "--reference", tb3_bag[0], "--mission", MISSIONS / "paper_case2.yaml")
    assert 0.9 * offset <= d["drift_max"] <= offset + 1e-9
    same = _json(
        capsys, tb3_bag[0], "--reference", tb3_bag[0], "--mission", MISSIONS / "paper_case2.yaml"
    )
    assert same["drift_max"] == 0.0 and same["delay"] == 0.0


def test_reference_topics_need_not_match(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, tb3_bag: tuple
) -> None:
    """A namespaced robot bag against a simulation with the default names."""
    _, tr, m = tb3_bag
    robot = write_run_bag(
        tmp_path / "robot",
        tr.t,
        tr.x,
        tr.y,
        tr.theta,
        v=tr.v,
        w=tr.w,
        odom_topic="/tb3_0/odom",
        imu_topic=None,
        cmd_topic="/tb3_0/cmd_vel",
    )
    d = _json(
        capsys,
        robot,
        "--odom-topic",
        "/tb3_0/odom",
        "--reference",
        tb3_bag[0],
        "--mission",
        MISSIONS / "paper_case2.yaml",
    )
    assert d["drift_max"] == 0.0 and d["delay"] == pytest.approx(0.0, abs=1e-5)


def test_exports_and_figures(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, tb3_bag: tuple
) -> None:
    """The TUM export is the odometry of the run window: the simulated poses, exactly."""
    path, tr, m = tb3_bag
    tum, csv, plots = tmp_path / "run.tum", tmp_path / "run.csv", tmp_path / "fig"
    rc = main(
        [
            "eval",
            str(path),
            "--mission",
            str(MISSIONS / "paper_case2.yaml"),
            "--export-tum",
            str(tum),
            "--export-csv",
            str(csv),
            "--plot-dir",
            str(plots),
        ]
    )
    out = capsys.readouterr().out
    assert rc == 0 and "Sigma_i" in out and "wrote" in out
    rows = read_tum(tum)
    assert rows.shape == (len(tr.t), 8)
    assert (
        np.allclose(rows[:, 0] - rows[0, 0], tr.t, atol=1e-5) and rows[0, 0] > 1e9
    )  # absolute seconds
    assert np.allclose(rows[:, 1], tr.x, atol=1e-9) and np.allclose(rows[:, 2], tr.y, atol=1e-9)
    assert np.allclose(rows[:, 3], 0.0)
    yaw = 2.0 * np.arctan2(rows[:, 6], rows[:, 7])  # qz, qw of a planar pose
    assert np.allclose(np.angle(np.exp(1j * (yaw - tr.theta))), 0.0, atol=1e-7)
    assert np.allclose(np.linalg.norm(rows[:, 4:8], axis=1), 1.0)
    lines = csv.read_text().splitlines()
    header = lines[0].split(",")
    assert header[:5] == ["t", "stamp", "x", "y", "theta"] and "sigma" in header
    assert len(lines) - 1 == len(tr.t)
    first = dict(zip(header, lines[1].split(",")))
    assert float(first["x"]) == pytest.approx(tr.x[0], abs=1e-9)
    pngs = list(plots.glob("bag_*.png"))
    assert len(pngs) == 1 and pngs[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not any(p.name.startswith(".") for p in plots.iterdir())  # no temporary left


@pytest.mark.parametrize("name", ["paper_case1", "paper_case2_sim"])
def test_header_clock_gives_the_same_run(name: str, capsys: pytest.CaptureFixture[str]) -> None:
    """A recorded run and a simulated one (``ssmr bag simulate``: its status times are on its
    stamps' clock, as a node's are)."""
    a = _json(capsys, BAGS / name)
    b = _json(capsys, BAGS / name, "--time", "header")
    assert (a["reached"], a["total"]) == (b["reached"], b["total"])
    assert np.allclose(a["gamma_pos"], b["gamma_pos"], atol=1e-3)
    assert a["tau"] == pytest.approx(b["tau"], abs=0.1)


def test_bag_info(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bag", "info", str(BAGS / "paper_case2"), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    names = {t["name"]: t for t in info["topics"]}
    assert info["storage"] == "mcap" and names["/odom"]["type"] == "nav_msgs/msg/Odometry"
    assert names["/controller/mission"]["count"] >= 1


def test_a_named_ground_truth_is_evaluated_as_the_path_and_never_chosen_unnamed(
    capsys: pytest.CaptureFixture[str],
) -> None:
    seen = _json(capsys, BAGS / "paper_case2_noisy")
    true = _json(capsys, BAGS / "paper_case2_noisy", "--odom-topic", "/ground_truth/pose")
    assert seen["topics"]["odom"] == "/odom" and true["topics"]["odom"] == "/ground_truth/pose"
    assert (true["reached"], true["total"]) == (seen["reached"], seen["total"]) == (10, 10)
    # the same run, without the sensor faults: close to what the controller saw, not equal
    for a, b in zip(true["gamma_pos"][1:], seen["gamma_pos"][1:], strict=True):
        assert a == pytest.approx(b, abs=0.01)
    assert true["gamma_pos"] != seen["gamma_pos"]
    assert main(["eval", str(BAGS / "paper_case2_noisy"), "--odom-topic", "/controller/status"]) == 2
    err = capsys.readouterr().err
    assert "expected nav_msgs/msg/Odometry or geometry_msgs/msg/PoseStamped" in err
