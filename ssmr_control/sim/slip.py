"""Steady-turn characterisation of the MuJoCo robot: the emergent chi and x_ICR of one turn
(the lab's ``ssmr sim slip`` sweeps it), and the plant's own checks (drive, contact, time step,
surfaces) that ``ssmr sim plant`` prints.

A constant command ``(v, w)`` is held until the robot turns steadily; then, from the wheel
joints and the true body velocity:

- **chi**, the effective track factor, defined by ``w = (v_R - v_L) / (chi S)`` with the
  measured wheel speeds ``v_L, v_R`` (joint rate x radius) and ``S = 2 c = 0.287 m``;
- **x_ICR** with eq. 2's sign: the body-frame lateral velocity of the reference point is
  ``v_y = -x_ICR w``.

x_ICR is measured from the pose source's reference point; here that is the ground truth at
``base_footprint``, the geometric centre of the wheel contacts.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
import math
from typing import Any, Iterable, Sequence

from ssmr_control.core.metrics import finite_or_none
from ssmr_control.core.model import WHEEL_RADIUS, WHEELBASE
from ssmr_control.sim.mujoco_plant import TRACK, MujocoParams, MujocoPlant

__all__ = ["SteadyTurn", "steady_turn", "SURFACES", "CHECK_TURNS", "servo_step", "top_speed",
           "contact_check", "timestep_check", "surface_table", "chi_by_yaw_rate", "plant_report"]


@dataclass(frozen=True)
class SteadyTurn:
    """One steady turn.

    Attributes:
        v_cmd, w_cmd: the command [m/s, rad/s].
        v, v_y, w: true body velocity of the reference point, body frame [m/s, m/s, rad/s].
        v_left, v_right: measured wheel speeds [m/s].
        chi: effective track factor, ``(v_R - v_L) / (w S)`` [-] (NaN when not turning).
        x_icr: ICR offset, ``-v_y / w`` [m] (NaN when not turning).
        curvature: ``w / v`` of the true motion [1/m] (inf on the spot).
        com_offset_x, mu_lateral, mu_longitudinal: the model parameters.
    """

    v_cmd: float
    w_cmd: float
    v: float
    v_y: float
    w: float
    v_left: float
    v_right: float
    chi: float
    x_icr: float
    curvature: float
    com_offset_x: float
    mu_lateral: float
    mu_longitudinal: float

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly (NaN and inf become ``None``)."""
        return {k: finite_or_none(x) if isinstance(x, float) else x
                for k, x in asdict(self).items()}


def steady_turn(
    v: float,
    w: float,
    *,
    params: MujocoParams = MujocoParams(),
    settle: float = 2.0,
    window: float = 1.0,
    plant: MujocoPlant | None = None,
) -> SteadyTurn:
    """Hold ``(v [m/s], w [rad/s])`` for ``settle`` [s], then average over ``window`` [s].

    ``plant`` lets a sweep reuse one compiled model (it is reset first; its stages are used).
    """
    if settle < 0.0 or window <= 0.0:
        raise ValueError(f"settle must be >= 0 and window > 0, got {settle}, {window}")
    p = plant if plant is not None else MujocoPlant(params, cmd_timeout=0.0)
    p.reset()
    t0 = p.t
    p.command(v, w, t0)
    p.advance(t0 + settle)
    n = max(1, int(round(window / 0.01)))
    acc = [0.0] * 5
    for k in range(1, n + 1):
        p.advance(t0 + settle + k * window / n)
        bx, by, bw = p.body_velocity()
        vl, vr = p.wheel_speeds()
        for i, x in enumerate((bx, by, bw, vl, vr)):
            acc[i] += x / n
    bx, by, bw, vl, vr = acc
    turning = abs(bw) > 1e-4
    chi = (vr - vl) / (bw * TRACK) if turning else math.nan
    x_icr = -by / bw if turning else math.nan
    curvature = bw / bx if abs(bx) > 1e-6 else (math.inf if turning else math.nan)
    pp = p.params
    return SteadyTurn(v_cmd=float(v), w_cmd=float(w), v=bx, v_y=by, w=bw, v_left=vl, v_right=vr,
                      chi=chi, x_icr=x_icr, curvature=curvature, com_offset_x=pp.com_offset_x,
                      mu_lateral=pp.mu_lateral, mu_longitudinal=pp.mu_longitudinal)


