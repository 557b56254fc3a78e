"""Transmission elements: force–deflection laws of the elastic elements of antagonistic joints.

An element maps the deflection ε [m] of an elastic transmission to its force F(ε) [N] (Palli et
al. 2007, §V). The antagonistic model (Palli eqs. 37-39) needs F, its derivatives F' (joint
stiffness, eqs. 44 and 51), F'' (how the stiffness moves with the motors, eqs. 19-21) and F'''
(feedback linearization differentiates the joint torque four times, eq. 23), and the potential
energy P(ε) = ∫₀^ε F dε. The laws: linear F = kε, quadratic F = k₂ε² + k₁ε + k₀ (eq. 40),
exponential F = k(e^{bε} − 1) (eq. 47), sinh F = k·sinh(aε) (the qbmove law) and a user-defined
law given by its force function and derivatives. Constants may be arrays with one value per
joint (broadcast over the last axis of ε). Every element has an explicit open working range
lower < ε < upper: the paper's cable-driven quadratic and exponential elements must keep
ε < 0 (§V, "to avoid cable slack"). The module also solves the antagonistic preset problem of
one joint: the two deflections that give a prescribed force difference and stiffness sum.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from typing import Any, ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ._validation import FloatArray, _short
from .errors import InvalidArgument, WorkingRangeError

__all__ = [
    "CustomSpring",
    "ExponentialSpring",
    "LinearSpring",
    "PairSolution",
    "QuadraticSpring",
    "SinhSpring",
    "TransmissionElement",
    "WorkingRange",
    "combine_elements",
    "element_from_spec",
]

_INF = math.inf


class WorkingRange(NamedTuple):
    """Open interval ``lower < ε < upper`` of valid deflections in [m] (scalars or per joint)."""

    lower: FloatArray
    upper: FloatArray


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


class _Kernel(NamedTuple):
    """F(ε) = scale_out·h(scale_in·ε) + linear·ε + offset, for the robot's fused hot path.

    ``func(z, out)`` writes h(z) into ``out``; ``None`` means h ≡ 0. Constants broadcast
    against ε laid out as ``(2, n)``.
    """

    scale_in: ArrayLike
    func: Callable[[FloatArray, FloatArray], object] | None
    scale_out: ArrayLike
    linear: ArrayLike
    offset: ArrayLike


# -- argument helpers --------------------------------------------------------------------------
def _constant(name: str, value: ArrayLike, *, positive: bool = False) -> FloatArray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidArgument(f"`{name}` must be a number or array, got {_short(value)}") from exc
    if arr.ndim > 1:
        raise InvalidArgument(
            f"`{name}` must be a scalar or a vector with one value per joint, got shape "
            f"{arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise InvalidArgument(f"`{name}` must be finite, got {_short(arr)}")
    if positive and not np.all(arr > 0.0):
        raise InvalidArgument(f"`{name}` must be positive, got {_short(arr)}")
    return arr


def _deflection(eps: ArrayLike, name: str = "eps") -> FloatArray:
    try:
        arr = np.asarray(eps, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidArgument(f"`{name}` must be a numeric array, got {_short(eps)}") from exc
    if not np.all(np.isfinite(arr)):
        raise InvalidArgument(f"`{name}` must be finite, got {_short(arr)}")
    return arr


def _working_range(value: object) -> WorkingRange:
    try:
        pair = list(value)  # type: ignore[call-overload]
        if len(pair) != 2:
            raise ValueError("not a pair")
        lo: FloatArray = np.array(pair[0], dtype=np.float64)
        hi: FloatArray = np.array(pair[1], dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidArgument(
            f"`working_range` must be a pair (lower, upper) in [m], got {value!r}"
        ) from exc
    if lo.ndim > 1 or hi.ndim > 1 or np.any(np.isnan(lo)) or np.any(np.isnan(hi)):
        raise InvalidArgument(
            f"`working_range` bounds must be numbers or per-joint vectors, got {value!r}"
        )
    try:
        ok = np.all(lo < hi)
    except ValueError as exc:
        raise InvalidArgument(f"`working_range` bounds have mismatched shapes: {value!r}") from exc
    if not ok:
        raise InvalidArgument(
            f"`working_range` must satisfy lower < upper, got ({_short(lo)}, {_short(hi)})"
        )
    return WorkingRange(lo, hi)


def _fmt(value: ArrayLike) -> str:
    arr = np.asarray(value)
    if arr.ndim == 0:
        return f"{float(arr):.6g}"
    return _short(arr)


# -- the base class ------------------------------------------------------------------------------
class TransmissionElement(ABC):
    """A force–deflection law F(ε) with its derivatives, potential and working range.

    All evaluation methods take deflections ``eps`` in [m] of any shape that broadcasts
    against the element's constants (scalars, or one value per joint on the last axis) and
    return arrays of the broadcast shape. Forces are in [N], the k-th derivative in [N/mᵏ],
    potentials in [J]. The sign convention is Palli's: F is the element force seen by the
    joint torque φ = r_j (F(ε_α) − F(ε_β)) (eq. 39).

    Args:
        working_range: Open interval ``(lower, upper)`` of valid deflections in [m]; ``None``
            for the law's default (see each subclass).
    """

    #: Name of the law in messages and parameter files.
    law: ClassVar[str] = "element"
    #: What leaving the range through the lower / upper bound means physically.
    _bound_meaning: ClassVar[tuple[str, str]] = ("below the lower bound", "above the upper bound")

    def __init__(self, working_range: tuple[ArrayLike, ArrayLike] | None = None) -> None:
        self._range = _working_range(
            self._default_working_range() if working_range is None else working_range
        )

    # -- subclass hooks -------------------------------------------------------------------
    @abstractmethod
    def _eval(self, eps: FloatArray, order: int) -> FloatArray:
        """F^(order)(ε) for a checked float array, order 0..3."""

    @abstractmethod
    def _potential(self, eps: FloatArray) -> FloatArray:
        """∫₀^ε F for a checked float array."""

    @abstractmethod
    def parameters(self) -> dict[str, FloatArray]:
        """The law's constants by name (as arrays; scalars are 0-d)."""

    def _default_working_range(self) -> tuple[ArrayLike, ArrayLike]:
        return (-_INF, _INF)

    def _kernel(self) -> _Kernel:
        def h(z: FloatArray, out: FloatArray) -> None:
            out[...] = self._eval(z, 0)

        return _Kernel(1.0, h, 1.0, 0.0, 0.0)

    def _closed_form_pair(
        self, force_difference: FloatArray, stiffness_sum: FloatArray
    ) -> tuple[FloatArray, FloatArray, np.ndarray, list[str]] | None:
        """Closed-form preset (see :meth:`antagonistic_deflections`), or ``None``."""
        del force_difference, stiffness_sum
        return None

    def stiffness_sum_bounds(self, force_difference: ArrayLike) -> WorkingRange | None:
        """Reachable F'(ε_α) + F'(ε_β) in [N/m] for a force difference, or ``None``.

        The open interval of stiffness sums that an antagonistic pair can give, in its working
        range, while delivering ``F(ε_α) − F(ε_β) = force_difference`` [N]; ``None`` when the
        law has no closed form for it.
        """
        del force_difference
        return None

    @property
    def deflection_scale(self) -> FloatArray:
        """Length over which the law changes appreciably in [m] (Newton's scaling)."""
        return np.array(1e-2)

    @property
    def nominal_deflection(self) -> FloatArray:
        """A deflection well inside the working range in [m] (Newton's starting point)."""
        lo, hi = self._range
        w = self.deflection_scale
        with np.errstate(invalid="ignore"):
            mid = 0.5 * (lo + hi)
        inside = np.where(
            np.isfinite(lo) & np.isfinite(hi),
            mid,
            np.where(np.isfinite(hi), hi - w, np.where(np.isfinite(lo), lo + w, w)),
        )
        return np.asarray(inside, dtype=float)

    # -- evaluation ---------------------------------------------------------------------------
    def force(self, eps: ArrayLike) -> FloatArray:
        """Element force F(ε) in [N]."""
        return self._eval(_deflection(eps), 0)

    def force_derivative(self, eps: ArrayLike, order: int = 1) -> FloatArray:
        """The ``order``-th derivative dᵏF/dεᵏ in [N/mᵏ], ``order`` in 0..3 (0 is F)."""
        if order not in (0, 1, 2, 3):
            raise InvalidArgument(f"`order` must be 0, 1, 2 or 3, got {order!r}")
        return self._eval(_deflection(eps), int(order))

    def d1(self, eps: ArrayLike) -> FloatArray:
        """Element stiffness F'(ε) in [N/m]."""
        return self._eval(_deflection(eps), 1)

    def d2(self, eps: ArrayLike) -> FloatArray:
        """F''(ε) in [N/m²]."""
        return self._eval(_deflection(eps), 2)

    def d3(self, eps: ArrayLike) -> FloatArray:
        """F'''(ε) in [N/m³]."""
        return self._eval(_deflection(eps), 3)

    def potential(self, eps: ArrayLike) -> FloatArray:
        """Elastic energy P(ε) = ∫₀^ε F(s) ds in [J]."""
        return self._potential(_deflection(eps))

    # -- working range ------------------------------------------------------------------------
    @property
    def working_range(self) -> WorkingRange:
        """The open interval ``(lower, upper)`` of valid deflections in [m] (copies)."""
        return WorkingRange(self._range.lower.copy(), self._range.upper.copy())

    def in_range(self, eps: ArrayLike) -> np.ndarray:
        """Boolean array: ``lower < ε < upper``."""
        e = _deflection(eps)
        lo, hi = self._range
        return np.asarray((e > lo) & (e < hi))

    def range_violation(self, eps: ArrayLike, name: str = "eps") -> str | None:
        """A description of the entries of ``eps`` outside the working range, or ``None``."""
        e = _deflection(eps, name)
        lo, hi = self._range
        lo_b = np.broadcast_to(lo, np.broadcast_shapes(e.shape, lo.shape, hi.shape))
        hi_b = np.broadcast_to(hi, lo_b.shape)
        e_b = np.broadcast_to(e, lo_b.shape)
        bad = ~((e_b > lo_b) & (e_b < hi_b))
        if not np.any(bad):
            return None
        parts = []
        indices = (
            [()] if bad.ndim == 0 else [tuple(int(i) for i in row) for row in np.argwhere(bad)]
        )
        for idx in indices:
            val, l_, h_ = float(e_b[idx]), float(lo_b[idx]), float(hi_b[idx])
            where = self._bound_meaning[0] if val <= l_ else self._bound_meaning[1]
            label = f"{name}[{', '.join(map(str, idx))}]" if idx else name
            parts.append(f"{label} = {val:.6g} m outside ({l_:.6g}, {h_:.6g}) m ({where})")
        return f"{self!r}: " + "; ".join(parts)

    def check_range(self, eps: ArrayLike, name: str = "eps") -> None:
        """Raise :class:`~elastic_pin.errors.WorkingRangeError` if ε leaves the working range."""
        message = self.range_violation(eps, name)
        if message is not None:
            raise WorkingRangeError(message)

    # -- antagonistic preset --------------------------------------------------------------------
    def antagonistic_deflections(
        self,
        force_difference: ArrayLike,
        stiffness_sum: ArrayLike,
        *,
        method: str = "auto",
        tol: float = 1e-15,
        max_iter: int = 100,
    ) -> PairSolution:
        """Deflections (ε_α, ε_β) of an antagonistic pair with a given torque and stiffness.

        Solves ``F(ε_α) − F(ε_β) = force_difference`` and ``F'(ε_α) + F'(ε_β) =
        stiffness_sum`` with both deflections in the working range; the antagonistic joint of
        Palli eqs. 37-39 needs ``force_difference = φ/r_j`` and ``stiffness_sum = S/r_j²``.

        Args:
            force_difference: Required F(ε_α) − F(ε_β) in [N], shape ``(m,)`` or scalar.
            stiffness_sum: Required F'(ε_α) + F'(ε_β) in [N/m], positive, same shape.
            method: ``"auto"`` (the law's closed form when it has one, else Newton) or
                ``"newton"`` (the safeguarded Newton solve, for any law).
            tol: Newton's target for the scaled residual (it stops earlier when rounding stalls
                it; below 1e-10 counts as converged).
            max_iter: Newton's iteration limit.

        Returns:
            The deflections and, per entry, whether (and why) no solution was found; the
            method does not raise for unreachable requests, the caller decides.
        """
        T = np.atleast_1d(_deflection(force_difference, "force_difference"))
        C = np.atleast_1d(_deflection(stiffness_sum, "stiffness_sum"))
        if T.shape != C.shape or T.ndim != 1:
            raise InvalidArgument(
                f"`force_difference` and `stiffness_sum` must be vectors of the same shape, got "
                f"{T.shape} and {C.shape}"
            )
        if not np.all(C > 0.0):
            raise InvalidArgument(f"`stiffness_sum` must be positive, got {_short(C)}")
        if method not in ("auto", "newton"):
            raise InvalidArgument(f"`method` must be 'auto' or 'newton', got {method!r}")
        closed = self._closed_form_pair(T, C) if method == "auto" else None
        if closed is None:
            closed = self._newton_pair(T, C, tol, max_iter)
        ea, eb, failed, reason = closed
        ea = np.where(failed, np.nan, ea)
        eb = np.where(failed, np.nan, eb)
        return PairSolution(ea, eb, np.asarray(failed, dtype=bool), reason)

    def _newton_pair(
        self, T: FloatArray, C: FloatArray, tol: float, max_iter: int
    ) -> tuple[FloatArray, FloatArray, np.ndarray, list[str]]:
        # Safeguarded Newton on R(a, b) = [F(a) − F(b) − T, F'(a) + F'(b) − C], one 2×2 system
        # per entry. Safeguards: (1) starts are the best points of a grid over the working
        # range (within 20 deflection scales of the nominal deflection), so the iteration
        # does not begin on the wrong side of a fold of (a, b) ↦ (T, C) (mirror-symmetric laws
        # such as sinh fold along a = −b, where the Jacobian is singular); (2) a
        # fraction-to-boundary rule keeps iterates strictly inside the working range; (3)
        # backtracking (Armijo) on the scaled merit ‖R‖² makes every step a descent. Of the
        # converged starts the pair with the largest a + b is returned (the same branch as
        # the sinh closed form).
        m = T.size
        lo = np.broadcast_to(self._range.lower, (m,)).astype(float)
        hi = np.broadcast_to(self._range.upper, (m,)).astype(float)
        w = np.broadcast_to(self.deflection_scale, (m,)).astype(float)
        nominal = np.broadcast_to(self.nominal_deflection, (m,)).astype(float)
        f_scale = np.abs(T) + C * w

        def merit_of(a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
            with np.errstate(over="ignore", invalid="ignore"):
                r1 = self._eval(a, 0) - self._eval(b, 0) - T
                r2 = self._eval(a, 1) + self._eval(b, 1) - C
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
            da_, db_ = self._eval(a, 1), self._eval(b, 1)
            ha, hb = self._eval(a, 2), self._eval(b, 2)
            det = da_ * hb + db_ * ha
            singular = ~(np.abs(det) > 1e-300)
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                step_a = np.where(singular, 0.0, (-r1 * hb - db_ * r2) / det)
                step_b = np.where(singular, 0.0, (-da_ * r2 + ha * r1) / det)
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
        return a, b, failed, reason

    def _range_failures(
        self, ea: FloatArray, eb: FloatArray, failed: np.ndarray, reason: list[str]
    ) -> tuple[FloatArray, FloatArray, np.ndarray, list[str]]:
        """Mark entries of a closed-form pair that fall outside the working range."""
        lo, hi = self._range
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
        return ea, eb, failed | out, reason

    # -- helpers ---------------------------------------------------------------------------
    def _shape(self, eps: FloatArray) -> tuple[int, ...]:
        shapes = [eps.shape, *(p.shape for p in self.parameters().values())]
        return np.broadcast_shapes(*shapes)

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={_fmt(v)}" for k, v in self.parameters().items())
        return f"{type(self).__name__}({args})"


# -- the laws ------------------------------------------------------------------------------------
class LinearSpring(TransmissionElement):
    """Linear element F = kε: constant stiffness, so an antagonistic pair cannot tune it.

    Args:
        k: Stiffness in [N/m], positive, scalar or one per joint.
        working_range: Valid deflections in [m]; default unbounded.
    """

    law = "linear"

    def __init__(
        self, k: ArrayLike, working_range: tuple[ArrayLike, ArrayLike] | None = None
    ) -> None:
        self.k = _constant("k", k, positive=True)
        super().__init__(working_range)

    def parameters(self) -> dict[str, FloatArray]:
        return {"k": self.k}

    def _eval(self, eps: FloatArray, order: int) -> FloatArray:
        if order == 0:
            return self.k * eps
        if order == 1:
            return np.broadcast_to(self.k, self._shape(eps)).copy()
        return np.zeros(self._shape(eps))

    def _potential(self, eps: FloatArray) -> FloatArray:
        return 0.5 * self.k * eps * eps

    def _kernel(self) -> _Kernel:
        return _Kernel(1.0, None, 0.0, self.k, 0.0)

    @property
    def deflection_scale(self) -> FloatArray:
        return np.array(1e-2)

    def stiffness_sum_bounds(self, force_difference: ArrayLike) -> WorkingRange:
        T = _deflection(force_difference, "force_difference")
        both = np.broadcast_to(2.0 * self.k, np.broadcast_shapes(T.shape, self.k.shape)).copy()
        return WorkingRange(both, both.copy())

    def _closed_form_pair(
        self, force_difference: FloatArray, stiffness_sum: FloatArray
    ) -> tuple[FloatArray, FloatArray, np.ndarray, list[str]]:
        # F' ≡ k: the stiffness sum is fixed at 2k and only ε_α − ε_β = T/k is determined;
        # the pair is split symmetrically about the middle of the working range (zero
        # pretension for the default unbounded range).
        T, C = force_difference, stiffness_sum
        k = np.broadcast_to(self.k, T.shape)
        d = T / k
        lo, hi = (np.broadcast_to(v, T.shape) for v in self._range)
        with np.errstate(invalid="ignore"):
            centre = np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi), 0.0)
        centre = np.where(np.isfinite(lo) & ~np.isfinite(hi), lo + np.abs(d) + 1.0, centre)
        centre = np.where(~np.isfinite(lo) & np.isfinite(hi), hi - np.abs(d) - 1.0, centre)
        ea, eb = centre + 0.5 * d, centre - 0.5 * d
        wrong = np.abs(C - 2.0 * k) > 1e-12 * 2.0 * k
        reason = [
            f"a linear element gives the fixed stiffness sum 2k = {2.0 * k[i]:.6g} N/m, not "
            f"{C[i]:.6g} N/m"
            if wrong[i]
            else ""
            for i in range(T.size)
        ]
        return self._range_failures(ea, eb, wrong, reason)


