"""Fuzzed ``~/waypoints`` Path messages: always a clear rejection or a whole, valid mission.

1. The pure conversion (:func:`~ssmr_control.ros.conversions.mission_from_path`) under
   hypothesis: any frame ids, any floats (NaN, inf, huge), any quaternions, any length.
2. Over DDS, one controller gets a stream of garbage and good Paths: it never crashes, and
   after each message the mission it runs (``~/status``, ``~/mission``) is either the old one
   untouched (rejected, with the reason of the pure function) or exactly the new one.
"""

from __future__ import annotations

import math
import random
import time

from geometry_msgs.msg import PoseStamped
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Path as PathMsg
import pytest
from std_msgs.msg import String

from ssmr_control.io.mission import Mission, MissionError, dump_mission, mission_from_text
from ssmr_control.ros.conversions import (
    MAX_WAYPOINTS,
    QUAT_NORM_TOL,
    mission_from_path,
    yaw_from_quaternion,
)

from rosutil import (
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

FRAME = "odom"
ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True)
FRAMES = st.sampled_from(["", FRAME, "map", "odom ", "/odom", "ödom", "base_footprint"])


def _rare(draw, common, rare, one_in: int = 8):
    """Mostly ``common``, one draw in ``one_in`` from ``rare`` (so that whole missions occur)."""
    return draw(rare) if draw(st.integers(0, one_in - 1)) == 0 else draw(common)


@st.composite
def quaternions(draw) -> tuple[float, float, float, float]:
    kind = _rare(draw, st.just("yaw"), st.sampled_from(["near", "any", "zero", "nonfinite"]), one_in=6)
    if kind == "yaw":
        th = draw(st.floats(-10.0, 10.0))
        return 0.0, 0.0, math.sin(th / 2), math.cos(th / 2)
    if kind == "near":          # normalised within or just beyond the tolerance
        q = draw(st.tuples(*[st.floats(-1.0, 1.0)] * 4).filter(lambda q: sum(c * c for c in q) > 1e-6))
        n = math.sqrt(sum(c * c for c in q)) * draw(st.floats(1.0 - 3 * QUAT_NORM_TOL, 1.0 + 3 * QUAT_NORM_TOL))
        return tuple(c / n for c in q)  # type: ignore[return-value]
    if kind == "zero":
        return 0.0, 0.0, 0.0, 0.0
    if kind == "nonfinite":
        q = list(draw(st.tuples(*[st.floats(-1.0, 1.0)] * 4)))
        q[draw(st.integers(0, 3))] = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
        return tuple(q)  # type: ignore[return-value]
    return draw(st.tuples(ANY_FLOAT, ANY_FLOAT, ANY_FLOAT, ANY_FLOAT))


@st.composite
def paths(draw) -> PathMsg:
    msg = PathMsg()
    msg.header.frame_id = _rare(draw, st.sampled_from(["", FRAME]), FRAMES)
    for _ in range(draw(st.integers(0, 12))):
        ps = PoseStamped()
        ps.header.frame_id = _rare(draw, st.sampled_from(["", FRAME]), FRAMES, one_in=20)
        p = ps.pose.position
        p.x, p.y, p.z = (_rare(draw, st.floats(-20.0, 20.0), ANY_FLOAT, one_in=20) for _ in range(3))
        o = ps.pose.orientation
        o.x, o.y, o.z, o.w = draw(quaternions())
        msg.poses.append(ps)
    return msg


def convert(msg: PathMsg) -> Mission:
    return mission_from_path(msg, frame_id=FRAME, tolerance=0.1, goal_tolerance=1e-3)


