"""``ssmr sim``: run in-process through ``ssmr_control.cli.main.main`` and read its JSON."""

from __future__ import annotations

import json
import math

from conftest import MISSIONS
import pytest

from ssmr_control.cli.main import main

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
POSTURE_KEYS = {"law", "start", "goal", "sigma_i", "sigma_ss", "tau", "t_end", "converged", "final",
                "max_wheel_speed", "path_length"}
MISSION_KEYS = {"law", "mission", "reached", "total", "completed", "gamma_pos", "gamma_pose",
                "gamma_pos_max", "t_end", "path_length", "max_wheel_speed"}
REGION_KEYS = {"law", "grid", "thetas", "extent", "goal", "n", "dt", "control_dt", "t_max", "tol",
               "x_icr", "converged_fraction", "reached_3pct_fraction", "heading_flipped_fraction",
               "tau", "t_end", "half_plane", "per_heading"}
TABLE2 = [("3", "2", "1"), ("-2.5", "1.5", "-1"), ("1", "0", "1.5707963267948966"), ("2", "1", "0"),
          ("-1", "-2", "3.141592653589793")]


def run_json(capsys, *argv):
    rc = main(["sim", *argv, "--json"])
    out = capsys.readouterr().out
    assert rc == 0, out
    lines = [ln for ln in out.splitlines() if ln.strip()]
    assert len(lines) == 1, "--json prints exactly one JSON object"
    return json.loads(lines[0])


def run_error(capsys, *argv):
    rc = main(["sim", *argv])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("ssmr: error: ") and "Traceback" not in err
    return err


@pytest.mark.parametrize("case", range(5))
def test_robust_converges_on_table2(capsys, case):
    r = run_json(capsys, "posture", "--start", *TABLE2[case], "--law", "robust")
    assert set(r) == POSTURE_KEYS
    assert r["converged"] is True and r["sigma_ss"] < 1e-3
    assert r["tau"] is not None and 0 < r["tau"] < r["t_end"] <= 60.0
    assert r["max_wheel_speed"] <= 0.2 + 1e-12


def test_paper_law_fails_on_case2_heading_near_pi(capsys):
    r = run_json(capsys, "posture", "--start", *TABLE2[1], "--law", "paper", "--t-max", "40")
    assert r["converged"] is False and r["t_end"] == pytest.approx(40.0)
    assert r["tau"] is None  # Sigma never fell to 3 % of Sigma_i
    assert abs(abs(r["final"]["theta"]) - math.pi) < 0.05
    assert math.hypot(r["final"]["x"], r["final"]["y"]) < 1e-6  # the position did converge
    assert r["sigma_i"] == pytest.approx(3.0822, abs=1e-4)


def test_start_at_goal_stops_at_once_with_tau_zero(capsys):
    r = run_json(capsys, "posture", "--start", "1", "1", "0.5", "--goal", "1", "1", "0.5")
    assert r["converged"] and r["t_end"] == 0.0 and r["tau"] == 0.0 and r["path_length"] == 0.0


def test_params_and_integrator_change_the_run(capsys):
    base = run_json(capsys, "posture", "--start", "2", "1", "0", "--dt", "1e-2")
    slow = run_json(capsys, "posture", "--start", "2", "1", "0", "--dt", "1e-2", "--v-max", "0.1",
                    "--integrator", "euler")
    assert slow["converged"] and slow["t_end"] > 1.5 * base["t_end"]
    assert slow["max_wheel_speed"] <= 0.1 + 1e-12


def test_posture_plot_is_a_png(tmp_path, capsys):
    out = tmp_path / "figs" / "p.png"
    assert main(["sim", "posture", "--start", "1", "0.5", "0", "--dt", "1e-2", "--plot", str(out)]) == 0
    assert "figure:" in capsys.readouterr().out
    assert out.read_bytes()[:8] == PNG_MAGIC


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["posture", "--start", "1", "nan", "0"], "--start Y"),
        (["posture", "--start", "1", "2", "0", "--dt", "inf"], "--dt"),
        (["posture", "--start", "1", "2", "0", "--dt", "-1e-3"], "--dt"),
        (["posture", "--start", "1", "2", "0", "--t-max", "abc"], "--t-max"),
        (["posture", "--start", "1", "2", "0", "--tol", "0"], "--tol"),
        (["posture", "--start", "1", "2", "0", "--k1", "nan"], "--k1"),
        (["posture", "--start", "1", "2", "0", "--v-max", "0"], "v_max"),
        (["posture", "--start", "1", "2", "0", "--t-max", "1e9"], "too many"),
        (["posture", "--start", "1", "2", "0", "--plot", "x.pdf"], ".png"),
        (["region", "--grid", "4.5"], "--grid"),
        (["region", "--thetas", "0"], "--thetas"),
        (["region", "--extent", "-1"], "--extent"),
        (["compare"], "either"),
        (["compare", "--table2", "--laws", "paper,foo"], "foo"),
    ],
)
def test_bad_arguments_are_clean_errors(capsys, argv, needle):
    assert needle in run_error(capsys, *argv)


