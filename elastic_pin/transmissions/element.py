"""The transmission element contract: a force–deflection law F(ε) with derivatives and potential.

A transmission element maps the deflection ε [m] of an elastic transmission to its force F(ε)
[N] (Palli et al. 2007, §V). The antagonistic model (Palli eqs. 37-39) needs F, F' (joint
stiffness, eqs. 44 and 51), F'' (how the stiffness moves with the motors, eqs. 19-21) and F'''
(feedback linearization differentiates the joint torque four times, eq. 23), and the potential
P(ε) = ∫₀^ε F dε. This module declares :class:`TransmissionElement`, the one API every law
implements (:meth:`~TransmissionElement.derivatives`, :meth:`~TransmissionElement.potential`,
:attr:`~TransmissionElement.working_range`, :meth:`~TransmissionElement.force_kernel`), the
open working range ``lower < ε < upper`` (:class:`WorkingRange`), and the argument checks the
laws share. The laws themselves are in :mod:`~elastic_pin.transmissions.laws`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, float_array, short_repr
from ..errors import InvalidArgument, WorkingRangeError
from .presets import PairSolution, newton_pair

__all__ = [
    "ForceKernel",
    "KernelFunction",
    "TransmissionElement",
    "WorkingRange",
    "as_constant",
    "as_deflection",
    "as_working_range",
    "format_value",
]

_INF = math.inf
_ORDERS = (0, 1, 2, 3)


class WorkingRange(NamedTuple):
    """Open interval ``lower < ε < upper`` of valid deflections in [m] (scalars or per joint).

    Attributes:
        lower: Lower bound (``-inf`` when unbounded below).
        upper: Upper bound (``inf`` when unbounded above).
    """

    lower: FloatArray
    upper: FloatArray


#: The elementwise core h of a force kernel; ``func(z, out)`` writes h(z) into ``out``.
KernelFunction = Callable[[FloatArray, FloatArray], object]


class ForceKernel(NamedTuple):
    """F(ε) = scale_out·h(scale_in·ε) + linear·ε + offset: a law split for a fused hot path.

    A robot model folds ``scale_in`` into its deflection map, ``linear`` and ``offset`` into
    its linear terms and ``scale_out`` into its force map, so one right-hand side of its
    dynamics costs a single ufunc call ``func(z, out)``, which writes h(z) into ``out``.
    ``func`` is ``None`` when h ≡ 0 (the linear law). The constants are scalars or one value
    per joint; they broadcast against deflections laid out as ``(2, n)`` (α row, β row).

    Attributes:
        scale_in: Factor of ε in the argument of h (the exponential law's b, the sinh law's a,
            in [1/m]; 1 for a law used as its own core).
        func: The core h as ``func(z, out)``, writing h(z) into ``out``; ``None`` when h ≡ 0.
        scale_out: Factor of h in the force (the exponential and sinh laws' k in [N], the
            quadratic law's k₂ in [N/m²]).
        linear: Coefficient of the linear part in [N/m].
        offset: Constant part of the force in [N].
    """

    scale_in: ArrayLike
    func: KernelFunction | None
    scale_out: ArrayLike
    linear: ArrayLike
    offset: ArrayLike


# -- argument checks shared by the laws ---------------------------------------------------------
def as_constant(name: str, value: ArrayLike, *, positive: bool = False) -> FloatArray:
    """A law constant as a read-only float array: a scalar or one value per joint, finite.

    Raises:
        InvalidArgument: ``value`` is not numeric, has more than one axis, is not finite, or
            (with ``positive``) is not positive; the message names ``name``.
    """
    arr = float_array(name, value, "a number or array")
    if arr.ndim > 1:
        raise InvalidArgument(
            f"`{name}` must be a scalar or a vector with one value per joint, got shape "
            f"{arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise InvalidArgument(f"`{name}` must be finite, got {short_repr(arr)}")
    if positive and not np.all(arr > 0.0):
        raise InvalidArgument(f"`{name}` must be positive, got {short_repr(arr)}")
    arr.flags.writeable = False  # an element is immutable: robots precompute from it
    return arr


def as_deflection(eps: ArrayLike, name: str = "eps") -> FloatArray:
    """Deflections in [m] as a finite float array of any shape (no copy when already one).

    Raises:
        InvalidArgument: ``eps`` is not numeric or not finite; the message names ``name``.
    """
    try:
        arr = np.asarray(eps, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidArgument(f"`{name}` must be a numeric array, got {short_repr(eps)}") from exc
    if not np.isfinite(arr).all():
        raise InvalidArgument(f"`{name}` must be finite, got {short_repr(arr)}")
    return arr


def as_working_range(value: object) -> WorkingRange:
    """A pair ``(lower, upper)`` in [m] as a :class:`WorkingRange` with ``lower < upper``.

    Bounds may be ±∞ and scalars or per-joint vectors.

    Raises:
        InvalidArgument: Not a pair, NaN bounds, mismatched shapes or ``lower >= upper``.
    """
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
            f"`working_range` must satisfy lower < upper, got ({short_repr(lo)}, {short_repr(hi)})"
        )
    return WorkingRange(lo, hi)


def format_value(value: ArrayLike) -> str:
    """A constant for messages and reprs: ``6`` significant digits, arrays abbreviated."""
    arr = np.asarray(value)
    if arr.ndim == 0:
        return f"{float(arr):.6g}"
    return short_repr(arr)


def _check_upto(upto: object, name: str = "upto") -> int:
    if upto not in _ORDERS:
        raise InvalidArgument(f"`{name}` must be 0, 1, 2 or 3, got {upto!r}")
    return int(upto)


# -- the base class ------------------------------------------------------------------------------
class TransmissionElement(ABC):
    """A force–deflection law F(ε) with its derivatives, potential and working range.

    All evaluation methods take deflections ``eps`` in [m] of any shape that broadcasts
    against the element's constants (scalars, or one value per joint on the last axis) and
    return fresh arrays of the broadcast shape. Forces are in [N], the k-th derivative in
    [N/mᵏ], potentials in [J]. The sign convention is Palli's: F is the element force seen by
    the joint torque φ = r_j (F(ε_α) − F(ε_β)) (eq. 39). Elements are immutable: their
    constants are read-only arrays fixed at construction, so a robot may precompute from them.

    Public API: :meth:`force`, :meth:`derivatives` (the one derivative API), :meth:`potential`,
    :attr:`working_range` with :meth:`in_range` / :meth:`range_violation` /
    :meth:`check_range` and :attr:`bound_meaning`, :meth:`force_kernel`,
    :meth:`antagonistic_deflections` and :meth:`stiffness_sum_bounds`. A subclass implements
    ``_compute_derivatives(eps, upto)`` and ``_compute_potential(eps)`` (for checked float
    arrays) and :meth:`parameters`, and overrides the other hooks (``_default_working_range``,
    ``_closed_form_pair``, :meth:`force_kernel`, :meth:`stiffness_sum_bounds`,
    :attr:`deflection_scale`) where the law has something faster or in closed form: fast paths
    are overrides, never type checks by the callers.

    Args:
        working_range: Open interval ``(lower, upper)`` of valid deflections in [m]; ``None``
            for the law's default (see each subclass).
    """

    #: Name of the law in messages and parameter files.
    law: ClassVar[str] = "element"
    #: What leaving the working range through the lower / upper bound means physically, for
    #: messages, e.g. ``("element stiffness F' <= 0", "cable slack, eps >= 0")``.
    bound_meaning: ClassVar[tuple[str, str]] = (
        "below the lower bound",
        "above the upper bound",
    )

    def __init__(self, working_range: tuple[ArrayLike, ArrayLike] | None = None) -> None:
        self._bounds = as_working_range(
            self._default_working_range() if working_range is None else working_range
        )

    # -- subclass hooks -------------------------------------------------------------------
    @abstractmethod
    def _compute_derivatives(self, eps: FloatArray, upto: int) -> FloatArray:
        """[F, F', …, F^(upto)](ε) stacked on a new first axis, for a checked float array."""

    @abstractmethod
    def _compute_potential(self, eps: FloatArray) -> FloatArray:
        """∫₀^ε F for a checked float array."""

    @abstractmethod
    def parameters(self) -> dict[str, FloatArray]:
        """The law's constants by name (as arrays; scalars are 0-d)."""

    def _default_working_range(self) -> tuple[ArrayLike, ArrayLike]:
        return (-_INF, _INF)

    def _closed_form_pair(
        self, force_difference: FloatArray, stiffness_sum: FloatArray
    ) -> PairSolution | None:
        """Closed-form preset (see :meth:`antagonistic_deflections`), or ``None``.

        The returned deflections need not be masked where ``failed``.
        """
        del force_difference, stiffness_sum
        return None

    def force_kernel(self) -> ForceKernel:
        """The law as F(ε) = scale_out·h(scale_in·ε) + linear·ε + offset.

        Returns a :class:`~elastic_pin.transmissions.element.ForceKernel`. The default is h = F
        itself (scales 1, no linear part): correct for every law; the built-in laws override it
        with their elementwise core (``np.expm1``, ``np.sinh``, …) so that a robot's
        right-hand side costs one ufunc call.
        """

        def h(z: FloatArray, out: FloatArray) -> None:
            # The model hands over z = E x of a state it checked: no second check here.
            out[...] = self._compute_derivatives(z, 0)[0]

        return ForceKernel(1.0, h, 1.0, 0.0, 0.0)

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
        lo, hi = self._bounds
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
    def derivatives(self, eps: ArrayLike, upto: int = 3, *, check: bool = True) -> FloatArray:
        """F(ε) and its derivatives up to order ``upto``, stacked along a new first axis.

        Entry ``k`` of the result is dᵏF/dεᵏ in [N/mᵏ] (entry 0 is the force F in [N]), all
        evaluated at ``eps`` in one pass, so callers that need several orders (the stiffness
        F', its motor sensitivity F'', the snap's F''') pay for one evaluation of the law.

        Args:
            eps: Deflections in [m], any shape that broadcasts against the constants.
            upto: Highest derivative order, 0, 1, 2 or 3.
            check: ``False`` skips the conversion and finiteness check of ``eps``: for a
                caller on a hot path that hands over a float64 array computed from a state it
                has checked (a robot's deflections). With anything else the result is
                undefined.

        Returns:
            Array of shape ``(upto + 1, *shape)``, where ``shape`` is the broadcast shape of
            ``eps`` and the constants (``eps.shape`` whenever ``eps`` carries the joint axis
            or the constants are scalars).

        Raises:
            InvalidArgument: ``eps`` is not finite (when checked) or ``upto`` is not 0..3.
        """
        e = as_deflection(eps) if check else eps
        return self._compute_derivatives(e, _check_upto(upto))  # type: ignore[arg-type]

    def force(self, eps: ArrayLike) -> FloatArray:
        """Element force F(ε) in [N] (entry 0 of :meth:`derivatives`)."""
        return self._compute_derivatives(as_deflection(eps), 0)[0]

    def potential(self, eps: ArrayLike) -> FloatArray:
        """Elastic energy P(ε) = ∫₀^ε F(s) ds in [J], so dP/dε = :meth:`force`."""
        return self._compute_potential(as_deflection(eps))

    def force_derivative(self, eps: ArrayLike, order: int = 1) -> FloatArray:
        """The ``order``-th derivative dᵏF/dεᵏ in [N/mᵏ], ``order`` in 0..3 (0 is F).

        Alias of ``derivatives(eps, order)[order]``, kept for one release: use
        :meth:`derivatives`.
        """
        k = _check_upto(order, "order")
        return self.derivatives(eps, k)[k]

    def d1(self, eps: ArrayLike) -> FloatArray:
        """Element stiffness F'(ε) in [N/m].

        Alias of ``derivatives(eps, 1)[1]``, kept for one release: use :meth:`derivatives`.
        """
        return self.derivatives(eps, 1)[1]

    def d2(self, eps: ArrayLike) -> FloatArray:
        """F''(ε) in [N/m²].

        Alias of ``derivatives(eps, 2)[2]``, kept for one release: use :meth:`derivatives`.
        """
        return self.derivatives(eps, 2)[2]

    def d3(self, eps: ArrayLike) -> FloatArray:
        """F'''(ε) in [N/m³].

        Alias of ``derivatives(eps, 3)[3]``, kept for one release: use :meth:`derivatives`.
        """
        return self.derivatives(eps, 3)[3]

    # -- working range ------------------------------------------------------------------------
    @property
    def working_range(self) -> WorkingRange:
        """The open interval ``(lower, upper)`` of valid deflections in [m] (copies)."""
        return WorkingRange(self._bounds.lower.copy(), self._bounds.upper.copy())

    def in_range(self, eps: ArrayLike) -> np.ndarray:
        """Boolean array: ``lower < ε < upper``."""
        e = as_deflection(eps)
        lo, hi = self._bounds
        return np.asarray((e > lo) & (e < hi))

    def range_violation(self, eps: ArrayLike, name: str = "eps") -> str | None:
        """A description of the entries of ``eps`` outside the working range, or ``None``.

        Each entry names its index, value, the range and :attr:`bound_meaning` of the bound
        it crossed.
        """
        e = as_deflection(eps, name)
        lo, hi = self._bounds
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
            where = self.bound_meaning[0] if val <= l_ else self.bound_meaning[1]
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
                ``"newton"`` (the safeguarded Newton solve of
                :func:`~elastic_pin.transmissions.presets.newton_pair`, for any law).
            tol: Newton's target for the scaled residual (it stops earlier when rounding stalls
                it; below 1e-10 counts as converged).
            max_iter: Newton's iteration limit.

        Returns:
            The deflections and, per entry, whether (and why) no solution was found; the
            method does not raise for unreachable requests, the caller decides.
        """
        T = np.atleast_1d(as_deflection(force_difference, "force_difference"))
        C = np.atleast_1d(as_deflection(stiffness_sum, "stiffness_sum"))
        if T.shape != C.shape or T.ndim != 1:
            raise InvalidArgument(
                f"`force_difference` and `stiffness_sum` must be vectors of the same shape, got "
                f"{T.shape} and {C.shape}"
            )
        if not np.all(C > 0.0):
            raise InvalidArgument(f"`stiffness_sum` must be positive, got {short_repr(C)}")
        if method not in ("auto", "newton"):
            raise InvalidArgument(f"`method` must be 'auto' or 'newton', got {method!r}")
        sol = self._closed_form_pair(T, C) if method == "auto" else None
        if sol is None:
            lo, hi = self._bounds
            sol = newton_pair(
                self._compute_derivatives,
                lo,
                hi,
                self.deflection_scale,
                self.nominal_deflection,
                T,
                C,
                tol=tol,
                max_iter=max_iter,
            )
        failed = np.asarray(sol.failed, dtype=bool)
        return PairSolution(
            np.where(failed, np.nan, sol.eps_alpha),
            np.where(failed, np.nan, sol.eps_beta),
            failed,
            list(sol.reason),
        )

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={format_value(v)}" for k, v in self.parameters().items())
        return f"{type(self).__name__}({args})"
