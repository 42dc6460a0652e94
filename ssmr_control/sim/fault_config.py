"""The fake robot's fault settings: parameters and YAML -> a
:class:`~ssmr_control.sim.faults.FaultProfile`.

No ROS here. The fake robot (:mod:`ssmr_control.ros.fake_robot`) takes its faults from three
places, which combine:

- ``faults``: profile names, comma-separated (``drop30,noise``): the built-in profiles of
  :data:`ssmr_control.sim.faults.PROFILES` and those of ``fault_file``;
- ``fault_file``: a YAML file of named profiles (:func:`load_fault_file`)::

      profiles:
        wifi: {odom_delay: 0.05, odom_jitter: 0.03, odom_drop: 0.1}
        worn: {slip: 0.15, lag: 0.15, quantize: true}

- ``fault.<setting>`` parameters (``fault.odom_drop``, ...), one per
  :class:`~ssmr_control.sim.faults.FaultProfile` field: a value other than the neutral one (0,
  or 1 for ``x_icr_scale``) *replaces* what the named profiles give.

The measurement stages then run in :class:`Sensors`: one sample in, the odometry sample and
the IMU heading out, or nothing when the sample is dropped.
"""

from __future__ import annotations

from dataclasses import fields, replace
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

from ssmr_control.io.mission import read_text, yaml_data
from ssmr_control.sim.faults import PROFILES, FaultError, FaultProfile, ImuYawError
from ssmr_control.sim.plant import Measurement, MeasurementStage, apply_measurement_stages

__all__ = [
    "FAULT_SETTINGS",
    "NEUTRAL",
    "FaultConfigError",
    "load_fault_file",
    "fault_profile",
    "describe",
    "Sensors",
]

#: The numeric settings of a fault profile, i.e. the ``fault.<name>`` parameters.
FAULT_SETTINGS: tuple[str, ...] = tuple(
    f.name for f in fields(FaultProfile) if f.name != "quantize"
)
#: The value of each setting that means "no fault" (and "keep the profile's").
NEUTRAL: Mapping[str, float] = {
    name: (1.0 if name == "x_icr_scale" else 0.0) for name in FAULT_SETTINGS
}
_ALL_FIELDS = (*FAULT_SETTINGS, "quantize")


class FaultConfigError(ValueError):
    """Bad fault settings; the message names the file, the profile, the field and why."""


def _profile_from_mapping(data: Any, where: str) -> FaultProfile:
    if not isinstance(data, Mapping):
        raise FaultConfigError(f"{where}: expected a mapping of fault settings, got {data!r}")
    kw: dict[str, Any] = {}
    for key, value in data.items():
        if key not in _ALL_FIELDS:
            raise FaultConfigError(f"{where}: unknown setting {key!r} (allowed: "
                                   f"{', '.join(_ALL_FIELDS)})")
        if key == "quantize":
            if not isinstance(value, bool):
                raise FaultConfigError(f"{where}: setting 'quantize' must be true or false, got "
                                       f"{value!r}")
        elif isinstance(value, bool) or not isinstance(value, (int, float)):
            raise FaultConfigError(f"{where}: setting {key!r} must be a number, got {value!r}")
        kw[str(key)] = float(value) if key != "quantize" else value
    try:
        return FaultProfile(**kw)
    except FaultError as exc:
        raise FaultConfigError(f"{where}: {exc}") from None


def load_fault_file(path: str | Path) -> dict[str, FaultProfile]:
    """Named profiles from a YAML file (see the module docstring), all validated or none.

    Raises:
        FaultConfigError: unreadable file, bad YAML, a name that shadows a built-in profile,
            an unknown setting or an out-of-range value (naming the profile and the setting).
    """
    p = Path(path)
    data = yaml_data(read_text(p, FaultConfigError), str(p), FaultConfigError)
    well_formed = (
        isinstance(data, Mapping)
        and set(data) == {"profiles"}
        and isinstance(data["profiles"], Mapping)
    )
    if not well_formed:
        raise FaultConfigError(f"{p}: expected a single key 'profiles' mapping names to "
                               "fault settings")
    out: dict[str, FaultProfile] = {}
    for name, settings in data["profiles"].items():
        if not isinstance(name, str) or not name.strip() or "," in name:
            raise FaultConfigError(f"{p}: profile name {name!r} must be a non-empty string "
                                   f"without commas")
        if name in PROFILES:
            raise FaultConfigError(f"{p}: profile {name!r} is built in; choose another name")
        out[name] = _profile_from_mapping(settings, f"{p}: profile {name!r}")
    return out


