"""The Runge-Kutta arithmetic of the simulator, written once: classical RK4 steps and DOP853.

Every fixed-step pass of the simulator (the free-motion loop, the guarded pass that keeps its
nodes, the refined pass across contacts, the stick-slip stepper, a batch's free pass) takes
its classical RK4 steps through :func:`rk4_steps`, so that they sum the same terms in the same
order and agree bit for bit where their right-hand sides do. The adaptive passes call scipy's
DOP853 through :func:`dop853`, which turns a failed integration into
:class:`~elastic_pin.errors.SimulationDiverged`. (The fused stage maps of
:func:`~elastic_pin.simulation.stepping.integrators.fused_maps` are built by :func:`rk4_steps` too,
applied to linear maps instead of states.)
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from ..._validation import FloatArray
from ...errors import SimulationDiverged

__all__ = ["dop853", "end_state", "rk4_steps"]


def rk4_steps(
    f: Callable[..., Any],
    x: Any,
    w: Any,
    h: Any,
    substeps: int = 1,
    nodes: Any = None,
) -> tuple[Any, Any]:
    """``substeps`` classical RK4 steps of size ``h`` of ẋ = f(x, w), w held over them.

    Args:
        f: The right-hand side ``f(x, w)`` of a state (or of a stack of states, rows, with
            ``h`` a column of step sizes).
        x: The state at the start.
        w: The input term, the same at every stage (anything ``f`` takes).
        h: The step [s], a number or an array that broadcasts against ``x``.
        substeps: The number of steps.
        nodes: Where to keep the stage states, or ``None``: an array ``(substeps, 4, ..., m)``
            whose ``nodes[s, i]`` receives ``y[..., :m]`` of stage i of step s (the stage
            states x, x + h/2 k1, x + h/2 k2, x + h k3; ``m`` from the array's last axis).

    Returns:
        The end state, each step's x + h/6 (k1 + 2 (k2 + k3) + k4) in this order of
        operations, and the last step's k1 (for a Hermite interpolant over a single step).
    """
    half = 0.5 * h
    sixth = h / 6.0
    m = 0 if nodes is None else nodes.shape[-1]
    k1 = None
    for s in range(substeps):
        k1 = f(x, w)
        x2 = x + half * k1
        k2 = f(x2, w)
        x3 = x + half * k2
        k3 = f(x3, w)
        x4 = x + h * k3
        k4 = f(x4, w)
        if nodes is not None:
            node = nodes[s]
            node[0] = x[..., :m]
            node[1] = x2[..., :m]
            node[2] = x3[..., :m]
            node[3] = x4[..., :m]
        x = x + sixth * (k1 + 2.0 * (k2 + k3) + k4)
    return x, k1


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
