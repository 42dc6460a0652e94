"""What `ros2 run` / `ros2 launch` need from an install, and the shipped config and launch files."""

from __future__ import annotations

import importlib.util
import json
import math
import os
from pathlib import Path
import py_compile
import re
import shutil
import subprocess
import sys

from nav_msgs.msg import Odometry
import pytest
import yaml

from ssmr_control.control.config import CONTROLLER_PARAMS
from ssmr_control.control.robot_config import FAKE_ROBOT_PARAMS
from ssmr_control.orchestration.procs import start_child

from rosutil import REPO, Harness, StatusWatch, start_node, stop_node

PKG = "ssmr_control"
PY = f"python{sys.version_info.major}.{sys.version_info.minor}"
IGNORE = shutil.ignore_patterns(".git", ".venv", "build", "install", "log", "__pycache__", "*.egg-info",
                                ".pytest_cache", ".hypothesis", "bags", "docs", "out", "mutants")


#: What a clean build prints none of: setuptools' deprecations and unknown ``setup()`` options
#: (``tests_require`` was one: "Unknown distribution option").
BUILD_WARNING = re.compile(r".*(deprecat|unknown (distribution )?option).*", re.IGNORECASE)


def _build_warnings(*texts: str) -> list[str]:
    return [m.group(0).strip() for t in texts for m in BUILD_WARNING.finditer(t)]


def test_the_build_warning_check_reports_what_setuptools_prints():
    """The check is live: the lines setuptools prints for an unknown option and a deprecation."""
    assert _build_warnings("dist.py:289: UserWarning: Unknown distribution option: 'tests_require'\n"
                           "SetuptoolsDeprecationWarning: setup.py install is deprecated.\n"
                           "running build\nwarning: build_py: byte-compiling is disabled, skipping.\n") \
        == ["dist.py:289: UserWarning: Unknown distribution option: 'tests_require'",
            "SetuptoolsDeprecationWarning: setup.py install is deprecated."]


def _source_copy(tmp: Path) -> Path:
    src = tmp / "src" / PKG
    shutil.copytree(REPO, src, ignore=IGNORE)
    return src


def _check_layout(prefix: Path) -> None:
    lib = prefix / "lib" / PKG
    for exe in ("controller", "fake_robot"):
        assert (lib / exe).is_file() and os.access(lib / exe, os.X_OK), f"missing {lib / exe}"
    share = prefix / "share" / PKG
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / PKG).is_file()
    for rel in ("package.xml", "launch/sim.launch.py", "launch/robot.launch.py",
                "rviz/ssmr_control.rviz", "config/ssmr_params.yaml",
                "config/missions/paper_case2.yaml", "config/fields/sample_field.yaml"):
        assert (share / rel).is_file(), f"missing {share / rel}"


def test_setup_py_install_gives_the_ros2_run_layout(tmp_path):
    """The install step colcon runs for ament_python (setup.py install with setup.cfg; colcon
    silences setuptools' deprecation of ``setup.py install`` the same way)."""
    src = _source_copy(tmp_path)
    prefix = tmp_path / "install"
    (tmp_path / "egg").mkdir()
    p = subprocess.run(
        [sys.executable, "-W", "ignore:setup.py install is deprecated", "setup.py", "-q", "egg_info", "--egg-base", str(tmp_path / "egg"),
         "build", "--build-base", str(tmp_path / "build"),
         "install", "--prefix", str(prefix), "--record", str(tmp_path / "record.txt"),
         "--single-version-externally-managed"],
        cwd=src, capture_output=True, text=True, timeout=120,
    )
    assert p.returncode == 0, p.stderr[-2000:]
    assert not _build_warnings(p.stdout, p.stderr)
    _check_layout(prefix)
    site = prefix / "lib" / PY / "site-packages"
    env = dict(os.environ, AMENT_PREFIX_PATH=str(prefix), PYTHONPATH=str(site))
    # ament_index finds the package (what `ros2 run` and get_package_share_directory use) ...
    q = subprocess.run([sys.executable, "-c", "from ament_index_python.packages import get_package_share_directory as g;"
                        f"print(g('{PKG}'))"], env=env, capture_output=True, text=True, timeout=30)
    assert q.returncode == 0, q.stderr
    assert Path(q.stdout.strip()) == prefix / "share" / PKG
    # ... and the installed executable runs from the installed tree (a bad parameter: exit 2).
    r = subprocess.run([str(prefix / "lib" / PKG / "controller"), "--ros-args", "-p", "k1:=0.0"],
                       env=env, capture_output=True, text=True, timeout=30)
    assert r.returncode == 2, r.stderr
    assert "k1 must be > 0" in r.stderr
    # ... and the lab is not part of the install
    _check_no_lab(tmp_path, prefix, Path(next(p for p in sys.path if p.endswith("site-packages"))),
                  run=True)


