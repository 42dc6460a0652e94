"""Field files: load a field to sweep (the data type is :mod:`ssmr_control.coverage.field`).

A field file::

    name: sample_field
    boundary: [[0, 0], [6, 0], [6, 4], [0, 4]]     # [x, y] in the odometry frame [m]
    keep_out: [[[3.4, 1.5], [4.2, 1.5], [4.2, 2.3], [3.4, 2.3]]]
    start: {x: 0.15, y: 0.15, theta: 0.0}
    heading: 0.0

Validation happens on load and is all-or-nothing: a :class:`FieldError` names the file, the
field (``boundary``, ``keep_out 0``, ``start``, ...) and why.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from ssmr_control.coverage.field import Field, FieldError, parse_field
from ssmr_control.io.mission import read_text, yaml_data

__all__ = ["Field", "FieldError", "load_field", "field_from_text", "dump_field",
           "controller_params_yaml"]


def field_from_text(text: str, source: str = "<memory>") -> Field:
    """Parse and validate field YAML text (the safe loader: plain data only)."""
    return parse_field(yaml_data(text, source, FieldError), source)


def load_field(path: str | Path) -> Field:
    """Load and validate a field file."""
    return field_from_text(read_text(path, FieldError), str(Path(path)))


def dump_field(fld: Field) -> str:
    """Field as YAML text that :func:`field_from_text` reads back to an equal field."""
    return yaml.safe_dump(fld.to_dict(), sort_keys=False, default_flow_style=None)


def controller_params_yaml(plan: Any, mission_file: str | Path | None = None) -> str:
    """The controller parameters a coverage plan needs, in the ``ros__parameters`` convention
    of ``config/ssmr_params.yaml``: the geofence around the field's boundary, the ``x_icr``
    the plan was made for (its turns are about that ICR point) and, if given, the mission.
    """
    values: dict[str, Any] = {}
    if mission_file is not None:
        values["mission_file"] = str(mission_file)
    values["x_icr"] = float(plan.settings.x_icr)
    values.update(plan.geofence())
    head = [
        f"# Controller parameters for the coverage of {plan.field.name} at swath "
        f"{plan.swath:g} m (ssmr mission coverage).",
        "#   ssmr node controller --ros-args --params-file THIS_FILE",
        "# x_icr: the plan turns about the ICR point this far ahead of the reference point; "
        "keep them equal.",
        "# geofence_*: the boundary's bounding box in the odometry frame [m].",
    ]
    body = yaml.safe_dump({"controller": {"ros__parameters": values}}, sort_keys=False)
    return "\n".join(head) + "\n" + body
