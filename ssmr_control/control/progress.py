"""Mission progress on disk, so that a restarted controller resumes instead of driving back.

No ROS here. The controller keeps one small JSON file per node: the active way-point of
Algorithm 1 (the follower's index), a content hash of the mission it belongs to, and how the
last run ended::

    {"format": "ssmr_control.progress", "version": 1, "mission_hash": "<sha256 hex>",
     "mission": "paper_case2", "index": 3, "total": 6, "state": "running", "end": null}

``end`` is ``null`` while the controller runs: a run that is killed (SIGKILL, a crash, a power
loss) leaves it so. A clean end writes it: ``"SIGINT"``, ``"SIGTERM"`` or ``"shutdown"`` (the
process was stopped), ``"stop"`` (``~/stop``, with the state ``stopped``); the mission's own end
is its state (``succeeded``, ``failed``). A file without ``end`` (older) counts as unclean.

Writes are atomic: the record goes to a temporary file in the same directory, is fsynced,
renamed over the old file (``os.replace``, atomic on POSIX) and the directory is fsynced, so a
crash at any instant leaves either the old record or the new one, never a torn file.

Reading never raises: :func:`load_progress` returns a :class:`Resume` verdict, one of

- ``resume``: same mission, running or paused at way-point ``index`` and the run did not end
  cleanly (a crash): continue from there;
- ``halted``: same mission, running or paused at way-point ``index`` when the process was
  stopped cleanly (SIGINT, SIGTERM): an operator's stop; the controller waits at ``index``
  (paused: ``~/resume`` continues there, ``~/start`` starts over);
- ``ended``: same mission, already ended (succeeded, failed, or ``~/stop``): the controller
  waits for ``~/start``, which starts it fresh;
- ``different``: the file belongs to another mission (warn, start fresh);
- ``corrupt``: unreadable, not JSON, wrong fields or an index out of range (warn, start fresh);
- ``missing``: no file (start fresh).

The mission hash (:func:`mission_hash`) is the SHA-256 of a canonical JSON dump of the
way-points and the two tolerances in effect (epsilon and the goal's Sigma of Algorithm 1):
the same mission file gives the same hash in every process, and any change to a way-point
or a tolerance gives another. The name is not part of it (renaming changes no motion).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
import hashlib
import json
import os
from pathlib import Path
import re
import tempfile
from typing import Any, Mapping, Sequence

from ssmr_control.core.transforms import Pose

__all__ = [
    "FORMAT", "VERSION", "MAX_BYTES", "CLEAN_ENDS", "Outcome", "Progress", "Resume",
    "mission_hash",
    "default_state_path", "ros_home", "write_progress", "load_progress", "clear_progress",
    "ProgressKeeper",
]

#: Marker and version of the file layout.
FORMAT = "ssmr_control.progress"
VERSION = 1
#: A progress file is a few hundred bytes; anything larger than this is not ours [bytes].
MAX_BYTES = 65536
#: States in which the saved index is where to continue.
_ACTIVE_STATES = ("running", "paused")
_STATES = (*_ACTIVE_STATES, "succeeded", "failed", "stopped")
#: The values of ``end``: how a run ended cleanly (``""`` in :class:`Progress`: it did not).
CLEAN_ENDS = ("SIGINT", "SIGTERM", "shutdown", "stop")


def _canonical_float(v: float) -> float:
    """``-0.0`` and ``0.0`` hash alike; everything else is kept to the last bit."""
    return float(v) + 0.0


def mission_hash(waypoints: Sequence[Pose], tolerance: float, goal_tolerance: float) -> str:
    """SHA-256 (hex) of the way-points ``(x [m], y [m], theta [rad])`` and the tolerances
    (epsilon and the goal tolerance of Algorithm 1 [-]) in a canonical JSON form.
    """
    doc = {
        "waypoints": [[_canonical_float(c) for c in (w.x, w.y, w.theta)] for w in waypoints],
        "tolerance": _canonical_float(tolerance),
        "goal_tolerance": _canonical_float(goal_tolerance),
    }
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def ros_home(env: Mapping[str, str] | None = None) -> Path:
    """``$ROS_HOME``, else ``~/.ros`` (the ROS 2 convention for logs and state)."""
    env = os.environ if env is None else env
    home = env.get("ROS_HOME", "").strip()
    return Path(home).expanduser() if home else Path("~/.ros").expanduser()


def default_state_path(node_fqn: str, env: Mapping[str, str] | None = None,
                       domain_id: int = 0) -> Path:
    """``<ROS_HOME>/ssmr_control/domain<id>/<node>.progress.json`` for a node's fully qualified
    name and its ROS domain: one file per node, so that two controllers never share one.

    ``/robot1/controller`` becomes ``robot1.controller``: ROS names hold only letters, digits,
    ``_`` and ``/``, so mapping ``/`` to ``.`` keeps two nodes apart; anything else becomes ``_``.
    The domain keeps apart two robots whose controllers have the same name, each on its own
    ``ROS_DOMAIN_ID`` (one remote PC for several TurtleBots).
    """
    stem = re.sub(r"[^A-Za-z0-9_.]", "_", node_fqn.strip("/").replace("/", ".")) or "node"
    return ros_home(env) / "ssmr_control" / f"domain{int(domain_id)}" / f"{stem}.progress.json"


@dataclass(frozen=True)
class Progress:
    """One saved record.

    Attributes:
        mission_hash: :func:`mission_hash` of the mission the index belongs to.
        index: the active way-point, from 0 (the follower's index, Algorithm 1).
        total: the mission's number of way-points.
        state: ``running``, ``paused`` (active) or ``succeeded``, ``failed``, ``stopped``
            (ended).
        mission: the mission's name, for people reading the file.
        end: how the run ended cleanly (:data:`CLEAN_ENDS`), ``""`` while it runs (and after a
            crash).
    """

    mission_hash: str
    index: int
    total: int
    state: str = "running"
    mission: str = ""
    end: str = ""

    def to_json(self) -> str:
        return json.dumps({
            "format": FORMAT, "version": VERSION, "mission_hash": self.mission_hash,
            "mission": self.mission, "index": self.index, "total": self.total, "state": self.state,
            "end": self.end or None,
        }, sort_keys=True) + "\n"


class Outcome(str, Enum):
    """What :func:`load_progress` found."""

    RESUME = "resume"
    HALTED = "halted"
    ENDED = "ended"
    DIFFERENT = "different"
    CORRUPT = "corrupt"
    MISSING = "missing"


@dataclass(frozen=True)
class Resume:
    """The verdict on a state file.

    Attributes:
        outcome: see :class:`Outcome`.
        index: the way-point to start at (0 unless ``outcome`` is ``resume``).
        reason: one line for the log, naming the file.
        saved: the record read, when there was a valid one.
    """

    outcome: Outcome
    index: int
    reason: str
    saved: Progress | None = None

    @property
    def warn(self) -> bool:
        """A verdict the operator should see as a warning (the mission starts fresh)."""
        return self.outcome in (Outcome.DIFFERENT, Outcome.CORRUPT)


def _fsync_dir(directory: Path) -> None:
    """Make a rename durable (POSIX); a file system that cannot fsync a directory is let be."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_progress(path: str | Path, record: Progress) -> None:
    """Replace ``path`` with ``record`` atomically (temp file, fsync, rename, fsync the dir).

    Creates the directory. On any error the old file is untouched, the temporary file is
    removed, and the error is raised (:class:`OSError`): the caller logs it and goes on.
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    data = record.to_json().encode("utf-8")
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view):]
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, p)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    _fsync_dir(p.parent)


def clear_progress(path: str | Path) -> None:
    """Remove the state file (the next start is fresh); a missing file is fine."""
    p = Path(path)
    try:
        p.unlink()
    except FileNotFoundError:
        return
    _fsync_dir(p.parent)


def _int(value: Any) -> int | None:
    return value if isinstance(value, int) and not isinstance(value, bool) else None


def _parse(text: str) -> Progress | str:
    """The record in ``text``, or why it is not one."""
    try:
        doc = json.loads(text)
    except ValueError as exc:
        return f"not JSON ({exc})"
    if not isinstance(doc, dict):
        return f"expected a JSON object, got {type(doc).__name__}"
    if doc.get("format") != FORMAT:
        return f"field 'format' is {doc.get('format')!r}, expected {FORMAT!r}"
    if doc.get("version") != VERSION:
        return f"field 'version' is {doc.get('version')!r}, expected {VERSION}"
    h = doc.get("mission_hash")
    if not isinstance(h, str) or not re.fullmatch(r"[0-9a-f]{64}", h):
        return "field 'mission_hash' is not a SHA-256 hex digest"
    index, total = _int(doc.get("index")), _int(doc.get("total"))
    if total is None or total < 1:
        return f"field 'total' must be an integer >= 1, got {doc.get('total')!r}"
    if index is None or not 0 <= index < total:
        return f"field 'index' must be an integer in [0, {total - 1}], got {doc.get('index')!r}"
    state = doc.get("state")
    if state not in _STATES:
        return f"field 'state' must be one of {', '.join(_STATES)}, got {state!r}"
    name = doc.get("mission", "")
    if not isinstance(name, str):
        return "field 'mission' must be a string"
    end = doc.get("end")
    if end is not None and end not in CLEAN_ENDS:
        return f"field 'end' must be null or one of {', '.join(CLEAN_ENDS)}, got {end!r}"
    return Progress(h, index, total, state, name, end or "")


def load_progress(path: str | Path, expected_hash: str, total: int) -> Resume:
    """Judge the state file against the mission about to run (hash and way-point count).

    Never raises: an unreadable or malformed file is ``corrupt``, another mission's record
    is ``different``, no file is ``missing``.
    """
    p = Path(path)
    try:
        with open(p, "rb") as f:
            raw = f.read(MAX_BYTES + 1)
    except FileNotFoundError:
        return Resume(Outcome.MISSING, 0, f"no state file {p}: starting the mission fresh")
    except OSError as exc:
        return Resume(Outcome.CORRUPT, 0, f"state file {p} cannot be read ({exc}): starting fresh")
    if len(raw) > MAX_BYTES:
        return Resume(Outcome.CORRUPT, 0, f"state file {p} is larger than {MAX_BYTES} bytes: "
                      "starting fresh")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        return Resume(Outcome.CORRUPT, 0, f"state file {p} is not UTF-8 text: starting fresh")
    rec = _parse(text)
    if isinstance(rec, str):
        return Resume(Outcome.CORRUPT, 0, f"state file {p} is corrupt: {rec}; starting fresh")
    if rec.mission_hash != expected_hash or rec.total != total:
        return Resume(Outcome.DIFFERENT, 0, f"state file {p} belongs to another mission "
                      f"({rec.mission or 'unnamed'}, {rec.total} way-points, hash "
                      f"{rec.mission_hash[:12]}): starting fresh", rec)
    name = rec.mission or "unnamed"
    if rec.state not in _ACTIVE_STATES:
        how = "~/stop" if rec.state == "stopped" else rec.state
        return Resume(Outcome.ENDED, 0, f"state file {p}: mission {name} had ended ({how}): "
                      "waiting for ~/start", rec)
    if rec.end:
        return Resume(Outcome.HALTED, rec.index, f"state file {p}: mission {name} was "
                      f"stopped cleanly ({rec.end}) at way-point {rec.index} of {rec.total}: "
                      "waiting", rec)
    return Resume(Outcome.RESUME, rec.index, f"state file {p}: resuming mission "
                  f"{name} at way-point {rec.index} of {rec.total}", rec)


class ProgressKeeper:
    """The node's side of the file: write on change only, never raise, remember the error.

    Args:
        path: the state file.
        enabled: ``False`` (``resume:=false``) turns every call into a no-op.
    """

    def __init__(self, path: str | Path, enabled: bool = True) -> None:
        self.path = Path(path)
        self.enabled = enabled
        self.error: str | None = None
        self._last: Progress | None = None

    def load(self, expected_hash: str, total: int) -> Resume | None:
        """The verdict on the file for this mission (``None`` when disabled)."""
        return load_progress(self.path, expected_hash, total) if self.enabled else None

    def save(self, record: Progress) -> str | None:
        """Write ``record`` unless it is the one written last. Returns a new error message
        (to log once), else ``None``; the error is kept in :attr:`error` until a write works.
        """
        if not self.enabled or record == self._last:
            return None
        try:
            write_progress(self.path, record)
        except OSError as exc:
            first = self.error is None
            self.error = f"cannot write the state file {self.path}: {exc}"
            return self.error if first else None
        self._last, self.error = record, None
        return None

    def clear(self) -> str | None:
        """Remove the file (the mission was stopped); an error message, else ``None``."""
        if not self.enabled:
            return None
        self._last = None
        try:
            clear_progress(self.path)
        except OSError as exc:
            return f"cannot remove the state file {self.path}: {exc}"
        return None