# -- the plant's own checks: drive, contact, time step, surfaces (``ssmr sim plant``) -----------

#: Example surfaces ``(name, mu_lateral, mu_longitudinal)``: choices that span the anisotropy
#: (chi depends on the ratio, not on the level), not measured tyres.
SURFACES: tuple[tuple[str, float, float], ...] = (
    ("default floor (package default)", 1.0, 0.4),
    ("isotropic rubber, hard floor", 0.8, 0.8),
    ("isotropic, slippery", 0.3, 0.3),
    ("anisotropic 2:1", 1.0, 0.5),
    ("low traction patch", 1.0, 0.3),
    ("lateral grip only", 0.6, 0.2),
)
#: The turns of the checks: on the spot at the rhombus edge, tight, an arc, a gentle arc.
CHECK_TURNS: tuple[tuple[float, float], ...] = ((0.0, 1.32), (0.0475, 0.99), (0.1, 0.4),
                                               (0.1, 0.1))


def servo_step(params: MujocoParams = MujocoParams(), v: float = 0.1) -> dict[str, float]:
    """A step of the command from rest to ``(v, 0)``: when the wheel and the body reach 63 %
    and 95 % of the goal [s], and where the wheel settles [rad/s] (1 ms resolution).
    """
    plant = MujocoPlant(params, cmd_timeout=0.0)
    goal = v / WHEEL_RADIUS
    out: dict[str, float] = {"goal_rate": goal}
    plant.command(v, 0.0, 0.0)
    for k in range(1, 401):
        t = 0.001 * k
        plant.advance(t)
        rate = plant.wheel_rates()[0]
        speed = plant.body_velocity()[0]
        for name, x, ref in (("wheel", rate, goal), ("body", speed, v)):
            for frac in (0.63, 0.95):
                key = f"{name}_t{int(frac * 100)}"
                if key not in out and x >= frac * ref:
                    out[key] = t
    plant.advance(1.0)
    out["settled_rate"] = plant.wheel_rates()[0]
    return out


def top_speed(volts: float, params: MujocoParams = MujocoParams()) -> dict[str, float]:
    """Full command straight ahead at a battery voltage: the wheels' and the body's speed and
    the datasheet's no-load speed there.
    """
    from dataclasses import replace

    from ssmr_control.sim.drive import motor_at

    p = replace(params, battery_voltage=volts)
    plant = MujocoPlant(p, cmd_timeout=0.0)
    plant.command(0.3, 0.0, 0.0)
    plant.advance(2.0)
    motor = motor_at(volts, p.gear_friction)
    return {"battery_voltage": volts, "supply_voltage": plant.voltage,
            "no_load_speed": motor.no_load_speed, "stall_torque": motor.stall_torque,
            "wheel_rate": plant.wheel_rates()[0], "speed": plant.body_velocity()[0]}


def contact_check(params: MujocoParams = MujocoParams(), *, seconds: float = 1.0,
                  turns: Sequence[tuple[float, float]] = CHECK_TURNS) -> list[dict[str, Any]]:
    """Each turn held for 1.5 s, then every physics step for ``seconds``: the fraction of steps
    with any wheel off the floor (no normal force), each wheel's, and the yaw rate's
    coefficient of variation.
    """
    plant = MujocoPlant(params, cmd_timeout=0.0)
    out = []
    for v, w in turns:
        plant.reset()
        plant.command(v, w, plant.t)
        plant.advance(plant.t + 1.5)
        steps = int(round(seconds / plant.dt))
        off = [0, 0, 0, 0]
        any_off = 0
        rates = []
        for _ in range(steps):
            plant.advance(plant.t + plant.dt)
            loads = plant.wheel_loads()
            flags = [x <= 0.0 for x in loads]
            any_off += any(flags)
            off = [a + b for a, b in zip(off, flags)]
            rates.append(plant.body_velocity()[2])
        mean = sum(rates) / steps
        sd = math.sqrt(sum((r - mean) ** 2 for r in rates) / steps)
        out.append({"v": v, "w": w, "off_floor": any_off / steps,
                    "off_floor_per_wheel": [x / steps for x in off],
                    "yaw_rate": mean, "yaw_rate_cv": sd / abs(mean) if mean else math.nan})
    return out


