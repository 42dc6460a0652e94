"""χ on the move: a mission on the MuJoCo robot across a change of surface, four ways to set χ.

``ssmr bench adapt``: paper_case2 (or any mission) on the physics robot in lock-step time
(:func:`~ssmr_control.control.closedloop.run_configs`, the nodes' own controller code), with a
friction patch of lower longitudinal friction over part of the mission (the plant's
``mujoco.friction_file``), once with each of

- ``chi = 1``: the paper's kinematic model (the default);
- the identified χ of the floor (``ssmr identify`` on the default floor);
- the identified ``chi_curve`` of the floor (χ by yaw rate);
- ``chi_adapt``: the online estimate (:mod:`ssmr_control.control.chi_estimator`), from 1.

For each: completion, ``t_end / t*``, γ_pos,max, the online χ at the end, and the yaw-rate
tracking error on and off the patch: the achieved yaw rate (the ground truth's heading
change over a tick) against the one the law asked for at the start of that tick (the command
sent, divided by the χ the controller applied to it), as an RMS [rad/s]. The reference χ of
each surface is the plant's steady turn on that surface alone (:func:`~ssmr_control.sim.slip.
steady_turn`).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ssmr_control.control.closedloop import LoopResult, node_configs, run_configs
from ssmr_control.core.mission import Mission
from ssmr_control.core.params import ControlParams
from ssmr_control.core.saturation import chi_at
from ssmr_control.core.sim import MissionSummary
from ssmr_control.evaluation.controllers import t_star
from ssmr_control.sim.surface import FrictionPatch, load_friction_patches

__all__ = ["AdaptRun", "BagYaw", "CASES", "DEFAULT_PATCH", "bag_yaw_tracking", "figure_adapt",
           "markdown_table", "run_all", "run_case", "surface_chi", "tracking_error"]

#: The floor's χ and χ curve as ``ssmr identify`` finds them on the default MuJoCo floor
#: (docs/physics.md, "Calibration on the physics robot").
FLOOR_CHI = 1.788
FLOOR_CURVE = ((0.045, 1.8016), (0.092, 1.7902), (0.185, 1.7910), (0.370, 1.7900),
               (0.556, 1.7850), (0.740, 1.7888))

#: The patch by default: low traction (mu_longitudinal 0.3) over paper_case2's second half.
DEFAULT_PATCH = """patches:
  - {x: [2.25, 8.0], y: [-3.0, 5.0], mu_lateral: 1.0, mu_longitudinal: 0.3}
"""

#: The four settings compared: a name and the controller's parameter overrides.
CASES: dict[str, dict[str, Any]] = {
    "chi = 1": {},
    "identified chi": {"chi": FLOOR_CHI},
    "chi_curve": {"chi_curve_yaw_rate": [w for w, _ in FLOOR_CURVE],
                  "chi_curve_chi": [c for _, c in FLOOR_CURVE]},
    "online (chi_adapt)": {"chi_adapt": True},
}


@dataclass(frozen=True)
class AdaptRun:
    """One mission with one setting (see the module docstring)."""

    name: str
    completed: bool
    reached: int
    total: int
    t_end: float          # [s]
    t_star: float         # [s]
    gamma_pos_max: float  # [m]
    chi_end: float        # the χ applied at the end [-]
    yaw_error_patch: float  # RMS [rad/s]
    yaw_error_floor: float  # RMS [rad/s]
    first_within: float   # [s] after the robot entered the patch, χ within 5 % of the patch's
    loop: LoopResult

    def row(self) -> dict[str, Any]:
        """The table's numbers (no arrays)."""
        return {"setting": self.name, "completed": self.completed,
                "reached": f"{self.reached}/{self.total}", "t_end": self.t_end,
                "t_ratio": self.t_end / self.t_star, "gamma_pos_max": self.gamma_pos_max,
                "chi_end": self.chi_end, "yaw_error_patch": self.yaw_error_patch,
                "yaw_error_floor": self.yaw_error_floor, "first_within": self.first_within}


def _law_yaw_rate(w_sent: np.ndarray, chi_used: np.ndarray, p: ControlParams) -> np.ndarray:
    """The yaw rate the law asked for [rad/s]: the command divided by the χ applied to it. With
    a ``chi_curve`` the command is ``w chi(|w|)``, increasing in ``|w|``: inverted on a grid.
    """
    if not p.chi_curve:
        return w_sent / chi_used
    grid = np.linspace(0.0, 20.0, 20001)
    sent = grid * np.asarray(chi_at(p, grid))
    return np.sign(w_sent) * np.interp(np.abs(w_sent), sent, grid)


