"""``sim.runs.to_json``: what every ``--json`` of ``ssmr`` prints goes through it."""

from __future__ import annotations

from dataclasses import dataclass
import json
import math

import numpy as np

from ssmr_control.core.transforms import Pose
from ssmr_control.sim.runs import to_json


@dataclass
class _Row:
    tau: float
    n: np.int64
    pose: Pose


class _WithAsDict:
    def as_dict(self) -> dict:
        return {"max_dv": math.nan, "rate": np.float64(math.inf), "ok": np.bool_(True),
                "poses": (Pose(1.0, 2.0, 0.5),), "rows": [_Row(math.nan, np.int64(3),
                                                                Pose(0.0, 0.0, 0.0))]}


def test_nan_and_inf_become_null_also_inside_what_as_dict_gives() -> None:
    got = to_json(_WithAsDict())
    assert got == {"max_dv": None, "rate": None, "ok": True,
                   "poses": [{"x": 1.0, "y": 2.0, "theta": 0.5}],
                   "rows": [{"tau": None, "n": 3, "pose": {"x": 0.0, "y": 0.0, "theta": 0.0}}]}
    assert type(got["rows"][0]["n"]) is int and type(got["ok"]) is bool
    json.dumps(got, allow_nan=False)  # strict JSON: no NaN token
