"""Trajectory export: TUM text (evo, rpg tools) and CSV (spreadsheets, pandas).

TUM format, one pose per line, space separated, ``#`` comments allowed::

    timestamp tx ty tz qx qy qz qw

``timestamp`` in seconds (absolute, the bag's clock), position in metres, orientation as a
unit quaternion. The robot is planar: ``tz = 0`` and the quaternion is the heading about z,
``(0, 0, sin(theta/2), cos(theta/2))``. ``evo_traj tum FILE`` and ``evo_ape tum A B`` read it.

Both writers write to a temporary file next to the target and rename it into place, so a
failure never leaves a half-written file.
"""

from __future__ import annotations

import os
from pathlib import Path
import tempfile
from typing import Mapping, Sequence

import numpy as np

__all__ = ["ExportError", "write_atomic", "tum_text", "write_tum", "csv_text", "write_csv",
           "read_tum"]


class ExportError(OSError):
    """An export could not be written (the message names the file)."""


def write_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file and a rename."""
    p = Path(path)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", dir=p.parent)
        try:
            with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
                f.write(text)
            os.replace(tmp, p)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
    except OSError as exc:
        raise ExportError(f"{p}: cannot write: {exc.strerror or exc}") from None
    return p


def tum_text(stamp_s: np.ndarray, x: np.ndarray, y: np.ndarray, theta: np.ndarray,
             comment: str = "") -> str:
    """TUM lines for planar poses; ``stamp_s`` are absolute times [s]."""
    stamp_s = np.asarray(stamp_s, float)
    half = 0.5 * np.asarray(theta, float)
    rows = np.column_stack([
        stamp_s, np.asarray(x, float), np.asarray(y, float), np.zeros(stamp_s.size),
        np.zeros(stamp_s.size), np.zeros(stamp_s.size), np.sin(half), np.cos(half),
    ])
    head = "".join(f"# {line}\n" for line in comment.splitlines())
    head += "# timestamp tx ty tz qx qy qz qw\n"
    body = "\n".join(
        f"{r[0]:.9f} " + " ".join(f"{value:.9g}" for value in r[1:8]) for r in rows
    )
    return head + body + ("\n" if body else "")


def write_tum(path: str | Path, stamp_s: np.ndarray, x: np.ndarray, y: np.ndarray,
              theta: np.ndarray,
              comment: str = "") -> Path:
    """Write a TUM trajectory file (atomically)."""
    return write_atomic(path, tum_text(stamp_s, x, y, theta, comment))


def read_tum(path: str | Path) -> np.ndarray:
    """Read a TUM file back as an (N, 8) array (for tests and references)."""
    data = np.loadtxt(path, comments="#", ndmin=2)
    if data.size and data.shape[1] != 8:
        raise ExportError(f"{path}: expected 8 columns (timestamp tx ty tz qx qy qz qw), got "
                          f"{data.shape[1]}")
    return data.reshape(-1, 8)


def csv_text(columns: Mapping[str, Sequence[float] | np.ndarray], comment: str = "",
             fixed: Sequence[str] = ("stamp",)) -> str:
    """CSV with a header row; non-finite values are written empty.

    Columns named in ``fixed`` (absolute times) are written with 9 decimals, the others
    with 9 significant digits.
    """
    names = list(columns)
    cols = [np.asarray(columns[n], float) for n in names]
    n = len(cols[0]) if cols else 0
    if any(len(c) != n for c in cols):
        raise ValueError("CSV columns differ in length")
    fmts = ["{:.9f}" if name in fixed else "{:.9g}" for name in names]
    lines = [f"# {line}" for line in comment.splitlines()]
    lines.append(",".join(names))
    for i in range(n):
        lines.append(",".join(f.format(c[i]) if np.isfinite(c[i]) else "" for f,
                              c in zip(fmts, cols)))
    return "\n".join(lines) + "\n"


def write_csv(path: str | Path, columns: Mapping[str, Sequence[float] | np.ndarray],
              comment: str = "") -> Path:
    """Write a CSV file (atomically)."""
    return write_atomic(path, csv_text(columns, comment))
