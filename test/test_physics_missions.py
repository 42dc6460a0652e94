"""The real-robot workflow on the MuJoCo robot, end to end over DDS in lock-step.

``ssmr calibrate`` drives the physics robot, ``ssmr identify`` estimates chi (and its
``chi_curve``) from the bag, and the three paper missions then complete with the identified
parameters (paper_case2 with the curve) at each file's goal tolerance (in the odometry frame: the follower succeeds only when Sigma is below it),
through the OpenCR bridge's truncation. Nothing here is given the plant's chi.
"""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys

import numpy as np
import pytest

from ssmr_control.cli.main import main
from ssmr_lab.paper.robot import hunting

from rosutil import MISSIONS, REPO

SSMR = "import sys; from ssmr_control.cli.main import main; sys.exit(main())"


def ssmr(*args: str, timeout: float = 240.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", SSMR, *args], capture_output=True, text=True,
                          timeout=timeout, cwd=REPO)


def ssmr_side_by_side(runs: list[list[str]], timeout: float = 240.0
                      ) -> list[subprocess.CompletedProcess]:
    """Several ``ssmr`` commands at once (each in its own namespace): their start-ups, which
    mostly wait for discovery, overlap instead of adding up.
    """
    procs = [subprocess.Popen([sys.executable, "-c", SSMR, *args], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, cwd=REPO) for args in runs]
    done = []
    try:
        for args, proc in zip(runs, procs):
            out, err = proc.communicate(timeout=timeout)
            done.append(subprocess.CompletedProcess(args, proc.returncode, out, err))
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    return done


def test_hunting_counts_sign_changes_only_near_the_goal():
    x = np.linspace(1.0, 0.0, 1000)                # arrives at the goal (0, 0)
    w = np.where(np.arange(x.size) % 100 < 50, 0.2, -0.2)   # a square wave, period 100 samples
    near = x <= 0.1                                 # samples 900-999: +0.2, then -0.2
    assert np.flatnonzero(near)[0] == 900 and np.count_nonzero(near) == 100
    assert hunting(x, np.zeros_like(x), w, (0.0, 0.0)) == 1   # the far changes do not count
    assert hunting(x, np.zeros_like(x), w, (0.0, 0.0), radius=2.0) == 19
    assert hunting(x, np.zeros_like(x), np.full_like(w, 0.3), (0.0, 0.0)) == 0
    w0 = w.copy()
    w0[::2] = 0.0                                   # zeros between samples are no sign
    assert hunting(x, np.zeros_like(x), w0, (0.0, 0.0), radius=2.0) == 19


@pytest.mark.dds
@pytest.mark.slow
def test_calibrated_paper_missions_complete_on_the_physics_robot(tmp_path):
    bag = tmp_path / "calib"
    p = ssmr("calibrate", "--spawn-fake-robot", "--plant", "mujoco", "--lockstep",
             "--out", str(bag), "--json")
    assert p.returncode == 0, p.stderr
    out, err = io.StringIO(), io.StringIO()          # no DDS: in this process
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["identify", str(bag), "--json"])
    assert rc == 0, err.getvalue()
    ident = json.loads(out.getvalue())
    chi, curve = ident["chi"], ident["chi_curve"]
    assert 1.2 < chi < 2.6        # a skid-steer robot needs more than the geometric track
    assert len(curve) >= 4
    rates = "[" + ", ".join(repr(p["yaw_rate"]) for p in curve) + "]"
    chis = "[" + ", ".join(repr(p["chi"]) for p in curve) + "]"
    # the three missions side by side, one robot (and one lock-step clock) per namespace;
    # paper_case2 with the identified chi_curve in place of the single chi
    cases = (1, 2, 3)
    runs = ssmr_side_by_side([
        ["bringup", "--mission", str(MISSIONS / f"paper_case{case}.yaml"), "--plant", "mujoco",
         "--lockstep", "--quantize", "--timeout", "150", "--json", "--namespace", f"/pm{case}",
         "--controller-param", f"chi:={chi}", "--controller-param", "x_icr:=0.0"]
        + (["--controller-param", f"chi_curve_yaw_rate:={rates}",
            "--controller-param", f"chi_curve_chi:={chis}"] if case == 2 else [])
        for case in cases])
    for case, p in zip(cases, runs):
        assert p.returncode == 0, (case, p.stderr[-2000:])
        m = json.loads(p.stdout)
        assert m["completed"] and m["reached"] == m["total"], (case, m)
        assert m["max_wheel_speed"] <= 0.2 + 1e-9   # the rhombus at chi*c bounds |v| + c |chi w|
