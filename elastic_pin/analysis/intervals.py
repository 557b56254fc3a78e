"""Interval arithmetic in floating point, vectorized over many boxes, for the certified analyses.

An :class:`Interval` is a pair of arrays ``(lo, hi)`` of the same shape that encloses a real
quantity for each entry (one entry per box and component). Every operation rounds outward: the
float result of an elementary operation is within half an ulp of the exact one (IEEE 754
round-to-nearest), so one ``np.nextafter`` towards −∞ on ``lo`` and towards +∞ on ``hi`` after
each operation keeps the exact result inside. ``sin`` and ``cos`` are bounded from the values at
the ends of the argument interval and the extrema ±1 at the points kπ/2 inside it (found with a
slack, so that an extremum near an end is included rather than missed), then widened by
4·10⁻¹⁶ (a few ulps of any value in [−1, 1]; libm's sin/cos are accurate to < 1 ulp for the
moderate arguments here). Matrix products use the midpoint-radius form with an explicit
bound of the floating-point error of the midpoint product, γ·abs(A)·abs(B) with
γ = 2(k + 3)u (u = 2⁻⁵³, k the inner dimension), which exceeds Higham's γ_k. The model's
constants (masses, levers, placements, axes) are taken as the exact values of the model they
are stored in. The arithmetic is the library's own rather than python-flint's ball arithmetic
or codac: it adds no dependency, and it runs on numpy arrays holding thousands of boxes at
once, while arb balls are scalar Python objects (one interpreter call per operation and box),
far too slow for a branch and bound over boxes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray

__all__ = ["Interval", "cross", "dot", "matmul", "matvec", "reciprocal", "stack"]

_U = 2.0**-53  # unit roundoff of binary64
_TRIG_WIDEN = 4e-16  # a few ulps of any value in [-1, 1]
_SLACK = 1e-9  # slack in locating the extrema of sin/cos [rad]


def _down(x: FloatArray) -> FloatArray:
    return np.nextafter(x, -np.inf)


def _up(x: FloatArray) -> FloatArray:
    return np.nextafter(x, np.inf)


@dataclass(frozen=True)
class Interval:
    """An array of closed intervals [lo, hi], entrywise, with outward-rounded operations.

    Attributes:
        lo: Lower ends, any shape.
        hi: Upper ends, the same shape, ``hi >= lo``.
    """

    lo: FloatArray
    hi: FloatArray

    # numpy defers ``array * Interval`` to the Interval's reflected operators.
    __array_ufunc__ = None

    @staticmethod
    def point(x: ArrayLike) -> Interval:
        """The degenerate interval [x, x] (exact: x is a float)."""
        a = np.asarray(x, dtype=float)
        return Interval(a, a)

    @staticmethod
    def hull(lo: ArrayLike, hi: ArrayLike) -> Interval:
        """The interval [lo, hi] from two arrays."""
        return Interval(np.asarray(lo, dtype=float), np.asarray(hi, dtype=float))

    @property
    def shape(self) -> tuple[int, ...]:
        """Shape of the arrays."""
        return tuple(np.shape(self.lo))

    @property
    def mid(self) -> FloatArray:
        """Midpoints (floats inside each interval)."""
        return np.asarray(0.5 * self.lo + 0.5 * self.hi, dtype=float)

    @property
    def rad(self) -> FloatArray:
        """Radii about :attr:`mid`, rounded up: [mid − rad, mid + rad] ⊇ [lo, hi]."""
        m = self.mid
        return np.asarray(_up(np.maximum(_up(self.hi - m), _up(m - self.lo))), dtype=float)

    @property
    def width(self) -> FloatArray:
        """hi − lo (rounded to nearest, a measure, not an enclosure)."""
        return np.asarray(self.hi - self.lo, dtype=float)

    def __getitem__(self, index: object) -> Interval:
        return Interval(self.lo[index], self.hi[index])  # type: ignore[call-overload]

    def contains(self, x: ArrayLike) -> np.ndarray:
        """Entrywise lo ≤ x ≤ hi."""
        a = np.asarray(x, dtype=float)
        return np.asarray((self.lo <= a) & (a <= self.hi))

    def contains_zero(self) -> np.ndarray:
        """Entrywise 0 ∈ [lo, hi]."""
        return np.asarray((self.lo <= 0.0) & (self.hi >= 0.0))

    def __neg__(self) -> Interval:
        return Interval(-self.hi, -self.lo)

    def __add__(self, other: Interval | ArrayLike) -> Interval:
        o = _as_interval(other)
        return Interval(_down(self.lo + o.lo), _up(self.hi + o.hi))

    __radd__ = __add__

    def __sub__(self, other: Interval | ArrayLike) -> Interval:
        o = _as_interval(other)
        return Interval(_down(self.lo - o.hi), _up(self.hi - o.lo))

    def __rsub__(self, other: Interval | ArrayLike) -> Interval:
        return _as_interval(other) - self

    def __mul__(self, other: Interval | ArrayLike) -> Interval:
        o = _as_interval(other)
        p = (self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi)
        lo = np.minimum(np.minimum(p[0], p[1]), np.minimum(p[2], p[3]))
        hi = np.maximum(np.maximum(p[0], p[1]), np.maximum(p[2], p[3]))
        return Interval(_down(lo), _up(hi))

    __rmul__ = __mul__

    def sin(self) -> Interval:
        """Enclosure of sin over each interval."""
        return _trig(self, np.sin, 0.5 * np.pi)

    def cos(self) -> Interval:
        """Enclosure of cos over each interval."""
        return _trig(self, np.cos, 0.0)

    def intersects(self, other: Interval) -> np.ndarray:
        """Entrywise whether the two closed intervals meet."""
        return np.asarray((self.lo <= other.hi) & (other.lo <= self.hi))

    def interior_of(self, other: Interval) -> np.ndarray:
        """Entrywise other.lo < lo and hi < other.hi (strictly inside)."""
        return np.asarray((other.lo < self.lo) & (self.hi < other.hi))


def _as_interval(x: Interval | ArrayLike) -> Interval:
    return x if isinstance(x, Interval) else Interval.point(x)


def _trig(x: Interval, f: np.ufunc, peak: float) -> Interval:
    """Range of f ∈ {sin, cos} with maxima at peak + 2kπ and minima at peak + π + 2kπ."""
    a, b = x.lo, x.hi
    fa, fb = f(a), f(b)
    lo = np.minimum(fa, fb)
    hi = np.maximum(fa, fb)
    two_pi = 2.0 * np.pi
    # The largest k with peak + 2kπ ≤ b (+ slack): an extremum counts when it is ≥ a − slack.
    k_max = np.floor((b - peak) / two_pi + _SLACK)
    has_max = peak + two_pi * k_max >= a - _SLACK
    k_min = np.floor((b - peak - np.pi) / two_pi + _SLACK)
    has_min = peak + np.pi + two_pi * k_min >= a - _SLACK
    full = (b - a) >= two_pi
    hi = np.where(has_max | full, 1.0, _up(hi + _TRIG_WIDEN))
    lo = np.where(has_min | full, -1.0, _down(lo - _TRIG_WIDEN))
    return Interval(np.maximum(lo, -1.0), np.minimum(hi, 1.0))


def matvec(A: Interval, v: Interval) -> Interval:
    """Enclosure of A v for interval matrices ``(..., m, k)`` and vectors ``(..., k)``.

    Midpoint-radius: A v ⊆ A_m v_m ± r with
    r = abs(A_m) v_r + A_r (abs(v_m) + v_r) + γ abs(A_m) abs(v_m) + η,
    γ = 2(k + 3)u bounding the rounding of every product and sum (each radius term itself
    computed in floating point and inflated by (1 + γ)) and η the underflow allowance.
    """
    Am, Ar = A.mid, A.rad
    vm, vr = v.mid, v.rad
    k = Am.shape[-1]
    gamma = 2.0 * (k + 3) * _U
    center = np.einsum("...ij,...j->...i", Am, vm)
    absAm = np.abs(Am)
    radius = (
        np.einsum("...ij,...j->...i", absAm, vr)
        + np.einsum("...ij,...j->...i", Ar, np.abs(vm) + vr)
        + gamma * np.einsum("...ij,...j->...i", absAm, np.abs(vm))
    )
    radius = radius * (1.0 + gamma) + 1e-300
    return Interval(_down(center - radius), _up(center + radius))


def matmul(A: Interval, B: Interval) -> Interval:
    """Enclosure of A B for interval matrices ``(..., m, k)`` and ``(..., k, p)`` (as
    :func:`matvec`, column by column)."""
    Am, Ar = A.mid, A.rad
    Bm, Br = B.mid, B.rad
    k = Am.shape[-1]
    gamma = 2.0 * (k + 3) * _U
    absAm = np.abs(Am)
    center = Am @ Bm
    radius = absAm @ Br + Ar @ (np.abs(Bm) + Br) + gamma * (absAm @ np.abs(Bm))
    radius = radius * (1.0 + gamma) + 1e-300
    return Interval(_down(center - radius), _up(center + radius))


def reciprocal(x: Interval) -> Interval:
    """Enclosure of 1/x entrywise (outward rounded); (−∞, ∞) where the interval holds 0.

    ``reciprocal(Interval.point(k))`` encloses the exact 1/k of a float k (the float 1/k alone
    is the rounded value, not an enclosure).
    """
    lo, hi = x.lo, x.hi
    with np.errstate(all="ignore"):
        r_lo, r_hi = _down(1.0 / hi), _up(1.0 / lo)
    zero = (lo <= 0.0) & (hi >= 0.0)
    return Interval(np.where(zero, -np.inf, r_lo), np.where(zero, np.inf, r_hi))


def dot(u: Interval, v: Interval) -> Interval:
    """Enclosure of Σ_i u_i v_i over the last axis (outward-rounded products and sums)."""
    total = u[..., 0] * v[..., 0]
    for i in range(1, u.shape[-1]):
        total = total + u[..., i] * v[..., i]
    return total


def cross(u: Interval, v: Interval) -> Interval:
    """Enclosure of the cross product u × v of interval 3-vectors (last axis)."""
    return stack(
        [
            u[..., 1] * v[..., 2] - u[..., 2] * v[..., 1],
            u[..., 2] * v[..., 0] - u[..., 0] * v[..., 2],
            u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0],
        ]
    )


def stack(parts: list[Interval], axis: int = -1) -> Interval:
    """The intervals stacked along a new ``axis``."""
    return Interval(
        np.stack([p.lo for p in parts], axis=axis), np.stack([p.hi for p in parts], axis=axis)
    )
