"""The antagonistic preset problem of one joint: two deflections from a torque and a stiffness.

An antagonistic joint (Palli eqs. 37-39) holds the link with the force difference
T = F(ε_α) − F(ε_β) = φ/r_j and has the stiffness sum C = F'(ε_α) + F'(ε_β) = S/r_j². Given
(T, C), the preset is the pair (ε_α, ε_β) inside the element's working range. The laws solve it
in closed form where they can (quadratic eqs. 43-44, exponential eqs. 50-51, sinh, linear: see
:mod:`~elastic_pin.transmissions.laws`); this module holds the result type
:class:`PairSolution`, the safeguarded Newton iteration :func:`newton_pair` for any law, and
:func:`flag_outside_range`, which marks closed-form pairs that leave the working range.
Elements call these through
:meth:`~elastic_pin.transmissions.element.TransmissionElement.antagonistic_deflections`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray

__all__ = ["PairSolution", "flag_outside_range", "newton_pair"]


class PairSolution(NamedTuple):
    """Deflections of an antagonistic pair and which entries could not be realized.

    Attributes:
        eps_alpha: Deflection of the α element in [m] (``nan`` where ``failed``).
        eps_beta: Deflection of the β element in [m] (``nan`` where ``failed``).
        failed: ``True`` where no pair in the working range was found.
        reason: One line per failed entry saying why (``""`` elsewhere).
    """

    eps_alpha: FloatArray
    eps_beta: FloatArray
    failed: np.ndarray
    reason: list[str]


def flag_outside_range(solution: PairSolution, lower: ArrayLike, upper: ArrayLike) -> PairSolution:
    """Mark the entries of a closed-form pair that fall outside ``lower < ε < upper``.

    Args:
        solution: Deflections of shape ``(m,)`` with the entries already known to fail.
        lower: Lower bound of the working range in [m], scalar or ``(m,)``.
        upper: Upper bound in [m], scalar or ``(m,)``.

    Returns:
        The same deflections with ``failed`` and ``reason`` extended by the range test.
    """
    ea, eb, failed, reason = solution
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    with np.errstate(invalid="ignore"):
        out = ~((ea > lo) & (ea < hi) & (eb > lo) & (eb < hi))
    out = np.broadcast_to(out, ea.shape)
    hi_b = np.broadcast_to(hi, ea.shape)
    lo_b = np.broadcast_to(lo, ea.shape)
    reason = list(reason)
    for i in np.nonzero(out & ~failed)[0]:
        reason[i] = (
            f"needs eps_alpha = {ea[i]:.6g} m, eps_beta = {eb[i]:.6g} m, outside the "
            f"working range ({lo_b[i]:.6g}, {hi_b[i]:.6g}) m"
        )
    return PairSolution(ea, eb, failed | out, reason)


def newton_pair(
    derivatives: Callable[[FloatArray, int], FloatArray],
    lower: ArrayLike,
    upper: ArrayLike,
    deflection_scale: ArrayLike,
    nominal_deflection: ArrayLike,
    force_difference: FloatArray,
    stiffness_sum: FloatArray,
    *,
    tol: float = 1e-15,
    max_iter: int = 100,
) -> PairSolution:
    """Safeguarded Newton solve of F(a) − F(b) = T, F'(a) + F'(b) = C, entry by entry.

    Safeguards: (1) starts are the best points of a grid over the working range (within 20
    deflection scales of the nominal deflection), so the iteration does not begin on the wrong
    side of a fold of (a, b) ↦ (T, C) (mirror-symmetric laws such as sinh fold along a = −b,
    where the Jacobian is singular); (2) a fraction-to-boundary rule keeps iterates strictly
    inside the working range; (3) backtracking (Armijo) on the scaled merit ‖R‖² makes every
    step a descent. Of the converged starts the pair with the largest a + b is returned (the
    same branch as the sinh closed form).

    Args:
        derivatives: ``derivatives(eps, upto)`` → [F, …, F^(upto)](eps) stacked on a new first
            axis, for float arrays of any shape (the element's law; it may be handed
            trial points where the law overflows, which count as rejected).
        lower: Lower bound of the working range in [m], scalar or ``(m,)``.
        upper: Upper bound in [m], scalar or ``(m,)``.
        deflection_scale: Length over which the law changes appreciably in [m].
        nominal_deflection: A deflection inside the working range in [m].
        force_difference: T in [N], shape ``(m,)``.
        stiffness_sum: C in [N/m], positive, shape ``(m,)``.
        tol: Target of the scaled residual (below 1e-10 counts as converged).
        max_iter: Iteration limit.

    Returns:
        The best pair per entry (not masked) and which entries did not converge, and why.
    """
    T, C = force_difference, stiffness_sum
    m = T.size
    lo = np.broadcast_to(lower, (m,)).astype(float)
    hi = np.broadcast_to(upper, (m,)).astype(float)
    w = np.broadcast_to(deflection_scale, (m,)).astype(float)
    nominal = np.broadcast_to(nominal_deflection, (m,)).astype(float)
    f_scale = np.abs(T) + C * w

    def merit_of(a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        with np.errstate(over="ignore", invalid="ignore"):
            Fa, Fb = derivatives(a, 1), derivatives(b, 1)
            r1 = Fa[0] - Fb[0] - T
            r2 = Fa[1] + Fb[1] - C
            merit = (r1 / f_scale) ** 2 + (r2 / C) ** 2
        return r1, r2, np.where(np.isfinite(merit), merit, np.inf)

    # (1) Grid of G×G pairs per entry, entries on the last axis (per-joint constants).
    G, n_starts = 61, 6
    left = np.maximum(lo, nominal - 20.0 * w)
    right = np.minimum(hi, nominal + 20.0 * w)
    t = np.linspace(0.0, 1.0, G + 2)[1:-1, None]
    grid = left + (right - left) * t  # (G, m), strictly inside
    ga = np.broadcast_to(grid[:, None, :], (G, G, m)).reshape(G * G, m)
    gb = np.broadcast_to(grid[None, :, :], (G, G, m)).reshape(G * G, m)
    best = np.argsort(merit_of(ga, gb)[2], axis=0, kind="stable")[:n_starts]
    a = np.take_along_axis(ga, best, axis=0)
    b = np.take_along_axis(gb, best, axis=0)
    lo, hi = np.broadcast_to(lo, a.shape), np.broadcast_to(hi, a.shape)

    r1, r2, merit = merit_of(a, b)
    stalled = np.zeros(a.shape, dtype=bool)
    for _ in range(max_iter):
        active = (merit > tol**2) & ~stalled
        if not np.any(active):
            break
        with np.errstate(over="ignore"):
            Da, Db = derivatives(a, 2), derivatives(b, 2)
        da_, db_, ha, hb = Da[1], Db[1], Da[2], Db[2]
        det = da_ * hb + db_ * ha
        singular = ~(np.abs(det) > 1e-300)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            step_a = np.where(singular, 0.0, (-r1 * hb - db_ * r2) / det)
            step_b = np.where(singular, 0.0, (-da_ * r2 + ha * r1) / det)
        # A step that overflows cannot be taken: that start has stalled, as if singular.
        singular |= ~(np.isfinite(step_a) & np.isfinite(step_b))
        step_a = np.where(singular, 0.0, step_a)
        step_b = np.where(singular, 0.0, step_b)
        stalled |= active & singular
        active &= ~singular
        # (2) Fraction to the boundary.
        lam = np.ones(a.shape)
        for step, x in ((step_a, a), (step_b, b)):
            with np.errstate(divide="ignore", invalid="ignore"):
                to_hi = np.where(step > 0, 0.99 * (hi - x) / step, np.inf)
                to_lo = np.where(step < 0, 0.99 * (lo - x) / step, np.inf)
            lam = np.minimum(lam, np.minimum(to_hi, to_lo))
        # (3) Backtracking.
        accepted = ~active
        for _ in range(60):
            a_try = np.where(accepted, a, a + lam * step_a)
            b_try = np.where(accepted, b, b + lam * step_b)
            r1_t, r2_t, merit_t = merit_of(a_try, b_try)
            good = ~accepted & (merit_t <= (1.0 - 1e-4 * lam) * merit)
            a = np.where(good, a_try, a)
            b = np.where(good, b_try, b)
            r1 = np.where(good, r1_t, r1)
            r2 = np.where(good, r2_t, r2)
            merit = np.where(good, merit_t, merit)
            accepted |= good
            if np.all(accepted):
                break
            lam = np.where(accepted, lam, 0.5 * lam)
        # A start that cannot decrease its merit is at its best reachable point.
        stalled |= ~accepted
    converged = merit <= max(tol, 1e-10) ** 2
    score = np.where(converged, a + b, -np.inf)
    pick = np.where(np.any(converged, axis=0), np.argmax(score, axis=0), np.argmin(merit, 0))
    a = np.take_along_axis(a, pick[None, :], axis=0)[0]
    b = np.take_along_axis(b, pick[None, :], axis=0)[0]
    merit = np.take_along_axis(merit, pick[None, :], axis=0)[0]
    failed = ~np.any(converged, axis=0)
    reason = [
        (
            f"Newton found no deflections in the working range (best scaled residual "
            f"{math.sqrt(merit[i]):.3g} at eps_alpha = {a[i]:.6g} m, eps_beta = {b[i]:.6g} m)"
            if failed[i]
            else ""
        )
        for i in range(m)
    ]
    return PairSolution(a, b, failed, reason)
