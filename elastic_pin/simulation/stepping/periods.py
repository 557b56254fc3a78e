"""One control period at a time: the free-motion step, redone finer where a stop or contact acts.

Per control period the plant is first advanced with the integrator's free-motion stepper (RK4
with the step from the plant at x₀, fused stages where they apply). If any RK4 node of the
period lies beyond a joint limit (:mod:`~elastic_pin.simulation.hybrid.stops`) or in contact with
an environment, the period is redone from its start state with the stop torques and contact
forces, at the step of :mod:`~elastic_pin.simulation.hybrid.contact_step`,
h ≤ step_ratio/sqrt(ω_max² + ω_stop² + ω_env²), and with each onset and release located within
its step (:mod:`~elastic_pin.simulation.hybrid.events`). A stop torque or a contact force is
exactly zero at a node outside the limits and out of contact, so a period in which none acts is the
free-motion step bit for bit; far from limits and walls a run pays only the check of the
period's nodes (two reductions when every joint is limited). A refined period is a function
of its start alone (so a continued run repeats the long one). The exponential method
(:mod:`~elastic_pin.simulation.stepping.exponential`) is checked the same way on its stage nodes,
and its refined periods are RK4 too, their plant part of the step the one of the default RK4
started at the period's start (it has no RK4 step to take it from). The adaptive method (DOP853)
integrates stops and contact in its right-hand side; a period in which they act, at a step
point or on a grid of its dense output, is redone with ``max_step`` at the contact step.
Each refined period leaves its largest stop penetration and contact force peak for the
result (:class:`StepRecord`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from ..._validation import FloatArray
from ...environment import Environment
from ...models.base import ActuatedRobot
from ..hybrid.contact_step import (
    NodeLoads,
    contact_frequency,
    node_loads,
    peak_of_samples,
    refinement_cause,
)
from ..hybrid.contact_step import refined_substeps as _substeps
from ..hybrid.events import HybridPass
from ..hybrid.exact_stops import exact_stops
from ..hybrid.stops import (
    JointRange,
    JointStops,
    StopTorques,
    joint_limit_options,
    joint_range,
)
from ..record.step_records import PeriodRecords, StepRecord, sample_record
from .exponential import Exponential, fused_exponential
from .integrators import RK4, Adaptive, Advance, Integrator, Plant, fused_rk4
from .locked import LockedPeriods, method_maps
from .runge_kutta import dop853, end_state, rk4_steps

__all__ = ["PeriodStepper", "period_stepper"]


class PeriodStepper:
    """The stepper of one run: ``advance(x, w, t)`` over a period, and its records.

    Args:
        integrator: The option object.
        plant: The plant, start state, period and contact torques.
        envs: The environments (for the contact step and the peak force).
        joint_limits: ``"stop"``, ``"error"``, ``"ignore"`` or a :class:`JointStops`.

    Attributes:
        step: The free-motion step (RK4 or exponential) [s] (``nan`` for the adaptive
            method).
        stops: The compliant stops of the run, or ``None``.
        exact: The exact stops of the run, or ``None``.
    """

    def __init__(
        self,
        integrator: RK4 | Adaptive | Exponential,
        plant: Plant,
        envs: list[Environment],
        joint_limits: str | JointStops,
    ) -> None:
        robot, x0, dt, _external = plant
        mode, options = joint_limit_options(joint_limits)
        self.robot, self.dt, self.envs = robot, dt, envs
        self.n = n = robot.n
        self._period = 0
        self._mask = np.zeros(n, dtype=bool)  # the joints whose stops set the refined step
        limits = joint_range(robot.arm)
        limited = limits.any_limited
        stopped = limited and mode == "stop"
        self.exact = exact_stops(robot, options) if stopped and options.exact else None
        self.stops = StopTorques(robot, x0, options) if stopped and not options.exact else None
        self._external = plant.external
        self._loads: NodeLoads = node_loads(robot, envs, self.stops)
        self._hybrid = HybridPass(robot, self.stops, envs, self.exact)
        self._records = PeriodRecords(robot, dt)
        self._locked_periods: LockedPeriods | None = None
        # The end of the last locked period whose free joints ended clear of every limit, and
        # its resting set (exact.resting of that state, known without it).
        self._rests: tuple[FloatArray | None, tuple[int, ...]] = (None, ())
        self._check: Any = limits if limited and mode == "error" else None
        base, self.step = integrator.stepper(plant)
        wanted = (limited and mode == "stop") or bool(envs)
        self.omega, self._omega_at = _plant_frequency(integrator, robot, x0, dt, self.step, wanted)
        if isinstance(integrator, Adaptive):
            self._adaptive = integrator
            self.step = self._records.min_step = float("nan")
            hybrid = self.stops is not None or self.exact is not None or bool(envs)
            self.advance: Advance = self._adapt if hybrid else base
            self._rk4 = RK4()
        else:
            self._rk4 = integrator if isinstance(integrator, RK4) else integrator.refined()
            self.advance = base
            guard = self.stops if self.stops is not None else self.exact
            if guard is not None or envs:
                scheme = integrator.scheme if isinstance(integrator, Exponential) else None
                self._coarse, self._nodes, self._hit, fused = _free_motion(
                    plant, self.step, scheme
                )
                self.advance = self._guarded
                if guard is not None and not envs and fused is not None:
                    self.advance = self._fast_guard(fused, self._nodes, guard)
                if self.exact is not None and not envs and robot.linear_part() is not None:
                    maps, substeps = method_maps(plant, self.step, scheme), round(dt / self.step)
                    self._locked_periods = LockedPeriods(robot, maps, substeps, self.exact)
        if self._check is not None:
            # The guarded and adaptive passes count the periods themselves.
            self._counts = self.advance is not base
            self._checked_base = self.advance
            self.advance = self._checked

    # -- the free-motion pass and its check -------------------------------------------------
    def _guarded(self, x: FloatArray, w: FloatArray, t: float) -> FloatArray:
        self._period += 1
        exact = self.exact
        if exact is not None:
            locked = exact.resting(x)
            if locked:
                return self._locked(x, w, t, locked)
        self._hit[0] = False
        x_next = self._coarse(x, w, t)
        stops = self.stops if exact is None else exact
        if (
            not self._hit[0]
            and (stops is None or not stops.engaged(self._nodes))
            and (exact is None or not exact.engaged(x_next[: self.n]))
        ):
            return x_next
        if self.stops is not None:
            self._mask = self.stops.joints_beyond(self._nodes)
        return self._refine(x, w, t)

    def _fast_guard(
        self,
        fused: Callable[[FloatArray, FloatArray], FloatArray],
        nodes: FloatArray,
        stops: JointRange,
    ) -> Advance:
        """:meth:`_guarded` for the fused stepper with stops and no environment: the check of
        the period's nodes is two reductions against the narrowest limits when every joint
        has limits (the default run far from them pays little more); with exact stops a start
        at a limit is checked first for a lock."""
        lo_max, hi_min, every, scale = stops.quick_bounds
        refine, engaged, joints_beyond = self._refine, stops.engaged, stops.joints_beyond
        scaled = np.empty(nodes.shape)
        multiply, largest, smallest = np.multiply, np.maximum.reduce, np.minimum.reduce
        exact, n, compliant = self.exact, self.n, self.stops is not None
        # Exact stops: the end state clear of every limit by ``margin`` (scaled) is remembered,
        # so that the next period, which starts there, skips the test for resting joints.
        margin = 0.0 if exact is None else exact.scaled_margin
        inside: list[FloatArray | None] = [None]
        end_scaled = np.empty(n)

        def advance(x: FloatArray, w: FloatArray, t: float) -> FloatArray:
            self._period += 1
            if exact is not None and x is not inside[0]:
                locked = self._rests[1] if x is self._rests[0] else exact.resting(x)
                if locked:
                    return self._locked(x, w, t, locked)
            x_next = fused(x, w)
            if every:
                s = nodes if scale is None else multiply(nodes, scale, out=scaled)
                if largest(s, axis=None) <= hi_min and smallest(s, axis=None) >= lo_max:
                    if exact is None:
                        return x_next
                    q = (
                        x_next[:n]
                        if scale is None
                        else multiply(x_next[:n], scale, out=end_scaled)
                    )
                    if largest(q) < hi_min - margin and smallest(q) > lo_max + margin:
                        inside[0] = x_next
                        return x_next
            if not engaged(nodes) and (exact is None or not engaged(x_next[:n])):
                return x_next
            if compliant:
                self._mask = joints_beyond(nodes)
            return refine(x, w, t)

        return advance

    # -- the locked periods of exact stops ---------------------------------------------------
    def _locked(
        self, x: FloatArray, w: FloatArray, t: float, locked: tuple[int, ...]
    ) -> FloatArray:
        """A period that starts with the joints of the exact stops ``locked`` resting on
        them: the method's own steps on the locked arm where the plant's steps are fused maps
        and no environment acts, kept when no free joint's node passes a limit and no locked
        stop pulls at a step's start or at the end; else (and for other plants) the refined
        pass, which releases the stops that pull."""
        done = None if self._locked_periods is None else self._locked_periods.run(x, w, locked)
        if done is None:
            return self._refine(x, w, t)
        x_next, self._records.at[self._period], clear = done
        if clear:  # the next period starts with the same joints resting, none other
            self._rests = (x_next, locked)
        return x_next

    @property
    def batchable(self) -> bool:
        """Whether another stepper may compute this run's free-motion passes
        (:meth:`complete`): RK4, not the adaptive method."""
        return not math.isnan(self.step)

    def _checked(self, x: FloatArray, w: FloatArray, t: float) -> FloatArray:
        check = self._check
        if self._period == 0:
            check.check(x[: self.n], t)
        x_next = self._checked_base(x, w, t)
        if not self._counts:
            self._period += 1
        check.check(x_next[: self.n], t + self.dt)
        return x_next

    def complete(
        self,
        period: int,
        x: FloatArray,
        w: FloatArray,
        t: float,
        x_free: FloatArray,
        nodes: FloatArray,
        contact: bool,
    ) -> FloatArray:
        """Finish control period number ``period`` (1 for the first) of the run, whose
        free-motion pass from ``x`` at ``t`` was computed elsewhere (a batch of runs,
        :mod:`~elastic_pin.simulation.batch.runs`): the pass ended at ``x_free``, its nodes had
        the link positions ``nodes`` ``(substeps, stages, n)``, and ``contact`` says whether one
        of them touched an environment. The period is redone (or locked) as the stepper's own
        ``advance`` would, and ``joint_limits="error"`` is checked.

        Returns:
            The state at the end of the period.
        """
        self._period = period
        stops = self.stops
        exact = self.exact
        locked = exact.resting(x) if exact is not None else ()
        if locked:
            x_free = self._locked(x, w, t, locked)
        elif contact or (stops is not None and stops.engaged(nodes)):
            self._mask = stops.joints_beyond(nodes) if stops is not None else self._mask
            x_free = self._refine(x, w, t)
        elif exact is not None and (exact.engaged(nodes) or exact.engaged(x_free[: self.n])):
            x_free = self._refine(x, w, t)
        check = self._check
        if check is not None:
            if period == 1:
                check.check(x[: self.n], t)
            check.check(x_free[: self.n], t + self.dt)
        return x_free

    # -- the refined pass -------------------------------------------------------------------
    def _frequency(self, x: FloatArray, contact: bool) -> float:
        q = x[: self.n]
        omega2 = self.omega**2 if self._omega_at is None else self._omega_at(x) ** 2
        if self.stops is not None:
            omega2 += self.stops.frequency(q, self._mask) ** 2
        if contact and self.envs:
            omega2 += contact_frequency(self.robot, self.envs, q) ** 2
        return math.sqrt(omega2)

    def _refine(self, x: FloatArray, w: FloatArray, t: float) -> FloatArray:
        # Everything here is a function of the period's start (state, input, the free pass's
        # nodes): the modes are taken from the state and the step from the frequency there, so
        # that a run continued from a sample (continue_simulation) repeats the long run.
        rk4 = self._rk4
        contact = bool(self.envs)
        while True:
            omega = self._frequency(x, contact)
            m = _substeps(
                self.dt, omega, rk4.step_ratio, rk4.max_step, rk4.max_substeps, t, self._cause
            )
            x_next, times, forces, pen, touched, last = self._hybrid.run(x, w, self.dt, m, True)
            if self.stops is None or not (touched & ~self._mask).any():
                break
            self._mask |= touched  # a stop engaged that the step did not account for
        sides = self._hybrid.sides_touched if self.exact is not None else None
        self._records.refined(self._period, self.dt / m, pen, times, forces, last, sides)
        return x_next

    def _cause(self) -> str:
        mask = self._mask if self.stops is not None else None
        return refinement_cause(self.robot, mask, self.envs)

    # -- the adaptive method ----------------------------------------------------------------
    def _adapt(self, x: FloatArray, w: FloatArray, t: float) -> FloatArray:
        self._period += 1
        rhs, loads, dt, n = self.robot.state_derivative, self._loads, self.dt, self.n
        ad = self._adaptive

        def f(_t: float, y: FloatArray) -> FloatArray:
            return rhs(y, w, loads(y)[0])

        def solve(max_step: float) -> Any:
            return dop853(f, t, dt, x, ad.rtol, ad.atol, max_step=max_step, dense_output=True)

        exact = self.exact
        tau = None if exact is None or self._external is None else self._external(x)
        if exact is not None and exact.holding(x, w, tau):
            return self._refine(x, w, t)  # exact stops: their refined pass, RK4 with events
        if self.stops is not None:
            self._mask = np.isfinite(self.stops.lower) | np.isfinite(self.stops.upper)
        h = self._rk4.step_ratio / self._frequency(x, True)
        grid = np.linspace(t, t + dt, max(2, math.ceil(dt / h) + 1))
        sol = solve(math.inf)
        states = np.column_stack((sol.y, sol.sol(grid)))
        if exact is not None and exact.engaged(states[:n].T):
            return self._refine(x, w, t)
        if not any(loads(y)[0] is not None for y in states.T):
            return end_state(sol)
        sol = solve(h)
        fine = np.linspace(t, t + dt, max(3, 4 * math.ceil(dt / h) + 1))
        evaluated = [loads(y) for y in sol.sol(fine).T]
        pens = [p for _, _, p in evaluated if p is not None]
        if pens:
            stack = np.array(pens)
            self._records.pen[self._period] = stack[np.argmax(np.abs(stack), axis=0), np.arange(n)]
        peak = peak_of_samples(np.array([m for _, m, _ in evaluated]))
        if peak > 0.0:
            self._records.peak[self._period] = peak
        return end_state(sol)

    # -- records ----------------------------------------------------------------------------
    @property
    def min_step(self) -> float:
        """The smallest step of a refined period so far [s] (``inf`` before one)."""
        return self._records.min_step

    def record(
        self, xs: FloatArray, forces: FloatArray, done: int | None = None, base: Any = None
    ) -> StepRecord:
        """The per-sample records of the run, from the first ``done`` samples (all by
        default; the rest is zero) and the refined and locked periods; ``base``, when given,
        is ``sample_record(robot, xs, forces, done)`` computed already (its arrays are
        updated)."""
        base = sample_record(self.robot, xs, forces, done) if base is None else base
        return self._records.record(done, base, self.step)


class _FreeMotion(NamedTuple):
    """The free-motion pass of a guarded run: ``advance``, the link positions of its nodes
    ``(substeps, stages, n)`` (overwritten by every call), a flag set when ``external`` acted
    at a node, and the fused ``advance(x, w)`` when the pass has no external torques."""

    advance: Advance
    nodes: FloatArray
    hit: list[bool]
    fused: Callable[[FloatArray, FloatArray], FloatArray] | None


def _free_motion(plant: Plant, h: float, scheme: str | None) -> _FreeMotion:
    """The free-motion pass of ``plant`` at the step ``h`` [s], RK4 or (with ``scheme``) the
    exponential method, fused where the plant has a ``linear_part()``, keeping its nodes."""
    robot, _, dt, external = plant
    substeps = round(dt / h)
    L = robot.linear_part()
    hit = [False]

    def flagged(x: FloatArray) -> FloatArray | None:
        tau = None if external is None else external(x)
        if tau is not None:
            hit[0] = True
        return tau

    if scheme is not None and L is not None:
        exp = fused_exponential(
            robot, L, h, substeps, None if external is None else flagged, scheme
        )
        step = exp.advance
        return _FreeMotion(
            lambda x, w, t: step(x, w), exp.link_nodes, hit, step if external is None else None
        )
    if L is not None and external is None:
        fused = fused_rk4(robot, L, h, substeps)
        advance = fused.advance
        return _FreeMotion(lambda x, w, t: advance(x, w), fused.link_nodes, hit, advance)
    n = robot.n
    nodes = np.zeros((substeps, 4, n))
    rhs = robot.state_derivative

    def f(y: FloatArray, w: FloatArray) -> FloatArray:
        return rhs(y, w, flagged(y))

    def coarse(x: FloatArray, w: FloatArray, t: float) -> FloatArray:
        return rk4_steps(f, x, w, h, substeps, nodes)[0]

    return _FreeMotion(coarse, nodes, hit, None)


def _plant_frequency(
    integrator: Integrator, robot: ActuatedRobot, x0: FloatArray, dt: float, h: float, wanted: bool
) -> tuple[float, Callable[[FloatArray], float] | None]:
    """The plant's part of the refined step, as a constant or a function of the period's start.

    For RK4 the frequency its free step resolves, step_ratio/h (a continued run, whose step is
    pinned, gets the same); for the exponential method, whose step resolves the links only, the
    one the default RK4 step from the period's own start resolves (so that a refined period is
    a function of its start); else ω_max(x₀). Zero when no stop or environment may act.
    """
    if not wanted:
        return 0.0, None
    if isinstance(integrator, RK4):
        return integrator.step_ratio / h, None
    if isinstance(integrator, Exponential):
        rk4 = integrator.refined()
        return 0.0, lambda x: rk4.step_ratio * rk4.substeps(robot, x, dt) / dt
    return robot.highest_frequency(x0), None


def period_stepper(
    integrator: RK4 | Adaptive | Exponential,
    plant: Plant,
    envs: list[Environment],
    joint_limits: object,
) -> PeriodStepper:
    """The :class:`PeriodStepper` of a run (``joint_limits`` checked here)."""
    mode, options = joint_limit_options(joint_limits)
    return PeriodStepper(integrator, plant, envs, options if mode == "stop" else mode)
