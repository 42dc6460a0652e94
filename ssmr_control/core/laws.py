"""Posture laws: errors in, ``(v, w)`` out.

Every law maps the robot pose expressed in the target frame, ``(X~, Y~, theta~)`` of
eq. 10, to an *unsaturated* body command ``(v [m/s], w [rad/s])``. Saturation
(Algorithm 2) is applied afterwards, to every law alike (:mod:`.saturation`).

Each law is written once against an ``ops`` namespace, so it runs on floats (the nodes)
and on numpy arrays (the batch simulator) with the same arithmetic.

Laws:

``paper``
    Eq. 16-17 exactly as printed, on the signed polar coordinates of eq. 3-4.
``robust``
    Ours: a bidirectional Lyapunov polar law applied at the ICR point P. Converges from
    every start pose for any ``x_ICR``; see :func:`robust_law`.
``astolfi``
    Baseline: the forward-only polar law of Aicardi, Casalino, Bicchi and Balestrino (1995)
    at the ICR point P.
``graceful``
    Baseline: the Park-Kuipers smooth law (as in Nav2's graceful controller) at P, with a
    slow-down radius and a final rotation.
``pure_pursuit``
    Baseline: pure pursuit of the goal point P, rotate-in-place when the goal is behind,
    and a final rotation to the goal heading.
``rotation_shim``
    Baseline: rotate in place to face P_d (either way), drive straight, then turn to the goal
    heading, as Nav2's rotation shim does in front of a path tracker. Rotate, translate,
    rotate is the shortest motion under Algorithm 2's rhombus, so with high gains this law
    sits close to the time bound ``t* = (d + c |dtheta|) / v_max``.
``mppi``
    Peer: a sampling-based MPPI law after Nav2's (:mod:`ssmr_control.core.mppi`). It is
    stateful (warm start, seeded noise), so it runs on the scalar path only: it is in
    :data:`ALL_LAW_NAMES` but not in :data:`LAW_NAMES`, the laws the batch simulator and
    the sweeps iterate over.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Protocol, Sequence, TypeVar

from ssmr_control.core._ops import ARRAY, SCALAR, FloatArray, Ops, Real
from ssmr_control.core.mppi import Mppi, MppiConfig
from ssmr_control.core.params import ControlParams, ParamError
from ssmr_control.core.transforms import signed_polar, wrap_angle

__all__ = [
    "Law",
    "LAWS",
    "LAW_NAMES",
    "STATEFUL_LAW_NAMES",
    "ALL_LAW_NAMES",
    "make_law",
    "paper_law",
    "robust_law",
    "astolfi_law",
    "graceful_law",
    "pure_pursuit_law",
    "rotation_shim_law",
]


#: The value type of a law's gains: a float, or one value per robot of a batch.
_G = TypeVar("_G", float, FloatArray, covariant=True)


class LawGains(Protocol[_G]):
    """The parameters a law reads: a :class:`ControlParams`, or the batch simulator's view
    of one with some gains given per robot (``simulate_batch(gains=...)``).

    ``x_icr`` [m] and ``v_max`` [m/s] are one value for every robot; the gains of eq. 14-17
    (``k1``, ``k2``) and of the Lyapunov polar law (``k_rho``, ``k_alpha``, ``k_beta``)
    [1/s] are a float or, on the batch path, one float per robot.
    """

    @property
    def x_icr(self) -> float: ...
    @property
    def v_max(self) -> float: ...
    @property
    def k1(self) -> _G | float: ...
    @property
    def k2(self) -> _G | float: ...
    @property
    def k_rho(self) -> _G | float: ...
    @property
    def k_alpha(self) -> _G | float: ...
    @property
    def k_beta(self) -> _G | float: ...


class LawFn(Protocol):
    """A posture law: ``(v [m/s], w [rad/s])`` from the target-frame error of eq. 10."""

    def __call__(
        self, ex: Real, ey: Real, eth: Real, p: LawGains[Real], ops: Ops[Real] = ..., /
    ) -> tuple[Real, Real]: ...


#: Below this distance to P_d [m] the baselines stop translating and turn to the goal heading.
FINAL_ROTATION_RADIUS = 2.5e-4
#: Park-Kuipers / Nav2 graceful defaults: k_phi, k_delta, beta, lambda, slow-down radius [m].
GRACEFUL_K_PHI = 2.0
GRACEFUL_K_DELTA = 1.0
GRACEFUL_BETA = 0.4
GRACEFUL_LAMBDA = 2.0
GRACEFUL_SLOWDOWN = 0.2
#: ``rotation_shim`` translates only once the bearing of P_d is within this [rad].
SHIM_ALIGNED = 0.02
#: Nav2's ``initial_rotation_threshold`` [rad]: turn in place first if the goal bearing is larger.
GRACEFUL_ROTATE_FIRST = math.pi / 2.0


def paper_law(
    ex: Real, ey: Real, eth: Real, p: LawGains[Real], ops: Ops[Real] = SCALAR
) -> tuple[Real, Real]:
    """Eq. 16-17 as printed, with ``psi + theta = phi`` (eq. 4).

    ``v = rho (k2 phi sin(psi) - k1 cos(psi))``,
    ``w = (rho / x_ICR)(k2 phi cos(psi) + k1 sin(psi))``.

    With the exact polar kinematics (docs/method.md §2) this gives ``rho' = -k1 rho``
    and ``phi' = -k2 phi`` (eq. 13-15). The heading is *not* driven: ``theta' = w`` is
    proportional to ``rho`` and freezes as ``rho -> 0``, so the final heading error is
    whatever the path left it at (docs/method.md §7).

    At ``rho = 0`` the command is zero. At ``X = 0`` we take ``sgn(0) = +1`` (see
    :func:`signed_polar`). Across ``X = 0`` (``Y != 0``) the law is discontinuous, as the
    paper intends: ``rho`` changes sign and ``phi`` jumps from ``+-pi/2`` to ``-+pi/2``, so
    the ``k1`` part of the command is continuous while the ``k2 phi`` part flips sign.
    """
    rho, phi, psi = signed_polar(ex, ey, eth, ops)
    cp = ops.cos(psi)
    sp = ops.sin(psi)
    v = rho * (p.k2 * phi * sp - p.k1 * cp)
    w = (rho / p.x_icr) * (p.k2 * phi * cp + p.k1 * sp)
    return v, w


def icr_error(ex: Real, ey: Real, c: Real, s: Real, x_icr: float) -> tuple[Real, Real]:
    """Position of the ICR point P relative to the goal's P_d, in the target frame [m].

    ``(ex, ey)`` is the COG error of eq. 10 and ``(c, s)`` the cosine and sine of the heading
    error. The goal COG is the origin with heading 0, so ``P_d = (x_ICR, 0)``.
    """
    return ex + x_icr * (c - 1.0), ey + x_icr * s


def _lyapunov_polar(
    px: Real, py: Real, th: Real, c: Real, s: Real, k_e: Real | float, k_a: Real | float,
    h: Real | float, ops: Ops[Real],
) -> tuple[Real, Real, Real, Real]:
    """Forward Lyapunov polar law for a unicycle at ``(px, py, th)`` going to the origin.

    ``c, s`` are ``cos(th), sin(th)``, which the caller already has. Returns the command
    ``(u, w)`` and the coordinates it was computed from, ``e`` [m] and ``alpha`` [rad].

    Coordinates (Aicardi et al. 1995): ``e = |p|``, ``beta = atan2(-py, -px)`` the
    direction to the goal in the goal frame, ``alpha = wrap(beta - th)`` the bearing of the
    goal seen from the robot. Kinematics: ``e' = -u cos(alpha)``,
    ``alpha' = -w + u sin(alpha)/e``, ``beta' = u sin(alpha)/e``.

    Law: ``u = k_e e cos(alpha)``, ``w = k_a alpha + k_e cos(alpha) sinc(alpha)(alpha + h beta)``.
    With ``V = (e^2 + alpha^2 + h beta^2)/2`` this gives
    ``V' = -k_e e^2 cos^2(alpha) - k_a alpha^2 <= 0``.

    ``cos(alpha)`` and ``sin(alpha)`` come from the direction to the goal and ``(c, s)`` by
    angle subtraction, and ``alpha = wrap(beta - th)``: one inverse trig call and no forward
    ones. At ``e = 0`` the direction is taken as ``beta = 0``.
    """
    e = ops.hypot(px, py)
    at_goal = e <= 0.0
    e_safe = ops.where(at_goal, 1.0, e)
    cb = ops.where(at_goal, 1.0, -px / e_safe)     # cos(beta)
    sb = -py / e_safe                              # sin(beta); (-)0 at the goal
    beta = ops.atan2(sb, cb)
    ca = cb * c + sb * s                           # cos(beta - th)
    sa = sb * c - cb * s                           # sin(beta - th)
    alpha = wrap_angle(beta - th, ops)  # = atan2(sa, ca), without a second atan2
    small = ops.fabs(alpha) < 1e-12
    sinc = ops.where(small, 1.0, sa / ops.where(small, 1.0, alpha))
    u = k_e * e * ca
    w = k_a * alpha + k_e * ca * sinc * (alpha + h * beta)
    return u, w, e, alpha


def _bidirectional_at_p(
    ex: Real, ey: Real, eth: Real, x_icr: float, ops: Ops[Real]
) -> tuple[Real, Real, Real, Real, Real]:
    """The ICR point's error and the direction of motion of the bidirectional laws.

    Returns ``(c, s, px, py, sgn)``: the cosine and sine of the heading error, P relative to
    P_d (:func:`icr_error`), and ``sgn = +1`` (forward) when P_d lies ahead of the robot
    (``-p . (cos, sin) >= 0``), else ``-1`` (the reversed vehicle).
    """
    c = ops.cos(eth)
    s = ops.sin(eth)
    px, py = icr_error(ex, ey, c, s, x_icr)
    sgn = ops.where(px * c + py * s <= 0.0, 1.0, -1.0)  # -px c - py s >= 0, exactly
    return c, s, px, py, sgn


def _final_rotation(
    dist: Real, v: Real, w: Real, eth: Real, k_alpha: Real | float, ops: Ops[Real]
) -> tuple[Real, Real]:
    """The baselines' last phase: within :data:`FINAL_ROTATION_RADIUS` [m] of the goal
    (``dist``), stop and turn in place to the goal heading, ``(0, -k_alpha theta~)``; else
    ``(v, w)``.
    """
    final = dist < FINAL_ROTATION_RADIUS
    return ops.where(final, 0.0, v), ops.where(final, -k_alpha * eth, w)


def robust_law(
    ex: Real, ey: Real, eth: Real, p: LawGains[Real], ops: Ops[Real] = SCALAR
) -> tuple[Real, Real]:
    """Ours: bidirectional signed-polar Lyapunov law at the ICR point P.

    Why it converges from every pose, for any ``x_ICR`` (including ``x_ICR < 0``):

    1. From eq. 2, the point ``P = COG + x_ICR (cos, sin)`` obeys ``P' = v (cos, sin)``,
       ``theta' = w``: an exact unicycle, no approximation. The goal pose maps to
       ``P_d = (x_ICR, 0)`` in the target frame with the same heading. ``P -> P_d`` and
       ``theta -> theta_d`` is the same as ``COG -> goal``.
    2. For the unicycle at P we use the Lyapunov polar law of :func:`_lyapunov_polar`
       (gains ``k_rho``, ``k_alpha``, ``k_beta``), whose ``V`` decreases along every trajectory, so
       ``e, alpha, beta -> 0``: position *and* heading converge, unlike eq. 16-17 which
       leave the heading free.
    3. Like the paper's signed polar ``rho``, the sign of the motion is chosen by the half
       plane: forward when the goal lies ahead of the robot (``cos(alpha) >= 0``), else the
       same law for the reversed vehicle (``(px, py) -> -(px, py)``, ``v -> -v``). In each
       mode ``|alpha| <= pi/2`` is invariant (at ``|alpha| = pi/2``, ``u = 0`` and
       ``alpha' = -k_alpha alpha`` points inwards), and near the boundary both modes push
       away from it, so the switch happens at most once and does not chatter.
    4. Algorithm 2 multiplies ``(v, w)`` by ``zeta in (0, 1]``: a time rescaling that keeps
       the path and the sign of ``V'``, so saturation keeps convergence.
    """
    c, s, px, py, sgn = _bidirectional_at_p(ex, ey, eth, p.x_icr, ops)
    u, w, _, _ = _lyapunov_polar(sgn * px, sgn * py, eth, c, s, p.k_rho, p.k_alpha, p.k_beta, ops)
    return sgn * u, w


def astolfi_law(
    ex: Real, ey: Real, eth: Real, p: LawGains[Real], ops: Ops[Real] = SCALAR
) -> tuple[Real, Real]:
    """Baseline: forward-only Aicardi/Astolfi polar law at the ICR point P.

    Same Lyapunov law as ``robust`` (gains ``k_rho``, ``k_alpha``, ``k_beta``) but always
    forward, so a goal behind the robot costs a turn.
    """
    c = ops.cos(eth)
    s = ops.sin(eth)
    px, py = icr_error(ex, ey, c, s, p.x_icr)
    u, w, _, _ = _lyapunov_polar(px, py, eth, c, s, p.k_rho, p.k_alpha, p.k_beta, ops)
    return u, w


def graceful_law(
    ex: Real, ey: Real, eth: Real, p: LawGains[Real], ops: Ops[Real] = SCALAR
) -> tuple[Real, Real]:
    """Baseline: Park-Kuipers smooth law at P, as in Nav2's graceful controller.

    Egocentric polar coordinates of P: ``r`` the distance to ``P_d``, ``theta_t`` the goal
    orientation and ``delta`` the robot heading, both relative to the line of sight.
    Curvature ``kappa = -(1/r)[k_delta (delta - atan(-k_phi theta_t))
    + (1 + k_phi/(1 + (k_phi theta_t)^2)) sin(delta)]``, speed
    ``v = v_cap / (1 + beta |kappa|^lambda)`` with ``v_cap`` ramping down inside a
    slow-down radius, ``w = kappa v``. As in Nav2, when the goal bearing ``|delta|`` exceeds
    :data:`GRACEFUL_ROTATE_FIRST` it first turns in place (``w = -k_alpha delta``); without
    that the forward-only law spirals away from goals behind it, since ``kappa ~ 1/r``.
    Inside :data:`FINAL_ROTATION_RADIUS` it turns in place to the goal heading.
    """
    px, py = icr_error(ex, ey, ops.cos(eth), ops.sin(eth), p.x_icr)
    r = ops.hypot(px, py)
    los = ops.atan2(-py, -px)
    theta_t = wrap_angle(-los, ops)
    delta = wrap_angle(eth - los, ops)
    r_safe = ops.maximum(r, 1e-12)
    k_phi = GRACEFUL_K_PHI
    kappa = -(1.0 / r_safe) * (
        GRACEFUL_K_DELTA * (delta - ops.atan2(-k_phi * theta_t, 1.0))
        + (1.0 + k_phi / (1.0 + (k_phi * theta_t) ** 2)) * ops.sin(delta)
    )
    v_cap = p.v_max * ops.minimum(1.0, r / GRACEFUL_SLOWDOWN)
    v = v_cap / (1.0 + GRACEFUL_BETA * ops.fabs(kappa) ** GRACEFUL_LAMBDA)
    w = kappa * v
    turn = ops.fabs(delta) > GRACEFUL_ROTATE_FIRST
    v = ops.where(turn, 0.0, v)
    w = ops.where(turn, -p.k_alpha * delta, w)
    return _final_rotation(r, v, w, eth, p.k_alpha, ops)


def pure_pursuit_law(
    ex: Real, ey: Real, eth: Real, p: LawGains[Real], ops: Ops[Real] = SCALAR
) -> tuple[Real, Real]:
    """Baseline: pure pursuit of P_d with rotate-in-place and a final rotation.

    Speed ``v = min(v_max, k_rho e)``, curvature ``2 sin(alpha) / e``. When the goal is
    behind (``cos(alpha) < 0``) it turns in place with ``w = k_alpha alpha``; inside
    :data:`FINAL_ROTATION_RADIUS` it turns to the goal heading with ``w = -k_alpha theta~``.
    """
    px, py = icr_error(ex, ey, ops.cos(eth), ops.sin(eth), p.x_icr)
    e = ops.hypot(px, py)
    alpha = wrap_angle(ops.atan2(-py, -px) - eth, ops)
    v = ops.minimum(p.v_max, p.k_rho * e)
    w = 2.0 * v * ops.sin(alpha) / ops.maximum(e, 1e-12)
    behind = ops.cos(alpha) < 0.0
    v = ops.where(behind, 0.0, v)
    w = ops.where(behind, p.k_alpha * alpha, w)
    return _final_rotation(e, v, w, eth, p.k_alpha, ops)


def rotation_shim_law(
    ex: Real, ey: Real, eth: Real, p: LawGains[Real], ops: Ops[Real] = SCALAR
) -> tuple[Real, Real]:
    """Baseline: rotate to face P_d, drive straight, rotate to the goal heading.

    The direction of motion is chosen as in :func:`robust_law` (forward when P_d lies ahead,
    else reversing), and the command is the polar law of :func:`_lyapunov_polar` with no
    approach-angle term (``h = 0``). Then ``alpha' = -w + u sin(alpha)/e = -k_alpha alpha``
    exactly: the bearing decays on its own and the path of P is the straight line to P_d.
    While the bearing is above :data:`SHIM_ALIGNED` the robot only turns
    (``v = 0``, ``w = k_alpha alpha``, so again ``alpha' = -k_alpha alpha``); inside
    :data:`FINAL_ROTATION_RADIUS` it turns to the goal heading with ``w = -k_alpha theta~``.
    Nav2's RotationShimController does the first turn in front of a path tracker.

    A turn, a straight line and a turn is the shortest motion from pose to pose under the
    rhombus ``|v| + c |w| <= v_max`` when the two turns go the same way, so with high gains
    (they saturate) the time approaches ``t* = (d + c |dtheta|) / v_max``. The price is
    a stop-and-turn motion and a heading that is not driven until the end.
    """
    c, s, px, py, sgn = _bidirectional_at_p(ex, ey, eth, p.x_icr, ops)
    u, w, e, alpha = _lyapunov_polar(sgn * px, sgn * py, eth, c, s, p.k_rho, p.k_alpha, 0.0, ops)
    turn = ops.fabs(alpha) > SHIM_ALIGNED
    v = ops.where(turn, 0.0, sgn * u)
    w = ops.where(turn, p.k_alpha * alpha, w)
    return _final_rotation(e, v, w, eth, p.k_alpha, ops)


LAWS: dict[str, LawFn] = {
    "paper": paper_law,
    "robust": robust_law,
    "astolfi": astolfi_law,
    "graceful": graceful_law,
    "pure_pursuit": pure_pursuit_law,
    "rotation_shim": rotation_shim_law,
}
#: The pure laws: functions of the error alone, on the scalar and the batch path.
LAW_NAMES: tuple[str, ...] = tuple(LAWS)
#: Laws with a state of their own (scalar path only, one instance per robot).
STATEFUL_LAW_NAMES: tuple[str, ...] = ("mppi",)
#: Every law the follower and the controller node accept.
ALL_LAW_NAMES: tuple[str, ...] = LAW_NAMES + STATEFUL_LAW_NAMES


def mppi_config(p: ControlParams) -> MppiConfig:
    """The ``mppi`` law's settings from the controller parameters (temperature and noise)."""
    return MppiConfig(temperature=p.mppi_temperature, noise_v=p.mppi_noise_v,
                      noise_w=p.mppi_noise_w)


@dataclass(frozen=True)
class Law:
    """A named law bound to its parameters. Returns unsaturated commands.

    A stateful law (``mppi``) keeps its state in the instance: build one per robot and
    call it once per control period; :meth:`reset` starts it afresh.
    """

    name: str
    params: ControlParams

    def __post_init__(self) -> None:
        if self.name not in ALL_LAW_NAMES:
            raise ValueError(
                f"unknown law {self.name!r}; choose one of {', '.join(ALL_LAW_NAMES)}")
        if self.name == "paper" and abs(self.params.x_icr) < 1e-6:
            raise ParamError("law 'paper' needs a non-zero x_icr: eq. 17 divides by it")
        if self.name == "mppi":
            p = self.params
            # the rhombus of Algorithm 2 is |v| + chi c |w| <= v_max (see _finish in the follower)
            object.__setattr__(self, "_mppi", Mppi(p.x_icr, p.c * p.chi, p.v_max, mppi_config(p)))

    @property
    def stateful(self) -> bool:
        """True for a law with a state of its own (warm start, noise generator)."""
        return self.name in STATEFUL_LAW_NAMES

    def __call__(self, ex: float, ey: float, eth: float) -> tuple[float, float]:
        """Scalar path: floats in, floats out."""
        if self.name == "mppi":
            return self._mppi.command(ex, ey, eth)  # type: ignore[attr-defined]
        v, w = LAWS[self.name](ex, ey, eth, self.params, SCALAR)
        return float(v), float(w)

    def plan(
        self, ex: float, ey: float, eth: float, ahead: Sequence[tuple[float, float, float]] = (),
        tolerance: float = 0.0,
    ) -> tuple[float, float]:
        """Scalar path with the mission's context: ``ahead`` are the next way-points in the
        active target's frame and ``tolerance`` Algorithm 1's epsilon. Only ``mppi`` looks
        at them (its way-point progress critic); for the others this is :meth:`__call__`.
        """
        if self.name == "mppi":
            mppi: Mppi = self._mppi  # type: ignore[attr-defined]
            return mppi.command(ex, ey, eth, ahead, tolerance)
        return self(ex, ey, eth)

    def reset(self) -> None:
        """Start a stateful law afresh (warm start cleared, noise seed restarted)."""
        if self.name == "mppi":
            self._mppi.reset()  # type: ignore[attr-defined]

    def batch(
        self, ex: FloatArray, ey: FloatArray, eth: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Array path: numpy arrays in, arrays out."""
        if self.name not in LAWS:
            raise ValueError(f"law {self.name!r} is stateful and runs on the scalar path only; "
                             f"the batch path takes {', '.join(LAW_NAMES)}")
        return LAWS[self.name](ex, ey, eth, self.params, ARRAY)


def make_law(name: str, params: ControlParams | None = None) -> Law:
    """Build a law by name (``paper``, ``robust``, ``astolfi``, ``graceful``, ``pure_pursuit``,
    ``rotation_shim``, ``mppi``). A stateful law gets a fresh state.
    """
    return Law(name, params or ControlParams())
