"""The gains of the outer linear law of feedback linearization (Palli et al. 2007, eqs. 30-36).

After the static feedback of eq. 23 the link positions and joint stiffnesses are chains of
integrators, q⁽⁴⁾ = v_q and S̈ = v_S; the outer law closes them with diagonal gains that make
λ⁴ + K₃λ³ + K₂λ² + K₁λ + K₀ and λ² + K₁ˢλ + K₀ˢ Hurwitz (eqs. 32-33). :class:`FeedbackGains`
holds those gains, from poles or from the CARE of each chain with diagonal weights;
:func:`companion_matrix` is the error dynamics they give; :class:`TrackingErrors` the errors
of the linearized coordinates (eq. 35).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import solve_continuous_are

from elastic_pin._validation import FloatArray, complex_array, float_array, short_repr
from elastic_pin.errors import InvalidArgument

__all__ = ["FeedbackGains", "TrackingErrors", "companion_matrix"]


def companion_matrix(coefficients: ArrayLike) -> FloatArray:
    """The error-dynamics matrix of e⁽ʳ⁾ + K_{r−1}e⁽ʳ⁻¹⁾ + … + K₀e = 0 for [e, ė, …, e⁽ʳ⁻¹⁾].

    Args:
        coefficients: [K₀, …, K_{r−1}], shape ``(r,)``.
    """
    k = float_array("coefficients", coefficients)
    r = k.size
    A = np.zeros((r, r))
    A[np.arange(r - 1), np.arange(1, r)] = 1.0
    A[-1] = -k
    return A


def _per_joint_rows(name: str, value: ArrayLike, n: int, width: int) -> FloatArray:
    arr = float_array(name, value, f"a number or an array of shape ({width},) or ({n}, {width})")
    if arr.ndim == 0:
        arr = np.full(width, float(arr))
    if arr.shape == (width,):
        arr = np.broadcast_to(arr, (n, width)).copy()
    if arr.shape != (n, width) or not np.all(np.isfinite(arr)):
        raise InvalidArgument(
            f"`{name}` must be finite with shape ({width},) (all joints) or ({n}, {width}), got "
            f"{short_repr(value)}"
        )
    return arr


@dataclass(frozen=True)
class FeedbackGains:
    """Diagonal gains of the outer linear law (Palli eqs. 30-33, 36).

    Attributes:
        position: [K₀, K₁, K₂, K₃] per joint, shape ``(n, 4)``, units [1/s⁴], …, [1/s].
        stiffness: [K₀ˢ, K₁ˢ] per joint, shape ``(n, 2)``, [1/s²], [1/s].
    """

    position: FloatArray
    stiffness: FloatArray

    def __post_init__(self) -> None:
        pos = float_array("position", self.position, "an (n, 4) array of gains")
        stiff = float_array("stiffness", self.stiffness, "an (n, 2) array of gains")
        if pos.ndim != 2 or pos.shape[1] != 4 or stiff.shape != (pos.shape[0], 2):
            raise InvalidArgument(
                f"`position` must have shape (n, 4) and `stiffness` (n, 2), got {pos.shape} and "
                f"{stiff.shape}"
            )
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(stiff))):
            raise InvalidArgument("gains must be finite")
        pos.flags.writeable = stiff.flags.writeable = False  # a law precomputes from them
        object.__setattr__(self, "position", pos)
        object.__setattr__(self, "stiffness", stiff)
        for label, rows in (("position", pos), ("stiffness", stiff)):
            for i, row in enumerate(rows):
                poles = np.linalg.eigvals(companion_matrix(row))
                if not np.all(poles.real < 0.0):
                    raise InvalidArgument(
                        f"`{label}` gains of joint {i} {short_repr(row)} are not Hurwitz (eqs. "
                        f"32-33): closed-loop poles {short_repr(poles)}"
                    )

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.position.shape[0])

    @property
    def position_poles(self) -> np.ndarray:
        """Roots of λ⁴ + K₃λ³ + K₂λ² + K₁λ + K₀ per joint, shape ``(n, 4)``, complex [1/s]."""
        return np.array([np.sort_complex(np.roots([1.0, *row[::-1]])) for row in self.position])

    @property
    def stiffness_poles(self) -> np.ndarray:
        """Roots of λ² + K₁ˢλ + K₀ˢ per joint, shape ``(n, 2)``, complex [1/s]."""
        return np.array([np.sort_complex(np.roots([1.0, *row[::-1]])) for row in self.stiffness])

    @classmethod
    def from_poles(
        cls, n: int, position_poles: ArrayLike, stiffness_poles: ArrayLike
    ) -> FeedbackGains:
        """Gains whose error equations have the given poles (eigenvalue assignment).

        Args:
            n: Number of joints.
            position_poles: Four poles in [1/s] with negative real part (complex ones in
                conjugate pairs), shape ``(4,)`` for all joints or ``(n, 4)``.
            stiffness_poles: Two poles, shape ``(2,)`` or ``(n, 2)``.
        """
        rows = []
        for name, poles, width in (
            ("position_poles", position_poles, 4),
            ("stiffness_poles", stiffness_poles, 2),
        ):
            p = complex_array(
                name, poles, f"an array of poles of shape ({width},) or ({n}, {width})"
            )
            if p.shape == (width,):
                p = np.broadcast_to(p, (n, width))
            if p.shape != (n, width) or not np.all(np.isfinite(p)):
                raise InvalidArgument(
                    f"`{name}` must have shape ({width},) or ({n}, {width}), got "
                    f"{short_repr(poles)}"
                )
            coef = []
            for row in p:
                c = np.poly(row)
                if np.max(np.abs(c.imag)) > 1e-9 * np.max(np.abs(c)):
                    raise InvalidArgument(
                        f"`{name}` {short_repr(row)}: complex poles must come in conjugate pairs"
                    )
                coef.append(c.real[1:][::-1])  # [K₀, …, K_{r−1}]
            rows.append(np.array(coef))
        return cls(position=rows[0], stiffness=rows[1])

    @classmethod
    def from_care(
        cls,
        n: int,
        position_weights: ArrayLike,
        stiffness_weights: ArrayLike,
        position_input_weight: ArrayLike = 1.0,
        stiffness_input_weight: ArrayLike = 1.0,
    ) -> FeedbackGains:
        """LQR gains of each integrator chain from the CARE with diagonal weights (Palli §IV).

        For the chain ż = A z + B v of eqs. 24-28 restricted to one joint (z = [e, ė, ë, e⁽³⁾]
        or [e_S, ė_S]), K = R⁻¹BᵀP with AᵀP + PA − PBR⁻¹BᵀP + W = 0, W = diag(weights).

        Args:
            n: Number of joints.
            position_weights: Diagonal of W for [e, ė, ë, e⁽³⁾], non-negative with a positive
                first entry, shape ``(4,)`` or ``(n, 4)``.
            stiffness_weights: Diagonal of W for [e_S, ė_S], shape ``(2,)`` or ``(n, 2)``.
            position_input_weight: R of the position chains, positive, scalar or ``(n,)``.
            stiffness_input_weight: R of the stiffness chains, positive, scalar or ``(n,)``.
        """
        rows = []
        for name, weights, rname, r, width in (
            (
                "position_weights",
                position_weights,
                "position_input_weight",
                position_input_weight,
                4,
            ),
            (
                "stiffness_weights",
                stiffness_weights,
                "stiffness_input_weight",
                stiffness_input_weight,
                2,
            ),
        ):
            W = _per_joint_rows(name, weights, n, width)
            if np.any(W < 0.0) or np.any(W[:, 0] <= 0.0):
                raise InvalidArgument(
                    f"`{name}` must be non-negative with a positive first entry (the error "
                    f"itself), got {short_repr(weights)}"
                )
            R = np.broadcast_to(float_array(rname, r, "a positive number or array"), (n,))
            if not np.all(np.isfinite(R)) or np.any(R <= 0.0):
                raise InvalidArgument(f"`{rname}` must be positive, got {short_repr(r)}")
            A = companion_matrix(np.zeros(width))
            B = np.zeros((width, 1))
            B[-1, 0] = 1.0
            gains = []
            for w, ri in zip(W, R, strict=True):
                P = solve_continuous_are(A, B, np.diag(w), np.array([[ri]]))
                gains.append((B.T @ P / ri)[0])
            rows.append(np.array(gains))
        return cls(position=rows[0], stiffness=rows[1])


class TrackingErrors(NamedTuple):
    """Errors of the linearized coordinates (Palli eq. 35: z_d − Φ(x)).

    Attributes:
        position: [e, ė, ë, e⁽³⁾] with e = q_d − q, shape ``(4, n)`` in [rad], [rad/s], ….
        stiffness: [e_S, ė_S] with e_S = S_d − S, shape ``(2, n)`` in [N·m/rad], [N·m/(rad·s)].
    """

    position: FloatArray
    stiffness: FloatArray
