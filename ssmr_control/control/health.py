"""Loud failures: detectors for the ways a robot silently does not move. No ROS here.

The node feeds these state machines with times [s] and facts it reads from the ROS graph and
its own loop; they say what is wrong, how badly and why. Four findings:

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
``no_odometry``    WARN     nothing publishes ``nav_msgs/msg/Odometry`` on the resolved
                            odometry topic; the reason names it and the odometry topics
                            that do exist (the same topic under another namespace)
=================  =======  ===========================================================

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

from dataclasses import dataclass, field
from enum import IntEnum
import math
from typing import Iterable, Sequence

from ssmr_control.core.transforms import Pose

__all__ = [
    "Level", "Finding", "Endpoint", "TWIST", "TWIST_STAMPED", "ODOMETRY", "GRAPH_PERIOD",
    "GRAPH_HOLD", "STARTUP_GRACE", "V_MOVING", "W_MOVING", "MOVED_DISTANCE", "MOVED_ANGLE",
    "DEFAULT_STALL_TIMEOUT",
    "type_mismatch", "no_subscriber", "no_odometry", "GraphHealth", "MotionWatch", "HealthBoard",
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