class QuadraticSpring(TransmissionElement):
    """Quadratic element F = k₂ε² + k₁ε + k₀ (Palli eq. 40, Migliore et al.).

    The antagonistic joint stiffness S = 2r_j²[k₂r_m(α + β) + k₁] (eq. 44) then depends on the
    motors only, not on the link position.

    Args:
        k2: Quadratic coefficient in [N/m²], non-zero (k₂ = 0 is a linear element, whose
            stiffness cannot be adjusted, eq. 45).
        k1: Stiffness at zero deflection in [N/m].
        k0: Force at zero deflection in [N].
        working_range: Valid deflections in [m]. Default: the paper's cable condition ε < 0
            (§V) intersected with positive element stiffness F' = 2k₂ε + k₁ > 0, i.e.
            ``(−k₁/(2k₂), 0)`` for k₂ > 0 and ``(−∞, min(0, −k₁/(2k₂)))`` for k₂ < 0.
    """

    law = "quadratic"
    _bound_meaning = ("element stiffness F' <= 0", "cable slack, eps >= 0")

    def __init__(
        self,
        k2: ArrayLike,
        k1: ArrayLike,
        k0: ArrayLike = 0.0,
        working_range: tuple[ArrayLike, ArrayLike] | None = None,
    ) -> None:
        self.k2 = _constant("k2", k2)
        if not np.all(self.k2 != 0.0):
            raise InvalidArgument(
                f"`k2` must be non-zero (k2 = 0 is a LinearSpring, whose stiffness an "
                f"antagonistic pair cannot adjust), got {_short(self.k2)}"
            )
        self.k1 = _constant("k1", k1)
        self.k0 = _constant("k0", k0)
        try:
            super().__init__(working_range)
        except InvalidArgument as exc:
            if working_range is not None:
                raise
            raise InvalidArgument(
                f"QuadraticSpring(k2={_fmt(self.k2)}, k1={_fmt(self.k1)}): the default working "
                "range (eps < 0 with positive element stiffness 2 k2 eps + k1) is empty; "
                "k1 must be positive when k2 > 0, or give `working_range`"
            ) from exc

    def _default_working_range(self) -> tuple[ArrayLike, ArrayLike]:
        knee = -self.k1 / (2.0 * self.k2)  # where F' = 0
        lower = np.where(self.k2 > 0, knee, -_INF)
        upper = np.where(self.k2 > 0, 0.0, np.minimum(0.0, knee))
        return lower, upper

    def parameters(self) -> dict[str, FloatArray]:
        return {"k2": self.k2, "k1": self.k1, "k0": self.k0}

    def _eval(self, eps: FloatArray, order: int) -> FloatArray:
        if order == 0:
            return (self.k2 * eps + self.k1) * eps + self.k0
        if order == 1:
            return 2.0 * self.k2 * eps + self.k1
        if order == 2:
            return np.broadcast_to(2.0 * self.k2, self._shape(eps)).copy()
        return np.zeros(self._shape(eps))

    def _potential(self, eps: FloatArray) -> FloatArray:
        return ((self.k2 / 3.0 * eps + 0.5 * self.k1) * eps + self.k0) * eps

    def _kernel(self) -> _Kernel:
        return _Kernel(1.0, np.square, self.k2, self.k1, self.k0)

    @property
    def deflection_scale(self) -> FloatArray:
        return np.asarray(np.abs(self.k1 / (2.0 * self.k2)) + 1e-3)

    def _closed_form_pair(
        self, force_difference: FloatArray, stiffness_sum: FloatArray
    ) -> tuple[FloatArray, FloatArray, np.ndarray, list[str]]:
        # F(a) − F(b) = (a − b)(k₂(a + b) + k₁) and F'(a) + F'(b) = 2(k₂(a + b) + k₁): the
        # stiffness fixes the sum a + b, then the torque fixes the difference (eqs. 43-44).
        T, C = force_difference, stiffness_sum
        s = (0.5 * C - self.k1) / self.k2
        d = 2.0 * T / C
        ea, eb = 0.5 * (s + d), 0.5 * (s - d)
        ea, eb = np.broadcast_arrays(ea, eb)
        return self._range_failures(
            np.array(ea), np.array(eb), np.zeros(T.size, dtype=bool), [""] * T.size
        )


