"""Loud failures: detectors for the ways a robot silently does not move. No ROS here.

The node feeds these state machines with times [s] and facts it reads from the ROS graph and
its own loop (the loop's own checks run in :class:`~ssmr_control.control.step.ControllerCore`);
they say what is wrong, how badly and why. The findings:

=================  =======  ===========================================================
name               level    condition
=================  =======  ===========================================================
``type_mismatch``  ERROR    a subscriber of the command topic uses another message type
                            (``Twist`` against ``TwistStamped``): DDS never matches them,
                            the robot receives nothing
``no_subscriber``  WARN     a mission runs and nobody subscribes to the command topic
``no_motion``      ERROR    motion is commanded but odometry shows none for
                            ``stall_timeout`` [s] (motors off, emergency stop, blocked);
                            the caller stops and fails the mission with the reason
``no_progress``    ERROR    the robot is driven but neither the position nor the heading
                            error to the active way-point has improved by
                            ``progress_fraction`` for ``progress_timeout`` [s] (spinning,
                            circling, a wrong heading); the caller stops and fails the
                            mission with the reason
``no_odometry``    WARN     nothing publishes ``nav_msgs/msg/Odometry`` on the resolved
                            odometry topic; the reason names it and the odometry topics
                            that do exist (the same topic under another namespace)
=================  =======  ===========================================================

The heading check, ``heading_mismatch`` (WARN), is made in :mod:`ssmr_control.control.heading`.

Timing. Graph facts settle only after discovery, so a graph condition is reported once it has
held for :data:`GRAPH_HOLD` [s] (a type mismatch at once: no discovery order produces one);
the node looks at the graph every :data:`GRAPH_PERIOD` [s], so each is reported at most
``GRAPH_HOLD + GRAPH_PERIOD`` = 1.5 s after it became true, within 2 s (plus the lateness of
the look; a look up to half a period early or late still counts as the one on time).
``no_motion`` is judged at each control step and reported in the step in which
``stall_timeout`` elapses.

Start-up. That something is *absent* from the graph (``no_subscriber``, ``no_odometry``) is
not detectable before discovery has run: Fast DDS exchanges endpoints over its built-in
reliable writers, and on a loaded machine that takes seconds (their heartbeat period is 3 s).
So an absence is not reported during :data:`STARTUP_GRACE` [s] after the first look at the
graph; one that lasts beyond it is reported at its end (within 2 s of it). A type mismatch
is reported during the grace too, and any absence that appears later within 1.5 s.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from enum import IntEnum
import math
from typing import Iterable, Sequence

from ssmr_control.core.transforms import Pose

__all__ = [
    "Level", "Finding", "Endpoint", "TWIST", "TWIST_STAMPED", "ODOMETRY", "GRAPH_PERIOD",
    "GRAPH_HOLD", "STARTUP_GRACE", "V_MOVING", "W_MOVING", "MOVED_DISTANCE", "MOVED_ANGLE",
    "DEFAULT_STALL_TIMEOUT", "DEFAULT_PROGRESS_TIMEOUT", "DEFAULT_PROGRESS_FRACTION",
    "PROGRESS_FLOOR", "HEADING_STEP", "HEADING_NEAR", "HOLD", "DRIVE_FRACTION",
    "type_mismatch", "no_subscriber", "no_odometry", "GraphHealth", "MotionWatch",
    "ProgressWatch", "HealthBoard",
]

TWIST = "geometry_msgs/msg/Twist"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
ODOMETRY = "nav_msgs/msg/Odometry"

#: How often the node should read the graph [s].
GRAPH_PERIOD = 0.5
#: A graph condition (other than a type mismatch) must hold this long to be reported [s].
GRAPH_HOLD = 1.0
#: After the node's first look at the graph, absences wait this long [s] (discovery).
STARTUP_GRACE = 3.0
#: A command faster than either of these is "commanding motion" [m/s], [rad/s]. The speed is
#: the TurtleBot3 bridge's quantum (``int(v * 100) / 100``): a slower command may be zeroed by
#: the robot itself and is no evidence that it should move.
V_MOVING = 0.01
W_MOVING = 0.05
#: Odometry that moved this far [m] or turned this much [rad] from where motion was first
#: commanded shows motion.
MOVED_DISTANCE = 0.005
MOVED_ANGLE = 0.01
#: Default ``stall_timeout`` [s].
DEFAULT_STALL_TIMEOUT = 3.0
#: Default ``progress_timeout`` [s] and ``progress_fraction`` [-] (:class:`ProgressWatch`).
DEFAULT_PROGRESS_TIMEOUT = 25.0
DEFAULT_PROGRESS_FRACTION = 0.1
#: A position error that improves by less than this is no progress [m] (numerical jitter).
PROGRESS_FLOOR = 1e-5
#: A heading error that improves by less than this is no progress [rad] (:class:`ProgressWatch`).
HEADING_STEP = 0.05
#: The heading error alone is progress only this close to the way-point [m] (the final
#: alignment, a turn on the spot at the goal); farther away the position has to improve.
HEADING_NEAR = 0.1
#: An error counts as reached once it has been held this long [s] (the largest of the last
#: HOLD seconds): a robot spinning or circling passes through small errors without holding them.
HOLD = 1.0
#: A wait without progress fails only if the commands drove the wheels (``|v| + c |w|``)
#: at least this fraction of ``v_max`` on average over ``progress_timeout`` [-].
DRIVE_FRACTION = 0.25
#: At most this many odometry topics are named in a ``no_odometry`` reason.
_MAX_LISTED = 6

#: One endpoint on a topic: (node fully qualified name, message type ``pkg/msg/Type``).
Endpoint = tuple[str, str]


class Level(IntEnum):
    """Severity, with the values of ``diagnostic_msgs/DiagnosticStatus``."""

    OK = 0
    WARN = 1
    ERROR = 2


@dataclass(frozen=True)
class Finding:
    """One thing wrong: ``name`` (stable, for tests and tools), level and a reason for people."""

    name: str
    level: Level
    reason: str


def _nodes(endpoints: Iterable[Endpoint]) -> str:
    return ", ".join(sorted({n or "<unknown node>" for n, _ in endpoints}))


def _type_hint(own_type: str, other: str) -> str:
    if own_type == TWIST_STAMPED and other == TWIST:
        return ("set use_stamped_cmd_vel:=false on the controller, or make the robot subscribe "
                "TwistStamped (turtlebot3_node: enable_stamped_cmd_vel:=true)")
    if own_type == TWIST and other == TWIST_STAMPED:
        return "set use_stamped_cmd_vel:=true on the controller"
    return f"the robot must subscribe {own_type}"


def type_mismatch(topic: str, own_type: str, subscriptions: Sequence[Endpoint]) -> Finding | None:
    """ERROR when a subscriber of ``topic`` uses a type other than ``own_type``."""
    others = sorted({t for _, t in subscriptions if t != own_type})
    if not others:
        return None
    parts = []
    for other in others:
        who = _nodes(e for e in subscriptions if e[1] == other)
        parts.append(f"{who} subscribe(s) {other}")
    return Finding("type_mismatch", Level.ERROR, (
        f"cmd_vel type mismatch on {topic}: {'; '.join(parts)}, but this controller publishes "
        f"{own_type}; those subscribers receive no command at all; "
        f"{_type_hint(own_type, others[0])}"))


def no_subscriber(topic: str, subscriptions: Sequence[Endpoint],
                  mission_running: bool) -> Finding | None:
    """WARN when a mission runs and nobody (of any type) subscribes to ``topic``."""
    if not mission_running or subscriptions:
        return None
    return Finding("no_subscriber", Level.WARN, (
        f"no subscriber on {topic} while a mission runs: the commands reach no robot "
        "(is the robot driver running, in this ROS_DOMAIN_ID and namespace?)"))


def no_odometry(topic: str, publishers: Sequence[Endpoint],
                topics: Sequence[tuple[str, Sequence[str]]]) -> Finding | None:
    """WARN when nothing publishes :data:`ODOMETRY` on the fully resolved ``topic``.

    Args:
        topic: the resolved topic the controller subscribes to (``/robot1/odom``).
        publishers: the publishers on ``topic``.
        topics: every topic on the graph with its types (``get_topic_names_and_types``).
    """
    if any(t == ODOMETRY for _, t in publishers):
        return None
    reason = (f"no odometry: nothing publishes {ODOMETRY} on {topic}, "
              "the topic this controller waits on")
    wrong = sorted({t for _, t in publishers})
    if wrong:
        reason += f" (its publishers {_nodes(publishers)} send {', '.join(wrong)})"
    found = sorted(name for name, types in topics if ODOMETRY in types and name != topic)
    if found:
        listed = ", ".join(found[:_MAX_LISTED]) + (" ..." if len(found) > _MAX_LISTED else "")
        reason += (f"; odometry topics on the graph: {listed} (remap odom:={found[0]} or start "
                   "the controller in that namespace)")
    else:
        reason += "; no odometry topic exists on the graph"
    return Finding("no_odometry", Level.WARN, reason)


@dataclass
class _Hold:
    """Debounce: true once a condition has held for ``hold`` [s] without a break."""

    hold: float
    since: float | None = None

    def update(self, now: float, present: bool) -> bool:
        if not present:
            self.since = None
            return False
        if self.since is None or now < self.since:     # first sighting, or time went back
            self.since = now
        return now - self.since >= self.hold


@dataclass
class GraphHealth:
    """The three graph findings with their debounce (see the module docstring).

    Call :meth:`update` every :data:`GRAPH_PERIOD` [s]; it returns the findings to report now.
    """

    hold: float = GRAPH_HOLD
    grace: float = STARTUP_GRACE
    period: float = GRAPH_PERIOD
    _holds: dict[str, _Hold] = field(default_factory=dict)
    _t0: float | None = None

    def _held(self, name: str, now: float, finding: Finding | None, hold: float) -> Finding | None:
        # The looks come every ``period`` with the timer's jitter: a look up to half a period
        # early counts as on time. Else a first sighting taken late and a look taken early
        # would put the report one period later (up to 2 s after the onset instead of 1.5 s).
        h = self._holds.setdefault(name, _Hold(max(0.0, hold - 0.5 * self.period)))
        return finding if h.update(now, finding is not None) else None

    def update(self, now: float, *, cmd_topic: str, cmd_type: str,
               cmd_subscriptions: Sequence[Endpoint], mission_running: bool, odom_topic: str,
               odom_publishers: Sequence[Endpoint],
               topics: Sequence[tuple[str, Sequence[str]]]) -> list[Finding]:
        """Findings at ``now`` [s]."""
        if self._t0 is None or now < self._t0:
            self._t0 = now
        settled = now - self._t0 >= self.grace
        out = [
            self._held("type_mismatch", now,
                       type_mismatch(cmd_topic, cmd_type, cmd_subscriptions), 0.0),
            self._held("no_subscriber", now,
                       no_subscriber(cmd_topic, cmd_subscriptions, mission_running), self.hold),
            self._held("no_odometry", now,
                       no_odometry(odom_topic, odom_publishers, topics), self.hold),
        ]
        return [f for f in out if f is not None and (settled or f.name == "type_mismatch")]

    def reset(self) -> None:
        self._holds.clear()
        self._t0 = None


def _angle_diff(a: float, b: float) -> float:
    d = a - b
    return math.atan2(math.sin(d), math.cos(d))


@dataclass
class MotionWatch:
    """``no_motion``: a command of motion that odometry does not follow.

    Each control step hands over the command sent ``(v [m/s], w [rad/s])`` (``None`` when
    nothing was sent) and the latest fresh odometry pose (``None`` when stale or absent).
    While motion is commanded, the pose at which it was first commanded is the anchor; once
    odometry has moved :data:`MOVED_DISTANCE` or turned :data:`MOVED_ANGLE` from it, the
    anchor moves there. ``stall_timeout`` [s] without that is a stall: the finding latches
    until :meth:`reset` (a new mission). ``stall_timeout <= 0`` turns the check off.
    """

    stall_timeout: float = DEFAULT_STALL_TIMEOUT
    stalled: Finding | None = None
    _anchor: tuple[float, Pose] | None = None
    _peak: tuple[float, float] = (0.0, 0.0)       # largest |v|, |w| commanded since the anchor

    def reset(self) -> None:
        self.stalled = None
        self._anchor = None
        self._peak = (0.0, 0.0)

    def update(self, now: float, cmd: tuple[float, float] | None,
               pose: Pose | None) -> Finding | None:
        """The finding, once (and as long as) the robot is stalled; else ``None``."""
        if self.stalled is not None:
            return self.stalled
        if self.stall_timeout <= 0.0:
            return None
        moving = cmd is not None and (abs(cmd[0]) >= V_MOVING or abs(cmd[1]) >= W_MOVING)
        if not moving or pose is None or cmd is None:
            self._anchor = None
            self._peak = (0.0, 0.0)
            return None
        if self._anchor is None or now < self._anchor[0]:
            self._anchor, self._peak = (now, pose), (0.0, 0.0)
        t0, p0 = self._anchor
        self._peak = (max(self._peak[0], abs(cmd[0])), max(self._peak[1], abs(cmd[1])))
        dist = math.hypot(pose.x - p0.x, pose.y - p0.y)
        turn = abs(_angle_diff(pose.theta, p0.theta))
        if dist >= MOVED_DISTANCE or turn >= MOVED_ANGLE:
            self._anchor, self._peak = (now, pose), (abs(cmd[0]), abs(cmd[1]))
            return None
        if now - t0 < self.stall_timeout:
            return None
        self.stalled = Finding("no_motion", Level.ERROR, (
            f"no motion: commanded up to |v|={self._peak[0]:.3f} m/s, "
            f"|w|={self._peak[1]:.3f} rad/s "
            f"for {now - t0:.1f} s (stall_timeout {self.stall_timeout:g} s) but odometry moved "
            f"{dist:.4f} m and turned {turn:.4f} rad (motors off, emergency stop, blocked, or the "
            "commands do not reach the robot): robot stopped, mission failed"))
        return self.stalled


@dataclass
class ProgressWatch:
    """``no_progress``: the robot is driven, but the active way-point's error does not shrink.

    Each control step of a running mission hands over the two parts of the error to the
    active way-point, the position error [m] and the heading error [rad] (eq. 10), the
    command's wheel-speed measure ``|v| + c |w|`` [m/s] and a *phase* key (the way-point and
    the follower's approach: a new key restarts the records). The watch keeps the best of each
    error reached in the phase, an error counting as reached once it has been held for
    :data:`HOLD` (the largest of the last second). A step is *progress* when one of them beats
    its best by ``fraction`` of it (the position by at least :data:`PROGRESS_FLOOR`; the
    heading by at least :data:`HEADING_STEP`, and only within :data:`HEADING_NEAR` of the
    way-point). It fails the mission when, for ``timeout`` [s], there was no
    progress *and* the commands drove the wheels at least :data:`DRIVE_FRACTION` of
    ``v_max * timeout`` (the robot is being moved). The finding latches until :meth:`reset`.

    Why these rules:

    - **Records, not rates.** Spinning on the spot, orbiting and limit cycles repeat the errors
      they have already had: they stop making records within one turn or one cycle, however
      much the robot moves. **Held**, because a robot that turns or circles *passes* close to
      the target heading or position on each turn, and may pass a little closer the next time
      by chance; one that converges stays there.
    - **A relative step.** The final convergence is exponential (e ~ e^(-k t)): a step of 10 %
      is crossed every ln(1/0.9)/k, a fraction of a second for the laws' gains, however small
      the error has become, so it always counts. An absolute step alone would stop counting it
      near the goal; no step would let noise count as progress.
    - **Two errors.** A law may have to turn away (a larger heading error) while it closes the
      distance: the position record is progress. At the way-point it may only turn (the
      final alignment, a start at the goal with the wrong heading): there the heading record
      is progress too. Farther away a heading record is not: a robot spinning on the spot
      passes the target heading once a turn, and only the distance tells it is not getting
      anywhere. The heading needs an absolute step as well: the headings a spinning robot
      samples come ever closer to the target heading by chance, in steps far below 0.05 rad.
    - **Driven.** A robot that barely moves (settling at its goal under sensor noise, where Σ
      only dips under the tolerance by chance; the dead band holding it still) is not "moving
      without getting closer"; a robot turning in place or circling drives its wheels at a
      good fraction of ``v_max``.

    Time that the caller marks as not ``active`` (stale odometry: the command is zero) does
    not count. ``timeout <= 0`` turns the check off.

    Attributes:
        longest: the longest time without progress while driven enough to fail, since
            :meth:`reset` [s] (how close the check came to firing: it fires at ``timeout``).
        longest_wait: the longest time without progress, driven or not [s].
    """

    timeout: float = DEFAULT_PROGRESS_TIMEOUT
    fraction: float = DEFAULT_PROGRESS_FRACTION
    v_max: float = 0.2
    stalled: Finding | None = None
    longest: float = 0.0
    longest_wait: float = 0.0
    _key: object = None
    _best: tuple[float, float] = (math.inf, math.inf)
    _window: deque[tuple[float, float, float]] = field(default_factory=deque)
    _since: float | None = None
    _last_t: float | None = None
    _idle_from: float | None = None
    _last_pose: Pose | None = None
    _moved: float = 0.0
    _turned: float = 0.0
    _driven: float = 0.0

    @property
    def min_drive(self) -> float:
        """The wheel travel that makes a wait without progress a failure [m]."""
        return DRIVE_FRACTION * self.v_max * self.timeout

    def reset(self) -> None:
        """A new mission: no finding, no records."""
        self.stalled = None
        self.longest = self.longest_wait = 0.0
        self.restart()

    def restart(self) -> None:
        """A new phase (way-point, resume): the records start over at the next step."""
        self._key = None
        self._best = (math.inf, math.inf)
        self._window.clear()
        self._since = self._last_t = self._idle_from = None
        self._last_pose = None
        self._moved = self._turned = self._driven = 0.0

    def _record(self, now: float, position: float, heading: float) -> bool:
        """Progress at ``now``: the errors held over the last :data:`HOLD` beat the best."""
        w = self._window
        w.append((now, position, heading))
        while w and w[0][0] < now - HOLD - 1e-9:
            w.popleft()
        position, heading = max(e[1] for e in w), max(e[2] for e in w)
        bp, bh = self._best
        if not (math.isfinite(bp) and math.isfinite(bh)):
            self._best = (position, heading)
            return True
        better_p = position <= bp - max(self.fraction * bp, PROGRESS_FLOOR)
        better_h = (heading <= bh - max(self.fraction * bh, HEADING_STEP)
                    and position <= HEADING_NEAR)
        if better_h:
            bh = heading
        if better_p:
            bp = position
        self._best = (bp, bh)
        return better_p or better_h

    def update(self, now: float, key: object, position: float, heading: float, drive: float,
               pose: Pose | None, active: bool = True, where: str = "") -> Finding | None:
        """The finding, once (and as long as) progress has stalled; else ``None``.

        Args:
            now: controller time [s].
            key: the phase (way-point index and approach); a change restarts the records.
            position: the position error to the active way-point [m]; ``heading``: the
                heading error [rad].
            drive: ``|v| + c |w|`` of the command that goes out [m/s].
            pose: the control pose (the distance driven and the angle turned, for the reason).
            active: ``False`` while the robot is held (stale odometry): that time is not
                counted.
            where: the way-point, for the reason (``"way-point 4 of 10 (2.5, 0.9, 0.08)"``).
        """
        if self.stalled is not None:
            return self.stalled
        if self.timeout <= 0.0 or not (math.isfinite(position) and math.isfinite(heading)):
            return None
        if key != self._key or self._since is None or now < self._since:
            self.restart()
            self._key = key
            self._since = now
        if not active:
            if self._idle_from is None:
                self._idle_from = now
            self._last_t = None
            return None
        if self._idle_from is not None:         # held: shift the clock by the time held
            self._since += now - self._idle_from
            self._idle_from = None
            self._last_pose = None
        if self._last_t is not None and now > self._last_t:
            self._driven += abs(drive) * (now - self._last_t)
        self._last_t = now
        if pose is not None:
            if self._last_pose is not None:
                self._moved += math.hypot(pose.x - self._last_pose.x, pose.y - self._last_pose.y)
                self._turned += abs(_angle_diff(pose.theta, self._last_pose.theta))
            self._last_pose = pose
        waited = now - self._since
        if self._record(now, position, heading):
            self._since = now
            self._moved = self._turned = self._driven = 0.0
            return None
        self.longest_wait = max(self.longest_wait, waited)
        if self._driven < self.min_drive:
            return None
        self.longest = max(self.longest, waited)
        if waited < self.timeout:
            return None
        bp, bh = self._best
        self.stalled = Finding("no_progress", Level.ERROR, (
            f"no progress: neither the position error nor the heading error to "
            f"{where or 'the active way-point'} improved by {100 * self.fraction:g} % for "
            f"{waited:.1f} s (progress_timeout {self.timeout:g} s): best {bp:.4g} m and "
            f"{bh:.4g} rad, now {position:.4g} m and {heading:.4g} rad, while the commands "
            f"drove the wheels {self._driven:.2f} m and the robot moved {self._moved:.2f} m "
            f"and turned {self._turned:.2f} rad (spinning, circling or a wrong heading?): "
            "robot stopped, mission failed"))
        return self.stalled


@dataclass
class HealthBoard:
    """The findings in force, and what changed: the node logs a finding when it appears (or
    its reason changes) and when it clears, and publishes the board in ``/diagnostics`` and
    ``~/status``.
    """

    active: dict[str, Finding] = field(default_factory=dict)

    def set(self, findings: Iterable[Finding]) -> tuple[list[Finding], list[Finding]]:
        """Replace the findings; return ``(new or changed, cleared)``."""
        now = {f.name: f for f in findings}
        new = [f for n, f in now.items() if self.active.get(n) != f]
        cleared = [f for n, f in self.active.items() if n not in now]
        self.active = now
        return new, cleared

    @property
    def level(self) -> Level:
        return max((f.level for f in self.active.values()), default=Level.OK)

    def reason(self) -> str:
        """The findings' reasons, worst first (empty when healthy)."""
        fs = sorted(self.active.values(), key=lambda f: (-f.level, f.name))
        return "; ".join(f.reason for f in fs)

    def as_list(self) -> list[dict[str, object]]:
        """For ``~/status``: ``[{"name", "level" ("WARN"/"ERROR"), "reason"}]``."""
        fs = sorted(self.active.values(), key=lambda f: (-f.level, f.name))
        return [{"name": f.name, "level": f.level.name, "reason": f.reason} for f in fs]
