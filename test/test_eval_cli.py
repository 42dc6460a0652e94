"""``ssmr eval`` on bags: JSON keys, the live metrics of the sample runs, TurtleBot3-style bags,
references, exports and figures.

Tolerances against the live run (``ssmr bringup --json`` printed when the sample was
recorded, kept as ``bags/NAME.live.json``):

- ``reached`` and ``total``: equal;
- ``max_wheel_speed``: within 1e-9 m/s (the same commands);
- ``gamma_pos`` per way-point: within 1 mm. The bringup monitor and the bag see the same
  odometry, but the bag evaluation also keeps the samples of the 0.5 s settle after the end
  (evaluation.SETTLE), where the robot may come to rest nearer;
- except a way-point at the start pose (paper cases 2 and 3 begin on way-point 1): the
  monitor keeps odometry from the first sample *after* the start, the bag evaluation also
  keeps the pose at the start (gamma 0 there). They differ by at most the travel of one
  odometry period, v_max / 20 Hz = 1 cm.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from ssmr_control.cli.main import main
from ssmr_control.core.laws import make_law
from ssmr_control.core.params import ControlParams
from ssmr_control.core.sim import simulate
from ssmr_control.evaluation.run import JSON_KEYS, REFERENCE_KEYS
from ssmr_control.io.bag_write import write_run_bag
from ssmr_control.io.export import read_tum
from ssmr_control.io.mission import load_mission

REPO = Path(__file__).resolve().parents[1]
BAGS = REPO / "bags"
MISSIONS = REPO / "config" / "missions"
LIVE = sorted(p.name.removesuffix(".live.json") for p in BAGS.glob("*.live.json"))
MISSION_KEYS = ("sigma_i", "sigma_ss", "tau", "reached", "total", "gamma_pos", "gamma_pose", "gamma_pos_max")


def _json(capsys: pytest.CaptureFixture[str], *args: object) -> dict:
    rc = main(["eval", *map(str, args), "--json"])
    out = capsys.readouterr()
    assert rc == 0, out.err
    return json.loads(out.out)


@pytest.fixture(scope="module")
def tb3_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, object, object]:
    """A TurtleBot3-style bag: odom, imu, cmd_vel as plain Twist, no status, no mission."""
    m = load_mission(MISSIONS / "paper_case2.yaml")
    tr = simulate(make_law("robust", ControlParams()), m.start, m.waypoints, tolerance=m.tolerance,
                  goal_tolerance=m.goal_tolerance, control_dt=0.05, t_max=60)
    path = tmp_path_factory.mktemp("tb3") / "tb3"
    write_run_bag(path, tr.t, tr.x, tr.y, tr.theta, v=tr.v, w=tr.w, stamped=False)
    return path, tr, m


@pytest.mark.parametrize("name", LIVE)
def test_sample_bags_give_the_live_metrics(capsys: pytest.CaptureFixture[str], name: str) -> None:
    live = json.loads((BAGS / f"{name}.live.json").read_text())
    d = _json(capsys, BAGS / name, "--use-imu-yaw")     # the controller's own heading source
    assert list(d) == list(JSON_KEYS)
    assert (d["reached"], d["total"]) == (live["reached"], live["total"])
    if "gamma_pos" in live:
        m = load_mission(MISSIONS / f"{live['mission']}.yaml")
        at_start = [math.dist(w[:2], m.start[:2]) < 1e-9 for w in m.waypoints]
        for got, want, start in zip(d["gamma_pos"], live["gamma_pos"], at_start):
            assert got == pytest.approx(want, abs=0.01 if start else 1e-3)
        assert d["max_wheel_speed"] == pytest.approx(live["max_wheel_speed"], abs=1e-9)
    assert d["tau"] is not None and 0 < d["tau"] <= d["duration"]
    assert d["cmd_rate"] == pytest.approx(20.0, rel=0.1)      # the 20 Hz timer, on a loaded machine


def test_mcap_and_sqlite3_samples_agree(capsys: pytest.CaptureFixture[str]) -> None:
    a = _json(capsys, BAGS / "table2_case3")
    b = _json(capsys, BAGS / "table2_case3_sqlite3")
    assert a == b


def test_turtlebot3_bag_with_twist_and_a_mission_file(capsys: pytest.CaptureFixture[str], tb3_bag: tuple) -> None:
    path, tr, m = tb3_bag
    d = _json(capsys, path, "--mission", MISSIONS / "paper_case2.yaml")
    g = tr.gamma()
    assert d["topics"]["cmd"] == "/cmd_vel" and d["topics"]["status"] is None
    assert (d["reached"], d["total"]) == (10, 10)
    assert d["gamma_pos"] == list(g.pos) and d["gamma_pos_max"] == g.pos_max
    assert d["duration"] == pytest.approx(tr.t[-1], abs=1e-5)


def test_without_mission_the_mission_keys_are_null(capsys: pytest.CaptureFixture[str], tb3_bag: tuple) -> None:
    d = _json(capsys, tb3_bag[0])
    assert list(d) == list(JSON_KEYS)
    assert all(d[k] is None for k in MISSION_KEYS)
    assert d["max_wheel_speed"] == pytest.approx(0.2, abs=1e-9) and d["saturated_fraction"] > 0


def test_bag_carrying_its_mission_needs_no_file(capsys: pytest.CaptureFixture[str]) -> None:
    d = _json(capsys, BAGS / "paper_case2")
    assert d["total"] == 10 and d["topics"]["mission"] == "/controller/mission"


def test_namespaced_topics_are_found_or_named(tmp_path: Path, capsys: pytest.CaptureFixture[str], tb3_bag: tuple) -> None:
    _, tr, m = tb3_bag
    path = write_run_bag(tmp_path / "ns", tr.t, tr.x, tr.y, tr.theta, v=tr.v, w=tr.w,
                         odom_topic="/tb3_0/odom", imu_topic="/tb3_0/imu", cmd_topic="/tb3_0/cmd_vel")
    auto = _json(capsys, path, "--mission", MISSIONS / "paper_case2.yaml")
    named = _json(capsys, path, "--mission", MISSIONS / "paper_case2.yaml", "--odom-topic", "tb3_0/odom",
                  "--cmd-topic", "/tb3_0/cmd_vel", "--imu-topic", "/tb3_0/imu")
    assert auto["topics"]["odom"] == named["topics"]["odom"] == "/tb3_0/odom"
    assert auto == named and auto["reached"] == 10


def test_reference_gives_drift_and_delay(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    sim = tmp_path / "sim"
    assert main(["bag", "simulate", str(MISSIONS / "paper_case2.yaml"), str(sim)]) == 0
    capsys.readouterr()
    d = _json(capsys, BAGS / "paper_case2_noisy", "--reference", sim, "--mission", MISSIONS / "paper_case2.yaml")
    assert list(d) == list(JSON_KEYS + REFERENCE_KEYS)
    assert 0.0 < d["drift_max"] < 0.1          # the same mission, noisier: centimetres apart
    assert d["delay"] is not None and math.isfinite(d["delay"])
    same = _json(capsys, sim, "--reference", sim)
    assert same["drift_max"] == 0.0 and same["delay"] == 0.0


def test_reference_topics_need_not_match(capsys: pytest.CaptureFixture[str], tmp_path: Path, tb3_bag: tuple) -> None:
    """A namespaced robot bag against a simulation with the default names."""
    _, tr, m = tb3_bag
    robot = write_run_bag(tmp_path / "robot", tr.t, tr.x, tr.y, tr.theta, v=tr.v, w=tr.w,
                          odom_topic="/tb3_0/odom", imu_topic=None, cmd_topic="/tb3_0/cmd_vel")
    d = _json(capsys, robot, "--odom-topic", "/tb3_0/odom", "--reference", tb3_bag[0],
              "--mission", MISSIONS / "paper_case2.yaml")
    assert d["drift_max"] == 0.0 and d["delay"] == pytest.approx(0.0, abs=1e-5)


def test_exports_and_figures(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    tum, csv, plots = tmp_path / "run.tum", tmp_path / "run.csv", tmp_path / "fig"
    rc = main(["eval", str(BAGS / "paper_case2"), "--export-tum", str(tum), "--export-csv", str(csv),
               "--plot-dir", str(plots)])
    out = capsys.readouterr().out
    assert rc == 0 and "Sigma_i" in out and "wrote" in out
    rows = read_tum(tum)
    assert rows.shape[1] == 8 and rows.shape[0] > 100
    assert np.all(np.diff(rows[:, 0]) > 0) and rows[0, 0] > 1e9          # absolute seconds
    assert np.allclose(np.linalg.norm(rows[:, 4:8], axis=1), 1.0)
    header = csv.read_text().splitlines()[0].split(",")
    assert header[:5] == ["t", "stamp", "x", "y", "theta"] and "sigma" in header
    pngs = list(plots.glob("bag_*.png"))
    assert len(pngs) == 1 and pngs[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not any(p.name.startswith(".") for p in plots.iterdir())     # no temporary left


def test_header_clock_gives_the_same_run(capsys: pytest.CaptureFixture[str]) -> None:
    a = _json(capsys, BAGS / "paper_case1")
    b = _json(capsys, BAGS / "paper_case1", "--time", "header")
    assert (a["reached"], a["total"]) == (b["reached"], b["total"])
    assert np.allclose(a["gamma_pos"], b["gamma_pos"], atol=1e-3)
    assert a["tau"] == pytest.approx(b["tau"], abs=0.1)


def test_bag_info(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bag", "info", str(BAGS / "paper_case2"), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    names = {t["name"]: t for t in info["topics"]}
    assert info["storage"] == "mcap" and names["/odom"]["type"] == "nav_msgs/msg/Odometry"
    assert names["/controller/mission"]["count"] >= 1