class ExponentialSpring(TransmissionElement):
    """Exponential element F = k(e^{bε} − 1) (Palli eq. 47: gum balls in a cylinder).

    In the default working range ε < 0 (§V) the element stiffness F' = kb·e^{bε} lies in
    (0, kb), so an antagonistic joint reaches at most S < 2kb·r_j² (eq. 51).

    Args:
        k: Force scale in [N], positive.
        b: Exponential rate in [1/m], positive.
        working_range: Valid deflections in [m]; default ``(−∞, 0)``.
    """

    law = "exponential"
    _bound_meaning = ("below the lower bound", "cable slack, eps >= 0")

    def __init__(
        self, k: ArrayLike, b: ArrayLike, working_range: tuple[ArrayLike, ArrayLike] | None = None
    ) -> None:
        self.k = _constant("k", k, positive=True)
        self.b = _constant("b", b, positive=True)
        super().__init__(working_range)

    def _default_working_range(self) -> tuple[ArrayLike, ArrayLike]:
        return (-_INF, 0.0)

    def parameters(self) -> dict[str, FloatArray]:
        return {"k": self.k, "b": self.b}

    def _eval(self, eps: FloatArray, order: int) -> FloatArray:
        if order == 0:
            return self.k * np.expm1(self.b * eps)
        return self.k * self.b**order * np.exp(self.b * eps)

    def _potential(self, eps: FloatArray) -> FloatArray:
        x = self.b * eps
        return self.k / self.b * (np.expm1(x) - x)

    def _kernel(self) -> _Kernel:
        return _Kernel(self.b, np.expm1, self.k, 0.0, 0.0)

    @property
    def deflection_scale(self) -> FloatArray:
        return np.asarray(1.0 / self.b)

    def stiffness_sum_bounds(self, force_difference: ArrayLike) -> WorkingRange:
        # With u = e^{bε_α}, v = e^{bε_β} in (e^{b·lower}, e^{b·upper}): T = k(u − v) and
        # C = kb(u + v), so C ∈ (b(2k e^{b·lower} + |T|), b(2k e^{b·upper} − |T|)).
        T = np.abs(_deflection(force_difference, "force_difference"))
        lo, hi = self._range
        k, b = self.k, self.b
        with np.errstate(over="ignore"):
            lower = b * (2.0 * k * np.exp(b * lo) + T)
            upper = b * (2.0 * k * np.exp(b * hi) - T)
        return WorkingRange(np.asarray(lower), np.asarray(upper))

    def _closed_form_pair(
        self, force_difference: FloatArray, stiffness_sum: FloatArray
    ) -> tuple[FloatArray, FloatArray, np.ndarray, list[str]]:
        # Eqs. 50-51 are linear in u = e^{bε_α} and v = e^{bε_β}: u − v = T/k, u + v = C/(kb).
        T, C = force_difference, stiffness_sum
        k = np.broadcast_to(self.k, T.shape)
        b = np.broadcast_to(self.b, T.shape)
        u = 0.5 * (C / (k * b) + T / k)
        v = 0.5 * (C / (k * b) - T / k)
        no_root = ~((u > 0.0) & (v > 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            ea = np.log(u) / b
            eb = np.log(v) / b
        reason = [
            f"stiffness sum {C[i]:.6g} N/m is below b|T| = {b[i] * abs(T[i]):.6g} N/m, the "
            f"least any pair of this law gives with force difference {T[i]:.6g} N"
            if no_root[i]
            else ""
            for i in range(T.size)
        ]
        return self._range_failures(ea, eb, no_root, reason)


class SinhSpring(TransmissionElement):
    """Hyperbolic-sine element F = k·sinh(aε), the qbmove-like law.

    Args:
        k: Force scale in [N], positive.
        a: Rate in [1/m], positive.
        working_range: Valid deflections in [m]; default unbounded.
    """

    law = "sinh"

    def __init__(
        self, k: ArrayLike, a: ArrayLike, working_range: tuple[ArrayLike, ArrayLike] | None = None
    ) -> None:
        self.k = _constant("k", k, positive=True)
        self.a = _constant("a", a, positive=True)
        super().__init__(working_range)

    def parameters(self) -> dict[str, FloatArray]:
        return {"k": self.k, "a": self.a}

    def _eval(self, eps: FloatArray, order: int) -> FloatArray:
        x = self.a * eps
        scale = self.k * self.a**order
        return scale * (np.sinh(x) if order % 2 == 0 else np.cosh(x))

    def _potential(self, eps: FloatArray) -> FloatArray:
        # k(cosh(aε) − 1)/a written without cancellation near ε = 0.
        s = np.sinh(0.5 * self.a * eps)
        return 2.0 * self.k / self.a * s * s

    def _kernel(self) -> _Kernel:
        return _Kernel(self.a, np.sinh, self.k, 0.0, 0.0)

    @property
    def deflection_scale(self) -> FloatArray:
        return np.asarray(1.0 / self.a)

    def stiffness_sum_bounds(self, force_difference: ArrayLike) -> WorkingRange | None:
        # C² − a²T² = 4k²a²cosh²(a·mean) ≥ 4k²a² (see _closed_form_pair), on the full line.
        if np.any(np.isfinite(self._range.lower)) or np.any(np.isfinite(self._range.upper)):
            return None
        T = _deflection(force_difference, "force_difference")
        lower = self.a * np.sqrt(4.0 * self.k**2 + T**2)
        return WorkingRange(np.asarray(lower), np.full(np.shape(lower), _INF))

    def _closed_form_pair(
        self, force_difference: FloatArray, stiffness_sum: FloatArray
    ) -> tuple[FloatArray, FloatArray, np.ndarray, list[str]]:
        # With mean μ and half-difference δ of the deflections: F(ε_α) − F(ε_β) =
        # 2k·cosh(aμ)·sinh(aδ) and F'(ε_α) + F'(ε_β) = 2ka·cosh(aμ)·cosh(aδ). So
        # tanh(aδ) = aT/C and cosh(aμ) = C/(2ka·cosh(aδ)); of the two mirror solutions ±μ the
        # one with μ ≥ 0 (both elements stretched towards positive deflection) is returned.
        T, C = force_difference, stiffness_sum
        k = np.broadcast_to(self.k, T.shape)
        a = np.broadcast_to(self.a, T.shape)
        ratio = a * T / C
        with np.errstate(invalid="ignore", divide="ignore"):
            delta = np.arctanh(ratio) / a
            c_mu = C / (2.0 * k * a * np.cosh(a * delta))
            mu = np.arccosh(c_mu) / a
        no_root = ~((np.abs(ratio) < 1.0) & (c_mu >= 1.0))
        least = a * np.sqrt(4.0 * k**2 + T**2)
        reason = [
            f"stiffness sum {C[i]:.6g} N/m is below a*sqrt(4k^2 + T^2) = {least[i]:.6g} N/m, "
            f"the least any pair of this law gives with force difference {T[i]:.6g} N"
            if no_root[i]
            else ""
            for i in range(T.size)
        ]
        return self._range_failures(mu + delta, mu - delta, no_root, reason)


class CustomSpring(TransmissionElement):
    """A user-defined law from its force function and three derivatives.

    The functions must accept float arrays of any shape and work elementwise (numpy style).

    Args:
        force: F(ε) in [N].
        d1: F'(ε) in [N/m].
        d2: F''(ε) in [N/m²].
        d3: F'''(ε) in [N/m³].
        potential: P(ε) = ∫₀^ε F in [J]; default: adaptive quadrature of ``force`` (slow,
            fine for energy checks, not for hot loops).
        working_range: Valid deflections in [m]; default unbounded.
        name: Label in messages.
        deflection_scale: Length over which the law changes appreciably in [m]; scales the
            preset solver.
        nominal_deflection: A deflection inside the working range in [m] where the preset
            solver starts; default from the range and ``deflection_scale``.
        check_points: Deflections in [m] where the derivatives (and ``potential``) are
            checked against central differences of the next lower function; a mismatch
            raises :class:`~elastic_pin.errors.InvalidArgument`. ``None`` skips the check.
    """

    law = "custom"

    def __init__(
        self,
        force: Callable[[FloatArray], ArrayLike],
        d1: Callable[[FloatArray], ArrayLike],
        d2: Callable[[FloatArray], ArrayLike],
        d3: Callable[[FloatArray], ArrayLike],
        potential: Callable[[FloatArray], ArrayLike] | None = None,
        working_range: tuple[ArrayLike, ArrayLike] | None = None,
        *,
        name: str = "custom",
        deflection_scale: float = 1e-2,
        nominal_deflection: float | None = None,
        check_points: ArrayLike | None = None,
    ) -> None:
        funcs = {"force": force, "d1": d1, "d2": d2, "d3": d3}
        if potential is not None:
            funcs["potential"] = potential
        for label, f in funcs.items():
            if not callable(f):
                raise InvalidArgument(f"`{label}` must be callable, got {type(f).__name__}")
        self._funcs = (force, d1, d2, d3)
        self._potential_func = potential
        self.name = str(name)
        scale = _constant("deflection_scale", deflection_scale, positive=True)
        if scale.ndim != 0:
            raise InvalidArgument(f"`deflection_scale` must be a scalar, got {_short(scale)}")
        self._scale = scale
        super().__init__(working_range)
        self._nominal: FloatArray | None = None
        if nominal_deflection is not None:
            nom = _constant("nominal_deflection", nominal_deflection)
            if not np.all(self.in_range(nom)):
                raise InvalidArgument(
                    f"`nominal_deflection` {_fmt(nom)} m must lie inside the working range "
                    f"({_fmt(self._range.lower)}, {_fmt(self._range.upper)}) m"
                )
            self._nominal = nom
        if check_points is not None:
            self.verify_derivatives(check_points)

    def parameters(self) -> dict[str, FloatArray]:
        return {}

    def _eval(self, eps: FloatArray, order: int) -> FloatArray:
        out = np.asarray(self._funcs[order](eps), dtype=float)
        return np.broadcast_to(out, eps.shape) if out.shape != eps.shape else out

    def _potential(self, eps: FloatArray) -> FloatArray:
        if self._potential_func is not None:
            out = np.asarray(self._potential_func(eps), dtype=float)
            return np.broadcast_to(out, eps.shape).copy()
        from scipy.integrate import quad  # only needed without a closed-form potential

        force = self._funcs[0]

        def integrand(s: float) -> float:
            return float(np.asarray(force(np.array(s)), dtype=float))

        flat = np.array(
            [quad(integrand, 0.0, e, epsabs=0.0, epsrel=1e-13, limit=200)[0] for e in eps.ravel()]
        )
        return flat.reshape(eps.shape)

    @property
    def deflection_scale(self) -> FloatArray:
        return self._scale

    @property
    def nominal_deflection(self) -> FloatArray:
        return super().nominal_deflection if self._nominal is None else self._nominal

    def verify_derivatives(self, points: ArrayLike, rtol: float = 1e-5) -> None:
        """Check d1..d3 (and the potential) against central differences at ``points``.

        Raises:
            InvalidArgument: A function disagrees with the derivative of the one below it.
        """
        pts = np.atleast_1d(_deflection(points, "check_points")).ravel()
        h = 1e-5 * self.deflection_scale
        names = ("force", "d1", "d2", "d3")

        def lower_function(order: int) -> Callable[[FloatArray], FloatArray]:
            if order < 0:
                return self._potential
            return lambda e: self._eval(e, order)

        pairs = [(names[i + 1], names[i], lower_function(i)) for i in range(3)]
        if self._potential_func is not None:
            pairs.insert(0, ("force", "potential", lower_function(-1)))
        for upper, lower, f in pairs:
            order = names.index(upper)
            analytic = self._eval(pts, order)
            numeric = (f(pts + h) - f(pts - h)) / (2.0 * h)
            err = np.abs(analytic - numeric)
            tol = rtol * (np.abs(analytic) + np.abs(numeric)) + 1e-9 * np.max(np.abs(numeric))
            bad = np.nonzero(err > tol)[0]
            if bad.size:
                i = int(bad[0])
                raise InvalidArgument(
                    f"`{upper}` of {self!r} does not match the derivative of `{lower}` at eps = "
                    f"{pts[i]:.6g} m: {analytic[i]:.6g} vs central difference {numeric[i]:.6g}"
                )

    def __repr__(self) -> str:
        return f"CustomSpring({self.name!r})"


# -- per-joint combination -----------------------------------------------------------------------
class _JointwiseElement(TransmissionElement):
    """Different laws on different joints: element j acts on ε[..., j]."""

    law = "jointwise"

    def __init__(self, elements: Sequence[TransmissionElement]) -> None:
        self.elements = tuple(elements)
        lo = np.array([float(e._range.lower) for e in self.elements])
        hi = np.array([float(e._range.upper) for e in self.elements])
        super().__init__((lo, hi))

    def parameters(self) -> dict[str, FloatArray]:
        return {}

    def _per_joint(self, eps: FloatArray, fn: Callable[[TransmissionElement, FloatArray], Any]):
        n = len(self.elements)
        shape = np.broadcast_shapes(eps.shape, (n,))
        e = np.broadcast_to(eps, shape)
        out = np.empty(shape)
        for j, el in enumerate(self.elements):
            out[..., j] = fn(el, e[..., j])
        return out

    def _eval(self, eps: FloatArray, order: int) -> FloatArray:
        return self._per_joint(eps, lambda el, e: el._eval(e, order))

    def _potential(self, eps: FloatArray) -> FloatArray:
        return self._per_joint(eps, lambda el, e: el._potential(e))

    @property
    def deflection_scale(self) -> FloatArray:
        return np.array([float(e.deflection_scale) for e in self.elements])

    @property
    def nominal_deflection(self) -> FloatArray:
        return np.array([float(e.nominal_deflection) for e in self.elements])

    def stiffness_sum_bounds(self, force_difference: ArrayLike) -> WorkingRange | None:
        T = np.broadcast_to(
            _deflection(force_difference, "force_difference"), (len(self.elements),)
        )
        bounds = [e.stiffness_sum_bounds(T[j]) for j, e in enumerate(self.elements)]
        if any(b is None for b in bounds):
            return None
        return WorkingRange(
            np.array([float(b.lower) for b in bounds if b is not None]),
            np.array([float(b.upper) for b in bounds if b is not None]),
        )

    def _closed_form_pair(
        self, force_difference: FloatArray, stiffness_sum: FloatArray
    ) -> tuple[FloatArray, FloatArray, np.ndarray, list[str]]:
        n = len(self.elements)
        if force_difference.shape != (n,):
            raise InvalidArgument(
                f"`force_difference` must have shape ({n},) for per-joint elements, got "
                f"{force_difference.shape}"
            )
        ea, eb = np.empty(n), np.empty(n)
        failed = np.zeros(n, dtype=bool)
        reason = [""] * n
        for j, el in enumerate(self.elements):
            sol = el.antagonistic_deflections(force_difference[j], stiffness_sum[j])
            ea[j], eb[j], failed[j], reason[j] = (
                sol.eps_alpha[0],
                sol.eps_beta[0],
                sol.failed[0],
                sol.reason[0],
            )
        return ea, eb, failed, reason

    def __repr__(self) -> str:
        return "[" + ", ".join(repr(e) for e in self.elements) + "]"


def combine_elements(elements: Sequence[TransmissionElement]) -> TransmissionElement:
    """One element acting jointwise on the last axis: element j on joint j.

    Elements of one built-in law are stacked into a single vectorized element (its constants
    become per-joint vectors); mixed laws or user-defined ones are evaluated joint by joint.

    Raises:
        InvalidArgument: An entry is not a transmission element or has per-joint constants.
    """
    elements = list(elements)
    if not elements:
        raise InvalidArgument("`spring` must hold at least one element")
    for j, e in enumerate(elements):
        if not isinstance(e, TransmissionElement):
            raise InvalidArgument(
                f"`spring[{j}]` must be a TransmissionElement, got {type(e).__name__}"
            )
        shapes = [p.shape for p in e.parameters().values()]
        shapes += [e._range.lower.shape, e._range.upper.shape]
        if any(s != () for s in shapes):
            raise InvalidArgument(
                f"`spring[{j}]` {e!r} has per-joint constants; give scalar elements per joint "
                "or one element with per-joint constants"
            )
    kind = type(elements[0])
    if kind in _STACKABLE and all(type(e) is kind for e in elements):
        params = {
            key: np.array([float(e.parameters()[key]) for e in elements])
            for key in elements[0].parameters()
        }
        lo = np.array([float(e._range.lower) for e in elements])
        hi = np.array([float(e._range.upper) for e in elements])
        return kind(**params, working_range=(lo, hi))
    return _JointwiseElement(elements)


_STACKABLE: tuple[type[TransmissionElement], ...] = (
    LinearSpring,
    QuadraticSpring,
    ExponentialSpring,
    SinhSpring,
)

_LAWS: dict[str, type[TransmissionElement]] = {cls.law: cls for cls in _STACKABLE}


def element_from_spec(spec: dict[str, Any], where: str = "spring") -> TransmissionElement:
    """Build a built-in element from a parameter-file entry such as
    ``{"law": "exponential", "k": 2000.0, "b": 10.0}`` (keys ending in ``_reason`` ignored,
    optional ``"working_range": [lower, upper]`` with ``null`` for ±∞).
    """
    if not isinstance(spec, dict) or "law" not in spec:
        raise InvalidArgument(f"`{where}` must be an object with a 'law' entry, got {spec!r}")
    law = spec["law"]
    if law not in _LAWS:
        raise InvalidArgument(f"`{where}.law` must be one of {sorted(_LAWS)}, got {law!r}")
    kwargs = {
        k: v
        for k, v in spec.items()
        if k not in ("law", "working_range") and not k.endswith("_reason")
    }
    rng = spec.get("working_range")
    if rng is not None:
        lo, hi = rng
        kwargs["working_range"] = (-_INF if lo is None else lo, _INF if hi is None else hi)
    try:
        return _LAWS[law](**kwargs)
    except TypeError as exc:
        raise InvalidArgument(f"`{where}` has wrong constants for law {law!r}: {exc}") from exc