def fault_profile(
    names: str,
    settings: Mapping[str, float] | None = None,
    *,
    fault_file: str = "",
    quantize: bool = False,
) -> FaultProfile:
    """The combined profile of ``names``, the file's profiles, ``fault.*`` settings and
    ``quantize``.

    Named profiles combine as :meth:`FaultProfile.combine` does (the larger of each setting,
    scales multiplied); a non-neutral setting in ``settings`` then replaces the result's.

    Raises:
        FaultConfigError: an unknown name (listing the known ones), a bad file or setting.
    """
    extra = load_fault_file(fault_file) if fault_file else {}
    known = {**PROFILES, **extra}
    profile = FaultProfile()
    for name in (s.strip() for s in names.split(",")):
        if not name:
            continue
        if name not in known:
            raise FaultConfigError(f"faults: unknown fault profile {name!r}; choose from "
                                   f"{', '.join(known)}")
        profile = profile.combine(known[name])
    override: dict[str, Any] = {}
    for key, value in (settings or {}).items():
        if key not in NEUTRAL:
            raise FaultConfigError(f"fault.{key}: unknown setting (allowed: "
                                   f"{', '.join(FAULT_SETTINGS)})")
        value = float(value)
        if not math.isfinite(value):
            raise FaultConfigError(f"fault.{key}: must be finite, got {value}")
        if value != NEUTRAL[key]:
            override[key] = value
    if quantize:
        override["quantize"] = True
    try:
        return profile.with_settings(**override) if override else profile
    except FaultError as exc:
        raise FaultConfigError(f"fault.{exc}") from None


def describe(profile: FaultProfile) -> str:
    """The non-neutral settings, ``odom_drop=0.3 quantize`` (``none`` for a perfect robot)."""
    parts = [
        f"{k}={getattr(profile, k):g}"
        for k in FAULT_SETTINGS
        if getattr(profile, k) != NEUTRAL[k]
    ]
    if profile.quantize:
        parts.append("quantize")
    return " ".join(parts) or "none"


class Sensors:
    """The measurement stages of a fault profile, split into what ``odom`` and ``imu`` report.

    One sample goes through every stage except the IMU heading error, in order (noise, delay
    with jitter, drop); the IMU heading error (bias + drift) is then added to the IMU's
    heading only. A delayed sample keeps its own time ``t`` (the stamp it is published with).

    Args:
        stages: measurement stages from :func:`ssmr_control.sim.faults.build_stages`.
        t0: the time the IMU drift counts from [s] (the plant time of a wall-clock robot is
            the epoch time; the drift starts when the faults are set up).
    """

    def __init__(self, stages: Sequence[MeasurementStage], t0: float = 0.0) -> None:
        self.t0 = float(t0)
        self.imu_stages = [s for s in stages if isinstance(s, ImuYawError)]
        self.odom_stages = [s for s in stages if not isinstance(s, ImuYawError)]
        self.silent = 0      # samples not published (dropped, or held back by a delay)

    def __call__(self, m: Measurement) -> tuple[Measurement, float] | None:
        """``(odometry sample, IMU heading [rad])``, or ``None`` when nothing is published."""
        out = apply_measurement_stages(m, self.odom_stages)
        if out is None:
            self.silent += 1
            return None
        imu = apply_measurement_stages(replace(out, t=out.t - self.t0), self.imu_stages)
        return out, (imu.pose.theta if imu is not None else out.pose.theta)