def test_mission_robust_completes_paper_case2(capsys):
    r = run_json(capsys, "mission", str(MISSIONS / "paper_case2.yaml"), "--law", "robust")
    assert set(r) == MISSION_KEYS
    assert r["mission"] == "paper_case2" and r["completed"] and r["reached"] == r["total"] == 10
    assert len(r["gamma_pos"]) == len(r["gamma_pose"]) == 10
    # the CLI reports the core's run of that mission (eq. 2 + Algorithm 1 at dt = 1 ms)
    from ssmr_control.core import MissionSummary, make_law, simulate
    from ssmr_control.io.mission import load_mission

    m = load_mission(MISSIONS / "paper_case2.yaml")
    tr = simulate(make_law("robust"), m.start_pose(), m.waypoints, tolerance=m.tolerance,
                  goal_tolerance=m.goal_tolerance, t_max=300.0)
    s = MissionSummary.of(tr)
    assert (r["gamma_pos"], r["gamma_pose"]) == (list(s.gamma_pos), list(s.gamma_pose))
    assert (r["t_end"], r["path_length"]) == (pytest.approx(s.t_end), pytest.approx(s.path_length))


def test_mission_paper_law_stalls(capsys):
    r = run_json(capsys, "mission", str(MISSIONS / "paper_case2.yaml"), "--law", "paper", "--t-max", "30",
                 "--dt", "1e-2")
    assert not r["completed"] and r["reached"] < r["total"] and r["t_end"] == pytest.approx(30.0)


def test_mission_without_start_begins_at_the_origin(tmp_path, capsys):
    f = tmp_path / "m.yaml"
    f.write_text("name: two\ntolerance: 0.1\nwaypoints:\n  - {x: 1.0, y: 1.0, theta: 0.3}\n"
                 "  - {x: 1.5, y: 1.2, theta: 0.0}\n")
    r = run_json(capsys, "mission", str(f), "--dt", "1e-2")
    origin = run_json(capsys, "mission", str(f), "--dt", "1e-2", "--start", "0", "0", "0")
    assert r["completed"] and r == origin
    at_wp1 = run_json(capsys, "mission", str(f), "--dt", "1e-2", "--start", "1", "1", "0.3")
    assert at_wp1["gamma_pos"][0] == 0.0 and r["path_length"] > at_wp1["path_length"] + 1.0


def test_bag_simulate_of_a_mission_without_start_begins_at_the_origin_too(tmp_path, capsys):
    from ssmr_control.io.bag_run import load_run

    f = tmp_path / "m.yaml"
    f.write_text("name: one\ntolerance: 0.1\nwaypoints:\n  - {x: 0.5, y: 0.2, theta: 0.3}\n")
    assert main(["bag", "simulate", str(f), str(tmp_path / "bag")]) == 0
    capsys.readouterr()
    run = load_run(tmp_path / "bag").run
    assert (run.x[0], run.y[0], run.theta[0]) == (0.0, 0.0, 0.0)
    assert math.hypot(run.x[-1] - 0.5, run.y[-1] - 0.2) < 0.01


def test_malformed_mission_names_the_field(tmp_path, capsys):
    f = tmp_path / "bad.yaml"
    f.write_text("name: bad\nwaypoints:\n  - {x: 1.0, y: 0.0, theta: 0.0}\n  - {x: 2.0, theta: 0.0}\n")
    err = run_error(capsys, "mission", str(f))
    assert "bad.yaml" in err and "waypoint 1" in err and "'y'" in err
    err = run_error(capsys, "compare", str(tmp_path / "missing.yaml"))
    assert "missing.yaml" in err


def test_mission_plot_is_a_png(tmp_path, capsys):
    out = tmp_path / "m.png"
    assert main(["sim", "mission", str(MISSIONS / "paper_case2.yaml"), "--dt", "1e-2", "--plot", str(out)]) == 0
    assert out.read_bytes()[:8] == PNG_MAGIC


def test_region_robust_everywhere_paper_not(tmp_path, capsys):
    args = ["region", "--grid", "5", "--thetas", "2", "--extent", "2", "--t-max", "40", "--dt", "2e-2",
            "--no-progress", "--workers", "1"]
    out = tmp_path / "r.png"
    rob = run_json(capsys, *args, "--law", "robust", "--plot", str(out))
    assert out.read_bytes()[:8] == PNG_MAGIC
    assert set(rob) == REGION_KEYS and set(rob["half_plane"]) == {"x_pos", "x_neg"}
    assert set(rob["tau"]) == {"min", "median", "mean", "p95", "max"}
    assert rob["n"] == 50 and rob["grid"] == 5 and len(rob["thetas"]) == 2
    assert rob["converged_fraction"] == 1.0 and rob["tau"]["max"] <= 40.0
    assert [h["theta"] for h in rob["per_heading"]] == pytest.approx([0.0, math.pi])
    pap = run_json(capsys, *args, "--law", "paper")
    assert pap["converged_fraction"] < 0.5
    assert pap["heading_flipped_fraction"] > 0.2


def test_compare_table2_and_mission(tmp_path, capsys):
    r = run_json(capsys, "compare", "--table2", "--laws", "paper,robust", "--dt", "1e-2")
    laws = r["table2"]["laws"]
    assert set(laws) == {"paper", "robust"}
    assert all(c["converged"] for c in laws["robust"])
    assert [c["converged"] for c in laws["paper"]][1] is False
    out = tmp_path / "c.png"
    m = run_json(capsys, "compare", str(MISSIONS / "paper_case2.yaml"), "--laws", "robust,astolfi", "--dt",
                 "1e-2", "--plot", str(out))
    assert set(m["laws"]) == {"robust", "astolfi"} and set(m["laws"]["robust"]) == MISSION_KEYS
    assert out.read_bytes()[:8] == PNG_MAGIC
