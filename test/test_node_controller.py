"""The controller node over real DDS: inputs, safety, parameters, missions, services.

One controller process serves the module. The test plays the robot with a fixed odometry
pose far from the way-point, so a running mission commands a non-zero speed for as long
as odometry is fresh.
"""

from __future__ import annotations

import math
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
import pytest
from std_msgs.msg import String

from rosutil import (
    BEST_EFFORT,
    LATCHED,
    RELIABLE,
    CmdWatch,
    Harness,
    OdomSource,
    StatusWatch,
    qos,
    start_node,
    stop_node,
    write_mission,
)

pytestmark = pytest.mark.dds

ODOM_TIMEOUT = 0.5   # [s]
RATE = 20.0          # [Hz]
C = "/controller"


@pytest.fixture(scope="module")
def ctl(tmp_path_factory):
    d = tmp_path_factory.mktemp("controller")
    mission = write_mission(d / "far.yaml", [(3.0, 0.0, 0.0)], name="far")
    # The test's odometry never moves: the no-motion stop is off here (test_health_dds.py).
    proc = start_node("controller", [f"mission_file:={mission}", "autostart:=true", "stall_timeout:=0.0",
                                     f"odom_timeout:={ODOM_TIMEOUT}", f"control_rate:={RATE}"], d / "controller.log")
    h = Harness("test_controller")
    st = StatusWatch(h)
    cmd = CmdWatch(h)
    rel = OdomSource(h, (0.0, 0.0, 0.0), profile=RELIABLE)
    be = OdomSource(h, (0.0, 0.0, 0.0), profile=BEST_EFFORT)
    be.enabled = False
    assert h.spin_until(lambda: st.last.get("mission") == "far", 20.0), (d / "controller.log").read_text()
    yield {"h": h, "st": st, "cmd": cmd, "rel": rel, "be": be, "dir": d, "proc": proc}
    h.close()
    assert stop_node(proc) == 0


def moving(ctl, timeout: float = 5.0) -> bool:
    """Wait for a fresh non-zero command."""
    t0 = time.monotonic()
    return ctl["h"].spin_until(lambda: any(abs(v) > 1e-3 for _, v, _ in ctl["cmd"].since(t0)), timeout)


def test_commands_are_finite_saturated_and_nonzero_while_running(ctl):
    assert moving(ctl)
    assert ctl["st"].last["state"] == "running"
    for _, v, w in ctl["cmd"].samples:
        assert math.isfinite(v) and math.isfinite(w)
        assert abs(v) + 0.1435 * abs(w) <= 0.2 + 1e-9   # Algorithm 2 rhombus


def test_best_effort_and_reliable_odometry_both_connect(ctl):
    h, rel, be = ctl["h"], ctl["rel"], ctl["be"]
    st = ctl["st"]
    assert moving(ctl)
    try:
        for now, other in ((be, rel), (rel, be)):
            # Off with one source: the controller says its odometry is stale (so nothing the
            # source sent still counts); then the other alone must get it moving again.
            other.enabled = False
            assert h.spin_until(lambda: st.last.get("stale") is True, 3.0)
            now.enabled = True
            assert moving(ctl), f"no command from {'best-effort' if now is be else 'reliable'} odometry"
            assert h.spin_until(lambda: st.last.get("stale") is False, 2.0)
    finally:
        rel.enabled, be.enabled = True, False


def test_stale_odometry_gives_zero_within_timeout_plus_one_period_and_resumes(ctl):
    h, src, cmd, st = ctl["h"], ctl["rel"], ctl["cmd"], ctl["st"]
    assert moving(ctl)
    stale_before = st.last["counters"]["stale_events"]
    src.enabled = False
    t_last = src.last_sent
    assert h.spin_until(lambda: any(v == 0.0 and w == 0.0 for _, v, w in cmd.since(t_last)), 3.0)
    t_zero = next(t for t, v, w in cmd.since(t_last) if v == 0.0 and w == 0.0)
    # Bound of the issue, plus 0.15 s for DDS delivery on a loaded 2-core machine.
    assert t_zero - t_last <= ODOM_TIMEOUT + 1.0 / RATE + 0.15
    h.spin_for(0.5)
    assert all(v == 0.0 and w == 0.0 for _, v, w in cmd.since(t_zero)), "non-zero command while stale"
    assert h.spin_until(lambda: st.last.get("stale") is True, 2.0)
    assert st.last["state"] == "running"
    src.enabled = True
    assert moving(ctl), "mission did not resume when odometry came back"
    assert h.spin_until(lambda: st.last.get("stale") is False, 2.0)
    assert st.last["state"] == "running"
    assert st.last["counters"]["stale_events"] == stale_before + 1


