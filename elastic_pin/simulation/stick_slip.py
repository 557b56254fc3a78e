"""Stick-slip friction in the simulator: joints and motors as a hybrid system.

Every joint and motor with dry friction (:class:`~elastic_pin.models.friction.Friction`,
``robot.joint_friction`` on q, ``robot.motor_friction`` on the motor positions) is in one of two
modes. *Slipping* in a direction s = ±1: the friction torque is the smooth law
τ_f = −[F_c + (F_s − F_c)e^{−(v/v_s)²}]s − b_v v with s held constant, so that every integration
step sees a smooth right-hand side. *Stuck*: velocity and acceleration are zero and the
friction is the torque λ that holds the coordinate, as long as |λ| ≤ F_s. For the links the
constrained dynamics are solved with the mass matrix: with a0 = ABA(q, q̇, τ) the unconstrained
accelerations and b = M(q)a0 = τ − h(q, q̇), the free joints F move with M_FF q̈_F = b_F and
the stuck joints S need λ_S = M_SF q̈_F − b_S. Motors have their own diagonal inertia and no
inertial coupling to the links (Spong's reduced model, Palli eqs. 2-3), so each stuck motor
needs λ = −B θ̈_free alone. Motor friction enters through ``robot.input_term`` (a motor
torque), joint friction beside the environment's torques (``Plant.external``).

The mode changes are events located inside the step: the event functions are s·v/|v₀| for a
slipping coordinate (its velocity reaches zero) and (F_s − |λ|)/F_s for a stuck one (its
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
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp

from .._validation import FloatArray
from ..errors import SimulationDiverged
from ..models.base import ActuatedRobot
from ..models.friction import Friction
from .integrators import RK4, Adaptive, Integrator, Plant, Stepper

__all__ = ["FrictionEvent", "StickSlip", "friction_stepper", "has_friction"]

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
    return Friction(np.zeros(size))


class StickSlip:
    """The hybrid friction model of one robot: modes, constrained dynamics, events, transitions.

    Args:
        robot: The plant (with ``joint_friction`` and/or ``motor_friction``).
        external: External joint torques of a state (``Plant.external``), or ``None``.

    Attributes:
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
        self._joint_tracked = jt
        self._motor_tracked = mt
        self._vel = np.concatenate((n + jt, self._mv[mt])).astype(int)
        self._pos = np.concatenate((jt, self._mp[mt])).astype(int)
        self._static = np.concatenate((self._jf.static[jt], self._mf.static[mt]))
        self._labels = [robot.layout.state_labels[i] for i in self._vel]
        self._inertia_m = np.asarray(robot.motor_inertia, dtype=float)
        # Slip directions of the tracked coordinates (0: stuck); untracked ones have no dry
        # friction and direction 0 gives their viscous part alone.
        self.direction = np.zeros(len(self._vel))
        self._dir_j = np.zeros(n)
        self._dir_m = np.zeros(nu)
        self._started = False
        self.events: list[FrictionEvent] = []

    # -- modes ----------------------------------------------------------------------------
    @property
    def stuck(self) -> FloatArray:
        """Whether each tracked coordinate (joints with F_s > 0, then motors) is stuck."""
        return np.asarray(self.direction == 0.0)

    def _set_directions(self) -> None:
        self._dir_j[self._joint_tracked] = self.direction[: self._nj]
        self._dir_m[self._motor_tracked] = self.direction[self._nj :]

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
        n = self._n
        robot = self.robot
        tau_ext = None if self.external is None else self.external(x)
        if self._has_joint:
            tau_f = self._jf.sliding_torque(x[n : 2 * n], self._dir_j)
            tau_ext = tau_f if tau_ext is None else tau_ext + tau_f
        if self._has_motor:
            w = w + robot.input_term(self._mf.sliding_torque(x[self._mv], self._dir_m))
        dx = robot.state_derivative(x, w, tau_ext)
        lam = np.zeros(len(self._vel))
        stuck = self.direction == 0.0
        if not stuck.any():
            return dx, lam
        sm = stuck[self._nj :]
        if sm.any():
            k = self._motor_tracked[sm]
            lam[self._nj :][sm] = -self._inertia_m[k] * dx[self._mv[k]]
            dx[self._mv[k]] = 0.0
            dx[self._mp[k]] = 0.0
        sj = stuck[: self._nj]
        if sj.any():
            S = self._joint_tracked[sj]
            free = np.ones(n, dtype=bool)
            free[S] = False
            model, data = robot.arm.model, robot.arm.data
            M = np.array(pin.crba(model, data, x[:n]))
            b = M @ dx[n : 2 * n]
            acc = np.zeros(n)
            if free.any():
                acc[free] = np.linalg.solve(M[np.ix_(free, free)], b[free])
            lam[: self._nj][sj] = M[S] @ acc - b[S]
            dx[n : 2 * n] = acc
            dx[S] = 0.0
        return dx, lam

    def event_values(self, x: FloatArray, lam: FloatArray, v_ref: FloatArray) -> FloatArray:
        """The event functions (positive while each mode holds): s·v/|v₀| or (F_s − |λ|)/F_s.

        Coordinates excluded from event location (slipping from rest, ``v_ref`` = 0) give +inf.
        """
        g = (self._static - np.abs(lam)) / self._static
        slipping = self.direction != 0.0
        if slipping.any():
            v = x[self._vel]
            with np.errstate(divide="ignore", invalid="ignore"):
                gs = np.where(v_ref > 0.0, self.direction * v / v_ref, np.inf)
            g = np.where(slipping, gs, g)
        return np.asarray(g)

    # -- transitions ----------------------------------------------------------------------
    def _zero_velocities(self, x: FloatArray, which: FloatArray) -> None:
        """Set the velocities of tracked coordinates ``which`` (bool) to zero, in place, by the
        least-kinetic-energy impulse (links: with the joints already stuck held at rest)."""
        n = self._n
        wm = which[self._nj :]
        x[self._mv[self._motor_tracked[wm]]] = 0.0
        wj = which[: self._nj]
        if not wj.any():
            return
        hold = np.zeros(n, dtype=bool)
        hold[self._joint_tracked[wj | (self.direction[: self._nj] == 0.0)]] = True
        v = x[n : 2 * n]
        M = np.array(pin.crba(self.robot.arm.model, self.robot.arm.data, x[:n]))
        Minv = np.linalg.inv(M)
        v -= Minv[:, hold] @ np.linalg.solve(Minv[np.ix_(hold, hold)], v[hold])
        v[hold] = 0.0
        x[n : 2 * n] = v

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
        for i in np.flatnonzero(candidates | (was != self.direction)):
            if candidates[i]:
                kind = "stick" if self.direction[i] == 0.0 else "reverse"
            elif was[i] == 0.0:
                kind = "breakaway"
            else:
                continue
            self.events.append(FrictionEvent(t, self._labels[i], kind))

    def start(self, x: FloatArray, w: FloatArray, t: float) -> None:
        """Modes from a state: moving coordinates slip their way, resting ones stick if held."""
        v = x[self._vel]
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
        v = x[self._vel]
        moving = v != 0.0
        if np.any(moving & (np.sign(v) != self.direction)):
            self.direction = np.where(moving, np.sign(v), self.direction)
            self._set_directions()

    # -- one step with events -------------------------------------------------------------
    def step(
        self,
        x: FloatArray,
        w: FloatArray,
        t: float,
        h: float,
        integrate: Callable[[FloatArray, FloatArray, float], FloatArray],
    ) -> FloatArray:
        """Advance ``x`` by ``h`` [s] from time ``t`` with ``integrate(x, w, τ)`` (one smooth
        partial step of length τ in the current modes), locating every mode change inside."""
        x = np.array(x, dtype=float)
        remaining = h
        elapsed = 0.0
        for _ in range(4 * len(self.direction) + 4):
            v_ref = np.abs(x[self._vel])
            x_end = integrate(x, w, remaining)
            g_end = self._events_at(x_end, w, v_ref)
            if not np.any(g_end <= 0.0):
                return self._finish(x, x_end, w, t + h)
            tau, x_ev = self._locate(x, w, remaining, x_end, v_ref, integrate)
            elapsed += tau
            g = self._events_at(x_ev, w, v_ref)
            hit = g <= EVENT_TOLERANCE
            hit[int(np.argmin(g))] = True
            slipping = hit & (self.direction != 0.0)
            self._zero_velocities(x_ev, slipping)
            stuck_hit = hit & (self.direction == 0.0)
            if stuck_hit.any():
                _, lam = self.evaluate(x_ev, w)
                self.direction[stuck_hit] = -np.sign(lam[stuck_hit])
                self._set_directions()
            self._settle_after(x_ev, w, t + elapsed, slipping, stuck_hit)
            x = x_ev
            remaining = h - elapsed
            if remaining <= 1e-12 * h:
                return x
        # Too many events in one step (a Zeno-like sequence): finish it in the last modes.
        return self._finish(x, integrate(x, w, remaining), w, t + h)

    def _settle_after(
        self,
        x: FloatArray,
        w: FloatArray,
        t: float,
        candidates: FloatArray,
        broke: FloatArray,
    ) -> None:
        for i in np.flatnonzero(broke):
            self.events.append(FrictionEvent(t, self._labels[i], "breakaway"))
        self.settle(x, w, t, candidates)

    def _events_at(self, x: FloatArray, w: FloatArray, v_ref: FloatArray) -> FloatArray:
        if np.any(self.direction == 0.0):
            lam = self.evaluate(x, w)[1]
        else:
            lam = np.zeros(len(self.direction))
        return self.event_values(x, lam, v_ref)

    def _locate(
        self,
        x0: FloatArray,
        w: FloatArray,
        span: float,
        x_end: FloatArray,
        v_ref: FloatArray,
        integrate: Callable[[FloatArray, FloatArray, float], FloatArray],
    ) -> tuple[float, FloatArray]:
        """The earliest root of min_i g_i in (0, span], and the state there (just past it)."""
        # ga, gb are the bracket's weights (Illinois halves the one retained twice).
        a, ga = 0.0, float(np.min(self._events_at(x0, w, v_ref)))
        b, gb, xb = span, float(np.min(self._events_at(x_end, w, v_ref))), x_end
        if ga <= 0.0:
            return 0.0, x0.copy()
        side = 0
        for _ in range(MAX_ITERATIONS):
            tau = b - gb * (b - a) / (gb - ga)
            if not a < tau < b:
                tau = 0.5 * (a + b)
            x_tau = integrate(x0, w, tau)
            g = float(np.min(self._events_at(x_tau, w, v_ref)))
            if abs(g) <= EVENT_TOLERANCE:
                return tau, x_tau
            if g < 0.0:
                b, gb, xb = tau, g, x_tau
                if side == -1:
                    ga *= 0.5
                side = -1
            else:
                a, ga = tau, g
                if side == 1:
                    gb *= 0.5
                side = 1
            if b - a <= 1e-12 * span:
                break
        return b, xb

    def _finish(self, x0: FloatArray, x_end: FloatArray, w: FloatArray, t: float) -> FloatArray:
        """End of a step: coordinates that slipped from rest and moved backwards stick again."""
        back = (
            (self.direction != 0.0)
            & (x0[self._vel] == 0.0)
            & (self.direction * x_end[self._vel] <= 0.0)
        )
        if back.any():
            x_end = np.array(x_end)
            self._zero_velocities(x_end, back)
            self.settle(x_end, w, t, back)
        return x_end


