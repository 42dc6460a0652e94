"""package.xml declares what the code imports (read with :mod:`ast`, lazy imports included).

Every top-level module that the package, its launch file and its tests import is one of:
the standard library, the package itself (or a test helper), a Python library with its
rosdep key (``PYTHON_KEYS``), a library pip installs (``PIP_ONLY``: package.xml says so in
a comment), or a ROS package, which package.xml must declare by its own name. A new import
that is none of these fails here until it is declared or classified.
"""

from __future__ import annotations

import ast
from pathlib import Path
import re
import sys
import xml.etree.ElementTree as ET

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE_XML = REPO / "package.xml"

#: Python libraries (not ROS packages) and their rosdep keys.
PYTHON_KEYS = {"numpy": "python3-numpy", "yaml": "python3-yaml",
               "matplotlib": "python3-matplotlib", "tqdm": "python3-tqdm",
               "shapely": "python3-shapely", "pytest": "python3-pytest",
               "hypothesis": "python3-hypothesis"}
#: Not in rosdep (or optional): package.xml names them in a comment, the README says how to
#: install them. mutmut is the mutation-testing tool of ``make mutation`` only.
PIP_ONLY = {"rosbags", "mcap", "mujoco", "mutmut"}


def top_level_imports(path: Path) -> set[str]:
    """The top-level module of every absolute import in ``path``."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            out.add(node.module.split(".")[0])
    return out


def _local(paths: list[Path]) -> set[str]:
    """Modules that are this repository's own: the package, the lab and the test helpers."""
    return {"ssmr_control", "ssmr_lab"} | {p.stem for p in paths if p.parent.name == "test" or
                               p.parent.parent.name == "test"}


def classify(modules: set[str], local: set[str]) -> dict[str, set[str]]:
    """``modules`` less the standard library and ``local``, as ``ros`` (declared by name),
    ``python`` (their rosdep keys) and ``pip``."""
    third = modules - set(sys.stdlib_module_names) - local - {"__future__"}
    return {"python": {PYTHON_KEYS[m] for m in third & set(PYTHON_KEYS)},
            "pip": third & PIP_ONLY,
            "ros": third - set(PYTHON_KEYS) - PIP_ONLY}


def declared() -> tuple[dict[str, set[str]], str]:
    """package.xml's dependencies by tag, and its comments (one string)."""
    text = PACKAGE_XML.read_text()
    root = ET.fromstring(text)
    deps: dict[str, set[str]] = {}
    for el in root:
        if el.tag.endswith("depend"):
            deps.setdefault(el.tag, set()).add((el.text or "").strip())
    return deps, " ".join(re.findall(r"<!--(.*?)-->", text, re.S))


def _sources(*parts: str, pattern: str = "*.py") -> list[Path]:
    return sorted(p for part in parts for p in (REPO / part).rglob(pattern))


RUN = _sources("ssmr_control") + _sources("launch")
TEST = _sources("test")
#: The lab (not installed by colcon; the tests run it, so what it imports is the tests' need).
LAB = _sources("lab/ssmr_lab")


def test_every_imported_ros_package_is_an_exec_depend():
    deps, _ = declared()
    run = set().union(*(top_level_imports(p) for p in RUN))
    need = classify(run, _local(RUN))
    exec_deps = deps.get("exec_depend", set()) | deps.get("depend", set())
    assert "rclpy" in need["ros"] and "rcl_interfaces" in need["ros"]   # the scan sees them
    missing = sorted((need["ros"] | need["python"]) - exec_deps)
    assert not missing, f"imported but not an exec_depend of package.xml: {missing}"


def test_what_the_tests_import_is_declared():
    """What the tests and the lab they run import."""
    assert LAB, "no lab sources"
    deps, _ = declared()
    used = set().union(*(top_level_imports(p) for p in TEST + LAB))
    need = classify(used, _local(TEST) | _local(RUN))
    have = deps.get("exec_depend", set()) | deps.get("depend", set()) | deps.get("test_depend", set())
    missing = sorted((need["ros"] | need["python"]) - have)
    assert not missing, f"the tests import these, package.xml has no depend: {missing}"


def test_pip_only_libraries_are_said_in_package_xml_and_not_declared():
    """MuJoCo (optional) and the bag libraries have no apt rosdep key: package.xml says how
    to get them in a comment, and declares no pip key that `rosdep install` would need."""
    deps, comments = declared()
    run = set().union(*(top_level_imports(p) for p in RUN))
    for name in classify(run, _local(RUN))["pip"] | {"mcap"}:
        assert re.search(rf"\b{name}\b", comments), f"package.xml does not say how to get {name}"
    keys = set().union(*deps.values())
    assert not [k for k in keys if k.endswith("-pip")], keys


def test_the_lifecycle_node_dependency_is_declared():
    """The controller as a lifecycle node imports lifecycle_msgs; declared ahead of that."""
    deps, _ = declared()
    assert "lifecycle_msgs" in deps["exec_depend"]


@pytest.mark.parametrize("source, ros", [
    ("import rclpy\nfrom nav_msgs.msg import Odometry\n", {"rclpy", "nav_msgs"}),
    ("def f():\n    from tf2_msgs.msg import TFMessage\n", {"tf2_msgs"}),     # lazy imports too
    ("import numpy as np\nimport json\nfrom . import x\nfrom ssmr_control.core import model\n", set()),
])
def test_the_scan_finds_ros_imports(tmp_path, source, ros):
    """The checker is live: ROS imports (top level or inside a function) are found; the
    standard library, relative imports, the package itself and Python libraries are not."""
    f = tmp_path / "m.py"
    f.write_text(source)
    assert classify(top_level_imports(f), {"ssmr_control"})["ros"] == ros
