"""ControllerCore.supervise without ROS: each safety stop on its own, on the system clock
(the geofence excursion, no motion, no progress), and what a stop does: a zero stamped now,
the mission failed with the finding's reason, the finding in force."""

from __future__ import annotations

import math

from ssmr_control.control.closedloop import node_configs
from ssmr_control.control.health import Level
from ssmr_control.control.runner import State
from ssmr_control.control.step import ControllerCore
from ssmr_control.core import Pose
from ssmr_control.core.mission import Mission

T0 = 1000.0
DT = 0.05
AHEAD = Mission("ahead", (Pose(0.8, 0.0, 0.0),), tolerance=0.1, goal_tolerance=1e-3)


def _core(**overrides: object) -> ControllerCore:
    values = {"law": "robust", "use_imu_yaw": False, "stall_timeout": 0.0,
              "progress_timeout": 0.0} | overrides
    ctl, _ = node_configs(values, {})
    core = ControllerCore(ctl, sim_time=False)
    core.set_mission(AHEAD, T0)
    return core


def _drive(core: ControllerCore, poses, t: float = T0):
    """Odometry at each pose of ``poses`` (one every DT, stamped at receipt); the outputs."""
    outs = []
    for p in poses:
        outs.append((t, core.on_odom(t, t, p)))
        t += DT
    return outs


def _failed_once(core: ControllerCore, outs, name: str) -> float:
    """The time of the stop: the one zero stamped then, the mission failed with the reason of
    the finding ``name`` (ERROR), nothing but zeros after it."""
    r = core.runner
    assert r.state is State.FAILED, (r.state, r.reason)
    found = [f for f in core.findings if f.name == name]
    assert len(found) == 1 and found[0].level is Level.ERROR and r.reason == found[0].reason
    stops = [(t, o) for t, o in outs if o is not None and (o.v, o.w) == (0.0, 0.0)]
    moving = [(t, o) for t, o in outs if o is not None and (o.v, o.w) != (0.0, 0.0)]
    t_stop, first_zero = stops[0]
    assert first_zero.stamp == t_stop and all(t < t_stop for t, _ in moving)
    return t_stop - T0


def test_a_geofence_excursion_fails_at_once_with_the_fence_s_reason():
    core = _core(geofence_enabled=True, geofence_x_min=-1.0, geofence_x_max=1.0,
                 geofence_y_min=-1.0, geofence_y_max=1.0, geofence_margin=0.2)
    inside = _drive(core, [Pose(1.15, 0.0, math.pi)] * 3)        # within the margin: runs
    assert all(o is not None and (o.v, o.w) != (0.0, 0.0) for _, o in inside)
    assert core.runner.state is State.RUNNING and core.findings == ()
    outs = inside + _drive(core, [Pose(1.25, 0.0, math.pi)] * 3, T0 + 3 * DT)
    assert abs(_failed_once(core, outs, "geofence_excursion") - 3 * DT) < 1e-9
    assert core.excursion is not None
    assert core.excursion.reason == core.cfg.geofence.excursion(1.25, 0.0)
    assert "geofence excursion" in core.runner.reason and "1.250" in core.runner.reason


def test_a_robot_that_does_not_move_fails_after_stall_timeout():
    """Fresh odometry that stays put while motion is commanded: no_motion after 3 s."""
    core = _core(stall_timeout=3.0)
    outs = _drive(core, [Pose(0.0, 0.0, 0.0)] * 80)             # 4 s at the start
    t = _failed_once(core, outs, "no_motion")
    assert 3.0 <= t <= 3.0 + 2 * DT, t


def test_a_robot_moving_as_told_never_stalls():
    core = _core(stall_timeout=3.0)
    poses = [Pose(0.01 * k, 0.0, 0.0) for k in range(80)]       # 0.2 m/s, as commanded
    outs = _drive(core, poses)
    assert core.runner.state is State.RUNNING and core.findings == ()
    assert all(o is not None and o.v > 0.0 for _, o in outs)


def test_a_robot_that_spins_instead_of_driving_fails_for_no_progress():
    """It turns on the spot whatever it is told (odometry shows motion, so no stall): the
    error to the way-point never improves; no_progress within the timeout plus a step."""
    core = _core(stall_timeout=3.0, progress_timeout=5.0)
    poses = [Pose(0.0, 0.0, 0.5 * DT * k) for k in range(160)]  # 0.5 rad/s for 8 s
    outs = _drive(core, poses)
    t = _failed_once(core, outs, "no_progress")
    assert 5.0 <= t <= 5.0 + 2 * DT, t
    assert not [f for f in core.findings if f.name == "no_motion"]
