"""Size of the runtime (``ssmr_control/``) and the lab (``lab/ssmr_lab/``) in lines of code.

A line of code holds a token that is not a comment, and is not part of a docstring (the first
string statement of a module, class or function); blank lines do not count. A function's size
is its lines of code from ``def`` to its last line (a nested function counts in its parent
too). Run ``python test/code_size.py`` for the report; ``test_code_size.py`` checks the targets
and the test session prints the same report at its end.
"""

from __future__ import annotations

import ast
import io
import tokenize
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TREES = {"runtime": ROOT / "ssmr_control", "lab": ROOT / "lab" / "ssmr_lab"}
#: The targets: the runtime and runtime plus lab in lines of code, a module, a function.
RUNTIME_TARGET = 9_000
TOTAL_TARGET = 14_000
MODULE_TARGET = 600
FUNCTION_TARGET = 80

_SKIP = {tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT,
         tokenize.ENDMARKER}
_SCOPES = (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)


def _docstring_lines(tree: ast.Module) -> set[int]:
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, _SCOPES) and node.body:
            first = node.body[0]
            if (isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)
                    and isinstance(first.value.value, str)):
                lines.update(range(first.lineno, (first.end_lineno or first.lineno) + 1))
    return lines


def code_lines(source: str) -> tuple[set[int], ast.Module]:
    """The numbers of the lines of code in ``source``, and its syntax tree."""
    tree = ast.parse(source)
    docs = _docstring_lines(tree)
    lines: set[int] = set()
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type not in _SKIP:
            lines.update(n for n in range(tok.start[0], tok.end[0] + 1) if n not in docs)
    return lines, tree


@dataclass
class TreeSize:
    """Lines of code of one tree of modules."""

    name: str
    prefix: str
    modules: dict[str, int] = field(default_factory=dict)
    functions: dict[str, int] = field(default_factory=dict)

    @property
    def total(self) -> int:
        return sum(self.modules.values())

    def longest_module(self) -> tuple[str, int]:
        return max(self.modules.items(), key=lambda kv: kv[1])

    def longest_function(self) -> tuple[str, int]:
        return max(self.functions.items(), key=lambda kv: kv[1])

    def over(self, table: dict[str, int], limit: int) -> dict[str, int]:
        return {k: n for k, n in sorted(table.items()) if n > limit}

    def by_package(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for path, n in self.modules.items():
            parts = path[len(self.prefix):].split("/")
            key = parts[0] if len(parts) > 1 else "(top level)"
            out[key] = out.get(key, 0) + n
        return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def measure(name: str, root: Path) -> TreeSize:
    """Measure every ``*.py`` file under ``root``; paths are relative to the repository."""
    size = TreeSize(name, root.relative_to(ROOT).as_posix() + "/")
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        lines, tree = code_lines(path.read_text(encoding="utf-8"))
        size.modules[rel] = len(lines)
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                end = node.end_lineno or node.lineno
                n = sum(1 for line in lines if node.lineno <= line <= end)
                size.functions[f"{rel}:{node.lineno} {node.name}"] = n
    return size


@lru_cache(maxsize=1)
def measure_all() -> dict[str, TreeSize]:
    """Both trees, measured once per process (the files do not change during a session)."""
    return {name: measure(name, root) for name, root in TREES.items()}


def report(sizes: dict[str, TreeSize] | None = None) -> str:
    """The size report: totals against the targets, the longest module and function."""
    sizes = sizes or measure_all()
    run, lab = sizes["runtime"], sizes["lab"]
    out = ["lines of code (without docstrings, comments and blank lines)"]
    for size, target in ((run, RUNTIME_TARGET), (lab, None)):
        mod, fn = size.longest_module(), size.longest_function()
        goal = f" (target <= {target})" if target else ""
        out.append(f"  {size.name:8s} {size.total:6d}{goal}; longest module {mod[0]} {mod[1]}, "
                   f"longest function {fn[0]} {fn[1]}")
        out.append("           " + ", ".join(f"{k} {n}" for k, n in size.by_package().items()))
    out.append(f"  total    {run.total + lab.total:6d} (target <= {TOTAL_TARGET})")
    for size in (run, lab):
        for k, n in {**size.over(size.modules, MODULE_TARGET),
                     **size.over(size.functions, FUNCTION_TARGET)}.items():
            out.append(f"  over the limit: {k} {n}")
    return "\n".join(out)


if __name__ == "__main__":
    print(report())