def test_nan_and_corrupt_odometry_never_produce_a_nonfinite_command(ctl):
    h, src, cmd, st = ctl["h"], ctl["rel"], ctl["cmd"], ctl["st"]
    n = {"k": 0}

    def corrupt(m):
        n["k"] += 1
        k = n["k"] % 4
        if k == 0:
            m.pose.pose.position.x = math.nan
        elif k == 1:
            m.pose.pose.orientation.w = math.inf
        elif k == 2:
            m.pose.pose.orientation.z = 0.5      # not normalised
        # k == 3: valid

    before = dict(st.last["counters"])
    t0 = time.monotonic()
    src.override = corrupt
    try:
        h.spin_for(1.5)
        only_nan = {"on": True}
        src.override = lambda m: setattr(m.pose.pose.position, "y", math.nan) if only_nan["on"] else None
        h.spin_for(1.5)
    finally:
        src.override = None
    samples = cmd.since(t0)
    assert samples
    assert all(math.isfinite(v) and math.isfinite(w) for _, v, w in samples)
    assert h.spin_until(lambda: st.last["counters"]["odom_nonfinite"] > before["odom_nonfinite"] + 10, 3.0)
    assert st.last["counters"]["odom_bad_quaternion"] > before["odom_bad_quaternion"]
    assert moving(ctl)


@pytest.mark.parametrize("name, value, words", [
    ("k1", 0.0, "k1 must be > 0"),
    ("k1", -1.0, "k1"),
    ("v_max", 0.0, "v_max must be > 0"),
    ("v_max", -0.2, "v_max"),
    ("law", "nonsense", "unknown"),
    ("chi", 50.0, "chi"),
    ("terminal_radius", -0.1, "terminal_radius"),
])
def test_invalid_parameters_are_rejected_with_a_reason_and_the_old_value_stays(ctl, name, value, words):
    h = ctl["h"]
    (old,) = h.get_params(C, name)
    (res,) = h.set_params(C, **{name: value})
    assert not res.successful
    assert words in res.reason
    assert h.get_params(C, name) == [old]
    assert moving(ctl)


def test_valid_parameter_change_is_applied(ctl):
    h = ctl["h"]
    (res,) = h.set_params(C, law="astolfi")
    assert res.successful, res.reason
    try:
        assert h.spin_until(lambda: ctl["st"].last.get("law") == "astolfi", 3.0)
        assert moving(ctl)
    finally:
        (res,) = h.set_params(C, law="robust")
        assert res.successful


def test_malformed_mission_file_is_rejected_and_the_mission_goes_on(ctl):
    h, st, d = ctl["h"], ctl["st"], ctl["dir"]
    bad = d / "bad.yaml"
    bad.write_text("name: bad\nwaypoints:\n  - {x: 1.0, y: 2.0}\n")
    (res,) = h.set_params(C, mission_file=str(bad))
    assert not res.successful
    assert "waypoint 0" in res.reason and "theta" in res.reason
    (res,) = h.set_params(C, mission_file=str(d / "missing.yaml"))
    assert not res.successful and "cannot read" in res.reason
    # the next status (the node refreshes it every second) is from after both refusals
    t = time.monotonic()
    assert h.spin_until(lambda: bool(st.since(t)), 3.0)
    assert st.last["mission"] == "far" and st.last["state"] == "running" and st.last["total"] == 1
    assert moving(ctl)


def _path(poses, frame="odom"):
    msg = PathMsg()
    msg.header.frame_id = frame
    for x, y, q in poses:
        ps = PoseStamped()
        ps.pose.position.x, ps.pose.position.y = x, y
        ps.pose.orientation.x, ps.pose.orientation.y, ps.pose.orientation.z, ps.pose.orientation.w = q
        msg.poses.append(ps)
    return msg


