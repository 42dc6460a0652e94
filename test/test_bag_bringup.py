"""``ssmr bringup --record``, then ``ssmr eval``: the same metrics as the live run; then
``ssmr replay``: the same commands.

One short posture mission (Table 2 case 3, about 10 s) over real DDS. Tolerances as in
test_eval_cli: reached/total equal, gamma_pos within 1 mm (the way-point is not the start
pose), max_wheel_speed within 1e-9 m/s; the replay within 1e-6.
"""

from __future__ import annotations

import json
from pathlib import Path
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.dds, pytest.mark.slow]     # two bring-ups of the nodes over DDS

REPO = Path(__file__).resolve().parents[1]
SSMR = [sys.executable, "-c", "import sys; from ssmr_control.cli.main import main; sys.exit(main())"]


def _run(*args: str, timeout: float = 240) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*SSMR, *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("twist", [False, True], ids=["TwistStamped", "Twist"])
def test_record_then_eval_gives_the_live_metrics(tmp_path: Path, twist: bool) -> None:
    bag = tmp_path / "run"
    mission = REPO / "config" / "missions" / "table2_case3.yaml"
    live = _run("bringup", "--mission", str(mission), "--record", str(bag), "--json", "--timeout", "120",
                *(["--twist"] if twist else []))
    assert live.returncode == 0, live.stderr[-3000:]
    want = json.loads(live.stdout.strip().splitlines()[-1])
    assert want["completed"]

    ev = _run("eval", str(bag), "--json", "--use-imu-yaw")
    assert ev.returncode == 0, ev.stderr
    got = json.loads(ev.stdout)
    assert (got["reached"], got["total"]) == (want["reached"], want["total"]) == (1, 1)
    assert got["gamma_pos"][0] == pytest.approx(want["gamma_pos"][0], abs=1e-3)
    assert got["max_wheel_speed"] == pytest.approx(want["max_wheel_speed"], abs=1e-9)
    assert got["sigma_i"] == pytest.approx(1.8621, abs=1e-3)          # Table 2, case 3
    assert got["sigma_ss"] < 2e-3 and got["tau"] is not None
    assert got["topics"]["mission"] == "/controller/mission" and got["topics"]["status"] == "/controller/status"

    # the fake robot's ground truth is recorded too; without faults it is the odometry's pose
    truth = _run("eval", str(bag), "--json", "--odom-topic", "/ground_truth/pose")
    assert truth.returncode == 0, truth.stderr
    t = json.loads(truth.stdout)
    assert t["topics"]["odom"] == "/ground_truth/pose" and (t["reached"], t["total"]) == (1, 1)
    from ssmr_control.io.bag import Bag

    with Bag(bag) as b:
        raw = b.read_raw(["/odom", "/ground_truth/pose"])
        od, gt = (b.decode(n, *raw[n]) for n in ("/odom", "/ground_truth/pose"))
    assert len(gt) > 100
    at = {int(s): k for k, s in enumerate(gt.stamp_ns)}
    pairs = [(k, at[int(s)]) for k, s in enumerate(od.stamp_ns) if int(s) in at]
    assert len(pairs) > 0.9 * len(od)
    for a, g in pairs:
        assert (od.x[a], od.y[a], od.yaw[a]) == pytest.approx((gt.x[g], gt.y[g], gt.yaw[g]),
                                                              abs=1e-12)

    rep = _run("replay", str(bag), "--json")
    assert rep.returncode == 0, rep.stdout + rep.stderr
    r = json.loads(rep.stdout)
    assert r["passed"] and r["max_diff"] <= 1e-6 and r["compared"] > 100