def _colcon() -> list[str] | None:
    exe = os.environ.get("SSMR_COLCON") or shutil.which("colcon") or shutil.which("colcon", path=str(Path(sys.executable).parent))
    return [exe] if exe else None


def _colcon_build(ws: Path, symlink: bool = False) -> Path:
    """``colcon build`` of a copy of this package in the workspace ``ws``: the build succeeds
    without a deprecation or unknown-option warning, and gives the ``ros2 run`` layout.
    Returns the package's install prefix."""
    _source_copy(ws)
    args = ["build", "--base-paths", "src"] + (["--symlink-install"] if symlink else [])
    p = subprocess.run([*_colcon(), *args], cwd=ws, capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
    # setup.py's output is in colcon's (colcon-core alone writes no per-package log files)
    assert not _build_warnings(p.stdout, p.stderr)
    prefix = ws / "install" / PKG
    _check_layout(prefix)
    assert os.access(prefix / "lib" / PKG / "ssmr", os.X_OK), "no ssmr for `ros2 run ssmr_control ssmr`"
    return prefix


_FIND = ("from ssmr_control.io.resources import missions_dir, package_file;"
         "print(missions_dir()); print(package_file('models', 'tb3_ssmr.xml'))")


#: Modules that moved from the runtime to the lab (the batch simulator, the process pool, the
#: studies' figures): an install of the runtime ships none of them.
MOVED_TO_LAB = ("core/batch.py", "core/pool.py", "plotting/studies.py")


def _without_the_lab(venv_site: Path, into: Path) -> Path:
    """A copy of ``venv_site`` (symlinks) without the lab's distribution, its editable finder
    and ``.pth``: the libraries of a machine where only the runtime is installed."""
    into.mkdir()
    for entry in venv_site.iterdir():
        if "ssmr_lab" not in entry.name.lower():
            (into / entry.name).symlink_to(entry)
    return into


def _check_no_lab(ws: Path, prefix: Path, venv_site: Path, run: bool) -> None:
    """The install tree ships no ``ssmr_lab`` (lab/ is neither a colcon package nor a package
    of the runtime's setup.py), and (``run``) none of the modules that moved to the lab, and
    its ``ssmr bench`` (``sim region``, ...) says in one line where it went."""
    shipped = [os.path.join(d, n) for d, dirs, files in os.walk(ws / "install")
               for n in dirs + files if "ssmr_lab" in n.lower()]
    assert shipped == [], shipped
    assert not (ws / "install" / "ssmr_lab").exists()
    if not run:
        return
    site = prefix / "lib" / PY / "site-packages"
    assert (site / PKG / "core" / "sim.py").is_file()
    assert [m for m in MOVED_TO_LAB if (site / PKG / m).exists()] == []
    runtime_only = _without_the_lab(venv_site, ws / "runtime_only_site")
    env = dict(os.environ, AMENT_PREFIX_PATH="", PYTHONPATH=f"{site}:{runtime_only}")
    for argv in (["bench", "latency"], ["sim", "reproduce", "--quick"], ["fleet"],
                 ["sim", "region", "--grid", "3", "--json"]):
        q = subprocess.run([sys.executable, "-S", str(prefix / "lib" / PKG / "ssmr"), *argv],
                           env=env, capture_output=True, text=True, timeout=60, cwd=ws)
        assert q.returncode == 2, (argv, q.stdout, q.stderr)
        assert q.stdout == "" and q.stderr.splitlines() == [
            f"ssmr {' '.join(argv[:2] if argv[0] == 'sim' else argv[:1])}: part of the lab: "
            "lab/ in the repository; `make venv` installs it"], q.stderr


@pytest.mark.skipif(_colcon() is None, reason="colcon is not installed (pip install colcon-ros); set SSMR_COLCON")
@pytest.mark.parametrize("symlink", [False, True], ids=["copy", "symlink-install"])
def test_colcon_build_gives_the_ros2_run_layout_and_finds_its_resources(tmp_path, symlink):
    """``colcon build`` with and without ``--symlink-install``: the ``ros2 run`` layout, and
    the package finds its missions and package data from the install tree, both with the
    workspace sourced (ament index) and without (the install prefix from its own location).
    The lab is not in the install tree, and the install's ``ssmr`` says where its commands
    went."""
    prefix = _colcon_build(tmp_path, symlink)
    site = prefix / "lib" / PY / "site-packages"
    # ``python -S`` with the venv's site-packages on PYTHONPATH: the venv's libraries without
    # its .pth files, so this checkout's editable install cannot shadow the workspace's.
    venv_site = next(p for p in sys.path if p.endswith("site-packages"))
    setup = tmp_path / "install" / "local_setup.sh"
    runs = {  # sourced as a user does (colcon's PYTHONPATH and AMENT_PREFIX_PATH hooks) ...
        "sourced": ["bash", "-c", f". {setup} && PYTHONPATH=$PYTHONPATH:{venv_site} "
                                  f"{sys.executable} -S -c \"{_FIND}\""],
    }
    if not symlink:   # ... and not sourced: only the install's site-packages on the path
        runs["plain"] = [sys.executable, "-S", "-c", _FIND]
    for how, cmd in runs.items():
        env = dict(os.environ, AMENT_PREFIX_PATH="",
                   PYTHONPATH="" if how == "sourced" else f"{site}:{venv_site}")
        q = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=60,
                           cwd=tmp_path)
        assert q.returncode == 0, q.stderr
        missions, model = (Path(x) for x in q.stdout.split())
        assert (missions / "paper_case2.yaml").is_file() and model.is_file()
        # the workspace's package (installed, or symlinked to its src/), never this checkout
        assert str(missions.resolve()).startswith(str(tmp_path)), (how, missions)
        assert str(model.resolve()).startswith(str(tmp_path)), (how, model)
    # (a symlink install's package is found through a .pth file, which ``python -S`` skips)
    _check_no_lab(tmp_path, prefix, Path(venv_site), run=not symlink)


