"""The Runge-Kutta arithmetic of the simulator, written once: the classical RK4 step and DOP853.

Every fixed-step pass of the simulator (the free-motion loop, the guarded pass that keeps its
nodes, the refined pass across contacts, the stick-slip stepper, a batch's free pass) takes
its classical RK4 steps through :func:`rk4_step`, so that they sum the same terms in the same
order and agree bit for bit where their right-hand sides do. The adaptive passes call scipy's
DOP853 through :func:`dop853`, which turns a failed integration into
:class:`~elastic_pin.errors.SimulationDiverged`. (The fused stage maps of
:func:`~elastic_pin.simulation.integrators.fused_maps` are the same tableau applied to linear
maps.)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from scipy.integrate import solve_ivp

from .._validation import FloatArray
from ..errors import SimulationDiverged

__all__ = ["RK4Step", "dop853", "end_state", "rk4_step"]


class RK4Step(NamedTuple):
    """One classical RK4 step.

    Attributes:
        x: The state at the step's end.
        k1: The derivative at the step's start (for a Hermite interpolant over the step).
        nodes: The four stage states x, x + h/2 k1, x + h/2 k2, x + h k3.
    """

    x: Any
    k1: Any
    nodes: tuple[Any, Any, Any, Any]


def rk4_step(f: Callable[[Any], Any], x: Any, h: Any) -> RK4Step:
    """One classical RK4 step of size ``h`` of ẋ = f(x).

    Args:
        f: The right-hand side of a state (or of a stack of states, rows, with ``h`` a column
            of step sizes).
        x: The state at the step's start.
        h: The step [s], a number or an array that broadcasts against ``x``.

    Returns:
        The end state, k1 and the stage nodes; the end state is
        x + h/6 (k1 + 2 (k2 + k3) + k4), in this order of operations.
    """
    half = 0.5 * h
    k1 = f(x)
    x2 = x + half * k1
    k2 = f(x2)
    x3 = x + half * k2
    k3 = f(x3)
    x4 = x + h * k3
    k4 = f(x4)
    return RK4Step(x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4), k1, (x, x2, x3, x4))


def dop853(
    f: Callable[[float, FloatArray], FloatArray],
    t: float,
    span: float,
    x: FloatArray,
    rtol: float,
    atol: float,
    *,
    max_step: float = math.inf,
    dense_output: bool = False,
    what: str = "adaptive integration",
    report_time: bool = True,
) -> Any:
    """scipy's DOP853 of ẏ = f(t, y) from ``x`` at ``t`` over ``span`` [s].

    Args:
        f: The right-hand side.
        t: The start time [s].
        span: The length of the interval [s].
        x: The start state.
        rtol: Relative tolerance.
        atol: Absolute tolerance.
        max_step: Largest step [s].
        dense_output: Whether the solution carries its interpolant (``sol.sol``).
        what: What is integrated, for the error message.
        report_time: Whether the message names ``t`` (not where ``t`` is relative to a
            segment of unknown start).

    Returns:
        scipy's solution object (``sol.y[:, -1]`` the end state).

    Raises:
        SimulationDiverged: The integration failed.
    """
    sol = solve_ivp(
        f,
        (t, t + span),
        x,
        method="DOP853",
        rtol=rtol,
        atol=atol,
        max_step=max_step,
        dense_output=dense_output,
    )
    if not sol.success:
        when = f" after t = {t:.6g} s" if report_time else ""
        raise SimulationDiverged(f"{what} failed{when}: {sol.message}", time=t, state=x)
    return sol


def end_state(sol: Any) -> FloatArray:
    """The end state of a :func:`dop853` solution, a fresh array."""
    return np.array(sol.y[:, -1])