def tracking_error(
    loop: LoopResult, p: ControlParams, patches: Sequence[FrictionPatch]
) -> tuple[float, float, np.ndarray, np.ndarray]:
    """RMS yaw-rate tracking error on the patches and off them [rad/s], with the per-tick
    errors and the on-patch mask (see the module docstring).
    """
    tr = loop.true
    dt = np.diff(tr.t)
    achieved = np.diff(np.unwrap(tr.theta)) / dt
    asked = _law_yaw_rate(tr.w[:-1], loop.chi[:-1], p)
    err = achieved - asked
    on = np.array([any(p.contains(float(x), float(y)) for p in patches)
                   for x, y in zip(tr.x[:-1], tr.y[:-1])], bool)

    def rms(mask: np.ndarray) -> float:
        return float(np.sqrt(np.mean(err[mask] ** 2))) if mask.any() else math.nan

    return rms(on), rms(~on), err, on


def run_case(name: str, overrides: dict[str, Any], mission: Mission, friction_file: str, *,
             patch_chi: float, t_max: float = 300.0) -> AdaptRun:
    """One mission on the MuJoCo robot with the patches of ``friction_file``."""
    start = mission.start_pose()
    robot = {"plant": "mujoco", "mujoco.friction_file": friction_file,
             "initial_pose": [start.x, start.y, start.theta]}
    ctl, rob = node_configs(overrides, robot)
    loop = run_configs(ctl, rob, mission, t_max=t_max)
    patches = load_friction_patches(friction_file)
    on_rms, off_rms, _, on = tracking_error(loop, ctl.control, patches)
    s = MissionSummary.of(loop.true)
    ts = t_star(start, mission.waypoints, ctl.control.c, ctl.control.v_max, 0.0)
    t = loop.true.t
    first = math.nan
    if on.any():
        entered = float(t[:-1][on][0])
        close = np.abs(loop.chi - patch_chi) <= 0.05 * patch_chi
        hits = t[(t >= entered) & close]
        first = float(hits[0] - entered) if hits.size else math.nan
    return AdaptRun(name, s.completed, s.reached, s.total, s.t_end, ts, s.gamma_pos_max,
                    float(loop.chi[-1]), on_rms, off_rms, first, loop)


def surface_chi(mu_longitudinal: float, mu_lateral: float = 1.0) -> float:
    """The plant's steady-turn χ on a uniform surface (a turn on the spot at 0.8 rad/s)."""
    from ssmr_control.sim.mujoco_plant import MujocoParams
    from ssmr_control.sim.slip import steady_turn

    params = MujocoParams(mu_lateral=mu_lateral, mu_longitudinal=mu_longitudinal)
    return steady_turn(0.0, 0.8, params=params, settle=1.0, window=0.5).chi


def run_all(mission: Mission, friction_file: str, *, progress: bool = False,
            t_max: float = 300.0) -> tuple[list[AdaptRun], float]:
    """Every setting of :data:`CASES`; with the patch's reference χ."""
    patches = load_friction_patches(friction_file)
    if not patches:
        raise ValueError(f"{friction_file}: no friction patch")
    patch_chi = surface_chi(patches[0].mu_longitudinal, patches[0].mu_lateral)
    items: Any = CASES.items()
    if progress:
        from tqdm import tqdm

        items = tqdm(items, desc="missions on the MuJoCo robot", unit="run", total=len(CASES))
    runs = [run_case(n, o, mission, friction_file, patch_chi=patch_chi, t_max=t_max)
            for n, o in items]
    return runs, patch_chi


def markdown_table(runs: Sequence[AdaptRun]) -> str:
    """The comparison as a markdown table."""
    head = ("| setting | completed | t_end [s] | t_end/t* | γ_pos,max [mm] | χ at the end | "
            "yaw-rate error on the patch [rad/s] | off it [rad/s] |\n"
            "|---|---|---|---|---|---|---|---|")
    lines = [head]
    for r in runs:
        chi_end = "by yaw rate" if r.name == "chi_curve" else f"{r.chi_end:.3f}"
        lines.append(
            f"| {r.name} | {'yes' if r.completed else '**no**'} ({r.reached}/{r.total}) | "
            f"{r.t_end:.1f} | {r.t_end / r.t_star:.2f} | {1e3 * r.gamma_pos_max:.1f} | "
            f"{chi_end} | {r.yaw_error_patch:.4f} | {r.yaw_error_floor:.4f} |")
    return "\n".join(lines)


