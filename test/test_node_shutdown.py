"""SIGINT and SIGTERM on a running controller: the last cmd_vel a subscriber sees is zero."""

from __future__ import annotations

import signal
import time

import pytest

from rosutil import (
    CmdWatch,
    Harness,
    OdomSource,
    StatusWatch,
    start_node,
    stop_node,
    write_mission,
)

pytestmark = pytest.mark.dds


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("stamped", [True, False], ids=["TwistStamped", "Twist"])
def test_signal_leaves_a_zero_command_last(tmp_path, sig, stamped):
    mission = write_mission(tmp_path / "far.yaml", [(3.0, 0.0, 0.0)])
    proc = start_node("controller", [f"mission_file:={mission}", f"use_stamped_cmd_vel:={str(stamped).lower()}"],
                      tmp_path / "controller.log")
    h = Harness("test_shutdown")
    try:
        cmd = CmdWatch(h, stamped=stamped)
        st = StatusWatch(h)
        OdomSource(h, (0.0, 0.0, 0.0))
        ok = h.spin_until(lambda: st.last.get("state") == "running" and any(abs(v) > 0.01 for _, v, _ in cmd.samples),
                          20.0)
        assert ok, (tmp_path / "controller.log").read_text()
        t_sig = time.monotonic()
        proc.send_signal(sig)
        assert h.spin_until(lambda: proc.poll() is not None, 10.0), "controller did not exit"
        h.spin_for(0.3)
        assert proc.returncode == 0, (tmp_path / "controller.log").read_text()
        assert cmd.samples[-1][1:] == (0.0, 0.0)
        assert any(t >= t_sig for t, _, _ in cmd.samples), "no command after the signal"
    finally:
        h.close()
        if proc.poll() is None:
            stop_node(proc, signal.SIGKILL)