def _rk4_partial(model: StickSlip) -> Callable[[FloatArray, FloatArray, float], FloatArray]:
    evaluate = model.evaluate

    def integrate(x: FloatArray, w: FloatArray, h: float) -> FloatArray:
        half = 0.5 * h
        k1 = evaluate(x, w)[0]
        k2 = evaluate(x + half * k1, w)[0]
        k3 = evaluate(x + half * k2, w)[0]
        k4 = evaluate(x + h * k3, w)[0]
        return np.asarray(x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4))

    return integrate


def _dop853_partial(
    model: StickSlip, rtol: float, atol: float
) -> Callable[[FloatArray, FloatArray, float], FloatArray]:
    evaluate = model.evaluate

    def integrate(x: FloatArray, w: FloatArray, h: float) -> FloatArray:
        sol = solve_ivp(
            lambda _t, y: evaluate(y, w)[0], (0.0, h), x, method="DOP853", rtol=rtol, atol=atol
        )
        if not sol.success:
            raise SimulationDiverged(
                f"adaptive integration with friction failed: {sol.message}", time=0.0, state=x
            )
        return np.array(sol.y[:, -1])

    return integrate


def friction_substeps(integrator: RK4, plant: Plant) -> int:
    """RK4 steps per control period: the plant's own count, and enough to resolve the friction
    law's steepest slope (b_v + √(2/e)(F_s − F_c)/v_s over the inertia) with ``step_ratio``."""
    robot, x0, dt, _ = plant
    steps = integrator.substeps(robot, x0, dt)
    n = robot.n
    rates = []
    if robot.joint_friction is not None:
        M = robot.arm.mass_matrix(x0[:n])
        rates.append(robot.joint_friction.rate_bound() * np.diag(np.linalg.inv(M)))
    if robot.motor_friction is not None:
        rates.append(robot.motor_friction.rate_bound() / robot.motor_inertia)
    omega = float(max((float(np.max(r)) for r in rates), default=0.0))
    if omega > 0.0:
        h_max = integrator.step_ratio / omega
        if integrator.max_step is not None:
            h_max = min(h_max, integrator.max_step)
        steps = max(steps, math.ceil(dt / h_max - 1e-9))
    return steps


def friction_stepper(integrator: Integrator, plant: Plant) -> tuple[Stepper, float, StickSlip]:
    """The stick-slip stepper over one control period, its step size h [s], and its model.

    With :class:`~elastic_pin.simulation.integrators.RK4` each period is ``substeps`` RK4
    steps (:func:`friction_substeps`), with events located inside each; with
    :class:`~elastic_pin.simulation.integrators.Adaptive` each period is one DOP853 segment
    (step ``nan``), events located the same way.
    """
    model = StickSlip(plant.robot, plant.external)
    dt = plant.dt
    if isinstance(integrator, Adaptive):
        integrate = _dop853_partial(model, integrator.rtol, integrator.atol)
        substeps, h = 1, dt
    else:
        integrate = _rk4_partial(model)
        substeps = friction_substeps(integrator, plant)
        h = dt / substeps

    def step(x: FloatArray, w: FloatArray, t: float) -> FloatArray:
        model.sync(x, w, t)
        for i in range(substeps):
            x = model.step(x, w, t + i * h, h, integrate)
        return x

    return step, (h if isinstance(integrator, RK4) else float("nan")), model
