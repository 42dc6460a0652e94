"""The ground of the MuJoCo robot: friction patches and a height field (no MuJoCo).

**Friction patches.** Axis-aligned rectangles of another surface, in the odometry frame at
start (which is the ground-truth ``world`` frame: the two coincide at start and after a
reset). A YAML file lists them (:func:`load_friction_patches`)::

    patches:
      - {x: [0.5, 1.5], y: [-1.0, 1.0], mu_lateral: 1.0, mu_longitudinal: 0.25}
      - {x: [2.0, 3.0], y: [-0.5, 0.5], mu_lateral: 0.6, mu_longitudinal: 0.6}

A top-level list (without ``patches:``) is accepted too. A wheel whose centre is inside a
patch gets that patch's friction; where patches overlap, the one listed last wins; elsewhere
the plant's ``mu_lateral``/``mu_longitudinal`` apply (:func:`friction_at`).

**Terrain.** Smooth bumps for rough ground: value noise, a seeded random height on a square
lattice of spacing ``scale`` [m], blended between lattice points with a smoothstep, so the
height and its slope are continuous (:class:`Terrain`). The heights are uniform in
``[0, height]``. The lattice covers the 10 m x 10 m floor; beyond it the ground is flat.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Any, Sequence

__all__ = [
    "SurfaceError",
    "FrictionPatch",
    "load_friction_patches",
    "parse_friction_patches",
    "friction_at",
    "Terrain",
    "TERRAIN_HALF_SIZE",
]

#: The terrain lattice covers [-TERRAIN_HALF_SIZE, TERRAIN_HALF_SIZE]^2 [m] (the floor).
TERRAIN_HALF_SIZE = 5.0


class SurfaceError(ValueError):
    """A bad friction file or patch; the message names the file, the patch and the field."""


@dataclass(frozen=True)
class FrictionPatch:
    """A rectangle of another surface, odometry frame at start.

    Attributes:
        x_min, x_max, y_min, y_max: its extent [m].
        mu_lateral: Coulomb friction across the wheels inside it [-].
        mu_longitudinal: Coulomb friction along the wheels inside it [-].
    """

    x_min: float
    x_max: float
    y_min: float
    y_max: float
    mu_lateral: float
    mu_longitudinal: float

    def contains(self, x: float, y: float) -> bool:
        """True when ``(x, y)`` [m] is inside (edges included)."""
        return self.x_min <= x <= self.x_max and self.y_min <= y <= self.y_max


_FIELDS = ("x", "y", "mu_lateral", "mu_longitudinal")


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SurfaceError(f"{where} must be a finite number, got {value!r}")
    return float(value)


def _patch(item: Any, where: str) -> FrictionPatch:
    if not isinstance(item, dict):
        raise SurfaceError(f"{where}: expected a mapping with {', '.join(_FIELDS)}, got {item!r}")
    unknown = sorted(set(map(str, item)) - set(_FIELDS))
    missing = [k for k in _FIELDS if k not in item]
    if unknown:
        raise SurfaceError(f"{where}: unknown field {unknown[0]!r} (allowed: "
                           f"{', '.join(_FIELDS)})")
    if missing:
        raise SurfaceError(f"{where}: missing field {missing[0]!r}")
    bounds = []
    for axis in ("x", "y"):
        pair = item[axis]
        if not isinstance(pair, (list, tuple)) or len(pair) != 2:
            raise SurfaceError(f"{where}: field {axis!r} must be [min, max], got {pair!r}")
        lo, hi = (_number(p, f"{where}: field {axis!r}") for p in pair)
        if not lo < hi:
            raise SurfaceError(f"{where}: field {axis!r} must be [min, max] with min < max, "
                               f"got {list(pair)!r}")
        bounds += [lo, hi]
    mus = []
    for name in ("mu_lateral", "mu_longitudinal"):
        mu = _number(item[name], f"{where}: field {name!r}")
        if not 0.0 < mu <= 5.0:
            raise SurfaceError(f"{where}: field {name!r} must be in (0, 5], got {mu!r}")
        mus.append(mu)
    return FrictionPatch(*bounds, *mus)


def parse_friction_patches(data: Any, where: str = "friction patches"
                           ) -> tuple[FrictionPatch, ...]:
    """Patches from parsed YAML: ``{patches: [...]}`` or a list (``None``/empty: none)."""
    if data is None:
        return ()
    if isinstance(data, dict):
        extra = sorted(set(map(str, data)) - {"patches"})
        if extra:
            raise SurfaceError(f"{where}: unknown key {extra[0]!r} (expected 'patches')")
        data = data.get("patches") or []
    if not isinstance(data, list):
        raise SurfaceError(f"{where}: expected a list of patches, got {type(data).__name__}")
    return tuple(_patch(item, f"{where}: patch {k}") for k, item in enumerate(data))


def load_friction_patches(path: str | Path) -> tuple[FrictionPatch, ...]:
    """Read and validate a friction file (see the module docstring).

    Raises:
        SurfaceError: the file is missing, not YAML, or a patch is bad (named by its index and
            field).
    """
    import yaml

    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise SurfaceError(f"friction file {p}: cannot be read ({exc.strerror or exc})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise SurfaceError(f"friction file {p}: not valid YAML ({exc})") from None
    return parse_friction_patches(data, f"friction file {p}")


def friction_at(patches: Sequence[FrictionPatch], x: float, y: float,
                default: tuple[float, float]) -> tuple[float, float]:
    """``(mu_lateral, mu_longitudinal)`` at ``(x, y)`` [m]: the last patch containing it, else
    ``default``.
    """
    for patch in reversed(patches):
        if patch.contains(x, y):
            return patch.mu_lateral, patch.mu_longitudinal
    return default


def _smooth(t: float) -> tuple[float, float]:
    """Smoothstep ``3t^2 - 2t^3`` and its derivative."""
    return t * t * (3.0 - 2.0 * t), 6.0 * t * (1.0 - t)


@dataclass(frozen=True)
class Terrain:
    """Seeded value-noise bumps (see the module docstring).

    Attributes:
        height: the largest bump height [m] (0: flat).
        scale: lattice spacing, about the bump width [m].
        seed: seed of the heights [-].
    """

    height: float
    scale: float = 0.15
    seed: int = 0
    _grid: Any = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        import numpy as np

        if not (math.isfinite(self.height) and self.height >= 0.0):
            raise SurfaceError(f"terrain height must be >= 0 m, got {self.height!r}")
        if not (math.isfinite(self.scale) and 0.02 <= self.scale <= 2.0):
            raise SurfaceError(f"terrain scale must be in [0.02, 2] m, got {self.scale!r}")
        n = int(math.ceil(2.0 * TERRAIN_HALF_SIZE / self.scale)) + 1
        rng = np.random.default_rng([int(self.seed), 0x7E11A])
        grid = rng.uniform(0.0, self.height, size=(n, n))
        # flat beyond the lattice: its border is 0
        grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = 0.0
        object.__setattr__(self, "_grid", grid.tolist())

    @property
    def flat(self) -> bool:
        return self.height == 0.0

    def height_and_slope(self, x: float, y: float) -> tuple[float, float, float]:
        """``(z [m], dz/dx [-], dz/dy [-])`` of the ground at ``(x, y)`` [m]."""
        if self.flat:
            return 0.0, 0.0, 0.0
        s = self.scale
        u, v = (x + TERRAIN_HALF_SIZE) / s, (y + TERRAIN_HALF_SIZE) / s
        grid = self._grid
        n = len(grid)
        i, j = int(math.floor(u)), int(math.floor(v))
        if not (0 <= i < n - 1 and 0 <= j < n - 1):
            return 0.0, 0.0, 0.0
        su, du = _smooth(u - i)
        sv, dv = _smooth(v - j)
        z00, z10, z01, z11 = grid[i][j], grid[i + 1][j], grid[i][j + 1], grid[i + 1][j + 1]
        a = z00 + su * (z10 - z00)
        b = z01 + su * (z11 - z01)
        z = a + sv * (b - a)
        dzdu = du * ((z10 - z00) + sv * ((z11 - z01) - (z10 - z00)))
        dzdv = dv * (b - a)
        return z, dzdu / s, dzdv / s
