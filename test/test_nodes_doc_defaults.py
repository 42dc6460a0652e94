"""Every default in docs/nodes.md's parameter tables equals the ParamSpec default in code."""

from __future__ import annotations

from fnmatch import fnmatch
import math
import re
from typing import Any

from conftest import REPO
import pytest

from ssmr_control.control.config import CONTROLLER_PARAMS
from ssmr_control.control.robot_config import FAKE_ROBOT_PARAMS

DOC = (REPO / "docs" / "nodes.md").read_text()
SPECS = {"controller": {s.name: s.default for s in CONTROLLER_PARAMS},
         "fake_robot": {s.name: s.default for s in FAKE_ROBOT_PARAMS}}


def _split(cell: str) -> list[str]:
    """``a, [1, 2], b`` -> ``['a', '[1, 2]', 'b']`` (commas inside brackets stay)."""
    out, depth, cur = [], 0, ""
    for ch in cell:
        depth += ch == "["
        depth -= ch == "]"
        if ch == "," and depth == 0:
            out.append(cur.strip())
            cur = ""
        else:
            cur += ch
    return [*out, cur.strip()] if cur.strip() else out


def _value(text: str) -> Any:
    t = text.strip().strip("`")
    if t == '""':
        return ""
    if t in ("true", "false"):
        return t == "true"
    if t.startswith("["):
        return [_value(x) for x in _split(t[1:-1])]
    try:
        return float(t)
    except ValueError:
        return t


def _expand(name: str) -> list[str]:
    m = re.search(r"\{([^}]*)\}", name)
    if not m:
        return [name]
    return [x for alt in m.group(1).split(",")
            for x in _expand(name[:m.start()] + alt + name[m.end():])]


def _rows(node: str) -> list[tuple[list[str], str]]:
    """(name groups, default cell) of the parameter table in the ``## `node``` section."""
    part = DOC[DOC.index(f"## `{node}`"):]
    part = part[:part.find("\n## ", 5)] if "\n## " in part[5:] else part
    out, in_table = [], False
    for line in part.splitlines():
        if line.startswith("| Parameter | Default"):
            in_table = True
            continue
        if in_table and line.startswith("|---"):
            continue
        if in_table and line.startswith("| `"):
            cells = [c.strip() for c in line.strip("|").split(" | ")]
            out.append((re.findall(r"`([^`]+)`", cells[0]), cells[1]))
        elif in_table:
            in_table = False
    return out


def _same(doc: Any, code: Any) -> bool:
    if isinstance(code, bool) or isinstance(doc, bool):
        return doc is code
    if isinstance(code, (int, float)):
        return isinstance(doc, (int, float)) and math.isclose(doc, code, rel_tol=0, abs_tol=1e-12)
    if isinstance(code, (list, tuple)):
        return isinstance(doc, list) and len(doc) == len(code) and all(
            _same(a, b) for a, b in zip(doc, code))
    return doc == code


def _dataclass_defaults(name: str) -> dict[str, Any]:
    """A default cell ``(`MujocoParams`)``: the field defaults of that class of the plant."""
    from dataclasses import MISSING, fields

    from ssmr_control.sim import mujoco_plant

    cls = getattr(mujoco_plant, name)
    return {f.name: f.default for f in fields(cls) if f.default is not MISSING}


def _checks(node: str) -> list[tuple[str, Any]]:
    """(parameter, documented default) for every documented parameter of ``node``."""
    specs = SPECS[node]
    out = []
    for groups, cell in _rows(node):
        ref = re.fullmatch(r"\(`([A-Z]\w+)`\)", cell)
        if ref:         # "the defaults of this class": each parameter, by its last name part
            defaults = _dataclass_defaults(ref.group(1))
            names = [k for g in groups for k in specs if fnmatch(k, g)]
            assert names, groups
            # the parameters the class does not hold need a row of their own (checked there)
            out += [(n, defaults[n.rpartition(".")[2]]) for n in names
                    if n.rpartition(".")[2] in defaults]
            assert any(n.rpartition(".")[2] in defaults for n in names), groups
            continue
        m = re.fullmatch(r"(.*?) \(`([^`]+)` (.*)\)", cell)
        exceptions = {m.group(2): _value(m.group(3))} if m else {}
        values = _split(m.group(1) if m else cell)
        assert len(values) in (1, len(groups)), (groups, cell)
        for i, group in enumerate(groups):
            names = [n for pattern in _expand(group) for n in
                     ([k for k in specs if fnmatch(k, pattern)] if "*" in pattern else [pattern])]
            assert names, group
            for name in names:
                short = name.rpartition(".")[2]
                doc = exceptions.get(short, _value(values[i if len(values) > 1 else 0]))
                out.append((name, doc))
    return out


@pytest.mark.parametrize("node", ["controller", "fake_robot"])
def test_every_documented_default_is_the_code_default(node):
    checks = _checks(node)
    assert len(checks) >= 20
    wrong = [(name, doc, SPECS[node].get(name, "<not a parameter>")) for name, doc in checks
             if name not in SPECS[node] or not _same(doc, SPECS[node][name])]
    assert not wrong, wrong


def test_parameters_a_class_row_leaves_out_have_their_own_row():
    own = {n for groups, cell in _rows("fake_robot") if not cell.startswith("(`")
           for n in groups}
    fields = _dataclass_defaults("MujocoParams")
    extra = {k for k in SPECS["fake_robot"] if k.startswith("mujoco.")
             and k.rpartition(".")[2] not in fields}
    assert extra and extra <= own


def test_the_deadband_defaults_are_documented_as_the_nodes():
    checks = dict(_checks("controller"))
    assert checks["deadband_v"] == checks["deadband_w"] == SPECS["controller"]["deadband_v"] == 0.01
