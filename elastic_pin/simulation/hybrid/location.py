"""Locating an event inside a step: the step's cubic Hermite interpolant and the crossing.

The refined pass (:mod:`~elastic_pin.simulation.hybrid.events`) finds where a constraint's
event function turns positive inside a step on the cubic Hermite interpolant of the step's two
ends and their derivatives, to 2⁻³⁰ ≈ 1e-9 of the step, by the Illinois variant of regula falsi
with bisection as its safeguard, the answer put on the grid of spacing 2⁻³⁰ so that it does not
depend on the path that found it.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..._validation import FloatArray

__all__ = ["BISECTIONS", "RELEASE_BITS", "crossing", "earliest_crossing", "hermite"]

#: Halvings of the step that the located θ resolves (2⁻³⁰ ≈ 1e-9 of the step).
BISECTIONS = 30
#: Halvings of the step for the release of an exact stop alone, 2⁻²⁰ ≈ 1e-6 of the step. Its
#: torque is continuous there, so a release found that much early or late moves the link by
#: O(λ̇ δt²/m), far below the stop's own 1e-9 rad, and its event function is the costlier one.
RELEASE_BITS = 20


def hermite(
    x0: FloatArray, f0: FloatArray, x1: FloatArray, f1: FloatArray, h: float, th: float
) -> FloatArray:
    """The cubic Hermite interpolant at θ ∈ [0, 1] of a step of size h [s] from ``x0`` (slope
    ``f0``) to ``x1`` (slope ``f1``)."""
    t2, t3 = th * th, th * th * th
    return ((2 * t3 - 3 * t2 + 1) * x0 + (t3 - 2 * t2 + th) * h * f0 + (3 * t2 - 2 * t3) * x1) + (
        t3 - t2
    ) * h * f1


def crossing(
    triggers: Callable[[FloatArray, np.ndarray], FloatArray],
    x0: FloatArray,
    f0: FloatArray,
    x1: FloatArray,
    f1: FloatArray,
    h: float,
    cand: np.ndarray,
) -> Callable[[float], float]:
    """φ(θ): the largest of ``triggers`` (of a state and the mask of the values needed) of the
    constraints ``cand`` on the step's Hermite interpolant at θ ∈ [0, 1]."""

    def phi(th: float) -> float:
        return float(triggers(hermite(x0, f0, x1, f1, h, th), cand)[cand].max())

    return phi


def earliest_crossing(
    phi: Callable[[float], float], phi0: float, phi1: float, bits: int = BISECTIONS
) -> float:
    """A θ in (0, 1] where ``phi`` (φ(0) = ``phi0`` ≤ 0 < φ(1) = ``phi1``) has turned positive,
    within 2⁻ᵇ of the crossing (b = ``bits``, by default 30: 1e-9): the bracket of the crossing
    narrowed by the Illinois variant of regula falsi while it shrinks by at least half every
    two evaluations, by bisection otherwise (so never more than 2b evaluations), then put on
    the grid of spacing 2⁻ᵇ."""
    lo, hi, f_lo, f_hi = 0.0, 1.0, phi0, phi1
    side = 0
    width = 1.0
    for k in range(2 * bits):
        if hi - lo <= 2.0**-bits:
            break
        if k % 2 == 0:
            if hi - lo > 0.5 * width:  # the last two points did not halve it: bisect
                side = 2
            width = hi - lo
        th = 0.5 * (lo + hi)
        if side != 2 and f_hi != f_lo:
            th = hi - f_hi * (hi - lo) / (f_hi - f_lo)
            if not lo < th < hi:
                th = 0.5 * (lo + hi)
        value = phi(th)
        if value > 0.0:
            hi, f_hi = th, value
            if side == 1:
                f_lo *= 0.5
            side = 1
        else:
            lo, f_lo = th, value
            if side == -1:
                f_hi *= 0.5
            side = -1
    # The answer on the grid of spacing 2⁻³⁰ (the first grid point past the crossing, as a
    # bisection would find it): a function of the crossing alone, not of the path that found
    # it, so that runs whose states agree to rounding (a batch and its single runs) cut their
    # steps at the same θ.
    grid = 2.0**bits
    first = math.floor(lo * grid) + 1.0
    g = first / grid
    if g < hi and phi(g) <= 0.0:
        g = (first + 1.0) / grid
    return min(g, 1.0)
