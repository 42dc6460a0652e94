"""Test-wide setup.

DDS must stay on loopback on this machine: every process that may touch rclpy runs with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and its own ``ROS_DOMAIN_ID``. We set both here,
before anything imports rclpy, and child processes inherit them.
"""

from __future__ import annotations

import atexit
from collections import Counter
import fcntl
import itertools
import json
import os
from pathlib import Path
import shutil
import signal
import sys
import tempfile
import time
from typing import Iterator

from hypothesis import settings
import pytest

# pytest caches the assertion-rewritten test modules in test/__pycache__ (gitignored) only while
# bytecode writing is on. Where the environment turns it off (PYTHONDONTWRITEBYTECODE=1, as the
# development machine does), every worker rewrote all test modules again on every run: about 3 s
# of each worker's collection. This process's own cache only; child processes keep the setting.
sys.dont_write_bytecode = False

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
#: The suite's domains: a range kept free of manual runs (101 is the top safe id on Linux).
_DOMAINS = range(61, 102)
# Each test module claims a domain of its own when it starts (``_claim_domain``), whatever the
# caller exported, unless SSMR_TEST_DOMAIN_ID puts every module on that one. Until then (no
# node runs outside a module) the process sits on a domain of the range chosen by its pid.
os.environ["ROS_DOMAIN_ID"] = os.environ.get("SSMR_TEST_DOMAIN_ID",
                                             str(_DOMAINS[os.getpid() % len(_DOMAINS)]))
os.environ.setdefault("MPLBACKEND", "Agg")
# The controller keeps its mission progress under ROS_HOME: the suite never reads or leaves one
# in the user's ~/.ros, and each test gets its own (the autouse fixture below), so a mission
# interrupted in one test is never resumed in another.
os.environ["ROS_HOME"] = tempfile.mkdtemp(prefix="ssmr_test_ros_home_")
atexit.register(shutil.rmtree, os.environ["ROS_HOME"], True)

# Property tests draw the same examples on every run (``derandomize``): the suite gives the same
# verdict twice, and a failure reproduces. ``HYPOTHESIS_PROFILE=explore`` draws new examples
# (and more of them) to hunt for new counterexamples.
settings.register_profile("suite", derandomize=True, database=None)
settings.register_profile("explore", max_examples=500)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "suite"))

REPO = Path(__file__).resolve().parents[1]
MISSIONS = REPO / "config" / "missions"

if str(REPO) not in sys.path:  # the package is installed editable; this is only a fallback
    sys.path.insert(0, str(REPO))


@pytest.fixture(autouse=True)
def _own_ros_home(tmp_path_factory: pytest.TempPathFactory,
                  monkeypatch: pytest.MonkeyPatch) -> None:
    """Each test's node children get a ROS_HOME of their own (mission progress files)."""
    monkeypatch.setenv("ROS_HOME", str(tmp_path_factory.mktemp("ros_home")))


_BASE_DOMAIN = int(os.environ["ROS_DOMAIN_ID"])
_MODULE_COUNT = itertools.count()
#: One lock file per domain, shared by every run of the suite on this machine. A module holds
#: its domain's lock while it runs, so no two modules that run at once share a domain: not two
#: workers of one run, and not two runs started side by side (a pid-chosen domain could meet).
#: (``SSMR_TEST_LOCK_DIR`` moves it: the suite's own tests of this rule use a private one.)
_LOCK_DIR = Path(os.environ.get("SSMR_TEST_LOCK_DIR",
                                Path(tempfile.gettempdir()) / "ssmr_test_domains"))
#: How often a module that found every domain taken looks again [s].
_CLAIM_POLL = 0.2


