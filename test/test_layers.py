"""The package's layers import one way, and the pure layers import no ROS.

Read from the source with :mod:`ast` (function-level imports included), so a lazy import
cannot hide a dependency. The layer of a module is its first package under
``ssmr_control``. The order (README, Layout)::

    core <- coverage <- evaluation <- io (+ plotting) <- sim <- control <- ros <- orchestration <- cli
         <- lab

The lab (``lab/ssmr_lab``: bench, paper, fleet, ...) is a layer above ``cli``: it may import
every layer of the runtime, and no runtime module imports it (``ssmr`` finds the lab's commands
through entry points). Within the lab only its ``cli`` imports its ``cli``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "ssmr_control"
LAB = Path(__file__).resolve().parents[1] / "lab" / "ssmr_lab"

PURE = {"core", "coverage", "sim", "control", "evaluation", "io", "plotting"}
#: layer -> the layers it may import (itself always).
ALLOWED: dict[str, set[str]] = {
    "core": set(),
    "coverage": {"core"},
    "evaluation": {"core", "coverage"},
    "io": {"core", "coverage", "evaluation"},
    "plotting": {"core", "coverage", "evaluation", "io"},
    "sim": {"core", "coverage", "evaluation", "io"},
    "control": {"core", "coverage", "evaluation", "io", "sim"},
}
ALLOWED["ros"] = PURE - {"ros"}
ALLOWED["orchestration"] = ALLOWED["ros"] | {"ros"}
ALLOWED["cli"] = ALLOWED["orchestration"] | {"orchestration"}
ALLOWED["models"] = set()
#: The lab imports every runtime layer (bench times the command line too).
ALLOWED["lab"] = set(ALLOWED) | {"cli"}
#: Top-level names that mean ROS: rclpy and the message packages.
ROS = {"rclpy", "geometry_msgs", "nav_msgs", "sensor_msgs", "std_msgs", "std_srvs",
       "rcl_interfaces", "rosgraph_msgs", "diagnostic_msgs", "visualization_msgs", "tf2_msgs",
       "builtin_interfaces", "launch", "launch_ros"}


def _layer(path: Path) -> str:
    return path.relative_to(PKG).parts[0]


def _imports(path: Path, root: Path = PKG, name: str = "ssmr_control") -> list[tuple[int, str]]:
    """``(line, absolute module)`` of every import in the file (of package ``name`` at
    ``root``)."""
    tree = ast.parse(path.read_text(), str(path))
    pkg = [name, *path.relative_to(root).parts[:-1]]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg[: len(pkg) - node.level + 1]
                out.append((node.lineno, ".".join(base + ([node.module] if node.module else []))))
            else:
                out.append((node.lineno, node.module or ""))
    return out


MODULES = sorted(p for p in PKG.rglob("*.py") if p.parent != PKG)
LAB_MODULES = sorted(LAB.rglob("*.py"))


def test_every_module_belongs_to_a_known_layer():
    layers = {_layer(p) for p in MODULES}
    assert layers <= set(ALLOWED), f"modules outside the layers: {sorted(layers - set(ALLOWED))}"
    loose = sorted(p.name for p in PKG.glob("*.py") if p.name != "__init__.py")
    assert not loose, f"modules loose at the package root: {loose}"


def violations(layer: str, imports: list[tuple[int, str]]) -> list[str]:
    """What breaks the rules among ``imports`` of a module in ``layer``."""
    bad = []
    for line, mod in imports:
        parts = mod.split(".")
        if parts[0] == "ssmr_lab" and layer != "lab":
            bad.append(f"line {line}: {mod} (the runtime imports no lab module)")
        if parts[0] == "ssmr_control" and len(parts) > 1:
            target = parts[1]
            if target != layer and target not in ALLOWED[layer]:
                bad.append(f"line {line}: {mod} ({layer} may import {sorted(ALLOWED[layer])})")
        if layer in PURE and parts[0] in ROS:
            bad.append(f"line {line}: {mod} (the {layer} layer imports no ROS)")
    return bad


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PKG)))
def test_imports_run_one_way(path):
    bad = violations(_layer(path), _imports(path))
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("path", LAB_MODULES, ids=lambda p: str(p.relative_to(LAB)))
def test_the_lab_imports_the_runtime_and_only_its_cli_imports_its_cli(path):
    imports = _imports(path, LAB, "ssmr_lab")
    bad = violations("lab", imports)
    if path.relative_to(LAB).parts[0] != "cli":
        bad += [f"line {line}: {mod} (only the lab's cli imports the lab's cli)"
                for line, mod in imports if mod.split(".")[:2] == ["ssmr_lab", "cli"]]
    assert not bad, "\n".join(bad)


def test_the_runtime_finds_the_lab_only_through_entry_points():
    """No runtime module imports ``ssmr_lab``, and the runtime's cli names none of the lab's
    modules, not even in a string (``importlib.import_module``): ``ssmr`` loads the lab's
    commands from the ``ssmr_control.commands`` entry points."""
    assert LAB_MODULES, f"no lab at {LAB}"
    assert not (PKG / "bench").exists() and not (PKG / "paper").exists()
    for path in MODULES:
        assert not [m for _, m in _imports(path) if m.split(".")[0] == "ssmr_lab"], path
    for path in sorted((PKG / "cli").glob("*.py")):
        names = [n.value for n in ast.walk(ast.parse(path.read_text()))
                 if isinstance(n, ast.Constant) and isinstance(n.value, str)
                 and n.value.split(".")[0].split(":")[0] == "ssmr_lab"]
        assert names == [], f"{path}: {names}"


def test_the_checker_reports_a_forbidden_import():
    """The rule is live: a core module importing the ROS layer or rclpy is reported, as is
    sim importing control; control importing sim is allowed."""
    assert len(violations("core", [(1, "ssmr_control.ros.controller"), (2, "rclpy.node")])) == 2
    assert len(violations("sim", [(1, "ssmr_control.control.step")])) == 1
    assert violations("control", [(1, "ssmr_control.sim.plant"), (2, "numpy")]) == []
    # the coverage geometry sits between core and evaluation: one way only
    assert len(violations("coverage", [(1, "ssmr_control.evaluation.run")])) == 1
    assert violations("evaluation", [(1, "ssmr_control.coverage.sweep")]) == []
    # the runtime's cli may not import the lab; the lab may import the runtime's cli
    assert len(violations("cli", [(1, "ssmr_lab.bench.stats")])) == 1
    assert violations("lab", [(1, "ssmr_control.cli.main"), (2, "ssmr_lab.paper")]) == []


def test_the_controller_node_imports_no_plant_fault_or_test_loop_module():
    """In a fresh interpreter, ``import ssmr_control.ros.controller`` loads neither MuJoCo nor
    a plant, fault or closed-loop module (the fake robot's parameters live apart from the
    controller's: control/robot_config.py). Prints the closure's size."""
    import subprocess
    import sys

    code = ("import sys, json; import ssmr_control.ros.controller; "
            "print(json.dumps(sorted(m for m in sys.modules "
            "if m == 'mujoco' or m.startswith(('ssmr_control', 'mujoco.')))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    import json

    mods = json.loads(out.strip().splitlines()[-1])
    print(f"import ssmr_control.ros.controller loads {len(mods)} modules of the package")
    assert "mujoco" not in mods
    bad = [m for m in mods if m.startswith("ssmr_control.sim") or "fault" in m
           or "closedloop" in m or "robot_config" in m]
    assert bad == [], bad
    assert "ssmr_control.control.step" in mods       # the walk saw the controller's own


def test_the_fake_robot_builds_its_plant_from_the_sim_layer_not_the_test_loop():
    import subprocess
    import sys

    code = ("import sys; import ssmr_control.ros.fake_robot; "
            "print(sorted(m for m in sys.modules if m.startswith('ssmr_control')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    assert "ssmr_control.sim.build" in out and "closedloop" not in out, out
