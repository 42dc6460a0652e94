"""Two robots on one DDS domain: ``/tb3_0`` and ``/tb3_1`` run different missions at once.

Each is a :class:`~ssmr_control.orchestration.bringup.Bringup` in a namespace (fake robot and
controller as children, its monitor in this process, as ``ssmr bringup --namespace NS``
runs), in real time and in lock-step (where the clock is ``NS/clock``, so each pair keeps its
own simulated time). No crosstalk: every topic is namespaced (nothing on ``/cmd_vel``,
``/odom`` or ``/clock``), each robot ends on its own mission's goal and far from the other's,
and each controller publishes its own status and the shared ``/diagnostics``.

Both pairs are up and idle before either mission starts (the controllers wait for
``~/start``), so the graph is checked in both modes, however late this observer discovers
them, and the missions run at the same time.
"""

from __future__ import annotations

import math

from nav_msgs.msg import Odometry
import pytest

from ssmr_control.core import ControlParams
from ssmr_control.evaluation.report import run_metrics
from ssmr_control.io.mission import load_mission
from ssmr_control.orchestration.bringup import Bringup, BringupOptions
from ssmr_control.ros.monitor import TERMINAL

from rosutil import RELIABLE, Harness, qos

pytestmark = [pytest.mark.dds, pytest.mark.slow]

MISSIONS = {
    "/tb3_0": {"start": (0.0, 0.0, 0.0), "waypoints": [(0.6, 0.3, 0.4), (1.0, 0.5, 0.0)]},
    "/tb3_1": {"start": (0.0, 0.0, 3.0), "waypoints": [(-0.6, 0.1, 3.0), (-0.9, -0.4, -2.5)]},
}


def _mission_file(path, ns: str):
    m = MISSIONS[ns]
    sx, sy, st = m["start"]
    lines = [f"name: fleet{ns.replace('/', '_')}", "tolerance: 0.1", "goal_tolerance: 0.001",
             f"start: {{x: {sx}, y: {sy}, theta: {st}}}", "waypoints:"]
    lines += [f"  - {{x: {x}, y: {y}, theta: {t}}}" for x, y, t in m["waypoints"]]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("lockstep", [False, True], ids=["real_time", "lockstep"])
def test_two_namespaced_robots_complete_their_own_missions_at_once(tmp_path, lockstep):
    h = Harness("test_fleet")
    last: dict[str, Odometry] = {}
    for ns in MISSIONS:
        h.node.create_subscription(Odometry, f"{ns}/odom", lambda m, ns=ns: last.__setitem__(ns, m), qos(RELIABLE))
    node = h.node
    runs: dict[str, Bringup] = {}
    results = {}
    try:
        for ns in MISSIONS:
            f = _mission_file(tmp_path / f"{ns.strip('/')}.yaml", ns)
            runs[ns] = Bringup(BringupOptions(
                mission_file=f, mission=load_mission(f), lockstep=lockstep, namespace=ns,
                timeout=90.0, log_dir=tmp_path / f"logs{ns.replace('/', '_')}"))
        for b in runs.values():
            b.wait_ready()

        def controller_topics(ns: str) -> dict[str, list[str]]:
            try:
                return dict(node.get_publisher_names_and_types_by_node("controller", ns))
            except Exception:   # NodeNameNonExistentError: its endpoints are known, the node not yet
                return {}

        def announced(ns: str) -> bool:
            """Its status and the one /diagnostics topic that both controllers publish (their
            status names carry the namespace: test_reliability_safety.py checks "ssmr_control:
            simclock/controller"). Endpoints are discovered one at a time: both must be seen."""
            topics = controller_topics(ns)
            return "/diagnostics" in topics and f"{ns}/controller/status" in topics

        def both_seen() -> bool:
            return (all(node.count_publishers(f"{ns}/cmd_vel") == 1 for ns in MISSIONS)
                    and len(last) == 2 and all(announced(ns) for ns in MISSIONS)
                    and all(node.count_publishers(f"{ns}/clock") == (1 if lockstep else 0)
                            for ns in MISSIONS))

        assert h.spin_until(both_seen, 60.0), "this observer never saw both robots"
        for topic in ("/cmd_vel", "/odom", "/imu", "/clock", "/controller/status"):
            assert node.count_publishers(topic) == 0, f"un-namespaced publisher on {topic}"
        for ns in MISSIONS:
            assert node.count_subscribers(f"{ns}/cmd_vel") >= 1
        for b in runs.values():
            b.start_mission()
        # Each monitor spins in turn, a few control periods at a time, until both have ended.
        for _ in range(int(120.0 / 0.1)):
            for b in runs.values():
                b.spin_until(lambda b=b: b.state() in TERMINAL, 0.05)
            h.spin_for(0.0)
            if all(b.state() in TERMINAL for b in runs.values()):
                break
        for ns, b in runs.items():
            assert b.state() == "succeeded", (ns, b.state(), b.log_dir)
            t_end = b.record.t_terminal()
            b.session.spin_until(lambda b=b: bool(b.record.odom) and b.record.odom[-1][0] >= t_end, 2.0)
            m = load_mission(tmp_path / f"{ns.strip('/')}.yaml")
            results[ns] = run_metrics(b.record, law="robust", mission=m.name, waypoints=m.waypoints,
                                      c=ControlParams().c)
        # the robots' own odometry, as this observer saw it last (both stand still now)
        h.spin_for(0.2)
    finally:
        for b in runs.values():
            b.close()
        h.close()
    assert set(last) == set(MISSIONS)
    for ns, m in results.items():
        goal = MISSIONS[ns]["waypoints"][-1]
        assert m["completed"] and m["reached"] == m["total"] == 2, (ns, m)
        assert m["gamma_pose"][-1] < 1.5e-3, (ns, m)            # at its own goal, in its own odometry
        o = last[ns].pose.pose
        other = MISSIONS["/tb3_1" if ns == "/tb3_0" else "/tb3_0"]["waypoints"][-1]
        assert math.hypot(o.position.x - goal[0], o.position.y - goal[1]) < 0.01, ns
        assert math.hypot(o.position.x - other[0], o.position.y - other[1]) > 1.0, ns
