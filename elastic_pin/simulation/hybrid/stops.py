"""Joint stops: their options, the one test of positions against the limits, compliant stops.

The stops are exact unilateral constraints by default
(:mod:`~elastic_pin.simulation.hybrid.exact_stops`); this module holds their options
(:class:`JointStops`), the test of link positions against the limits every stepper uses
(:class:`JointRange`), and the compliant stops, the position limits as stiff, damped, unilateral
springs. With compliant stops a joint i with finite limits [q_lo, q_hi] feels, beyond a limit, the
torque of a stop that pushes back and never pulls. With the penetration δ = q_i − q_hi > 0 past the
upper limit the stop torque is τ_i = −max(0, k_i δ + d_i q̇_i); with δ = q_lo − q_i > 0 past the
lower limit it is τ_i = max(0, k_i δ − d_i q̇_i); inside the limits it is zero. A link pressed into
its stop by a torque τ rests at the limit plus the static penetration τ/k_i. The stops act on the
link positions q only and only in the simulator: the smooth model that ``linearize``, the feedback
linearization and the equilibrium analysis use has no stops.

Compliant stops given ``JointStops(stiffness_ratio=25)``: the stop of joint i is 25 times as stiff
as the joint's transmission, k_i = 25 S_i (S = ``robot.stiffness(x0)``, the constant K of elastic
joints), at least m_i·(100 rad/s)², so that a link pressed in by its transmission stops within 1/26
≈ 4 % of the spring's deflection past the limit (on Dexter driven into its limits by the eq. 6 law,
within 8e-5 rad), and d_i = 2ζ sqrt(k_i m_i) with ζ = 1 (critically damped: a link alone on its
stop leaves it with 0.14 of its impact speed, 0.30 at ζ = 0.5). m_i is the joint's effective
inertia 1/(M⁻¹(q))_ii (the link inertia the stop decelerates), the smallest found at the neutral
configuration and 64 configurations drawn within the limits (fixed seed): the effective inertia of
a wrist joint changes by an order of magnitude over the workspace (15 times on Dexter's joint 5),
and the smallest makes ζ an upper bound wherever the contact happens. The stop's frequency
sqrt(k_i/m_i) = 5 sqrt(S_i/m_i) is then about 5 times the joint's own spring mode, and the
fixed-step integrator takes about 5 times more steps, only in the control periods in which a stop
is engaged. All of it is a property of the robot (not of the initial state, for elastic joints), so
a continued run has the same stops.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ..._validation import (
    FloatArray,
    float_array,
    nonnegative_scalar,
    per_joint,
    positive_scalar,
    short_repr,
)
from ...arm import Arm
from ...errors import InvalidArgument, JointLimitError
from ...models.base import ActuatedRobot

__all__ = [
    "INERTIA_SAMPLES",
    "JOINT_LIMIT_MODES",
    "LOCK_TOLERANCE",
    "MIN_STOP_FREQUENCY",
    "JointRange",
    "JointStops",
    "StopSides",
    "StopTorques",
    "compliant_stops",
    "default_stop_stiffness",
    "joint_limit_options",
    "joint_range",
    "limit_violation_error",
    "pinned_joint_limits",
    "smallest_effective_inertia",
]

#: The names ``simulate(joint_limits=...)`` accepts (or a :class:`JointStops`).
JOINT_LIMIT_MODES = ("stop", "error", "ignore")
#: A joint within this distance of its limit [rad] (or [m]), relative to max(1, abs(limit)),
#: counts as at the limit (for a lock, or for a constraint an impact sees).
LOCK_TOLERANCE = 1e-12
#: Lowest default natural frequency of a stop on its joint's inertia in [rad/s] (a floor for
#: very soft transmissions).
MIN_STOP_FREQUENCY = 100.0


@dataclass(frozen=True)
class JointStops:
    """Options of the stops at the joint limits (``simulate(joint_limits=JointStops(...))``).

    By default the stops are exact unilateral constraints
    (:mod:`~elastic_pin.simulation.hybrid.exact_stops`): no penetration, impacts resolved by the
    impact law with the coefficient of restitution ``restitution``, a joint at rest on its stop
    held there until the stop would pull. Given ``stiffness`` or ``stiffness_ratio`` they are
    compliant: stiff, damped, unilateral springs (module docstring).

    Attributes:
        restitution: Coefficient of restitution e ∈ [0, 1] of the exact stops. The default 0
            (plastic: the least-kinetic-energy impulse) is the stop of geared and
            cable-driven arms, elastomer bumpers that take the impact without a rebound.
        rest_velocity: Approach speed below which an impact of the exact stops is plastic
            [rad/s] (or [m/s]), positive: it ends a bouncing sequence (e > 0) after finitely
            many impacts. At the default 0.01 rad/s a bounce rises by v²/(2q̈) ≈ 5e-6 rad
            against q̈ = 10 rad/s².
        stiffness: Stiffness k of compliant stops in [N·m/rad] (or [N/m] for prismatic
            joints), a scalar or one value per joint ``(n,)``.
        damping_ratio: ζ of each compliant stop on its joint's effective inertia, scalar or
            ``(n,)``, non-negative; d_i = 2ζ_i sqrt(k_i m_i).
        stiffness_ratio: Compliant stops of stiffness k_i = ``stiffness_ratio``·S_i, S_i the
            joint's transmission stiffness (module docstring; 25 was the former default);
            positive, unused when ``stiffness`` is given.
    """

    restitution: float = 0.0
    rest_velocity: float = 0.01
    stiffness: float | ArrayLike | None = None
    damping_ratio: float | ArrayLike = 1.0
    stiffness_ratio: float | None = None

    def __post_init__(self) -> None:
        e = nonnegative_scalar("restitution", self.restitution)
        if e > 1.0:
            raise InvalidArgument(f"`restitution` must be within [0, 1], got {e!r}")
        positive_scalar("rest_velocity", self.rest_velocity)
        if self.stiffness_ratio is not None:
            positive_scalar("stiffness_ratio", self.stiffness_ratio)
        if self.stiffness is not None and np.ndim(self.stiffness) == 0:
            positive_scalar("stiffness", self.stiffness)
        if np.ndim(self.damping_ratio) == 0:
            nonnegative_scalar("damping_ratio", self.damping_ratio)
        else:
            zeta = float_array("damping_ratio", self.damping_ratio)
            if not np.all(zeta >= 0.0):  # also refuses NaN
                raise InvalidArgument(f"`damping_ratio` must be non-negative, got {zeta}")

    @property
    def exact(self) -> bool:
        """Whether the stops are exact constraints (neither ``stiffness`` nor
        ``stiffness_ratio`` given)."""
        return self.stiffness is None and self.stiffness_ratio is None

    @property
    def ratio(self) -> float:
        """k_i/S_i of compliant stops without ``stiffness``: ``stiffness_ratio``, else 25."""
        return DEFAULT_STIFFNESS_RATIO if self.stiffness_ratio is None else self.stiffness_ratio


#: k_i/S_i of compliant stops given neither ``stiffness`` nor ``stiffness_ratio``.
DEFAULT_STIFFNESS_RATIO = 25.0


def pinned_joint_limits(
    robot: ActuatedRobot, x0: FloatArray, joint_limits: object
) -> str | JointStops:
    """``joint_limits`` as a run used it, with the stop stiffness the default chose pinned.

    The default stiffness follows the transmission's stiffness at the run's initial state
    (state-dependent for antagonistic joints): a run continued from a later state must reuse
    the first run's value to repeat it, as ``method=result.integrator`` reuses its step.
    """
    mode, options = joint_limit_options(joint_limits)
    if mode != "stop" or options.exact or options.stiffness is not None:
        return joint_limits if isinstance(joint_limits, str) else options
    return replace(options, stiffness=default_stop_stiffness(robot, x0, options.ratio))


def default_stop_stiffness(robot: ActuatedRobot, x0: FloatArray, ratio: float) -> FloatArray:
    """k_i = ``ratio``·S_i(x0), at least m_i·(100 rad/s)² (module docstring), shape ``(n,)``."""
    spring = np.abs(np.asarray(robot.stiffness(x0), dtype=float))
    m_eff = smallest_effective_inertia(robot.arm)
    return np.asarray(np.maximum(ratio * spring, m_eff * MIN_STOP_FREQUENCY**2))


def joint_limit_options(joint_limits: object) -> tuple[str, JointStops]:
    """The mode (``"stop"``, ``"error"``, ``"ignore"``) and stop options of ``joint_limits``."""
    if isinstance(joint_limits, JointStops):
        return "stop", joint_limits
    if isinstance(joint_limits, str) and joint_limits in JOINT_LIMIT_MODES:
        return joint_limits, JointStops()
    raise InvalidArgument(
        "`joint_limits` must be 'stop', 'error', 'ignore' or ep.JointStops(...), got "
        f"{short_repr(joint_limits)}"
    )


#: Configurations drawn (besides the neutral one) to find each joint's smallest effective
#: inertia.
INERTIA_SAMPLES = 64


#: Each arm's smallest effective inertias, computed once (65 mass matrices and inverses, a
#: few milliseconds: as much as a short run of a small arm).
_INERTIA_CACHE: weakref.WeakKeyDictionary[Arm, FloatArray] = weakref.WeakKeyDictionary()


def smallest_effective_inertia(arm: Arm) -> FloatArray:
    """The smallest 1/(M⁻¹(q))_ii of each joint over the neutral configuration and
    :data:`INERTIA_SAMPLES` configurations drawn uniformly within the limits (fixed seed), shape
    ``(n,)``: a property of the arm alone, computed once per arm (read-only)."""
    cached = _INERTIA_CACHE.get(arm)
    if cached is None:
        cached = _INERTIA_CACHE[arm] = _smallest_effective_inertia(arm)
        cached.setflags(write=False)
    return cached


def _smallest_effective_inertia(arm: Arm) -> FloatArray:
    rng = np.random.default_rng(0)
    neutral = np.clip(np.zeros(arm.nv), arm.lower_limits, arm.upper_limits)
    configurations = [neutral] + [arm.random_configuration(rng) for _ in range(INERTIA_SAMPLES)]
    largest = np.max([np.diag(np.linalg.inv(arm.mass_matrix(q))) for q in configurations], axis=0)
    return 1.0 / largest


class JointRange:
    """The position limits of an arm's joints and the one test of link positions against them.

    Every check of positions against the limits (the stop torques, the period stepper's check
    of its nodes, a batch's check of its members' nodes, ``joint_limits="error"``) is made
    here.

    Args:
        arm: The arm whose limits are taken.

    Attributes:
        lower: Lower limits of all joints (``-inf`` where there is none), shape ``(n,)``.
        upper: Upper limits of all joints (``inf`` where there is none), shape ``(n,)``.
        limited: Whether each joint has at least one finite limit, boolean ``(n,)``.
    """

    def __init__(self, arm: Arm) -> None:
        self.n = arm.nv
        self.names = arm.joint_names
        lo, hi = arm.lower_limits, arm.upper_limits
        self.limited = np.isfinite(lo) | np.isfinite(hi)
        self.lower = np.where(np.isfinite(lo), lo, -np.inf)
        self.upper = np.where(np.isfinite(hi), hi, np.inf)
        self._columns = (self.lower[:, None], self.upper[:, None])
        with np.errstate(invalid="ignore"):  # no tolerance at infinite limits
            tol_lo = np.where(np.isfinite(lo), LOCK_TOLERANCE * np.maximum(1.0, np.abs(lo)), 0.0)
            tol_hi = np.where(np.isfinite(hi), LOCK_TOLERANCE * np.maximum(1.0, np.abs(hi)), 0.0)
        self._near = (self.lower + tol_lo, self.upper - tol_hi)
        # Quick test for the common case of every joint limited: with the nodes scaled joint by
        # joint so that every range becomes [−1, 1] around its middle (symmetric limits: no
        # shift), all scaled nodes within [max scaled lower, min scaled upper] means no stop
        # can be engaged; with equal ranges no scaling is needed.
        self._all = bool(self.limited.all())
        same = (
            self._all
            and bool(np.all(self.lower == self.lower[0]))
            and bool(np.all(self.upper == self.upper[0]))
        )
        if self._all and not same:
            self._scale: FloatArray | None = 2.0 / (self.upper - self.lower)
            self._lo_max = float((self.lower * self._scale).max())
            self._hi_min = float((self.upper * self._scale).min())
        else:
            self._scale = None
            self._lo_max = float(self.lower.max())
            self._hi_min = float(self.upper.min())

    @property
    def any_limited(self) -> bool:
        """Whether any joint has a finite limit."""
        return bool(self.limited.any())

    @property
    def quick_bounds(self) -> tuple[float, float, bool, FloatArray | None]:
        """The largest (scaled) lower and the smallest upper limit, whether every joint is
        limited, and the per-joint scale of the nodes (``None`` when unscaled); nodes scaled so
        and within [largest lower, smallest upper] are inside every limit."""
        return self._lo_max, self._hi_min, self._all, self._scale

    def _limits(self, joint_axis: int) -> tuple[FloatArray, FloatArray]:
        if joint_axis == -1:
            return self.lower, self.upper
        if joint_axis != -2:
            raise InvalidArgument(f"`joint_axis` must be -1 or -2, got {joint_axis!r}")
        return self._columns

    def beyond(self, q: FloatArray, joint_axis: int = -1) -> np.ndarray:
        """Where the link positions ``q`` lie beyond a limit, boolean, the shape of ``q``.

        Args:
            q: Link positions, the joints along ``joint_axis``.
            joint_axis: ``-1`` (shape ``(..., n)``) or ``-2`` (shape ``(..., n, B)``: the
                joints as rows, one column per run of a batch).
        """
        lower, upper = self._limits(joint_axis)
        return (q > upper) | (q < lower)

    def joints_beyond(self, q: FloatArray) -> np.ndarray:
        """Which joints lie beyond a limit at any of the positions ``q`` (shape ``(..., n)``),
        boolean ``(n,)``: :meth:`beyond` reduced over the positions."""
        return np.asarray(self.beyond(q).reshape(-1, self.n).any(axis=0))

    def engaged(self, q: FloatArray, joint_axis: int = -1) -> bool:
        """Whether any link position of ``q`` lies beyond a limit: :meth:`beyond` reduced to
        one answer (without building the mask; two reductions against the narrowest limits
        first when every joint is limited and ``joint_axis`` is ``-1``)."""
        if self._all and joint_axis == -1:
            scaled = q if self._scale is None else q * self._scale
            if scaled.max() <= self._hi_min and scaled.min() >= self._lo_max:
                return False
        lower, upper = self._limits(joint_axis)
        return bool((q > upper).any() or (q < lower).any())

    def near(self, q: FloatArray) -> np.ndarray:
        """Which rows of ``q`` ``(B, n)`` have a joint at or beyond a limit (within the exact
        stops' :data:`LOCK_TOLERANCE`·max(1, abs(limit))), boolean ``(B,)``."""
        lower, upper = self._near
        return np.asarray(((q >= upper) | (q <= lower)).any(axis=1))

    def mark_at_limit(self, q: FloatArray, at: np.ndarray) -> None:
        """Set ``at`` (int8) to +1 / −1 where ``q`` ``(N, n)`` is :meth:`near` an upper / lower
        limit, in place."""
        lower, upper = self._near
        at[q >= upper], at[q <= lower] = 1, -1

    def one_sided(self, stiffness: FloatArray, damping: FloatArray) -> StopSides:
        """The limits as one-sided constraints, one per finite limit (a joint's upper one
        first), with the stop ``stiffness`` and ``damping`` of each joint ``(n,)``."""
        joints, sides, bounds = [], [], []
        for j in range(self.n):
            for side, limit in ((1.0, self.upper[j]), (-1.0, self.lower[j])):
                if np.isfinite(limit):
                    joints.append(j)
                    sides.append(side)
                    bounds.append(limit)
        at = np.array(joints, dtype=int)
        return StopSides(at, np.array(sides), np.array(bounds), stiffness[at], damping[at])

    def penetration(self, q: FloatArray) -> FloatArray:
        """Signed penetration beyond the limits, shape of ``q``: δ > 0 past the upper limit,
        −δ past the lower one, 0 inside."""
        return np.maximum(q - self.upper, 0.0) - np.maximum(self.lower - q, 0.0)

    def check(self, q: FloatArray, t: float) -> None:
        """Raise :class:`~elastic_pin.errors.JointLimitError` if ``q`` (shape ``(n,)``) is
        beyond a limit at time ``t`` [s]."""
        if not self.engaged(q):
            return
        signed = self.penetration(q)
        i = int(np.argmax(np.abs(signed)))
        raise limit_violation_error(self.names[i], q[i], self.lower[i], self.upper[i], t)


#: Each arm's joint range, built once.
_RANGE_CACHE: weakref.WeakKeyDictionary[Arm, JointRange] = weakref.WeakKeyDictionary()


def joint_range(arm: Arm) -> JointRange:
    """The :class:`JointRange` of ``arm``, built once per arm (its limits are fixed)."""
    limits = _RANGE_CACHE.get(arm)
    if limits is None:
        limits = _RANGE_CACHE[arm] = JointRange(arm)
    return limits


class StopSides(NamedTuple):
    """The stops of a run as one-sided constraints: one per finite limit of a joint.

    Attributes:
        joints: The joint of each constraint, shape ``(c,)`` (int).
        sides: +1 for an upper limit, −1 for a lower one, ``(c,)``.
        limits: The limit [rad] (or [m]), ``(c,)``.
        stiffness: k of the joint's stop, ``(c,)``.
        damping: d of the joint's stop, ``(c,)``.
    """

    joints: np.ndarray
    sides: FloatArray
    limits: FloatArray
    stiffness: FloatArray
    damping: FloatArray

    def values(self, q: FloatArray, v: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The penetration δ = side·(q − limit) (positive beyond the limit) and the force it
        would push with, s = k δ + d δ̇, of every constraint at the link positions ``q`` and
        velocities ``v`` (each ``(n,)``)."""
        delta = self.sides * (q[self.joints] - self.limits)
        s = self.stiffness * delta + self.damping * (self.sides * v[self.joints])
        return delta, s


class StopTorques(JointRange):
    """The stops of one run, resolved for a robot: which joints, their limits, k and d (and
    the test of positions against the limits, :class:`JointRange`).

    Args:
        robot: The plant.
        x0: Initial state (the transmission stiffness of the default is taken there; constant
            for elastic joints).
        options: The stop options.

    Attributes:
        joints: Indices of the joints with at least one finite limit, shape ``(m,)``.
        lower: Lower limits of all joints (``-inf`` where there is none), shape ``(n,)``.
        upper: Upper limits of all joints (``inf`` where there is none), shape ``(n,)``.
        stiffness: k of each joint's stops (0 where there is none), shape ``(n,)``.
        damping: d of each joint's stops (0 where there is none), shape ``(n,)``.
        sides: The stops as one-sided constraints (:class:`StopSides`).
    """

    def __init__(self, robot: ActuatedRobot, x0: FloatArray, options: JointStops) -> None:
        arm = robot.arm
        super().__init__(arm)
        n = self.n
        limited = self.limited
        self.joints = np.flatnonzero(limited)
        self._arm = arm
        m_eff = smallest_effective_inertia(arm)
        if options.stiffness is None:
            k = default_stop_stiffness(robot, x0, options.ratio)
        else:
            k = per_joint("stiffness", options.stiffness, n, positive=True)
        zeta = per_joint("damping_ratio", options.damping_ratio, n, nonnegative=True)
        self.stiffness = np.where(limited, k, 0.0)
        self.damping = np.where(limited, 2.0 * zeta * np.sqrt(k * m_eff), 0.0)
        self.damping_ratio = zeta
        self.sides = self.one_sided(self.stiffness, self.damping)

    def torque(self, x: FloatArray) -> tuple[FloatArray, FloatArray] | None:
        """The stop torques on the links at state ``x`` in [N·m] and the signed penetration
        (:meth:`~JointRange.penetration`), each shape ``(n,)``; ``None`` when no joint is
        beyond a limit."""
        n = self.n
        q = x[:n]
        over = q - self.upper
        under = self.lower - q
        if over.max() <= 0.0 and under.max() <= 0.0:
            return None
        pen = np.maximum(over, 0.0) - np.maximum(under, 0.0)
        # Past the upper limit (pen > 0) the stop pushes down with max(0, k δ + d q̇); past the
        # lower one (pen < 0) up with max(0, k δ − d q̇) = −min(0, k·pen + d q̇); else nothing.
        s = self.stiffness * pen + self.damping * x[n : 2 * n]
        return -np.clip(
            s, np.where(pen < 0.0, -np.inf, 0.0), np.where(pen > 0.0, np.inf, 0.0)
        ), pen

    def plus(
        self, external: Callable[[FloatArray], FloatArray | None] | None
    ) -> Callable[[FloatArray], FloatArray | None]:
        """``external`` (joint torques of a state, or ``None``) plus the stop torques, for a
        stepper that takes external joint torques at every node as they are (stick-slip)."""

        def torque(x: FloatArray) -> FloatArray | None:
            stop = self.torque(x)
            contact = None if external is None else external(x)
            if stop is None:
                return contact
            return stop[0] if contact is None else stop[0] + contact

        return torque

    def rate(self, x: FloatArray) -> float:
        """The highest frequency [rad/s] of the stops engaged at state ``x`` (0 when none is),
        for a stepper that refines its step while a stop acts."""
        q = x[: self.n]
        return self.frequency(q, self.beyond(q)) if self.engaged(q) else 0.0

    def frequency(self, q: FloatArray, joints: FloatArray) -> float:
        """Highest eigenvalue modulus in [rad/s] of the stops of ``joints`` (a boolean mask of
        shape ``(n,)``) on the arm at ``q``: of ``[[0, I], [−M⁻¹K, −M⁻¹D]]`` on those joints."""
        m = int(joints.sum())
        if m == 0:
            return 0.0
        Minv = np.linalg.inv(self._arm.mass_matrix(q))[np.ix_(joints, joints)]
        A = np.zeros((2 * m, 2 * m))
        A[:m, m:] = np.eye(m)
        A[m:, :m] = -Minv * self.stiffness[joints][None, :]
        A[m:, m:] = -Minv * self.damping[joints][None, :]
        return float(np.max(np.abs(np.linalg.eigvals(A))))


def compliant_stops(
    robot: ActuatedRobot, x0: FloatArray, joint_limits: object
) -> StopTorques | None:
    """The compliant stops of a run (``joint_limits`` a :class:`JointStops` with ``stiffness``
    or ``stiffness_ratio``, on an arm with limits), else ``None`` (exact stops, other modes)."""
    mode, options = joint_limit_options(joint_limits)
    if mode != "stop" or options.exact or not joint_range(robot.arm).any_limited:
        return None
    return StopTorques(robot, x0, options)


def limit_violation_error(
    joint: str, position: float, lower: float, upper: float, t: float
) -> JointLimitError:
    """The error of ``joint_limits="error"`` for a joint at ``position`` at time ``t``."""
    side, limit = ("upper", upper) if position > upper else ("lower", lower)
    return JointLimitError(
        f"joint {joint!r} passed its {side} limit {limit:.6g} at t = {t:.6g} s (position "
        f"{position:.6g}); pass joint_limits='stop' to simulate hard stops, or 'ignore'",
        joint=joint,
        side=side,
        time=t,
        position=float(position),
        limit=float(limit),
    )
