"""One lookup for the package's installed resources: ``config/``, its missions and fields.

The same code finds them in every way the package is used:

1. the source tree or an editable ``.venv`` install (``config/`` beside the package);
2. a ROS workspace: the ament index (``get_package_share_directory``) when it is sourced,
   else ``<prefix>/share/ssmr_control`` found from this file's location, which covers
   ``colcon build`` with and without ``--symlink-install``;
3. a plain ``pip``/``setup.py install``: ``sys.prefix/share/ssmr_control``.

Package data inside the Python package (the MuJoCo model) is found with
:func:`package_file`, through :mod:`importlib.resources`.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
import sys

__all__ = ["ResourceError", "share_dir", "config_dir", "missions_dir", "fields_dir",
           "package_file"]

PACKAGE = "ssmr_control"


class ResourceError(FileNotFoundError):
    """A resource of the package cannot be found; the message lists where it looked."""


def _candidates() -> list[Path]:
    here = Path(__file__).resolve()
    out = [here.parents[2]]  # the source tree (config/ next to ssmr_control/)
    try:  # a sourced ROS workspace or install
        from ament_index_python.packages import get_package_share_directory

        out.append(Path(get_package_share_directory(PACKAGE)))
    except Exception:  # noqa: BLE001 - not installed, or the package is not in the index
        pass
    out += [a / "share" / PACKAGE for a in here.parents]  # <prefix>/lib/pythonX/site-packages/...
    out.append(Path(sys.prefix) / "share" / PACKAGE)
    return out


def share_dir() -> Path:
    """The directory that holds ``config/`` (the source tree or ``share/ssmr_control``)."""
    tried = _candidates()
    for d in tried:
        if (d / "config" / "missions").is_dir():
            return d
    where = ", ".join(str(d) for d in tried)
    raise ResourceError(f"cannot find the {PACKAGE} config directory; looked in: {where}")


def config_dir() -> Path:
    """``config/`` of the package (parameter files, missions)."""
    return share_dir() / "config"


def missions_dir() -> Path:
    """``config/missions``: the paper's missions and the Table 2 cases."""
    return config_dir() / "missions"


def fields_dir() -> Path:
    """``config/fields``: fields to sweep (``ssmr mission coverage``)."""
    return config_dir() / "fields"


def package_file(*parts: str) -> Path:
    """A data file shipped inside the Python package, e.g. ``package_file("models", "x.xml")``."""
    p = Path(str(resources.files(PACKAGE).joinpath(*parts)))
    if not p.is_file():
        raise ResourceError(f"package data file not found: {p}")
    return p
