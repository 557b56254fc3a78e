"""Reference signals with exact time derivatives, for feedback linearization (Palli eqs. 30-35).

The tracking law of Palli et al. 2007 needs the desired link positions with derivatives up to
the 4th order and the desired stiffness up to the 2nd (eqs. 30-31, 35); asymptotic tracking
asks for them to be continuous (§IV). Each :class:`Reference` returns its value and its
derivatives at any time, in closed form: :class:`Constant`, :class:`Sinusoid`,
:class:`PolynomialSegments` (rest-to-rest moves through way-points with a polynomial of degree
2c + 1 whose first c derivatives vanish at both ends) and :class:`FilteredSteps` (steps shaped
by the critically damped filter ω^m/(s + ω)^m, the reference filters of Palli §VI, C^{m−1});
references of one size add up with ``+``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from bisect import bisect_right

import numpy as np
from numpy.typing import ArrayLike

from elastic_pin._validation import (
    FloatArray,
    float_array,
    positive_scalar,
    real_number,
    short_repr,
)
from elastic_pin.errors import InvalidArgument

__all__ = [
    "Constant",
    "FilteredSteps",
    "PolynomialSegments",
    "Reference",
    "ReferenceSum",
    "Sinusoid",
    "as_reference",
]


def _array(name: str, value: ArrayLike, ndim: int) -> FloatArray:
    arr = float_array(name, value, "numeric")
    if ndim == 1:
        arr = np.atleast_1d(arr)
    if arr.ndim != ndim:
        raise InvalidArgument(f"`{name}` must have {ndim} dimension(s), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidArgument(f"`{name}` must be finite, got {short_repr(arr)}")
    return arr


def _time(t: object) -> float:
    # The common case, a float from the simulator's clock, without a call.
    return t if type(t) is float else real_number("t", t)


def _check_order(order: object) -> int:
    if isinstance(order, bool) or not isinstance(order, int | np.integer) or order < 0:
        raise InvalidArgument(f"`order` must be a non-negative integer, got {order!r}")
    return int(order)


class Reference(ABC):
    """A vector signal r(t) of fixed size with closed-form time derivatives.

    The one reference protocol of the controllers: feedback linearization takes its position
    and stiffness references as ``Reference`` objects, and a pose path such as
    :class:`~elastic_pin.control.trajectory.QuinticLine` is one too. A subclass sets ``size``
    and ``continuity`` and implements :meth:`evaluate`; :meth:`derivatives` (checked) and
    calling the reference (its value) come from here, and references of one size add up
    with ``+``.

    Attributes:
        size: Number of components n.
        continuity: The highest derivative order that is continuous for all t (``math.inf``
            for analytic signals).
    """

    size: int
    continuity: float

    def derivatives(self, t: float, order: int = 4) -> FloatArray:
        """[r, ṙ, …, r⁽ᵒʳᵈᵉʳ⁾] at time t [s], shape ``(order + 1, size)``.

        At a point where derivative ``continuity + 1`` jumps, the right-hand value is given.

        Raises:
            InvalidArgument: ``order`` is not a non-negative integer.
        """
        return self.evaluate(_time(t), _check_order(order))

    def __call__(self, t: float) -> FloatArray:
        """The value r(t), shape ``(size,)``."""
        return self.evaluate(_time(t), 0)[0]

    @abstractmethod
    def evaluate(self, t: float, order: int) -> FloatArray:
        """:meth:`derivatives` without argument checks: what each reference implements.

        Controllers call it once per sample (Palli eqs. 30-31 need orders 4 and 2), so it
        trusts its arguments: ``t`` a float in [s], ``order`` an ``int`` ≥ 0. It returns a new
        array of shape ``(order + 1, size)`` that the caller may modify.
        """

    def __add__(self, other: object) -> ReferenceSum:
        if not isinstance(other, Reference):
            return NotImplemented
        return ReferenceSum([self, other])

    def __radd__(self, other: object) -> Reference:
        # sum() starts from 0.
        if isinstance(other, int | float) and other == 0:
            return self
        return NotImplemented


class Constant(Reference):
    """r(t) = value, every derivative zero.

    Args:
        value: The constant, shape ``(n,)``.
    """

    continuity = math.inf

    def __init__(self, value: ArrayLike) -> None:
        self.value = _array("value", value, 1)
        self.size = self.value.size

    def evaluate(self, t: float, order: int) -> FloatArray:
        out = np.zeros((order + 1, self.size))
        out[0] = self.value
        return out

    def __repr__(self) -> str:
        return f"Constant({short_repr(self.value)})"


class Sinusoid(Reference):
    """r(t) = offset + amplitude · sin(2π f t + phase), per component.

    Args:
        amplitude: Amplitudes, shape ``(n,)`` (units of the signal).
        frequency: Frequencies f in [Hz], non-negative, scalar or ``(n,)``.
        phase: Phases in [rad], scalar or ``(n,)``.
        offset: Mean values, scalar or ``(n,)``.
    """

    continuity = math.inf

    def __init__(
        self,
        amplitude: ArrayLike,
        frequency: ArrayLike,
        phase: ArrayLike = 0.0,
        offset: ArrayLike = 0.0,
    ) -> None:
        amp = _array("amplitude", amplitude, 1)
        n = amp.size
        parts = {}
        for name, value in (("frequency", frequency), ("phase", phase), ("offset", offset)):
            arr = float_array(name, value, f"a finite number or shape ({n},)")
            if arr.shape not in ((), (n,)) or not np.all(np.isfinite(arr)):
                raise InvalidArgument(
                    f"`{name}` must be a finite number or shape ({n},), got {short_repr(value)}"
                )
            parts[name] = np.broadcast_to(arr, (n,)).copy()
        if np.any(parts["frequency"] < 0.0):
            raise InvalidArgument(f"`frequency` must be non-negative, got {short_repr(frequency)}")
        self.amplitude = amp
        self.frequency = parts["frequency"]
        self.phase = parts["phase"]
        self.offset = parts["offset"]
        self.size = n
        self._omega = 2.0 * np.pi * self.frequency
        self._tables: dict[int, tuple[FloatArray, FloatArray]] = {}

    def evaluate(self, t: float, order: int) -> FloatArray:
        # dᵏ/dtᵏ A sin(ωt + φ) = A ωᵏ sin(ωt + φ + kπ/2), with A ωᵏ and φ + kπ/2 cached.
        table = self._tables.get(order)
        if table is None:
            k = np.arange(order + 1)[:, None]
            table = (self.amplitude * self._omega**k, self.phase + k * (np.pi / 2))
            self._tables[order] = table
        scale, shift = table
        out = scale * np.sin(self._omega * t + shift)
        out[0] += self.offset
        return out

    def __repr__(self) -> str:
        return (
            f"Sinusoid(amplitude={short_repr(self.amplitude)}, "
            f"frequency={short_repr(self.frequency)})"
        )


def _rest_to_rest(c: int) -> np.polynomial.Polynomial:
    """s(τ) of degree 2c + 1 with s(0) = 0, s(1) = 1 and s⁽ᵏ⁾(0) = s⁽ᵏ⁾(1) = 0 for k = 1..c."""
    coef = np.zeros(2 * c + 2)
    for k in range(c + 1):
        coef[c + 1 + k] = (-1) ** k * math.comb(c + k, k) * math.comb(2 * c + 1, c - k)
    return np.polynomial.Polynomial(coef)


class PolynomialSegments(Reference):
    """Rest-to-rest moves through way-points, all components together (coordinated moves).

    Between ``times[i]`` and ``times[i + 1]`` the signal goes from ``values[i]`` to
    ``values[i + 1]`` along ``values[i] + s(τ)(values[i + 1] − values[i])``, τ the normalized
    time, with the polynomial s of degree 2c + 1 whose derivatives 1..c vanish at both ends
    (c = 2 is the quintic of Zollo's paths, c = 4 the degree-9 law that gives the C⁴ position
    references of Palli §IV). Before the first and after the last time the signal rests; equal
    consecutive values hold it.

    Args:
        times: Increasing way-point times in [s], shape ``(m,)``, m ≥ 2.
        values: Way-points, shape ``(m, n)``.
        continuity: c, the number of derivatives that vanish at the ends of each move.
    """

    def __init__(self, times: ArrayLike, values: ArrayLike, continuity: int = 4) -> None:
        t = _array("times", times, 1)
        if t.size < 2 or not np.all(np.diff(t) > 0.0):
            raise InvalidArgument(
                f"`times` must be at least two strictly increasing instants, got {short_repr(t)}"
            )
        vals = float_array("values", values, f"numeric with shape ({t.size}, n)")
        if vals.ndim == 1:
            vals = vals[:, None]
        if vals.ndim != 2 or vals.shape[0] != t.size or not np.all(np.isfinite(vals)):
            raise InvalidArgument(
                f"`values` must be finite with shape ({t.size}, n), one row per time, got "
                f"shape {vals.shape}"
            )
        c = _check_order(continuity)
        if c < 1:
            raise InvalidArgument(f"`continuity` must be at least 1, got {continuity!r}")
        self.times = t
        self.values = vals
        self.continuity = float(c)
        self.size = vals.shape[1]
        self._times = [float(x) for x in t]
        self._durations = np.diff(t)
        self._steps = np.diff(vals, axis=0)
        s = _rest_to_rest(c)
        degree = 2 * c + 1
        # Rows: coefficients of s, s', s'', … (padded), evaluated by one product with τ^p.
        rows = [s]
        for _ in range(degree):
            rows.append(rows[-1].deriv())
        self._coef = np.zeros((degree + 1, degree + 1))
        for k, poly in enumerate(rows):
            self._coef[k, : poly.coef.size] = poly.coef
        self._powers = np.arange(degree + 1)

    def evaluate(self, t: float, order: int) -> FloatArray:
        out = np.zeros((order + 1, self.size))
        i = bisect_right(self._times, t) - 1
        if i < 0:
            out[0] = self.values[0]
            return out
        if i >= len(self._times) - 1:
            out[0] = self.values[-1]
            return out
        T = self._durations[i]
        tau = (t - self._times[i]) / T
        k = min(order, self._coef.shape[0] - 1)
        ds = self._coef[: k + 1] @ tau**self._powers / T ** np.arange(k + 1)
        out[: k + 1] = ds[:, None] * self._steps[i]
        out[0] += self.values[i]
        return out

    def __repr__(self) -> str:
        return (
            f"PolynomialSegments(times={short_repr(self.times)}, n={self.size}, "
            f"continuity={int(self.continuity)})"
        )


class FilteredSteps(Reference):
    """Steps shaped by the filter ω^m/(s + ω)^m: a smooth reference with m − 1 continuous
    derivatives (Palli §VI: "trajectories generated through filters of appropriate order").

    The signal starts at ``initial`` and at each ``times[k]`` its target jumps to
    ``values[k]``; the output is the exact response of the filter (at rest at ``initial``), so
    r(t) = initial + Σ_k Δ_k g(t − t_k) with the step response g(τ) = 1 − e^{−ωτ} Σ_{i<m}
    (ωτ)^i/i! and gᵏ(τ) = ωᵏ e^{−ωτ} p_k(ωτ), p₁(x) = x^{m−1}/(m − 1)!, p_{k+1} = p_k' − p_k.

    Args:
        initial: Value before the first step, shape ``(n,)``.
        times: Step instants in [s], non-decreasing, shape ``(k,)``.
        values: Targets after each step, shape ``(k, n)``.
        bandwidth: ω in [rad/s], positive (the filter's time constant is 1/ω).
        order: m ≥ 1; use m ≥ 5 for a position reference (C⁴) and m ≥ 3 for stiffness (C²).
    """

    def __init__(
        self,
        initial: ArrayLike,
        times: ArrayLike,
        values: ArrayLike,
        bandwidth: float,
        order: int = 5,
    ) -> None:
        start = _array("initial", initial, 1)
        n = start.size
        t = np.atleast_1d(float_array("times", times, "non-decreasing instants"))
        if t.ndim != 1 or not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0.0):
            raise InvalidArgument(
                f"`times` must be non-decreasing instants, got {short_repr(times)}"
            )
        vals = float_array("values", values, f"an array of shape ({t.size}, {n})")
        try:
            vals = vals.reshape(t.size, n)
        except ValueError as exc:
            raise InvalidArgument(
                f"`values` must have shape ({t.size}, {n}), got {short_repr(values)}"
            ) from exc
        if not np.all(np.isfinite(vals)):
            raise InvalidArgument(
                f"`values` must be finite with shape ({t.size}, {n}), got {short_repr(values)}"
            )
        omega = positive_scalar("bandwidth", bandwidth)
        m = _check_order(order)
        if m < 1:
            raise InvalidArgument(f"`order` must be at least 1, got {order!r}")
        self.initial = start
        self.times = t
        self.values = vals
        self.bandwidth = omega
        self.order = m
        self.size = n
        self.continuity = float(m - 1)
        self._times = [float(x) for x in t]
        self._jumps = np.diff(np.vstack((start, vals)), axis=0)
        self._powers = np.arange(m)[:, None]
        self._table = self._coefficients(4)

    def _coefficients(self, order: int) -> FloatArray:
        """Rows: the coefficients of Σ_{i<m} xⁱ/i! (value) and of ωᵏ p_k (derivative k)."""
        m = self.order
        rows = [np.array([1.0 / math.factorial(i) for i in range(m)])]
        p: FloatArray = np.zeros(m)
        p[-1] = 1.0 / math.factorial(m - 1)
        for k in range(1, order + 1):
            rows.append(self.bandwidth**k * p)
            # p_{k+1} = p_k' − p_k on coefficient vectors of degree < m.
            p = np.append(p[1:] * np.arange(1, m), 0.0) - p
        return np.array(rows)

    def evaluate(self, t: float, order: int) -> FloatArray:
        out = np.zeros((order + 1, self.size))
        out[0] = self.initial
        active = bisect_right(self._times, t)
        if active == 0:
            return out
        if order >= self._table.shape[0]:
            self._table = self._coefficients(order)
        x = self.bandwidth * (t - self.times[:active])
        # g = 1 − e^{−x}Σxⁱ/i!, gᵏ = ωᵏ e^{−x} p_k(x): one product with the powers of x.
        g = (self._table[: order + 1] @ x**self._powers) * np.exp(-x)
        g[0] = 1.0 - g[0]
        out += g @ self._jumps[:active]
        return out

    def __repr__(self) -> str:
        return (
            f"FilteredSteps(n={self.size}, steps={len(self._times)}, "
            f"bandwidth={self.bandwidth:g} rad/s, order={self.order})"
        )


class ReferenceSum(Reference):
    """The sum of references of one size; continuous up to the least continuity of its terms.

    Args:
        terms: The references, at least one, all of the same size.
    """

    terms: list[Reference]

    def __init__(self, terms: list[Reference]) -> None:
        flat: list[Reference] = []
        for term in terms:
            if not isinstance(term, Reference):
                raise InvalidArgument(
                    f"`terms` must hold Reference objects, got {type(term).__name__}"
                )
            if isinstance(term, ReferenceSum):
                flat.extend(term.terms)
            else:
                flat.append(term)
        if not flat:
            raise InvalidArgument("`terms` must hold at least one reference")
        sizes = {term.size for term in flat}
        if len(sizes) != 1:
            raise InvalidArgument(
                f"references of different sizes cannot be added: {sorted(sizes)}"
            )
        self.terms = flat
        self.size = flat[0].size
        self.continuity = min(term.continuity for term in flat)

    def evaluate(self, t: float, order: int) -> FloatArray:
        out = self.terms[0].evaluate(t, order)
        for term in self.terms[1:]:
            out += term.evaluate(t, order)
        return out

    def __repr__(self) -> str:
        return " + ".join(repr(term) for term in self.terms)


def as_reference(name: str, value: Reference | ArrayLike, size: int) -> Reference:
    """``value`` as a :class:`Reference` of the given size (arrays become :class:`Constant`).

    Raises:
        InvalidArgument: Wrong size or not numeric.
    """
    ref = value if isinstance(value, Reference) else Constant(_array(name, value, 1))
    if ref.size != size:
        raise InvalidArgument(f"`{name}` must have size {size}, got {ref.size}")
    return ref