def timestep_check(params: MujocoParams = MujocoParams(),
                   timesteps: Sequence[float] = (0.004, 0.002, 0.001),
                   turns: Sequence[tuple[float, float]] = CHECK_TURNS) -> list[dict[str, Any]]:
    """The chi and x_ICR of each turn at each time step, and their change from one to the next."""
    from dataclasses import replace

    rows: list[dict[str, Any]] = []
    plants = [MujocoPlant(replace(params, timestep=h), cmd_timeout=0.0) for h in timesteps]
    for v, w in turns:
        got = [steady_turn(v, w, plant=p) for p in plants]
        rows.append({"v": v, "w": w, "timesteps": list(timesteps),
                     "chi": [g.chi for g in got], "x_icr": [g.x_icr for g in got],
                     "chi_change": [b.chi / a.chi - 1.0 for a, b in zip(got, got[1:])],
                     "x_icr_change": [b.x_icr / a.x_icr - 1.0 for a, b in zip(got, got[1:])]})
    return rows


def surface_table(params: MujocoParams = MujocoParams(),
                  surfaces: Sequence[tuple[str, float, float]] = SURFACES
                  ) -> list[dict[str, Any]]:
    """The chi and x_ICR of each surface, on the spot (w = 1) and in an arc (0.1, 0.4)."""
    from dataclasses import replace

    rows = []
    for name, lat, lon in surfaces:
        p = replace(params, mu_lateral=lat, mu_longitudinal=lon)
        plant = MujocoPlant(p, cmd_timeout=0.0)
        spin = steady_turn(0.0, 1.0, plant=plant)
        arc = steady_turn(0.1, 0.4, plant=plant)
        rows.append({"surface": name, "mu_lateral": lat, "mu_longitudinal": lon,
                     "coulomb_chi": 1.0 + (lat / lon) ** 2 * (WHEELBASE / TRACK) ** 2,
                     "chi_spin": spin.chi, "x_icr_spin": spin.x_icr, "w_spin": spin.w,
                     "chi_arc": arc.chi, "x_icr_arc": arc.x_icr, "w_arc": arc.w})
    return rows


def chi_by_yaw_rate(com_offsets: Sequence[float] = (0.01, 0.02),
                    commands: Sequence[float] = (0.05, 0.08, 0.12, 0.2, 0.4, 0.8, 1.32),
                    params: MujocoParams = MujocoParams()) -> list[dict[str, Any]]:
    """Turns on the spot at several commands, for each centre-of-mass offset: chi against the
    true yaw rate.
    """
    from dataclasses import replace

    rows = []
    for com in com_offsets:
        plant = MujocoPlant(replace(params, com_offset_x=com), cmd_timeout=0.0)
        turns = [steady_turn(0.0, w, plant=plant) for w in commands]
        rows.append({"com_offset_x": com, "w_cmd": list(commands), "w": [t.w for t in turns],
                     "chi": [t.chi for t in turns], "x_icr": [t.x_icr for t in turns]})
    return rows


def plant_report(params: MujocoParams = MujocoParams(), progress: bool = False) -> dict[str, Any]:
    """Everything ``ssmr sim plant`` prints (docs/physics.md quotes it)."""
    steps: list[tuple[str, Any]] = [
        ("servo_step", lambda: servo_step(params)),
        ("top_speed", lambda: [top_speed(v, params) for v in (9.0, 11.1, 12.0, 12.6)]),
        ("contact", lambda: contact_check(params)),
        ("timestep", lambda: timestep_check(params)),
        ("surfaces", lambda: surface_table(params)),
        ("chi_by_yaw_rate", lambda: chi_by_yaw_rate(params=params)),
    ]
    it: Iterable[tuple[str, Any]] = steps
    if progress:
        from tqdm import tqdm

        it = tqdm(steps, desc="plant checks", unit="check", leave=False)
    return {name: fn() for name, fn in it}
