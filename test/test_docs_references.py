"""What the documentation names exists: files of the package and its tests, and Python names.

The README, ``docs/``, ``bags/README.md`` and the docstrings of the package and of the lab
point at modules (``ssmr_control/sim/faults.py``, ``lab/ssmr_lab/soak.py``, ``sim/plant.py``
inside a layer), at tests (``test/test_soak.py``) and at objects
(``ssmr_control.control.config.render_params_yaml``, ``ssmr_lab.paper.report.write``).
A module that moves must take its references along; this test names every reference left
behind.
"""

from __future__ import annotations

import importlib
from pathlib import Path
import re

import pytest

REPO = Path(__file__).resolve().parents[1]
PKG = REPO / "ssmr_control"
LAB = REPO / "lab" / "ssmr_lab"
DOCS = [REPO / "README.md", REPO / "bags" / "README.md", *sorted((REPO / "docs").glob("*.md"))]
SOURCES = sorted(PKG.rglob("*.py")) + sorted(LAB.rglob("*.py"))

#: ``ssmr_control/sim/faults.py``, ``lab/ssmr_lab/soak.py`` (not a share/ or src/ install path:
#: those hold config/).
PATH = re.compile(r"(?<![\w/.-])(?:ssmr_control|lab/ssmr_lab)/[\w/]+\.(?:py|xml)\b")
#: ``sim/plant.py``: a module named inside its layer (or a file of the repository).
SHORT = re.compile(r"(?<![\w/.-])(?!test/)[a-z_]+/\w+\.py\b")
TEST = re.compile(r"(?<![\w/.-])test/\w+\.py\b")
#: ``ssmr_control.io.bag.Bag``; not inside quotes (a format tag such as
#: "ssmr_control.progress" is a string, not a name), not the placeholder of ``ros.NAME``.
DOTTED = re.compile(r"(?<![\w/.\"'-])ssmr_(?:control|lab)(?:\.(?!NAME\b)[A-Za-z_]\w*)+")


def _resolves(name: str) -> bool:
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ImportError:
            continue
        for attr in parts[k:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


def _missing(files: list[Path]) -> list[str]:
    bad = []
    for f in files:
        text = f.read_text()
        where = f.relative_to(REPO) if f.is_relative_to(REPO) else f
        bad += [f"{where}: {m}" for m in PATH.findall(text) if not (REPO / m).exists()]
        bad += [f"{where}: {m}" for m in SHORT.findall(text)
                if not any((d / m).exists() for d in (PKG, LAB, REPO))]
        bad += [f"{where}: {m}" for m in TEST.findall(text) if not (REPO / m).exists()]
        bad += [f"{where}: {m}" for m in DOTTED.findall(text)
                if not m.endswith((".py", ".xml", ".yaml")) and not _resolves(m)]
    return sorted(set(bad))


@pytest.mark.parametrize("files", [DOCS, SOURCES], ids=["docs", "docstrings"])
def test_every_file_and_name_the_text_refers_to_exists(files):
    assert not _missing(files), "references to what does not exist:\n" + "\n".join(
        _missing(files))


def test_the_reference_check_sees_a_moved_module(tmp_path):
    doc = tmp_path / "x.md"
    doc.write_text("The stages (`ssmr_control/faults.py`, `nodes/plant.py`, `test/test_gone.py`)"
                   " and `ssmr_control.io.bag.NoSuchReader`, but not \"ssmr_control.progress\"."
                   " Present: `ssmr_control/sim/faults.py`, `sim/plant.py`, `test/test_soak.py`,"
                   " `ssmr_control.io.bag.Bag`, `lab/ssmr_lab/soak.py`, `ssmr_lab.paper.report.write`;"
                   " moved: `lab/ssmr_lab/gone.py`, `ssmr_lab.paper.nothing`.")
    assert [m.split(": ", 1)[1] for m in _missing([doc])] == [
        "lab/ssmr_lab/gone.py", "nodes/plant.py", "ssmr_control.io.bag.NoSuchReader",
        "ssmr_control/faults.py", "ssmr_lab.paper.nothing", "test/test_gone.py"]



#: ``:class:`~.config.ParamSpec```: a reference relative to the module's package.
RELATIVE = re.compile(r":(?:mod|class|func|data|meth|attr|exc):`~?(\.+[A-Za-z_][\w.]*)`")


def _relative_missing(package: str, text: str) -> list[str]:
    """The relative references of ``text``, in a module of ``package``, that do not resolve."""
    bad = []
    for ref in RELATIVE.findall(text):
        up = len(ref) - len(ref.lstrip("."))
        base = package.rsplit(".", up - 1)[0] if up > 1 else package
        if not _resolves(f"{base}.{ref.lstrip('.')}"):
            bad.append(ref)
    return bad


def test_every_relative_reference_of_the_package_resolves_from_its_package():
    """``:class:`~.params.ControllerConfig``` in ``ros/`` names ``ssmr_control.ros.params``: a
    module that moved to another layer is named in full (``ssmr_control.control.config``)."""
    bad = []
    for f in sorted(PKG.rglob("*.py")):
        package = ".".join(f.relative_to(REPO).parts[:-1])   # of a module and an __init__
        bad += [f"{f.relative_to(REPO)}: {r}" for r in _relative_missing(package, f.read_text())]
    assert not bad, "relative references to what is not there:\n" + "\n".join(bad)
    assert _relative_missing("ssmr_control.ros", ":class:`~.params.ControllerConfig`, "
                             ":mod:`.conversions`, :func:`..core.metrics.tau`") == [
        ".params.ControllerConfig"]


#: ``test_the_robot_stops_when_odometry_goes_stale`` in backticks; a trailing ``_`` names a
#: family of tests by their common prefix.
TEST_NAME = re.compile(r"`[^`\n]*?\b(test_\w+)(?!\.py)\b[^`\n]*`")


def _test_names() -> set[str]:
    names: set[str] = set()
    for p in (REPO / "test").rglob("*.py"):
        names |= set(re.findall(r"def (test_\w+)", p.read_text()))
    return names


def _missing_tests(texts: dict[str, str], names: set[str]) -> list[str]:
    bad = []
    for where, text in texts.items():
        for m in TEST_NAME.finditer(text):
            name = m.group(1)
            known = any(n.startswith(name) for n in names) if name.endswith("_") else (
                name in names or (REPO / "test" / f"{name}.py").exists())
            if not known:
                bad.append(f"{where}: {name}")
    return sorted(set(bad))


def test_every_test_the_docs_name_exists():
    texts = {str(f.relative_to(REPO)): f.read_text() for f in DOCS}
    assert _missing_tests(texts, _test_names()) == []


def test_the_test_name_check_sees_a_renamed_test():
    names = {"test_the_robot_stops", "test_a_family_one", "test_a_family_two"}
    text = ("`test_the_robot_stops` and `test_x.py::test_a_family_` pass; "
            "`test_a_renamed_one` does not exist")
    assert _missing_tests({"doc": text}, names) == ["doc: test_a_renamed_one"]