def _sourced_env(ws: Path, no_mujoco: Path) -> dict[str, str]:
    """The environment of a shell that sourced ``ws/install/local_setup.sh`` (and nothing else
    of ROS), with ``no_mujoco`` first on ``PYTHONPATH``: a ``mujoco`` package there that fails
    to import, as on a machine without MuJoCo."""
    (no_mujoco / "mujoco").mkdir(parents=True)
    (no_mujoco / "mujoco" / "__init__.py").write_text('raise ImportError("No module named \'mujoco\'")\n')
    base = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "AMENT_PREFIX_PATH")}
    q = subprocess.run(["bash", "-c", f". {ws / 'install' / 'local_setup.sh'} && env -0"], env=base,
                       capture_output=True, text=True, timeout=60, check=True)
    env = dict(line.split("=", 1) for line in q.stdout.split("\0") if "=" in line)
    env["PYTHONPATH"] = os.pathsep.join([str(no_mujoco), env.get("PYTHONPATH", "")])
    return env


@pytest.mark.dds
@pytest.mark.skipif(_colcon() is None, reason="colcon is not installed (pip install colcon-ros); set SSMR_COLCON")
def test_colcon_workspace_runs_ssmr_and_both_nodes_without_mujoco(tmp_path):
    """A workspace user's view, with MuJoCo absent: from the sourced install tree, what
    ``ros2 run ssmr_control ssmr ...`` runs (``--help``, ``mission coverage``, ``sim mission``),
    the fake robot and the controller closing the loop over DDS; ``plant:=mujoco`` and a
    physics command stop with exit status 2 and one line saying how to install MuJoCo."""
    ws = tmp_path / "ws"
    ws.mkdir()
    prefix = _colcon_build(ws)
    env = _sourced_env(ws, tmp_path / "no_mujoco")
    lib, share = prefix / "lib" / PKG, prefix / "share" / PKG
    python = (lib / "ssmr").read_text().splitlines()[0].removeprefix("#!").strip()

    def run(*argv: str | Path, timeout: float = 120) -> subprocess.CompletedProcess[str]:
        return subprocess.run([str(a) for a in argv], env=env, cwd=tmp_path, capture_output=True,
                              text=True, timeout=timeout)

    # the scripts' interpreter imports the workspace's package, and no mujoco
    q = run(python, "-c", "import ssmr_control; print(ssmr_control.__file__)")
    assert q.returncode == 0 and q.stdout.strip().startswith(str(prefix)), q.stdout + q.stderr
    q = run(python, "-c", "import mujoco")
    assert q.returncode != 0 and "No module named 'mujoco'" in q.stderr, q.stderr
    # ssmr: help, and real commands on the kinematic plant
    q = run(lib / "ssmr", "--help")
    assert q.returncode == 0 and "calibrate" in q.stdout and "identify" in q.stdout, q.stderr
    sweep = tmp_path / "sweep.yaml"
    q = run(lib / "ssmr", "mission", "coverage", share / "config" / "fields" / "sample_field.yaml",
            "--swath", "0.3", "--out", sweep)
    assert q.returncode == 0, q.stderr
    assert len(yaml.safe_load(sweep.read_text())["waypoints"]) > 10
    q = run(lib / "ssmr", "sim", "mission", share / "config" / "missions" / "paper_case1.yaml", "--json")
    assert q.returncode == 0, q.stderr
    summary = json.loads(q.stdout)
    assert summary["completed"] and summary["reached"] == summary["total"] == 10
    # the physics plant without MuJoCo: exit status 2, one line with the install command
    for argv in ((lib / "fake_robot", "--ros-args", "-p", "plant:=mujoco"), (lib / "ssmr", "sim", "plant")):
        q = run(*argv, timeout=60)
        assert q.returncode == 2, (argv, q.stdout, q.stderr)
        lines = q.stderr.strip().splitlines()
        assert len(lines) == 1 and "pip install mujoco" in lines[0], q.stderr
        assert "Traceback" not in q.stdout + q.stderr
    # both nodes from the install tree, over DDS on this module's domain
    mission = share / "config" / "missions" / "paper_case1.yaml"
    ctl = start_child("controller", [str(lib / "controller"), "--ros-args", "-p", f"mission_file:={mission}"],
                      tmp_path / "c.log", env)
    robot = start_child("fake_robot", [str(lib / "fake_robot")], tmp_path / "r.log", env)
    h = Harness("test_workspace_nodes")
    try:
        st = StatusWatch(h)
        odom: list[Odometry] = []
        h.node.create_subscription(Odometry, "odom", odom.append, 10)

        def moved() -> bool:
            return bool(odom) and math.hypot(odom[-1].pose.pose.position.x - odom[0].pose.pose.position.x,
                                             odom[-1].pose.pose.position.y - odom[0].pose.pose.position.y) > 0.05

        assert h.spin_until(lambda: st.last.get("mission") == "paper_case1" and st.last.get("state") == "running"
                            and moved(), 30.0), (tmp_path / "c.log").read_text() + (tmp_path / "r.log").read_text()
    finally:
        h.close()
        codes = ctl.stop(), robot.stop()
    assert codes == (0, 0), (tmp_path / "c.log").read_text() + (tmp_path / "r.log").read_text()


