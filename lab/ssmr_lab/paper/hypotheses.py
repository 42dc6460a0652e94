"""Hypotheses for the paper's results (``docs/method.md`` §7), as simulations one can run.

The literal eq. 16-17 on eq. 2 do not reproduce the paper's Tables 2, 3 and 5. Each
:class:`Variant` here changes one thing the paper leaves open or might have done
differently (a stopping rule, the ICR side, a sign convention, angle wrapping, atan2 for
atan, the printed polar model as the plant, no saturation, ...), and
:func:`run_variant` runs it in the loop of :func:`ssmr_control.core.simulate` (a follower
and, for eq. 9, a plant hook). The ``literal`` variant is tested to give the core
simulator's trajectory.

numpy and math only (the law functions and the model come from the core).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import partial
import math
from typing import Any, Callable, Sequence

import numpy as np

from ssmr_control.core import ControlParams, Law, Pose, Trajectory, make_law, saturate, simulate
from ssmr_control.core._ops import ARRAY, SCALAR
from ssmr_control.core.follower import Command, FollowerStatus, FollowerStep
from ssmr_control.core.laws import paper_law
from ssmr_control.core.model import derivative
from ssmr_control.core.transforms import target_frame_error

__all__ = [
    "Variant", "VARIANTS", "run_variant", "paper_law_atan2", "paper_law_atan2_signed",
    "paper_law_psi_flipped", "IdentityCheck", "polar_identity_residuals",
]

LawFn = Callable[[Any, Any, Any, ControlParams, Any], tuple[Any, Any]]


def _eq16_17(rho: Any, phi: Any, psi: Any, p: ControlParams, ops: Any) -> tuple[Any, Any]:
    """Eq. 16-17 on given polar coordinates ``(rho, phi, psi)``."""
    cp, sp = ops.cos(psi), ops.sin(psi)
    return rho * (p.k2 * phi * sp - p.k1 * cp), (rho / p.x_icr) * (p.k2 * phi * cp + p.k1 * sp)


def paper_law_atan2(
    ex: Any, ey: Any, eth: Any, p: ControlParams, ops: Any = SCALAR
) -> tuple[Any, Any]:
    """Eq. 16-17 on ordinary polar coordinates: ``rho = +sqrt(X^2 + Y^2)``, ``phi = atan2(Y, X)``.

    What a reader gets by writing ``atan2`` for the ``atan`` of eq. 4 and dropping sgn(X).
    """
    phi = ops.atan2(ey, ex)
    return _eq16_17(ops.hypot(ex, ey), phi, phi - eth, p, ops)


def paper_law_atan2_signed(
    ex: Any, ey: Any, eth: Any, p: ControlParams, ops: Any = SCALAR
) -> tuple[Any, Any]:
    """Eq. 16-17 with the signed ``rho`` of eq. 3 but ``phi = atan2(Y, X)`` in (-pi, pi]."""
    s = ops.where(ex >= 0.0, 1.0, -1.0)
    phi = ops.atan2(ey, ex)
    return _eq16_17(s * ops.hypot(ex, ey), phi, phi - eth, p, ops)


def paper_law_psi_flipped(
    ex: Any, ey: Any, eth: Any, p: ControlParams, ops: Any = SCALAR
) -> tuple[Any, Any]:
    """Eq. 16-17 with the opposite sign convention for psi: ``psi = theta - phi``.

    Figure 1 of the paper could be read either way; eq. 16-17 keep ``psi + theta = phi``
    replaced by ``theta - psi = phi``.
    """
    s = ops.where(ex >= 0.0, 1.0, -1.0)
    phi = ops.atan2(s * ey, ops.fabs(ex))
    return _eq16_17(s * ops.hypot(ex, ey), phi, eth - phi, p, ops)


@dataclass(frozen=True)
class Variant:
    """One way the paper's simulation could have differed from the printed equations.

    Attributes:
        key: short identifier.
        title: one line for tables.
        idea: what it tests and why it is plausible.
        law: the law function ``(ex, ey, eth, params, ops) -> (v, w)``.
        params: the law's parameters (Table 1 unless changed).
        plant_x_icr: the plant's x_ICR [m]; default the law's.
        plant: ``eq2`` (the kinematics of eq. 2) or ``eq9`` (the paper's printed polar model,
            eq. 9, typos included; point stabilisation to the origin only).
        wrap: wrap the heading error to (-pi, pi] (eq. 10 does not say).
        stop_on: ``pose`` (Sigma of Algorithm 1), ``position`` (``sqrt(X~^2 + Y~^2)``) or
            ``components`` (every one of ``|X~|, |Y~|, |theta~|`` below the tolerance).
        saturate: apply Algorithm 2.
        ratchet: Algorithm 2 read literally as *state*: ``k1 <- zeta k1``, ``k2 <- zeta k2``
            overwrite the gains, which then stay reduced for the rest of the run.
    """

    key: str
    title: str
    idea: str
    law: LawFn = paper_law
    params: ControlParams = field(default_factory=ControlParams)
    plant_x_icr: float | None = None
    plant: str = "eq2"
    wrap: bool = True
    stop_on: str = "pose"
    saturate: bool = True
    ratchet: bool = False


_NEG = ControlParams(x_icr=-0.045)
RUNNING, SUCCEEDED = FollowerStatus.RUNNING, FollowerStatus.SUCCEEDED

VARIANTS: tuple[Variant, ...] = (
    Variant("literal", "as printed",
            "eq. 16-17 on eq. 2, Algorithm 2, heading error wrapped, stop at Sigma < tol"),
    Variant("stop_position", "stop on position only",
            "stop (and switch way-points) when sqrt(X~^2 + Y~^2) < tol: "
            "the heading is not checked",
            stop_on="position"),
    Variant("stop_components", "stop when |X~|, |Y~|, |theta~| < tol",
            "the printed Table 2 residuals are each below 1e-3 while Sigma_ss reaches 1.2e-3",
            stop_on="components"),
    Variant("xicr_neg", "ICR on the other side (x_ICR = -0.045 in law and plant)",
            "the sign of x_ICR is a convention; the other side changes which half plane works",
            params=_NEG),
    Variant("law_sign", "law with -x_ICR, plant with +x_ICR",
            "a sign convention mismatch between the model (v_y = -x_ICR w) and the controller",
            params=_NEG, plant_x_icr=0.045),
    Variant("plant_sign", "law with +x_ICR, plant with -x_ICR",
            "the same mismatch the other way round", plant_x_icr=-0.045),
    Variant("no_wrap", "heading error not wrapped",
            "theta~ = theta - theta_d without wrapping (eq. 10 as printed)", wrap=False),
    Variant("atan2", "ordinary polar (rho >= 0, phi = atan2)",
            "atan2 for the atan of eq. 4 and no sgn(X) in eq. 3", law=paper_law_atan2),
    Variant("atan2_signed", "signed rho, phi = atan2",
            "atan2 for the atan of eq. 4, sgn(X) kept in eq. 3", law=paper_law_atan2_signed),
    Variant("psi_flipped", "psi = theta - phi",
            "the opposite reading of the angle psi in Figure 1", law=paper_law_psi_flipped),
    Variant("polar_plant", "plant = printed polar model eq. 9",
            "the authors simulated their own eq. 9 (with its typos) instead of eq. 2",
            plant="eq9"),
    Variant("unicycle_plant", "plant with x_ICR = 0",
            "the ICR effect left out of the simulated plant (law still with x_ICR = 0.045)",
            plant_x_icr=0.0),
    Variant("no_saturation", "no Algorithm 2",
            "unsaturated eq. 16-17 (speeds far beyond v_max)", saturate=False),
    Variant("unicycle_atan2", "plant with x_ICR = 0 and ordinary polar (atan2)",
            "the two most common simplifications together: a unicycle plant and atan2",
            law=paper_law_atan2, plant_x_icr=0.0),
    Variant("ratchet", "Algorithm 2 gains kept reduced",
            "k1 <- zeta k1, k2 <- zeta k2 overwrite the gains for the rest of the run",
            ratchet=True),
)


class _VariantFollower:
    """Algorithm 1 under a variant's error, stopping rule and command: the ``follower`` hook
    of :func:`~ssmr_control.core.sim.simulate` (loop, plant and record are the core's).
    """

    def __init__(self, variant: Variant, waypoints: Sequence[Pose], law: Law, tolerance: float,
                 goal_tolerance: float) -> None:
        self.v, self.p = variant, law.params
        self.waypoints = tuple(Pose(*w) for w in waypoints)
        self.tolerance, self.goal_tolerance = tolerance, goal_tolerance
        self.index = 0
        self.gain = 1.0  # Algorithm 2 gain factor carried over steps (``ratchet`` only)

    def _error(self, pose: Pose) -> tuple[float, float, float, float, float]:
        """``(X~, Y~, theta~, Sigma, stopping criterion)`` to the active way-point, eq. 10."""
        t = self.waypoints[self.index]
        ex, ey, eth = target_frame_error(pose.x, pose.y, pose.theta, t.x, t.y, t.theta)
        if not self.v.wrap:
            eth = pose.theta - t.theta
        s = math.sqrt(ex * ex + ey * ey + eth * eth)
        if self.v.stop_on == "position":
            return ex, ey, eth, s, math.hypot(ex, ey)
        if self.v.stop_on == "components":
            return ex, ey, eth, s, max(abs(ex), abs(ey), abs(eth))
        return ex, ey, eth, s, s

    def step(self, pose: Pose) -> FollowerStep:
        last = len(self.waypoints) - 1
        ex, ey, eth, s, crit = self._error(pose)
        while self.index < last and crit < self.tolerance:
            self.index += 1
            ex, ey, eth, s, crit = self._error(pose)
        if self.index == last and crit < self.goal_tolerance:
            return FollowerStep(Command(0.0, 0.0, 1.0, s), self.index, 0, SUCCEEDED)
        v = w = 0.0
        if math.isfinite(s):
            var, p = self.v, self.p
            v, w = var.law(ex, ey, eth, p, SCALAR)
            v, w = self.gain * v, self.gain * w
            if var.saturate:
                v, w, zeta = saturate(v, w, p.c, p.v_max)
                if var.ratchet:
                    self.gain *= zeta
            if not (math.isfinite(v) and math.isfinite(w)):
                v = w = 0.0
        return FollowerStep(Command(v, w, 1.0, s), self.index, 0, RUNNING)


class _Eq9Plant:
    """The paper's printed polar model, eq. 9 (typos included), as the ``plant`` hook.

    ``rho' = cos(psi) v - x_ICR sin(psi) w``, ``psi' = -sin(psi) v + (x_ICR cos(psi)/rho - 1) w``,
    ``theta' = w``, RK4 on ``(rho, psi)``; the loop's ``(x, y)`` are read back from it.
    """

    def __init__(self, start: Pose) -> None:
        sg = 1.0 if start.x >= 0.0 else -1.0
        self.rho = sg * math.hypot(start.x, start.y)
        self.psi = math.atan2(sg * start.y, abs(start.x)) - start.theta

    def __call__(self, x: float, y: float, th: float, v: float, w: float, xi: float,
                 dt: float) -> tuple[float, float, float]:
        def f(r: float, p: float) -> tuple[float, float]:
            rr = r if abs(r) > 1e-300 else 1e-300
            return (math.cos(p) * v - xi * math.sin(p) * w,
                    -math.sin(p) * v + (xi * math.cos(p) / rr - 1.0) * w)

        rho, psi = self.rho, self.psi
        k1 = f(rho, psi)
        k2 = f(rho + 0.5 * dt * k1[0], psi + 0.5 * dt * k1[1])
        k3 = f(rho + 0.5 * dt * k2[0], psi + 0.5 * dt * k2[1])
        k4 = f(rho + dt * k3[0], psi + dt * k3[1])
        self.rho = rho + dt / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        self.psi = psi + dt / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        th = th + dt * w
        return self.rho * math.cos(self.psi + th), self.rho * math.sin(self.psi + th), th


def run_variant(
    variant: Variant,
    start: Pose,
    waypoints: Sequence[Pose],
    *,
    tolerance: float = 0.1,
    goal_tolerance: float = 1e-3,
    dt: float = 1e-3,
    t_max: float = 60.0,
) -> Trajectory:
    """Algorithm 1 under the variant's rules, in the loop of :func:`ssmr_control.core.simulate`.

    ``sigma`` in the result is the full pose error of Algorithm 1 (with the variant's
    heading wrapping), whatever the stopping rule.
    """
    plant = None
    if variant.plant == "eq9":
        if len(waypoints) != 1 or any(waypoints[0]):
            raise ValueError("the eq. 9 plant is for point stabilisation to the origin only")
        plant = _Eq9Plant(Pose(*start))
    tr = simulate(make_law("paper", variant.params), start, waypoints, tolerance=tolerance,
                  goal_tolerance=goal_tolerance, dt=dt, t_max=t_max,
                  x_icr_plant=variant.plant_x_icr, follower=partial(_VariantFollower, variant),
                  plant=plant)
    return replace(tr, law=f"paper/{variant.key}")


@dataclass(frozen=True)
class IdentityCheck:
    """Largest residuals of eq. 13-15 over random poses (:func:`polar_identity_residuals`)."""

    n: float
    x_icr: float
    rho_rel: float  # max |rho' + k1 rho| / |rho| [-]
    phi_abs: float  # max |phi' + k2 phi| [rad/s]
    w_over_rho_max: float  # max |w / rho| [1/(m s)]
    w_over_rho_bound: float  # (k2 pi/2 + k1)/|x_ICR| [1/(m s)]


def polar_identity_residuals(
    n: int = 100_000, seed: int = 0, x_icr: float = 0.045
) -> IdentityCheck:
    """Check eq. 13-15 numerically: under unsaturated eq. 16-17, ``rho' = -k1 rho`` and
    ``phi' = -k2 phi`` exactly, while ``theta' = w`` is proportional to rho.

    ``n`` random poses with ``|X|, |Y| <= 4`` m (``|X| >= 1e-3`` to stay off the X = 0 jump)
    and any heading. ``rho'`` and ``phi'`` come from eq. 2 by the chain rule
    (``rho' = sgn(X)(X X' + Y Y')/|p|``, ``phi' = (X Y' - Y X')/|p|^2``), not from the law's
    own algebra.

    Returns the largest relative residuals, the largest ``|w / rho|`` seen and its bound
    ``(k2 pi/2 + k1)/|x_ICR|`` [1/(m s)].
    """
    rng = np.random.default_rng(seed)
    p = ControlParams(x_icr=x_icr)
    law = make_law("paper", p)
    x = rng.uniform(-4, 4, n)
    x = np.where(np.abs(x) < 1e-3, 1e-3, x)
    y = rng.uniform(-4, 4, n)
    th = rng.uniform(-math.pi, math.pi, n)
    v, w = law.batch(x, y, th)
    dx, dy, _ = derivative(x, y, th, v, w, p.x_icr, ARRAY)
    sg = np.where(x >= 0, 1.0, -1.0)
    r2 = x * x + y * y
    rho = sg * np.sqrt(r2)
    phi = np.arctan2(sg * y, np.abs(x))
    rho_dot = sg * (x * dx + y * dy) / np.sqrt(r2)
    phi_dot = (x * dy - y * dx) / r2
    return IdentityCheck(
        n=float(n), x_icr=x_icr,
        rho_rel=float(np.max(np.abs(rho_dot + p.k1 * rho) / np.abs(rho))),
        phi_abs=float(np.max(np.abs(phi_dot + p.k2 * phi))),
        w_over_rho_max=float(np.max(np.abs(w / rho))),
        w_over_rho_bound=(p.k2 * math.pi / 2 + p.k1) / abs(p.x_icr),
    )
