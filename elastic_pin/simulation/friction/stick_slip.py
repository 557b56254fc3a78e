"""Stick-slip friction in the simulator: joints and motors as a hybrid system.

Every joint and motor with dry friction (:class:`~elastic_pin.models.friction.Friction`,
``robot.joint_friction`` on q, ``robot.motor_friction`` on the motor positions) is in one of two
modes. *Slipping* in a direction s = ±1: the friction torque is the smooth law
τ_f = −[F_c + (F_s − F_c)e^{−(v/v_s)²}]s − b_v v with s held constant, so that every integration
step sees a smooth right-hand side. *Stuck*: velocity and acceleration are zero and the
friction is the torque λ that holds the coordinate, as long as abs(λ) ≤ F_s. For the links the
constrained dynamics are solved with the mass matrix: with a0 = ABA(q, q̇, τ) the unconstrained
accelerations and b = M(q)a0 = τ − h(q, q̇), the free joints F move with M_FF q̈_F = b_F and
the stuck joints S need λ_S = M_SF q̈_F − b_S. Motors have their own diagonal inertia and no
inertial coupling to the links (Spong's reduced model, Palli eqs. 2-3), so each stuck motor
needs λ = −B θ̈_free alone. Motor friction enters through ``robot.input_term`` (a motor
torque), joint friction beside the environment's torques (``Plant.external``).

The mode changes are events located inside the step: the event functions are s·v/abs(v₀) for a
slipping coordinate (its velocity reaches zero) and (F_s − abs(λ))/F_s for a stuck one (its
holding torque reaches the breakaway torque); when one turns negative at the end of a step, the
earliest root is found by the Illinois variant of regula falsi, re-integrating the partial step
from the step's start, and the step continues from there in the new modes. A velocity that
reaches zero is set to exactly zero by the impulse that minimises the kinetic energy (the
M-orthogonal projection q̇ ← q̇ − M⁻¹_{:S}(M⁻¹_{SS})⁻¹q̇_S for links, plain zeroing for motors), which
only removes kinetic energy: the friction never adds energy. The coordinate then sticks if its
holding torque is within F_s, otherwise it slips the other way (an active set: the coordinate
that most exceeds its F_s is released first, until every stuck one holds). While stuck, a
coordinate's position and velocity are exactly constant (no creep, no chatter). A coordinate
that starts a step at zero velocity (just released) and ends it moving backwards sticks again
at the step's end.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from ..._validation import FloatArray
from ...models.base import ActuatedRobot
from ...models.friction import Friction, friction_for

#: One smooth partial step ``integrate(x, w, τ)`` of length τ [s] in the current modes.
Partial = Callable[[FloatArray, FloatArray, float], FloatArray]

__all__ = [
    "EVENT_TOLERANCE",
    "MAX_ITERATIONS",
    "FrictionEvent",
    "Partial",
    "StickSlip",
    "first_root",
    "has_friction",
    "held_joints",
    "stop_joints",
]

#: Event functions within this (dimensionless) margin of zero count as having occurred.
EVENT_TOLERANCE = 1e-9
#: Root-finding iterations per event (Illinois regula falsi; each re-integrates a partial step).
MAX_ITERATIONS = 12


class FrictionEvent(NamedTuple):
    """A change of friction mode during a simulation.

    Attributes:
        time: When it happened in [s].
        coordinate: The state label of the coordinate's velocity, e.g. ``"dq[joint1]"``.
        kind: ``"stick"`` (a slipping coordinate came to rest and holds), ``"reverse"`` (it
            came to rest and slips the other way) or ``"breakaway"`` (a stuck one slips).
    """

    time: float
    coordinate: str
    kind: str


def has_friction(robot: ActuatedRobot) -> bool:
    """Whether ``robot`` carries joint or motor friction that exerts any torque."""
    frictions = (robot.joint_friction, robot.motor_friction)
    return any(f is not None and not f.is_zero for f in frictions)


def _zero(size: int) -> Friction:
    zero = friction_for("friction", Friction(), size)
    assert zero is not None
    return zero


def _law(f: Friction) -> Callable[[FloatArray, FloatArray], FloatArray]:
    """:meth:`Friction.sliding_torque` with its constants bound (the simulator's inner call)."""
    fc, dfs, bv = f.coulomb, f.static - f.coulomb, f.viscous
    inv_vs = 1.0 / f.stribeck_velocity
    exp = np.exp

    def torque(v: FloatArray, direction: FloatArray) -> FloatArray:
        r = v * inv_vs
        return -(fc + dfs * exp(-r * r)) * direction - bv * v

    return torque


class StickSlip:
    """The hybrid friction model of one robot: modes, constrained dynamics, events, transitions.

    Args:
        robot: The plant (with ``joint_friction`` and/or ``motor_friction``).
        external: External joint torques of a state (``Plant.external``), or ``None``.

    Attributes:
        joint_tracked: The joints with dry friction (F_s > 0), whose modes are tracked.
        motor_tracked: The motors (in the order of u) with dry friction.
        velocity_indices: Where the tracked coordinates' velocities sit in the state, joints
            first, then motors; every per-coordinate array of this class follows this order.
        labels: The state labels of those velocities, e.g. ``"dq[joint1]"``.
        stribeck_velocity: v_s of the tracked coordinates in [rad/s].
        direction: Mode of each tracked coordinate, +1 or −1 (slipping that way) or 0 (stuck).
        events: Every mode change so far, in time order.
    """

    def __init__(
        self,
        robot: ActuatedRobot,
        external: Callable[[FloatArray], FloatArray | None] | None = None,
    ) -> None:
        self.robot = robot
        self.external = external
        n, nu = robot.n, robot.nu
        self._n = n
        self._jf = robot.joint_friction if robot.joint_friction is not None else _zero(n)
        self._mf = robot.motor_friction if robot.motor_friction is not None else _zero(nu)
        self._has_joint = not self._jf.is_zero
        self._has_motor = not self._mf.is_zero
        self._mv = np.asarray(robot.layout.motor_velocities)
        self._mp = np.asarray(robot.layout.motor_positions)
        # The tracked coordinates (dry friction, F_s > 0): joints first, then motors.
        jt = np.flatnonzero(self._jf.static > 0.0)
        mt = np.flatnonzero(self._mf.static > 0.0)
        self._nj = len(jt)
        self.joint_tracked = jt
        self.motor_tracked = mt
        self.velocity_indices = np.concatenate((n + jt, self._mv[mt])).astype(int)
        self._pos = np.concatenate((jt, self._mp[mt])).astype(int)
        self._static = np.concatenate((self._jf.static[jt], self._mf.static[mt]))
        self.stribeck_velocity = np.concatenate(
            (self._jf.stribeck_velocity[jt], self._mf.stribeck_velocity[mt])
        )
        self.labels = [robot.layout.state_labels[i] for i in self.velocity_indices]
        self._inertia_m = np.asarray(robot.motor_inertia, dtype=float)
        self._joint_law = _law(self._jf)
        self._motor_law = _law(self._mf)
        self._rhs = robot.state_derivative
        self._input_term = robot.input_term
        self._crba = pin.crba
        self._model, self._data = robot.arm.model, robot.arm.data
        # Slip directions of the tracked coordinates (0: stuck); untracked ones have no dry
        # friction and direction 0 gives their viscous part alone.
        self.direction = np.zeros(len(self.velocity_indices))
        self._dir_j = np.zeros(n)
        self._dir_m = np.zeros(nu)
        self._slots = len(self.velocity_indices)
        self._max_events = 4 * len(self.direction) + 4
        self._set_directions()
        self._started = False
        self._memo: tuple[Any, ...] | None = None
        self.events: list[FrictionEvent] = []

    # -- modes ----------------------------------------------------------------------------
    @property
    def stuck(self) -> FloatArray:
        """Whether each tracked coordinate (joints with F_s > 0, then motors) is stuck."""
        return np.asarray(self.direction == 0.0)

    def _set_directions(self) -> None:
        """Spread ``direction`` to the joints and motors, and index the stuck ones once."""
        self._memo = None
        nj = self._nj
        self._dir_j[self.joint_tracked] = self.direction[:nj]
        self._dir_m[self.motor_tracked] = self.direction[nj:]
        stuck = self.direction == 0.0
        self._any_stuck = bool(stuck.any())
        sm = np.flatnonzero(stuck[nj:])
        k = self.motor_tracked[sm]
        minus_inertia = -self._inertia_m[k]
        self._stuck_m = (nj + sm, self._mv[k], self._mp[k], minus_inertia) if len(sm) else None
        sj = np.flatnonzero(stuck[:nj])
        self._stuck_j = held_joints(self._n, sj, self.joint_tracked[sj])

    # -- dynamics in the current modes ---------------------------------------------------
    def evaluate(self, x: FloatArray, w: FloatArray) -> tuple[FloatArray, FloatArray]:
        """ẋ in the current modes and the holding torques λ of the tracked coordinates.

        Args:
            x: State, shape ``(nx,)``.
            w: Input term ``robot.input_term(u)``.

        Returns:
            ẋ (stuck coordinates with zero velocity and acceleration) and λ [N·m], shape
            ``(tracked,)``, zero for the slipping ones.
        """
        # The end of one step is the start of the next: its evaluation is reused once (the
        # memo is dropped whenever the modes or a state are changed in place).
        memo = self._memo
        if memo is not None and memo[0] is x and memo[1] is w:
            return memo[2], memo[3]
        n = self._n
        tau_ext = None if self.external is None else self.external(x)
        if self._has_joint:
            tau_f = self._joint_law(x[n : 2 * n], self._dir_j)
            tau_ext = tau_f if tau_ext is None else tau_ext + tau_f
        w_total = w
        if self._has_motor:
            w_total = w + self._input_term(self._motor_law(x[self._mv], self._dir_m))
        dx = self._rhs(x, w_total, tau_ext)
        lam = np.zeros(self._slots)
        self._memo = (x, w, dx, lam)
        if not self._any_stuck:
            return dx, lam
        if self._stuck_m is not None:
            at, vel, pos, minus_inertia = self._stuck_m
            lam[at] = minus_inertia * dx[vel]
            dx[vel] = 0.0
            dx[pos] = 0.0
        if self._stuck_j is not None:
            sj, S, F, FF = self._stuck_j
            M = self._crba(self._model, self._data, x[:n])
            b = M @ dx[n : 2 * n]
            acc = np.zeros(n)
            if len(F):
                acc[F] = np.linalg.solve(M[FF], b[F])
            lam[sj] = M[S] @ acc - b[S]
            dx[n : 2 * n] = acc
            dx[S] = 0.0
        return dx, lam

    def event_values(self, x: FloatArray, lam: FloatArray, v_ref: FloatArray) -> FloatArray:
        """The event functions (positive while each mode holds): s·v/abs(v₀) or (F_s − abs(λ))/F_s.

        Coordinates excluded from event location (slipping from rest, ``v_ref`` = 0) give +inf.
        """
        g = (self._static - np.abs(lam)) / self._static
        slipping = self.direction != 0.0
        if slipping.any():
            v = x[self.velocity_indices]
            with np.errstate(divide="ignore", invalid="ignore"):
                gs = np.where(v_ref > 0.0, self.direction * v / v_ref, np.inf)
            g = np.where(slipping, gs, g)
        return np.asarray(g)

    # -- transitions ----------------------------------------------------------------------
    def _zero_velocities(self, x: FloatArray, which: FloatArray) -> None:
        """Set the velocities of tracked coordinates ``which`` (bool) to zero, in place (links:
        with the joints already stuck held at rest, :func:`stop_joints`)."""
        self._memo = None
        x[self._mv[self.motor_tracked[which[self._nj :]]]] = 0.0
        wj = which[: self._nj]
        if wj.any():
            held = self.joint_tracked[wj]
            if self._stuck_j is not None:  # with the joints held already
                held = np.union1d(held, self._stuck_j[1])
            stop_joints(self.robot, x, held)

    def settle(self, x: FloatArray, w: FloatArray, t: float, candidates: FloatArray) -> None:
        """Make the modes consistent at ``x``: ``candidates`` (bool, at zero velocity) stick,
        and stuck coordinates whose holding torque exceeds F_s slip (the largest excess first).

        Records the events at time ``t``.
        """
        was = self.direction.copy()
        self.direction[candidates] = 0.0
        self._set_directions()
        for _ in range(len(self.direction) + 1):
            _, lam = self.evaluate(x, w)
            excess = np.where(self.direction == 0.0, np.abs(lam) / self._static, 0.0)
            i = int(np.argmax(excess))
            if excess[i] <= 1.0:
                break
            self.direction[i] = -math.copysign(1.0, lam[i])
            self._set_directions()
        for j in np.flatnonzero(candidates | (was != self.direction)):
            i = int(j)
            if candidates[i]:
                kind = "stick" if self.direction[i] == 0.0 else "reverse"
            elif was[i] == 0.0:
                kind = "breakaway"
            else:
                continue
            self.events.append(FrictionEvent(t, self.labels[i], kind))

    def start(self, x: FloatArray, w: FloatArray, t: float) -> None:
        """Modes from a state: moving coordinates slip their way, resting ones stick if held."""
        v = x[self.velocity_indices]
        self.direction = np.sign(v)
        self._set_directions()
        self.settle(x, w, t, candidates=v == 0.0)
        # The modes a run starts in are not changes during the run.
        self.events.clear()
        self._started = True

    def sync(self, x: FloatArray, w: FloatArray, t: float) -> None:
        """Align the modes with a state handed in (the first one, or one changed outside)."""
        if not self._started:
            self.start(x, w, t)
            return
        v = x[self.velocity_indices]
        moving = v != 0.0
        if np.any(moving & (np.sign(v) != self.direction)):
            self.direction = np.where(moving, np.sign(v), self.direction)
            self._set_directions()

    def checkpoint(self) -> tuple[FloatArray, int]:
        """The modes and the length of the event log, for :meth:`restore`."""
        return self.direction.copy(), len(self.events)

    def restore(self, saved: tuple[FloatArray, int]) -> None:
        """Return to the modes of a :meth:`checkpoint` and forget the events since."""
        self.direction = saved[0].copy()
        self._set_directions()
        del self.events[saved[1] :]

    # -- one step with events -------------------------------------------------------------
    def step(
        self, x: FloatArray, w: FloatArray, t: float, h: float, integrate: Partial
    ) -> FloatArray:
        """Advance ``x`` by ``h`` [s] from time ``t`` with ``integrate(x, w, τ)`` (one smooth
        partial step of length τ in the current modes), locating every mode change inside."""
        x = np.asarray(x, dtype=float)
        remaining = h
        elapsed = 0.0
        for _ in range(self._max_events):
            v_ref = self._references(x, w)
            x_end = integrate(x, w, remaining)
            g_end = self._events_at(x_end, w, v_ref, remaining)
            if not np.any(g_end <= 0.0):
                return self._finish(x, x_end, w, t + h)
            tau, x_ev = self._locate(x, w, remaining, x_end, v_ref, integrate)
            elapsed += tau
            g = self._events_at(x_ev, w, v_ref, tau)
            hit = g <= EVENT_TOLERANCE
            hit[int(np.argmin(g))] = True
            self._transition(x_ev, w, t + elapsed, hit)
            x = x_ev
            remaining = h - elapsed
            if remaining <= 1e-12 * h:
                return x
        # Too many events in one step (a Zeno-like sequence): finish it in the last modes.
        return self._finish(x, integrate(x, w, remaining), w, t + h)

    def _transition(self, x: FloatArray, w: FloatArray, t: float, hit: np.ndarray) -> None:
        """The mode changes of the events ``hit`` at ``x`` (time ``t``), in place."""
        slipping = hit & (self.direction != 0.0)
        self._zero_velocities(x, slipping)
        broke = hit & (self.direction == 0.0)
        if broke.any():
            # It slips the way the holding torque λ (the friction needed) would oppose.
            lam = self.evaluate(x, w)[1][: len(broke)]
            self.direction[broke] = -np.sign(lam[broke])
            self._set_directions()
            for i in np.flatnonzero(broke):
                self.events.append(FrictionEvent(t, self.labels[i], "breakaway"))
        self.settle(x, w, t, slipping)

    def _references(self, x: FloatArray, w: FloatArray) -> FloatArray:
        """The scales of a step's event functions from its start ``x``: abs(v₀)."""
        return np.abs(x[self.velocity_indices])

    def _events_at(self, x: FloatArray, w: FloatArray, ref: Any, tau: float) -> FloatArray:
        """The event functions at ``x``, ``tau`` [s] into the partial step."""
        lam = self.evaluate(x, w)[1] if self._any_stuck else np.zeros(len(self.direction))
        return self.event_values(x, lam, ref)

    def _locate(
        self, x0: FloatArray, w: FloatArray, span: float, x_end: FloatArray, ref: Any, f: Partial
    ) -> tuple[float, FloatArray]:
        """The earliest root of min_i g_i in (0, span], and the state there."""

        def g(x: FloatArray, tau: float) -> float:
            return float(np.min(self._events_at(x, w, ref, tau)))

        return first_root(g, x0, span, x_end, lambda tau: f(x0, w, tau))

    def _finish(self, x0: FloatArray, x_end: FloatArray, w: FloatArray, t: float) -> FloatArray:
        """End of a step: coordinates that slipped from rest and moved backwards stick again."""
        back = (
            (self.direction != 0.0)
            & (x0[self.velocity_indices] == 0.0)
            & (self.direction * x_end[self.velocity_indices] <= 0.0)
        )
        if back.any():
            x_end = np.array(x_end)
            self._zero_velocities(x_end, back)
            self.settle(x_end, w, t, back)
        return x_end


def held_joints(n: int, slots: np.ndarray, S: np.ndarray) -> tuple[Any, ...] | None:
    """What :meth:`StickSlip.evaluate` holds: the joints ``S`` at rest among ``n``, the slots
    of their holding torques in λ, the free joints F and the index of M_FF (``None`` when
    ``S`` is empty)."""
    if not len(S):
        return None
    F = np.setdiff1d(np.arange(n), S)
    return (slots, S, F, np.ix_(F, F))


def stop_joints(robot: ActuatedRobot, x: FloatArray, held: FloatArray) -> None:
    """Bring the joints ``held`` to rest in place by the impulse of least kinetic energy.

    The M-orthogonal projection q̇ ← q̇ − M⁻¹_{:S}(M⁻¹_{SS})⁻¹q̇_S (S = ``held``) is the velocity
    after an impulsive torque on S alone that stops S; it removes ½q̇_Sᵀ(M⁻¹_{SS})⁻¹q̇_S ≥ 0 of
    kinetic energy and changes the other joints' velocities as little as that impulse does.
    """
    n = robot.n
    v = x[n : 2 * n]
    Minv = np.linalg.inv(robot.arm.mass_matrix(x[:n]))
    v -= Minv[:, held] @ np.linalg.solve(Minv[np.ix_(held, held)], v[held])
    v[held] = 0.0


def first_root(
    g: Callable[[FloatArray, float], float],
    x0: FloatArray,
    span: float,
    x_end: FloatArray,
    advance: Callable[[float], FloatArray],
) -> tuple[float, FloatArray]:
    """The first τ in (0, span] where the event function g(x(τ), τ) turns non-positive, and
    x(τ).

    Illinois regula falsi between g(x0) > 0 and g(x_end) ≤ 0; ``advance(τ)`` integrates the
    partial step from x0. Stops when abs(g) ≤ :data:`EVENT_TOLERANCE` (then either side of the
    root) or after :data:`MAX_ITERATIONS`, returning the side past the root.
    """
    # ga, gb are the bracket's weights: Illinois halves the one kept twice in a row.
    a, ga = 0.0, g(x0, 0.0)
    b, gb, xb = span, g(x_end, span), x_end
    if ga <= 0.0:
        return 0.0, x0.copy()
    side = 0
    for _ in range(MAX_ITERATIONS):
        tau = b - gb * (b - a) / (gb - ga)
        if not a < tau < b:
            tau = 0.5 * (a + b)
        x_tau = advance(tau)
        value = g(x_tau, tau)
        if abs(value) <= EVENT_TOLERANCE:
            return tau, x_tau
        if value < 0.0:
            b, gb, xb = tau, value, x_tau
            if side == -1:
                ga *= 0.5
            side = -1
        else:
            a, ga = tau, value
            if side == 1:
                gb *= 0.5
            side = 1
        if b - a <= 1e-12 * span:
            break
    return b, xb