@pytest.mark.parametrize("name", ["sim", "robot"])
def test_launch_file_compiles_and_imports_without_launch(tmp_path, name):
    path = REPO / "launch" / f"{name}.launch.py"
    py_compile.compile(str(path), cfile=str(tmp_path / f"{name}.pyc"), doraise=True)
    spec = importlib.util.spec_from_file_location(f"{name}_launch", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert callable(mod.generate_launch_description)
    # (what they build, with stand-ins for launch: test_launch_respawn.py,
    # test_robot_launch.py)


def test_params_yaml_lists_exactly_the_declared_parameters_with_their_defaults():
    data = yaml.safe_load((REPO / "config" / "ssmr_params.yaml").read_text())
    for node, specs in (("controller", CONTROLLER_PARAMS), ("fake_robot", FAKE_ROBOT_PARAMS)):
        values = data[node]["ros__parameters"]
        assert set(values) == {s.name for s in specs}, node
        for s in specs:
            assert values[s.name] == s.default and type(values[s.name]) is type(s.default), (node, s.name)


def test_params_yaml_is_what_the_parameter_specs_render():
    """Descriptions, ranges and read-only flags too: the file is regenerated, not hand-kept."""
    from ssmr_control.control.config import render_params_yaml

    assert (REPO / "config" / "ssmr_params.yaml").read_text() == render_params_yaml()


@pytest.mark.dds
def test_nodes_start_with_the_params_file(tmp_path):
    """Both nodes accept config/ssmr_params.yaml as it is (types, ranges, read-only flags)."""
    pf = ["--params-file", str(REPO / "config" / "ssmr_params.yaml")]
    mission = REPO / "config" / "missions" / "paper_case1.yaml"
    ctl = start_node("controller", [f"mission_file:={mission}", "autostart:=false"], tmp_path / "c.log", pf)
    robot = start_node("fake_robot", [], tmp_path / "r.log", pf)
    h = Harness("test_params_file")
    try:
        st = StatusWatch(h)
        odom = []
        h.node.create_subscription(Odometry, "odom", odom.append, 10)
        assert h.spin_until(lambda: st.last.get("mission") == "paper_case1" and odom, 20.0), \
            (tmp_path / "c.log").read_text() + (tmp_path / "r.log").read_text()
        assert st.last["law"] == "robust" and st.last["state"] == "idle"
    finally:
        h.close()
        assert stop_node(ctl) == 0 and stop_node(robot) == 0