def _claim_domain(start: int) -> tuple[int, int]:
    """The first free domain of ``_DOMAINS`` from index ``start`` on, and the descriptor that
    holds its lock (closing it frees the domain; so does this process's death). Waits while all
    41 are taken.
    """
    _LOCK_DIR.mkdir(mode=0o777, exist_ok=True)
    n = len(_DOMAINS)
    while True:
        for i in range(n):
            domain = _DOMAINS[(start + i) % n]
            # non-inheritable (PEP 446): a node a test starts never holds the lock
            fd = os.open(_LOCK_DIR / f"{domain}.lock", os.O_CREAT | os.O_RDWR, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                continue
            return domain, fd
        time.sleep(_CLAIM_POLL)


def _children() -> set[int]:
    """Live direct children of this pytest process (the nodes that tests started)."""
    me, out = os.getpid(), set()
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == me and fields[0] != "Z" and not _is_resource_tracker(d):
            out.add(int(d))
    return out


def _is_resource_tracker(pid: str) -> bool:
    """multiprocessing's resource tracker (started by a spawned pool) lives as long as pytest
    and ignores SIGTERM: it is not a node a test left behind."""
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return b"multiprocessing.resource_tracker" in f.read()
    except OSError:
        return False


def _stop(pids: set[int]) -> None:
    for sig, wait in ((signal.SIGTERM, 3.0), (signal.SIGKILL, 1.0)):
        live = set()
        for pid in pids:
            try:
                os.kill(pid, sig)
                live.add(pid)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + wait
        while live and time.monotonic() < deadline:
            for pid in list(live):
                try:
                    if os.waitpid(pid, os.WNOHANG)[0] == pid:
                        live.discard(pid)
                except ChildProcessError:
                    live.discard(pid)
            time.sleep(0.05)
        pids = live


@pytest.fixture(scope="module", autouse=True)
def _own_domain_and_no_leftovers() -> Iterator[None]:
    """Each test module runs on a ROS domain of its own, locked for it (``_claim_domain``), and
    any node it started that is still running afterwards (a test that failed before its cleanup)
    is stopped: a node left behind can never talk to the next module's nodes."""
    k = next(_MODULE_COUNT)
    lock = -1
    if "SSMR_TEST_DOMAIN_ID" in os.environ:
        domain = _BASE_DOMAIN
    else:
        # spread the first choices (pid and module count) so that claims rarely contend
        domain, lock = _claim_domain(_BASE_DOMAIN - _DOMAINS[0] + 7 * k)
    old = os.environ["ROS_DOMAIN_ID"]
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    before = _children()
    try:
        yield
    finally:
        os.environ["ROS_DOMAIN_ID"] = old
        left = _children() - before
        if left:
            _stop(left)
        if lock >= 0:
            os.close(lock)


# Workers per core, beyond one each. Most of a DDS test's wall time is spent waiting (discovery,
# timers, missions in real time): with one worker per core, make test kept the two cores of the
# development machine 53 % busy (357 CPU-s in 335 s); one worker more took it from 334 s to 281 s.
_EXTRA_WORKERS = 1
_MAX_WORKERS = 8


def pytest_configure(config: pytest.Config) -> None:
    """Run on every core by default, each module's DDS tests one after another on one worker.

    With pytest-xdist installed and no ``-n`` given, the suite runs as ``-n N --dist
    loadgroup``, N one more than the cores (at most ``_MAX_WORKERS``). The tests that start no
    DDS process spread over the workers one by one. The tests marked ``dds`` of one module form
    one group, which one worker runs in order: they share the module's domain and some of its
    fixtures. Several modules' DDS tests may run at once on several workers, each on a domain of
    its own (``_claim_domain``), so they never see each other's participants. ``-n 0`` (or
    ``-p no:xdist``) runs everything in this process.
    """
    opt = config.option
    if hasattr(config, "workerinput"):
        # A worker parses the command line again, without the default set below: the group
        # names reach the test ids (which is how loadgroup keeps a group on one worker) only
        # if the worker knows the distribution is loadgroup.
        if config.workerinput.get("ssmr_loadgroup"):
            opt.loadgroup = True
        return
    if (not config.pluginmanager.hasplugin("xdist") or opt.numprocesses is not None
            or opt.collectonly or opt.usepdb):
        return
    n = int(config.hook.pytest_xdist_auto_num_workers(config=config))
    if n < 2:
        return
    n = min(n + _EXTRA_WORKERS, _MAX_WORKERS)
    opt.numprocesses, opt.dist, opt.tx = n, "loadgroup", ["popen"] * n
    # The work goes out in the collection's order (pytest_collection_modifyitems), not by size.
    opt.loadscopereorder = False


@pytest.hookimpl(optionalhook=True)
def pytest_configure_node(node) -> None:  # type: ignore[no-untyped-def]
    """Tell each xdist worker whether the run distributes by group (see pytest_configure)."""
    node.workerinput["ssmr_loadgroup"] = getattr(node.config.option, "dist", None) == "loadgroup"


def pytest_terminal_summary(terminalreporter, exitstatus, config) -> None:  # type: ignore[no-untyped-def]
    """After a session that ran test_code_size.py, print the size report (code_size.py)."""
    ran = any(getattr(r, "nodeid", "").startswith("test/test_code_size.py")
              for reports in terminalreporter.stats.values() for r in reports)
    if ran and not hasattr(config, "workerinput"):
        from code_size import report

        terminalreporter.write_sep("-", "size of the runtime and the lab")
        terminalreporter.write_line(report())


#: A mutant's tests (make mutation, docs/testing.md): the quickest that reach it, up to this
#: much of their time in mutmut's timing run [s] (``SSMR_MUTANT_BUDGET`` changes it).
MUTANT_BUDGET = float(os.environ.get("SSMR_MUTANT_BUDGET", "3.0"))


def _mutant_selection(config: pytest.Config, items: list[pytest.Item]) -> None:
    """A mutant's run stops at its first failure: the quickest tests go first, as timed by
    mutmut, and only as many as fit in ``MUTANT_BUDGET`` (at least one)."""
    stats = json.loads((REPO / "mutmut-stats.json").read_text())["duration_by_test"]
    items.sort(key=lambda it: stats.get(it.nodeid, 0.0))
    total, keep = 0.0, 0
    for keep, it in enumerate(items):
        total += stats.get(it.nodeid, 0.0)
        if keep and total > MUTANT_BUDGET:
            break
    else:
        return
    config.hook.pytest_deselected(items=items[keep:])
    del items[keep:]


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Every ``dds`` test joins its module's xdist group ``dds-<module>`` (one worker runs a
    group in order).

    When the run is distributed, the DDS groups come first, the larger ones first, and the
    other tests after them: a DDS module takes seconds of wall time per test and cannot be
    split, so starting it late would leave the other workers idle at the end.
    """
    if os.environ.get("MUTANT_UNDER_TEST", "").partition("__mutmut_")[2]:
        _mutant_selection(config, items)
    size: Counter[str] = Counter()
    for item in items:
        if item.get_closest_marker("dds") is not None:
            item.add_marker(pytest.mark.xdist_group(f"dds-{item.path.stem}"))
            size[item.path.stem] += 1
    # (without xdist, ``-p no:xdist``, there is no ``dist`` option at all)
    if getattr(config.option, "loadgroup", False) or getattr(config.option, "dist",
                                                             None) == "loadgroup":
        items.sort(key=lambda it: -size[it.path.stem] if it.get_closest_marker("dds") else 1)