def _check_whole(msg: PathMsg, m: Mission) -> None:
    """A valid mission is the whole Path, pose for pose, and survives the round trip."""
    assert len(m.waypoints) == len(msg.poses) >= 1
    for wp, ps in zip(m.waypoints, msg.poses):
        q = ps.pose.orientation
        assert all(math.isfinite(v) for v in wp) and math.isfinite(ps.pose.position.z)
        assert ps.header.frame_id in ("", FRAME)
        assert (wp.x, wp.y) == (ps.pose.position.x, ps.pose.position.y)
        assert wp.theta == yaw_from_quaternion(q.x, q.y, q.z, q.w)
        assert abs(math.sqrt(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2) - 1.0) <= QUAT_NORM_TOL
    assert msg.header.frame_id in ("", FRAME)
    assert mission_from_text(dump_mission(m)) == m


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(paths())
def test_any_path_is_a_whole_mission_or_a_clear_rejection(msg):
    try:
        m = convert(msg)
    except MissionError as exc:
        text = str(exc)
        assert text.startswith("~/waypoints: ")
        assert "Traceback" not in text and len(text) < 400
        return
    _check_whole(msg, m)


def _with_z(msg: PathMsg, z: float) -> PathMsg:
    msg.poses[0].pose.position.z = z
    return msg


def test_each_kind_of_garbage_names_what_is_wrong():
    def path(n: int = 1, frame: str = FRAME, q=(0.0, 0.0, 0.0, 1.0), x: float = 1.0, pose_frame: str = "") -> PathMsg:
        msg = PathMsg()
        msg.header.frame_id = frame
        for _ in range(n):
            ps = PoseStamped()
            ps.header.frame_id = pose_frame
            ps.pose.position.x = x
            ps.pose.orientation.x, ps.pose.orientation.y, ps.pose.orientation.z, ps.pose.orientation.w = q
            msg.poses.append(ps)
        return msg

    cases = [
        (path(0), "empty"),
        (path(frame="map"), "header.frame_id is 'map'"),
        (path(pose_frame="map"), "waypoint 0: frame_id is 'map'"),
        (path(q=(0.0, 0.0, 0.0, 0.0)), "waypoint 0: field 'orientation' has norm 0"),
        (path(q=(0.0, 0.0, math.nan, 1.0)), "waypoint 0: field 'orientation' is not finite"),
        (path(x=math.inf), "waypoint 0: field 'x'"),
        (path(x=2e4), "beyond"),
        (_with_z(path(), math.nan), "waypoint 0: field 'z' is not finite"),
        (path(q=(0.0, 0.0, 0.0, 1.0), x=1.0, pose_frame="odom"), None),
        (path(MAX_WAYPOINTS + 1), f"at most {MAX_WAYPOINTS}"),
    ]
    for msg, words in cases:
        if words is None:
            assert convert(msg).waypoints == ((1.0, 0.0, 0.0),)
            continue
        with pytest.raises(MissionError) as e:
            convert(msg)
        assert words in str(e.value), (words, str(e.value))
    assert len(convert(path(MAX_WAYPOINTS)).waypoints) == MAX_WAYPOINTS


# -- over DDS ------------------------------------------------------------------------------------
C = "/controller"


def _garbage(rng: random.Random) -> PathMsg:
    """A random Path, about half of them valid, drawn without hypothesis (plain seeded RNG)."""
    msg = PathMsg()
    msg.header.frame_id = rng.choice(["", FRAME, FRAME, "map"])
    bad = rng.random() < 0.5
    for i in range(rng.randint(0 if bad else 1, 6)):
        ps = PoseStamped()
        th = rng.uniform(-3.0, 3.0)
        ps.pose.position.x, ps.pose.position.y = rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)
        o = ps.pose.orientation
        o.z, o.w = math.sin(th / 2), math.cos(th / 2)
        if bad and rng.random() < 0.4:
            spoil = rng.choice(["nan", "inf", "norm", "zero", "frame", "far"])
            if spoil == "nan":
                ps.pose.position.y = math.nan
            elif spoil == "inf":
                o.x = math.inf
            elif spoil == "norm":
                o.w *= 1.5
            elif spoil == "zero":
                o.z = o.w = 0.0
            elif spoil == "frame":
                ps.header.frame_id = "map"
            else:
                ps.pose.position.x = 1e9
        msg.poses.append(ps)
    return msg


