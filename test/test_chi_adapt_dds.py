"""χ on the move over real DDS: paper_case2 in lock-step on the MuJoCo robot, with a patch of
lower longitudinal friction over its second half and ``chi_adapt:=true`` (``ssmr bringup
--record``; about 37 s simulated).

The mission completes at its goal tolerance; the last ``chi_estimate`` of ``~/status`` is
within 5 % of the patch's steady-turn χ (the plant turning on that surface alone); and the
yaw-rate tracking error on the patch (ground truth against what the law asked for) is at most
half that of the default χ = 1, run through the nodes' own loop without DDS
(``control/closedloop.py``, the same controller code).
"""

from __future__ import annotations

import json
from pathlib import Path
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.dds, pytest.mark.slow]

REPO = Path(__file__).resolve().parents[1]
SSMR = [sys.executable, "-c", "import sys; from ssmr_control.cli.main import main; sys.exit(main())"]
MISSION = REPO / "config" / "missions" / "paper_case2.yaml"


def test_paper_case2_across_a_low_traction_patch_with_chi_adapt(tmp_path: Path) -> None:
    pytest.importorskip("mujoco")
    from ssmr_control.io.mission import load_mission
    from ssmr_lab.bench.chi_adapt import DEFAULT_PATCH, bag_yaw_tracking, run_case, surface_chi

    patch = tmp_path / "patch.yaml"
    patch.write_text(DEFAULT_PATCH)
    bag = tmp_path / "run"
    p = subprocess.run(
        [*SSMR, "bringup", "--mission", str(MISSION), "--lockstep", "--plant", "mujoco",
         "--robot-param", f"mujoco.friction_file:={patch}", "--controller-param",
         "chi_adapt:=true", "--record", str(bag), "--json", "--timeout", "600"],
        capture_output=True, text=True, timeout=700)
    assert p.returncode == 0, p.stderr[-3000:]
    run = json.loads(p.stdout.strip().splitlines()[-1])
    assert run["completed"] and run["reached"] == run["total"] == 10

    patch_chi = surface_chi(0.3, 1.0)
    floor_chi = surface_chi(0.4, 1.0)
    assert patch_chi > 1.25 * floor_chi          # the patch is a change worth adapting to
    live = bag_yaw_tracking(bag, str(patch))
    assert live.chi_estimates[-1] == pytest.approx(patch_chi, rel=0.05)
    assert live.chi_estimates[0] == pytest.approx(1.0)          # it started from chi

    fixed = run_case("chi = 1", {}, load_mission(MISSION), str(patch), patch_chi=patch_chi)
    assert fixed.completed and fixed.chi_end == 1.0
    assert live.yaw_error_patch <= 0.5 * fixed.yaw_error_patch, (live, fixed.row())