def test_bad_waypoints_path_is_rejected_and_a_good_one_replaces_the_mission(ctl):
    h, st = ctl["h"], ctl["st"]
    pub = h.node.create_publisher(PathMsg, f"{C}/waypoints", qos(RELIABLE))
    missions: list[str] = []
    h.node.create_subscription(String, f"{C}/mission", lambda m: missions.append(m.data), qos(LATCHED))
    assert h.spin_until(lambda: pub.get_subscription_count() >= 1, 5.0)
    rejected = st.last["counters"]["missions_rejected"]
    ident = (0.0, 0.0, 0.0, 1.0)
    for bad in (_path([(1.0, 0.0, ident), (2.0, 0.0, (0.0, 0.0, 0.0, 0.0))]),      # zero quaternion
                _path([(1.0, math.nan, ident)]),                                      # NaN position
                _path([]),                                                            # empty
                _path([(1.0, 0.0, ident)], frame="map")):                             # wrong frame
        pub.publish(bad)
        rejected += 1
        assert h.spin_until(lambda: st.last["counters"]["missions_rejected"] == rejected, 3.0)
        assert "~/waypoints rejected" in st.last["reason"]
        assert st.last["mission"] == "far" and st.last["state"] == "running"
    assert moving(ctl)
    pub.publish(_path([(2.0, 1.0, ident), (3.0, 1.0, (0.0, 0.0, math.sin(0.25), math.cos(0.25)))]))
    assert h.spin_until(lambda: st.last.get("mission") == "waypoints_topic", 3.0)
    assert st.last["total"] == 2 and st.last["state"] == "running"
    assert h.spin_until(lambda: bool(missions) and "waypoints_topic" in missions[-1], 3.0)
    assert "theta: 0.5" in missions[-1]
    assert moving(ctl)


def held_zero(ctl, t0: float) -> None:
    """After a transition out of running at ``t0``: a zero command comes, and every command
    after it is zero up to the node's next status refresh (once a second, 20 control periods
    later), while the test's odometry goes on arriving."""
    h, st, cmd = ctl["h"], ctl["st"], ctl["cmd"]
    assert h.spin_until(lambda: any((v, w) == (0.0, 0.0) for _, v, w in cmd.since(t0)), 2.0)
    t_zero = next(t for t, v, w in cmd.since(t0) if (v, w) == (0.0, 0.0))
    assert h.spin_until(lambda: bool(st.since(t_zero + 1e-6)), 3.0)
    assert all((v, w) == (0.0, 0.0) for _, v, w in cmd.since(t_zero))


def test_services_pause_resume_stop_start(ctl):
    h, st = ctl["h"], ctl["st"]
    assert moving(ctl)
    t0 = time.monotonic()
    r = h.trigger(f"{C}/pause")
    assert r.success, r.message
    assert h.spin_until(lambda: st.last.get("state") == "paused", 2.0)
    held_zero(ctl, t0)
    assert not h.trigger(f"{C}/pause").success          # not running
    assert h.trigger(f"{C}/resume").success
    assert moving(ctl)
    t1 = time.monotonic()
    assert h.trigger(f"{C}/stop").success
    assert h.spin_until(lambda: st.last.get("state") == "idle", 2.0)
    held_zero(ctl, t1)
    assert h.trigger(f"{C}/start").success
    assert not h.trigger(f"{C}/start").success          # already running
    assert moving(ctl)


def test_diagnostics_path_and_markers_are_published(ctl):
    from visualization_msgs.msg import MarkerArray

    h, status = ctl["h"], ctl["st"]
    diags, paths, markers = [], [], []
    h.node.create_subscription(DiagnosticArray, "/diagnostics", diags.append, 10)
    h.node.create_subscription(PathMsg, f"{C}/path", paths.append, 10)
    h.node.create_subscription(MarkerArray, f"{C}/markers", markers.append, qos(LATCHED))
    assert h.spin_until(lambda: diags and paths and markers, 4.0)
    st = diags[-1].status[0]
    assert st.name == "ssmr_control: controller"
    values = {kv.key: kv.value for kv in st.values}
    assert values["state"] == "running" and values["law"] == "robust"
    assert values["stale"] == "False" and values["mission"] == status.last["mission"]
    assert int(values["index"]) == status.last["index"]
    assert int(values["total"]) == status.last["total"] >= 1
    # Sigma of eq. 10 from the fixed odometry pose (the origin, heading 0) to the active target
    # (the marker): rotating the offset into the target's frame keeps its length, so it is
    # sqrt(x^2 + y^2 + theta^2) of the target.
    target = next(m for m in markers[-1].markers if m.ns == "target").pose
    yaw = 2.0 * math.atan2(target.orientation.z, target.orientation.w)
    assert float(values["sigma"]) == pytest.approx(
        math.sqrt(target.position.x ** 2 + target.position.y ** 2 + yaw ** 2), rel=1e-9)
    # the counters, as the status that the same once-a-second refresh published
    counters = {k: int(values[k]) for k in status.last["counters"]}
    assert any(s["counters"] == counters for s in status.history)
    assert paths[-1].header.frame_id == "odom"
    assert any(m.ns == "target" for m in markers[-1].markers)