@pytest.mark.dds
def test_garbage_paths_over_dds_never_crash_and_never_half_load(tmp_path):
    mission = write_mission(tmp_path / "far.yaml", [(3.0, 0.0, 0.0)], name="far")
    log = tmp_path / "controller.log"
    proc = start_node("controller", [f"mission_file:={mission}", "stall_timeout:=0.0"], log)  # odometry fixed
    h = Harness("test_waypoints_fuzz")
    try:
        st_ = StatusWatch(h)
        cmd = CmdWatch(h)
        OdomSource(h, (0.0, 0.0, 0.0))
        texts: list[str] = []
        h.node.create_subscription(String, f"{C}/mission", lambda m: texts.append(m.data), qos(LATCHED))
        pub = h.node.create_publisher(PathMsg, f"{C}/waypoints", qos(RELIABLE))
        assert h.spin_until(lambda: st_.last.get("state") == "running" and texts and pub.get_subscription_count(),
                            20.0), log.read_text()
        rng = random.Random(5)
        current = mission_from_text(texts[-1])
        seen = {"accepted": 0, "rejected": 0}
        n_start = len(texts)
        messages = [_garbage(rng) for _ in range(40)]
        big = PathMsg()
        big.header.frame_id = FRAME
        big.poses = [PoseStamped() for _ in range(MAX_WAYPOINTS + 5)]
        for ps in big.poses:
            ps.pose.orientation.w = 1.0
        messages.insert(17, big)
        for k, msg in enumerate(messages):
            c = st_.last["counters"]
            done = c["missions_accepted"] + c["missions_rejected"]
            n_texts = len(texts)
            pub.publish(msg)
            assert h.spin_until(lambda: st_.last["counters"]["missions_accepted"]
                                + st_.last["counters"]["missions_rejected"] == done + 1, 5.0), \
                (k, proc.poll(), log.read_text()[-2000:])
            last = st_.last
            try:
                want = convert(msg)
            except MissionError as exc:
                seen["rejected"] += 1
                assert last["reason"] == f"~/waypoints rejected: {exc}"
                assert (last["mission"], last["total"]) == (current.name, len(current.waypoints))
                continue     # no ~/mission for it: checked by the count at the next accepted Path
            seen["accepted"] += 1
            assert h.spin_until(lambda: len(texts) > n_texts, 3.0), "no ~/mission for an accepted Path"
            # ~/mission is one reliable, ordered stream: had a rejected Path before this one
            # published, its text would have come first (and differ from this one)
            assert len(texts) == n_texts + 1, "a rejected Path changed ~/mission"
            got = mission_from_text(texts[-1])
            assert got.waypoints == want.waypoints          # whole, in order, exactly
            assert (last["mission"], last["total"], last["state"]) == (want.name, len(want.waypoints), "running")
            current = got
        assert seen["accepted"] >= 10 and seen["rejected"] >= 10, seen
        # a last valid Path closes the stream: after it, exactly one text per accepted Path
        end = PathMsg()
        end.header.frame_id = FRAME
        end.poses = [PoseStamped()]
        end.poses[0].pose.position.x, end.poses[0].pose.orientation.w = 1.0, 1.0
        n_texts = len(texts)
        pub.publish(end)
        assert h.spin_until(lambda: len(texts) > n_texts, 5.0)
        assert len(texts) == n_texts + 1
        assert mission_from_text(texts[-1]).waypoints == convert(end).waypoints
        assert len(texts) == n_start + seen["accepted"] + 1, "a rejected Path changed ~/mission"
        h.spin_for(0.3)
        assert proc.poll() is None
        assert cmd.samples and all(math.isfinite(v) and math.isfinite(w) for _, v, w in cmd.samples)
        t = time.monotonic()
        assert h.spin_until(lambda: any(abs(v) > 1e-3 or abs(w) > 1e-3 for _, v, w in cmd.since(t)), 3.0)
    finally:
        h.close()
        assert stop_node(proc) == 0, log.read_text()
