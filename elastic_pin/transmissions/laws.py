"""The built-in force–deflection laws of Palli et al. 2007, §V, and the qbmove-like sinh law.

Linear F = kε (constant stiffness: eq. 45 shows an antagonistic pair of them cannot tune it),
quadratic F = k₂ε² + k₁ε + k₀ (eq. 40, with the joint stiffness of eq. 44 and the preset of
eqs. 43-44), exponential F = k(e^{bε} − 1) (eq. 47, preset eqs. 50-51) and sinh F = k·sinh(aε).
Each law gives its derivatives and potential in closed form, its force kernel
(:class:`~elastic_pin.transmissions.element.ForceKernel`) for the robots' fused right-hand side,
its default working range (the cable-driven quadratic and exponential elements keep ε < 0, §V,
"to avoid cable slack") and, where it exists, the closed-form antagonistic preset and the
reachable stiffness sums. Constants may be arrays with
one value per joint (broadcast over the last axis of ε).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, short_repr
from ..errors import InvalidArgument
from .element import (
    ForceKernel,
    TransmissionElement,
    WorkingRange,
    as_constant,
    as_deflection,
    format_value,
)
from .presets import PairSolution, flag_outside_range

__all__ = ["BUILTIN_LAWS", "ExponentialSpring", "LinearSpring", "QuadraticSpring", "SinhSpring"]

_INF = math.inf


def _stacked(upto: int, *factors: ArrayLike) -> FloatArray:
    """A zero array of shape ``(upto + 1, *broadcast shape of the factors)``."""
    return np.zeros((upto + 1, *np.broadcast_shapes(*(np.shape(f) for f in factors))))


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
        self._k = as_constant("k", k, positive=True)
        super().__init__(working_range)

    @property
    def k(self) -> FloatArray:
        """Stiffness in [N/m] (read-only)."""
        return self._k

    def parameters(self) -> dict[str, FloatArray]:
        return {"k": self.k}

    def _compute_derivatives(self, eps: FloatArray, upto: int) -> FloatArray:
        out = _stacked(upto, eps, self.k)
        out[0] = self.k * eps
        if upto >= 1:
            out[1] = self.k
        return out

    def _compute_potential(self, eps: FloatArray) -> FloatArray:
        return 0.5 * self.k * eps * eps

    def force_kernel(self) -> ForceKernel:
        return ForceKernel(1.0, None, 0.0, self.k, 0.0)

    @property
    def deflection_scale(self) -> FloatArray:
        return np.array(1e-2)

    def stiffness_sum_bounds(self, force_difference: ArrayLike) -> WorkingRange:
        T = as_deflection(force_difference, "force_difference")
        both = np.broadcast_to(2.0 * self.k, np.broadcast_shapes(T.shape, self.k.shape)).copy()
        return WorkingRange(both, both.copy())

    def _closed_form_pair(
        self, force_difference: FloatArray, stiffness_sum: FloatArray
    ) -> PairSolution:
        # F' ≡ k: the stiffness sum is fixed at 2k and only ε_α − ε_β = T/k is determined;
        # the pair is split symmetrically about the middle of the working range (zero
        # pretension for the default unbounded range).
        T, C = force_difference, stiffness_sum
        k = np.broadcast_to(self.k, T.shape)
        d = T / k
        lo, hi = (np.broadcast_to(v, T.shape) for v in self._bounds)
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
        return flag_outside_range(PairSolution(ea, eb, wrong, reason), *self._bounds)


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
    bound_meaning = ("element stiffness F' <= 0", "cable slack, eps >= 0")

    def __init__(
        self,
        k2: ArrayLike,
        k1: ArrayLike,
        k0: ArrayLike = 0.0,
        working_range: tuple[ArrayLike, ArrayLike] | None = None,
    ) -> None:
        self._k2 = as_constant("k2", k2)
        if not np.all(self.k2 != 0.0):
            raise InvalidArgument(
                f"`k2` must be non-zero (k2 = 0 is a LinearSpring, whose stiffness an "
                f"antagonistic pair cannot adjust), got {short_repr(self.k2)}"
            )
        self._k1 = as_constant("k1", k1)
        self._k0 = as_constant("k0", k0)
        try:
            super().__init__(working_range)
        except InvalidArgument as exc:
            if working_range is not None:
                raise
            raise InvalidArgument(
                f"QuadraticSpring(k2={format_value(self.k2)}, k1={format_value(self.k1)}): the "
                "default working range (eps < 0 with positive element stiffness 2 k2 eps + k1) "
                "is empty; k1 must be positive when k2 > 0, or give `working_range`"
            ) from exc

    def _default_working_range(self) -> tuple[ArrayLike, ArrayLike]:
        knee = -self.k1 / (2.0 * self.k2)  # where F' = 0
        lower = np.where(self.k2 > 0, knee, -_INF)
        upper = np.where(self.k2 > 0, 0.0, np.minimum(0.0, knee))
        return lower, upper

    @property
    def k2(self) -> FloatArray:
        """Quadratic coefficient in [N/m²] (read-only)."""
        return self._k2

    @property
    def k1(self) -> FloatArray:
        """Stiffness at zero deflection in [N/m] (read-only)."""
        return self._k1

    @property
    def k0(self) -> FloatArray:
        """Force at zero deflection in [N] (read-only)."""
        return self._k0

    def parameters(self) -> dict[str, FloatArray]:
        return {"k2": self.k2, "k1": self.k1, "k0": self.k0}

    def _compute_derivatives(self, eps: FloatArray, upto: int) -> FloatArray:
        out = _stacked(upto, eps, self.k2, self.k1, self.k0)
        out[0] = (self.k2 * eps + self.k1) * eps + self.k0
        if upto >= 1:
            out[1] = 2.0 * self.k2 * eps + self.k1
        if upto >= 2:
            out[2] = 2.0 * self.k2
        return out

    def _compute_potential(self, eps: FloatArray) -> FloatArray:
        return ((self.k2 / 3.0 * eps + 0.5 * self.k1) * eps + self.k0) * eps

    def force_kernel(self) -> ForceKernel:
        return ForceKernel(1.0, np.square, self.k2, self.k1, self.k0)

    @property
    def deflection_scale(self) -> FloatArray:
        return np.asarray(np.abs(self.k1 / (2.0 * self.k2)) + 1e-3)

    def _closed_form_pair(
        self, force_difference: FloatArray, stiffness_sum: FloatArray
    ) -> PairSolution:
        # F(a) − F(b) = (a − b)(k₂(a + b) + k₁) and F'(a) + F'(b) = 2(k₂(a + b) + k₁): the
        # stiffness fixes the sum a + b, then the torque fixes the difference (eqs. 43-44).
        T, C = force_difference, stiffness_sum
        s = (0.5 * C - self.k1) / self.k2
        d = 2.0 * T / C
        ea, eb = np.broadcast_arrays(0.5 * (s + d), 0.5 * (s - d))
        solution = PairSolution(
            np.array(ea), np.array(eb), np.zeros(T.size, dtype=bool), [""] * T.size
        )
        return flag_outside_range(solution, *self._bounds)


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
    bound_meaning = ("below the lower bound", "cable slack, eps >= 0")

    def __init__(
        self, k: ArrayLike, b: ArrayLike, working_range: tuple[ArrayLike, ArrayLike] | None = None
    ) -> None:
        self._k = as_constant("k", k, positive=True)
        self._b = as_constant("b", b, positive=True)
        super().__init__(working_range)
        # k bᵏ for k = 0..3 on a leading axis: F^(k) = k bᵏ e^{bε} for k ≥ 1 (eq. 47), so all
        # orders come from one exponential and one product (entry 0 is then replaced by F).
        self._rate_powers = np.stack([self._k * self._b**order for order in range(4)])
        # The powers laid out for ε of each (upto, number of axes): the element is immutable.
        self._power_layouts: dict[tuple[int, int], FloatArray] = {}

    def _default_working_range(self) -> tuple[ArrayLike, ArrayLike]:
        return (-_INF, 0.0)

    @property
    def k(self) -> FloatArray:
        """Force scale in [N] (read-only)."""
        return self._k

    @property
    def b(self) -> FloatArray:
        """Exponential rate in [1/m] (read-only)."""
        return self._b

    def parameters(self) -> dict[str, FloatArray]:
        return {"k": self.k, "b": self.b}

    def _compute_derivatives(self, eps: FloatArray, upto: int) -> FloatArray:
        x = self._b * eps
        powers = self._power_layouts.get((upto, x.ndim))
        if powers is None:
            powers = self._rate_powers[: upto + 1]
            lead = x.ndim - powers.ndim + 1  # axes of ε beyond the constants' own
            if lead > 0:
                powers = powers.reshape(upto + 1, *(1,) * lead, *powers.shape[1:])
            self._power_layouts[upto, x.ndim] = powers
        out = powers * np.exp(x)
        # F itself as k·expm1(bε), exact near ε = 0 where k e^{bε} − k cancels.
        np.multiply(self._k, np.expm1(x), out=out[0, ...])
        return out

    def _compute_potential(self, eps: FloatArray) -> FloatArray:
        x = self.b * eps
        return self.k / self.b * (np.expm1(x) - x)

    def force_kernel(self) -> ForceKernel:
        return ForceKernel(self.b, np.expm1, self.k, 0.0, 0.0)

    @property
    def deflection_scale(self) -> FloatArray:
        return np.asarray(1.0 / self.b)

    def stiffness_sum_bounds(self, force_difference: ArrayLike) -> WorkingRange:
        # With u = e^{bε_α}, v = e^{bε_β} in (e^{b·lower}, e^{b·upper}): T = k(u − v) and
        # C = kb(u + v), so C ∈ (b(2k e^{b·lower} + |T|), b(2k e^{b·upper} − |T|)).
        T = np.abs(as_deflection(force_difference, "force_difference"))
        lo, hi = self._bounds
        k, b = self.k, self.b
        with np.errstate(over="ignore"):
            lower = b * (2.0 * k * np.exp(b * lo) + T)
            upper = b * (2.0 * k * np.exp(b * hi) - T)
        return WorkingRange(np.asarray(lower), np.asarray(upper))

    def _closed_form_pair(
        self, force_difference: FloatArray, stiffness_sum: FloatArray
    ) -> PairSolution:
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
        return flag_outside_range(PairSolution(ea, eb, no_root, reason), *self._bounds)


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
        self._k = as_constant("k", k, positive=True)
        self._a = as_constant("a", a, positive=True)
        super().__init__(working_range)

    @property
    def k(self) -> FloatArray:
        """Force scale in [N] (read-only)."""
        return self._k

    @property
    def a(self) -> FloatArray:
        """Rate in [1/m] (read-only)."""
        return self._a

    def parameters(self) -> dict[str, FloatArray]:
        return {"k": self.k, "a": self.a}

    def _compute_derivatives(self, eps: FloatArray, upto: int) -> FloatArray:
        # F^(k) = k aᵏ sinh(aε) for even k and k aᵏ cosh(aε) for odd k.
        x = self.a * eps
        sinh = np.sinh(x)
        cosh = np.cosh(x) if upto else sinh
        out = _stacked(upto, x, self.k)
        for order in range(upto + 1):
            np.multiply(
                self.k * self.a**order, sinh if order % 2 == 0 else cosh, out=out[order, ...]
            )
        return out

    def _compute_potential(self, eps: FloatArray) -> FloatArray:
        # k(cosh(aε) − 1)/a written without cancellation near ε = 0.
        s = np.sinh(0.5 * self.a * eps)
        return 2.0 * self.k / self.a * s * s

    def force_kernel(self) -> ForceKernel:
        return ForceKernel(self.a, np.sinh, self.k, 0.0, 0.0)

    @property
    def deflection_scale(self) -> FloatArray:
        return np.asarray(1.0 / self.a)

    def stiffness_sum_bounds(self, force_difference: ArrayLike) -> WorkingRange | None:
        # C² − a²T² = 4k²a²cosh²(a·mean) ≥ 4k²a² (see _closed_form_pair), on the full line.
        lo, hi = self._bounds
        if np.any(np.isfinite(lo)) or np.any(np.isfinite(hi)):
            return None
        T = as_deflection(force_difference, "force_difference")
        lower = self.a * np.sqrt(4.0 * self.k**2 + T**2)
        return WorkingRange(np.asarray(lower), np.full(np.shape(lower), _INF))

    def _closed_form_pair(
        self, force_difference: FloatArray, stiffness_sum: FloatArray
    ) -> PairSolution:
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
        solution = PairSolution(mu + delta, mu - delta, no_root, reason)
        return flag_outside_range(solution, *self._bounds)


#: Every built-in law, in order. Elements of one of them stack into one vectorized element (see
#: :func:`~elastic_pin.transmissions.jointwise.combine_elements`) and parameter files name
#: them by their ``law`` (see :func:`~elastic_pin.transmissions.spec.element_from_spec`).
BUILTIN_LAWS: tuple[type[TransmissionElement], ...] = (
    LinearSpring,
    QuadraticSpring,
    ExponentialSpring,
    SinhSpring,
)
