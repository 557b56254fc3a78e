"""The simulator's stepper for robots with friction: RK4 or DOP853 segments between the
mode changes of :class:`~elastic_pin.simulation.friction.stick_slip.StickSlip` (with exact joint
stops, of :class:`~elastic_pin.simulation.friction.stick_slip_stops.StopStickSlip`).

With :class:`~elastic_pin.simulation.stepping.integrators.RK4` the step comes from the plant's
highest frequency at x0 (as without friction) and from the viscous friction b_v over the inertia
(the inertia of joint j is 1/(M⁻¹)_jj at x0); near zero velocity the Stribeck term's slope
√(2/e)(F_s − F_c)/v_s over the inertia (a negative damping) can be far steeper, so a fine step
resolving it (from the inertias at the state) is used while any slipping coordinate with a
Stribeck term moves slower than 3v_s (where the slope has fallen below 1e-3 of its peak), and a
coarse step that ends there or changes such a coordinate's mode is taken again in fine steps.
Stuck or fast coordinates keep the coarse step.
With :class:`~elastic_pin.simulation.stepping.integrators.Adaptive` each control period is one
DOP853 segment with the mode changes located the same way.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..._validation import FloatArray
from ...errors import InvalidArgument
from ...models.base import ActuatedRobot
from ..hybrid.exact_stops import ExactStops
from ..stepping.integrators import RK4, Adaptive, Advance, Integrator, Plant
from ..stepping.runge_kutta import dop853, end_state, rk4_steps
from .stick_slip import StickSlip
from .stick_slip_stops import StopStickSlip

__all__ = ["FrictionSteps", "friction_stepper", "friction_steps"]

#: Below this multiple of v_s a slipping coordinate is in the Stribeck band (fine steps).
STRIBECK_BAND = 3.0


def _rk4_partial(model: StickSlip) -> Callable[[FloatArray, FloatArray, float], FloatArray]:
    evaluate = model.evaluate

    def derivative(x: FloatArray, w: FloatArray) -> FloatArray:
        return evaluate(x, w)[0]

    def integrate(x: FloatArray, w: FloatArray, h: float) -> FloatArray:
        return np.asarray(rk4_steps(derivative, x, w, h)[0])

    return integrate


def _dop853_partial(
    model: StickSlip, rtol: float, atol: float
) -> Callable[[FloatArray, FloatArray, float], FloatArray]:
    evaluate = model.evaluate

    def integrate(x: FloatArray, w: FloatArray, h: float) -> FloatArray:
        sol = dop853(
            lambda _t, y: evaluate(y, w)[0],
            0.0,
            h,
            x,
            rtol,
            atol,
            what="adaptive integration with friction",
            report_time=False,
        )
        return end_state(sol)

    return integrate


class FrictionSteps(NamedTuple):
    """RK4 steps per control period with friction.

    Attributes:
        coarse: Steps per period away from zero velocity (the plant and the viscous friction).
        fine: Steps per period in the Stribeck band at the initial state, ``>= coarse`` (the
            count is taken again from the state at each coarse step that needs it).
        stribeck: Per tracked coordinate (as :class:`StickSlip` orders them), whether it has a
            Stribeck term (F_s > F_c), whose band may need fine steps.
    """

    coarse: int
    fine: int
    stribeck: NDArray[np.bool_]


class _Rates:
    """The friction's rates [1/s] at a state: the laws' slopes over the inertias."""

    def __init__(self, robot: ActuatedRobot, model: StickSlip) -> None:
        self.robot = robot
        jf, mf = robot.joint_friction, robot.motor_friction
        zero_j, zero_m = np.zeros(robot.n), np.zeros(robot.nu)
        self.viscous_j = zero_j if jf is None else jf.viscous
        self.viscous_m = zero_m if mf is None else mf.viscous
        slope_j = zero_j if jf is None else jf.rate_bound() - jf.viscous
        slope_m = zero_m if mf is None else mf.rate_bound() - mf.viscous
        self.jt, self.mt = model.joint_tracked, model.motor_tracked
        self.slope_j, self.slope_m = slope_j[self.jt], slope_m[self.mt]
        self.inv_m = 1.0 / np.asarray(robot.motor_inertia, dtype=float)
        self.stribeck = np.concatenate((self.slope_j, self.slope_m)) > 0.0

    def at(self, x: FloatArray) -> tuple[float, float]:
        """The largest viscous and Stribeck rates at ``x`` (joint inertias 1/(M⁻¹)_jj)."""
        n = self.robot.n
        inv_j = np.diag(np.linalg.inv(self.robot.arm.mass_matrix(x[:n])))
        viscous = max(
            float(np.max(self.viscous_j * inv_j, initial=0.0)),
            float(np.max(self.viscous_m * self.inv_m, initial=0.0)),
        )
        stribeck = max(
            float(np.max(self.slope_j * inv_j[self.jt], initial=0.0)),
            float(np.max(self.slope_m * self.inv_m[self.mt], initial=0.0)),
        )
        return viscous, stribeck


def _count(integrator: RK4, span: float, omega: float) -> int:
    """Equal steps over ``span`` [s] with h ω ≤ step_ratio (and h ≤ max_step)."""
    h_max = integrator.step_ratio / omega if omega > 0.0 else span
    if integrator.max_step is not None:
        h_max = min(h_max, integrator.max_step)
    return max(1, math.ceil(span / h_max - 1e-9))


def friction_steps(integrator: RK4, plant: Plant, model: StickSlip) -> FrictionSteps:
    """The coarse and (at x0) fine step counts per period for ``step_ratio``: h ω ≤ step_ratio
    with ω the plant's highest frequency and the friction rates over the inertias.

    A fixed ``integrator.step`` (a continued run) is the coarse step as it is.
    """
    robot, x0, dt, _ = plant
    rates = _Rates(robot, model)
    viscous, stribeck = rates.at(x0)
    # The plant's own step, whatever enters its choice (stiffest mode, contacts, stops).
    _, h_plant = integrator.stepper(plant)
    coarse = max(1, round(dt / h_plant))
    if getattr(integrator, "step", None) is None:
        coarse = max(coarse, _count(integrator, dt, viscous))
    fine = coarse * _count(integrator, dt / coarse, viscous + stribeck)
    return FrictionSteps(coarse, fine, rates.stribeck)


def friction_stepper(
    integrator: Integrator,
    plant: Plant,
    stiff_rate: Callable[[FloatArray], float] | None = None,
    stops: ExactStops | None = None,
) -> tuple[Advance, float, StickSlip]:
    """The stick-slip stepper over one control period, its step size h [s], and its model.

    With :class:`~elastic_pin.simulation.stepping.integrators.RK4` each period is made of coarse
    RK4 steps (:func:`friction_steps`; h is the coarse one), each split into equal fine ones where
    a coordinate with a Stribeck term slips slower than 3 v_s (the split taken from the state
    at the coarse step's start, so that a run continued from a sample repeats it exactly);
    events are located inside each. ``stiff_rate(x)`` [rad/s] is the frequency of what
    ``plant.external`` adds at a state beyond the plant (engaged joint stops, a wall in contact;
    0 when nothing acts): a coarse step that starts or ends where it is non-zero is taken again
    in steps with h·√(ω_coarse² + ω_stiff²) ≤ step_ratio (ω_coarse = step_ratio/h_coarse).
    With
    :class:`~elastic_pin.simulation.stepping.integrators.Adaptive` each period is one DOP853
    segment (step ``nan``), events located the same way. ``stops``, the run's exact stops, are
    unilateral constraints of the stepper
    (:class:`~elastic_pin.simulation.friction.stick_slip_stops.StopStickSlip`), their impacts
    logged in ``stops.impacts``.

    Raises:
        InvalidArgument: The integrator is the exponential method, which has no stick-slip
            stepper.
    """
    if not isinstance(integrator, RK4 | Adaptive):
        raise InvalidArgument(
            f"`method` {integrator.name!r} does not integrate dry friction (stick-slip) of "
            f"{plant.robot.name!r}: use method='rk4', or friction=False"
        )
    model = (
        StickSlip(plant.robot, plant.external)
        if stops is None
        else StopStickSlip(plant.robot, plant.external, stops)
    )
    dt = plant.dt
    if isinstance(integrator, Adaptive):
        integrate = _dop853_partial(model, integrator.rtol, integrator.atol)

        def adaptive_step(x: FloatArray, w: FloatArray, t: float) -> FloatArray:
            model.sync(x, w, t)
            return model.step(x, w, t, dt, integrate)

        return adaptive_step, float("nan"), model
    integrate = _rk4_partial(model)
    steps = friction_steps(integrator, plant, model)
    rates = _Rates(plant.robot, model)
    h_coarse = dt / steps.coarse
    band = STRIBECK_BAND * model.stribeck_velocity
    watched = steps.stribeck
    labels = {model.labels[i] for i in np.flatnonzero(watched)}
    tracked_velocity = model.velocity_indices

    def in_band(x: FloatArray) -> bool:
        v = np.abs(x[tracked_velocity])
        return bool(np.any(watched & (model.direction != 0.0) & (v < band)))

    omega_coarse = integrator.step_ratio / h_coarse

    def stiff(x: FloatArray) -> float:
        return 0.0 if stiff_rate is None else stiff_rate(x)

    def split(x: FloatArray, w: FloatArray, t: float, h: float, extra: float = 0.0) -> FloatArray:
        k = _count(integrator, h, sum(rates.at(x)))
        if extra > 0.0:
            k = max(k, _count(integrator, h, math.hypot(omega_coarse, extra)))
        for j in range(k):
            x = model.step(x, w, t + j * h / k, h / k, integrate)
        return x

    def step(x: FloatArray, w: FloatArray, t: float) -> FloatArray:
        model.sync(x, w, t)
        for i in range(steps.coarse):
            t_i = t + i * h_coarse
            extra = stiff(x)
            if extra > 0.0 or (watched.any() and in_band(x)):
                x = split(x, w, t_i, h_coarse, extra)
                continue
            saved = model.checkpoint()
            x_try = model.step(x, w, t_i, h_coarse, integrate)
            new = model.events[saved[1] :]
            extra = stiff(x_try)
            if (
                extra > 0.0
                or (watched.any() and in_band(x_try))
                or any(e.coordinate in labels for e in new)
            ):
                model.restore(saved)
                x = split(x, w, t_i, h_coarse, extra)
            else:
                x = x_try
        return x

    if not watched.any() and stiff_rate is None:
        return _plain(model, integrate, steps.coarse, h_coarse), h_coarse, model
    return step, h_coarse, model


def _plain(
    model: StickSlip,
    integrate: Callable[[FloatArray, FloatArray, float], FloatArray],
    substeps: int,
    h: float,
) -> Advance:
    def step(x: FloatArray, w: FloatArray, t: float) -> FloatArray:
        model.sync(x, w, t)
        for i in range(substeps):
            x = model.step(x, w, t + i * h, h, integrate)
        return x

    return step
