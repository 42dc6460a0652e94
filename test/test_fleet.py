"""Two robots on one DDS domain: ``/tb3_0`` and ``/tb3_1`` run different missions at once.

Each is an ``ssmr bringup --namespace NS`` (fake robot, controller and monitor in the
namespace), in real time and in lock-step (where the clock is ``NS/clock``, so each pair
keeps its own simulated time). No crosstalk: every topic is namespaced (nothing on ``/cmd_vel``, ``/odom`` or
``/clock``), each robot ends on its own mission's goal and far from the other's, and each
controller publishes its own status and the shared ``/diagnostics``.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest
from nav_msgs.msg import Odometry

from rosutil import REPO, RELIABLE, Harness, qos

pytestmark = [pytest.mark.dds, pytest.mark.slow]

SSMR = "import sys; from ssmr_control.cli.main import main; sys.exit(main())"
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
    """In real time both runs overlap for several seconds and the graph check is required. In
    lock-step a mission takes about a second of wall time, which may end before this observer
    has discovered both robots on a loaded machine: the graph is then checked if it was seen
    while both ran, and the missions' outcome always."""
    h = Harness("test_fleet")
    procs: dict[str, subprocess.Popen[str]] = {}
    try:
        last: dict[str, Odometry] = {}
        for ns in MISSIONS:
            h.node.create_subscription(Odometry, f"{ns}/odom", lambda m, ns=ns: last.__setitem__(ns, m), qos(RELIABLE))
        for ns in MISSIONS:
            f = _mission_file(tmp_path / f"{ns.strip('/')}.yaml", ns)
            procs[ns] = subprocess.Popen(
                [sys.executable, "-c", SSMR, "bringup", "--json", *(["--lockstep"] if lockstep else []), "--namespace", ns,
                 "--mission", str(f), "--timeout", "90", "--log-dir", str(tmp_path / f"logs{ns.replace('/', '_')}")],
                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO)
        node = h.node
        graph_ok = {"seen": False}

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

        def running_and_checked() -> bool:
            if (all(node.count_publishers(f"{ns}/cmd_vel") == 1 for ns in MISSIONS) and len(last) == 2
                    and all(announced(ns) for ns in MISSIONS)):
                for topic in ("/cmd_vel", "/odom", "/imu", "/clock", "/controller/status"):
                    assert node.count_publishers(topic) == 0, f"un-namespaced publisher on {topic}"
                for ns in MISSIONS:
                    assert node.count_publishers(f"{ns}/clock") == (1 if lockstep else 0)
                    assert node.count_subscribers(f"{ns}/cmd_vel") >= 1
                graph_ok["seen"] = True
            return graph_ok["seen"] or any(p.poll() is not None for p in procs.values())

        assert h.spin_until(running_and_checked, 60.0), "the two robots never came up"
        if not lockstep:
            assert graph_ok["seen"], {ns: p.poll() for ns, p in procs.items()}
        assert h.spin_until(lambda: all(p.poll() is not None for p in procs.values()), 120.0), "a bringup hung"
        h.spin_for(0.2)
        results = {}
        for ns, p in procs.items():
            out, err = p.communicate(timeout=10)
            assert p.returncode == 0, f"{ns}: {err}"
            results[ns] = json.loads(out)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
        h.close()
    for ns, m in results.items():
        goal = MISSIONS[ns]["waypoints"][-1]
        assert m["completed"] and m["reached"] == m["total"] == 2, (ns, m)
        assert m["gamma_pose"][-1] < 1.5e-3, (ns, m)            # at its own goal, in its own odometry
        if ns in last:          # the robot's own odometry, as this observer saw it last
            o = last[ns].pose.pose
            other = MISSIONS["/tb3_1" if ns == "/tb3_0" else "/tb3_0"]["waypoints"][-1]
            assert math.hypot(o.position.x - goal[0], o.position.y - goal[1]) < 0.01, ns
            assert math.hypot(o.position.x - other[0], o.position.y - other[1]) > 1.0, ns
    if graph_ok["seen"]:
        assert set(last) == set(MISSIONS)