def figure_adapt(runs: Sequence[AdaptRun], mission: Mission, friction_file: str,
                 patch_chi: float, path: str | Path) -> Path:
    """XY paths over the patch, the χ applied over time, and the yaw-rate errors."""
    from matplotlib.patches import Rectangle

    from ssmr_control.plotting import plot_waypoints, save, subplots

    patches = load_friction_patches(friction_file)
    fig, axes = subplots(1, 3, figsize=(15.0, 4.6))
    ax = axes[0]
    for p in patches:
        ax.add_patch(Rectangle((p.x_min, p.y_min), p.x_max - p.x_min, p.y_max - p.y_min,
                               color="tab:orange", alpha=0.15, lw=0,
                               label=f"patch (μ_long {p.mu_longitudinal:g})"))
    colors = {r.name: f"C{i}" for i, r in enumerate(runs)}   # one colour per setting
    for r in runs:
        ax.plot(r.loop.true.x, r.loop.true.y, lw=1.4, label=r.name, color=colors[r.name])
    plot_waypoints(ax, mission.waypoints)
    xs = np.concatenate([r.loop.true.x for r in runs])
    ys = np.concatenate([r.loop.true.y for r in runs])
    ax.set_xlim(xs.min() - 0.3, xs.max() + 0.3)
    ax.set_ylim(ys.min() - 0.3, ys.max() + 0.3)
    ax.set_aspect("equal")
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.set_title("ground-truth paths")
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(True, alpha=0.3)
    ax = axes[1]
    for r in runs:
        if r.name != "chi_curve":       # its chi depends on the yaw rate of each command
            ax.plot(r.loop.true.t, r.loop.chi, lw=1.4, label=r.name, color=colors[r.name])
    ax.axhline(patch_chi, color="tab:orange", ls="--", lw=1, label=f"patch χ {patch_chi:.3f}")
    ax.axhline(FLOOR_CHI, color="0.4", ls=":", lw=1, label=f"floor χ {FLOOR_CHI:.3f}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("χ applied (constant: the parameter)")
    ax.set_title("χ the controller uses")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    ax = axes[2]
    for r in runs:
        p = node_configs(CASES[r.name], {})[0].control if r.name in CASES else ControlParams()
        _, _, err, on = tracking_error(r.loop, p, patches)
        ax.plot(r.loop.true.t[:-1], np.abs(err), lw=0.8, label=r.name, color=colors[r.name])
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|achieved − asked| yaw rate [rad/s]")
    ax.set_title("yaw-rate tracking error")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    return save(fig, path, tight_layout=True)


@dataclass(frozen=True)
class BagYaw:
    """A recorded run's yaw-rate tracking (see :func:`bag_yaw_tracking`)."""

    yaw_error_patch: float   # RMS [rad/s]
    yaw_error_floor: float   # RMS [rad/s]
    chi_estimates: np.ndarray  # ``chi_estimate`` of each status [-] (NaN where null)
    chi_times: np.ndarray      # their ``t`` [s]


def bag_yaw_tracking(path: str | Path, friction_file: str, chi: float = 1.0, *,
                     namespace: str = "") -> BagYaw:
    """The yaw-rate tracking of a run recorded by ``ssmr bringup --record`` on the MuJoCo
    robot: the ground truth's heading change over each command's interval against the
    command divided by the χ in use at it (the last ``chi_estimate`` of ``~/status`` before
    it, else ``chi``), on and off the patches of ``friction_file``.
    """
    import json

    from ssmr_control.io.bag import Bag

    ns = namespace.rstrip("/")
    with Bag(path) as bag:
        cmd: Any = bag.series(f"{ns}/cmd_vel")
        truth: Any = bag.series(f"{ns}/ground_truth/pose")
        status: Any = bag.series(f"{ns}/controller/status")
    st = [json.loads(s) for s in status.texts]
    chi_t = np.array([float(s.get("t") or 0.0) for s in st])
    chi_v = np.array([math.nan if s.get("chi_estimate") is None else float(s["chi_estimate"])
                      for s in st])
    t_cmd = cmd.times_ns() * 1e-9
    t_gt = truth.times_ns() * 1e-9
    yaw = np.unwrap(truth.yaw)
    # the χ of each command: the last estimate published at or before its stamp
    k = np.searchsorted(chi_t, t_cmd + 1e-9, side="right") - 1
    chi_cmd = np.where(k >= 0, chi_v[np.clip(k, 0, None)], chi)
    chi_cmd = np.where(np.isfinite(chi_cmd), chi_cmd, chi)
    asked = cmd.wz / chi_cmd
    # the achieved yaw rate over [t_i, t_{i+1}), from the ground truth
    ok = (t_cmd[:-1] >= t_gt[0]) & (t_cmd[1:] <= t_gt[-1]) & (np.diff(t_cmd) > 0)
    t0, t1 = t_cmd[:-1][ok], t_cmd[1:][ok]
    achieved = (np.interp(t1, t_gt, yaw) - np.interp(t0, t_gt, yaw)) / (t1 - t0)
    err = achieved - asked[:-1][ok]
    x0, y0 = np.interp(t0, t_gt, truth.x), np.interp(t0, t_gt, truth.y)
    patches = load_friction_patches(friction_file)
    on = np.array([any(p.contains(float(x), float(y)) for p in patches)
                   for x, y in zip(x0, y0)], bool)

    def rms(mask: np.ndarray) -> float:
        return float(np.sqrt(np.mean(err[mask] ** 2))) if mask.any() else math.nan

    return BagYaw(rms(on), rms(~on), chi_v, chi_t)
