"""The simulator's stepper for robots with friction: RK4 or DOP853 segments between the
mode changes of :class:`~elastic_pin.simulation.stick_slip.StickSlip`.

With :class:`~elastic_pin.simulation.integrators.RK4` the step comes from the plant's highest
frequency at x0 (as without friction) and from the viscous friction b_v over the inertia (the
inertia of joint j is 1/(M⁻¹)_jj at x0); near zero velocity the Stribeck term's slope
√(2/e)(F_s − F_c)/v_s over the inertia (a negative damping) can be far steeper, so a fine step
resolving it is used while any slipping coordinate with such a slope moves slower than 3v_s
(where the slope has fallen below 1e-3 of its peak), and a coarse step that ends there or
changes a mode is taken again in fine steps. Stuck or fast coordinates keep the coarse step.
With :class:`~elastic_pin.simulation.integrators.Adaptive` each control period is one DOP853
segment with the mode changes located the same way.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from .._validation import FloatArray
from ..errors import SimulationDiverged
from .integrators import RK4, Adaptive, Integrator, Plant, Stepper
from .stick_slip import StickSlip

__all__ = ["FrictionSteps", "friction_stepper", "friction_steps"]

#: Below this multiple of v_s a slipping coordinate is in the Stribeck band (fine steps).
STRIBECK_BAND = 3.0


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


class FrictionSteps(NamedTuple):
    """RK4 steps per control period with friction.

    Attributes:
        coarse: Steps per period away from zero velocity (the plant and the viscous friction).
        fine: Steps per period in the Stribeck band (also its slope), ``>= coarse``.
        stribeck: Per tracked coordinate (as :class:`StickSlip` orders them), whether its
            Stribeck slope needs the fine step.
    """

    coarse: int
    fine: int
    stribeck: NDArray[np.bool_]


def friction_steps(integrator: RK4, plant: Plant, model: StickSlip) -> FrictionSteps:
    """The coarse and fine step counts per period for ``step_ratio``: h ω ≤ step_ratio with ω
    the plant's highest frequency and the friction rates over the inertias."""
    robot, x0, dt, _ = plant
    n = robot.n
    jf, mf = robot.joint_friction, robot.motor_friction
    inv_j = np.diag(np.linalg.inv(robot.arm.mass_matrix(x0[:n])))
    inv_m = 1.0 / np.asarray(robot.motor_inertia, dtype=float)
    viscous = [0.0]
    stribeck = np.zeros(0)
    for f, inv, tracked in ((jf, inv_j, model.joint_tracked), (mf, inv_m, model.motor_tracked)):
        if f is None:
            continue
        viscous.append(float(np.max(f.viscous * inv)))
        slope = (f.rate_bound() - f.viscous) * inv
        stribeck = np.concatenate((stribeck, slope[tracked]))

    def count(omega: float) -> int:
        h_max = integrator.step_ratio / omega if omega > 0.0 else dt
        if integrator.max_step is not None:
            h_max = min(h_max, integrator.max_step)
        return max(1, math.ceil(dt / h_max - 1e-9))

    # The plant's own step, whatever enters its choice (stiffest mode, contacts, stops).
    _, h_plant = integrator.stepper(plant)
    plant_steps = max(1, round(dt / h_plant))
    coarse = max(plant_steps, count(max(viscous)))
    fine = max(coarse, count(float(np.max(stribeck, initial=0.0)) + max(viscous)))
    h_coarse = dt / coarse
    return FrictionSteps(coarse, fine, stribeck * h_coarse > integrator.step_ratio)


def friction_stepper(integrator: Integrator, plant: Plant) -> tuple[Stepper, float, StickSlip]:
    """The stick-slip stepper over one control period, its step size h [s], and its model.

    With :class:`~elastic_pin.simulation.integrators.RK4` each period is made of RK4 steps,
    coarse or fine (:func:`friction_steps`; h is the coarse one), events located inside each;
    with
    :class:`~elastic_pin.simulation.integrators.Adaptive` each period is one DOP853 segment
    (step ``nan``), events located the same way.
    """
    model = StickSlip(plant.robot, plant.external)
    dt = plant.dt
    if isinstance(integrator, Adaptive):
        integrate = _dop853_partial(model, integrator.rtol, integrator.atol)

        def adaptive_step(x: FloatArray, w: FloatArray, t: float) -> FloatArray:
            model.sync(x, w, t)
            return model.step(x, w, t, dt, integrate)

        return adaptive_step, float("nan"), model
    integrate = _rk4_partial(model)
    steps = friction_steps(integrator, plant, model)
    h_coarse, h_fine = dt / steps.coarse, dt / steps.fine
    band = STRIBECK_BAND * model.stribeck_velocity
    watched = steps.stribeck
    labels = {model.labels[i] for i in np.flatnonzero(watched)}
    tracked_velocity = model.velocity_indices

    def in_band(x: FloatArray) -> bool:
        v = np.abs(x[tracked_velocity])
        return bool(np.any(watched & (model.direction != 0.0) & (v < band)))

    def fixed_step(x: FloatArray, w: FloatArray, t: float) -> FloatArray:
        model.sync(x, w, t)
        for i in range(steps.coarse):
            x = model.step(x, w, t + i * h_coarse, h_coarse, integrate)
        return x

    def banded_step(x: FloatArray, w: FloatArray, t: float) -> FloatArray:
        model.sync(x, w, t)
        elapsed = 0.0
        while dt - elapsed > 1e-9 * h_fine:
            if in_band(x):
                h = min(h_fine, dt - elapsed)
                x = model.step(x, w, t + elapsed, h, integrate)
                elapsed += h
                continue
            h = min(h_coarse, dt - elapsed)
            saved = model.checkpoint()
            x_try = model.step(x, w, t + elapsed, h, integrate)
            new = model.events[saved[1] :]
            if in_band(x_try) or any(e.coordinate in labels for e in new):
                model.restore(saved)
                k = math.ceil(h / h_fine - 1e-9)
                for j in range(k):
                    x = model.step(x, w, t + elapsed + j * h / k, h / k, integrate)
            else:
                x = x_try
            elapsed += h
        return x

    return (fixed_step if steps.fine == steps.coarse else banded_step), h_coarse, model
