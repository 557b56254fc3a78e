"""Static feedback linearization with simultaneous position and stiffness tracking (Palli §III-IV).

For an antagonistic robot, the input u = Q⁻¹(x)(v − [L_f⁴h_q(x); L_f²h_S(x)]) (eq. 23) turns
the link positions and joint stiffnesses into decoupled chains of integrators, q⁽⁴⁾ = v_q and
S̈ = v_S (eqs. 24-29). The outer law (eqs. 30-31, equivalently 34-36) is
v_q = q_d⁽⁴⁾ + K₃(q_d⁽³⁾ − L_f³h) + K₂(q̈_d − L_f²h) + K₁(q̇_d − L_f h) + K₀(q_d − q) and
v_S = S̈_d + K₁ˢ(Ṡ_d − L_f h_S) + K₀ˢ(S_d − S), with diagonal gains that make
λ⁴ + K₃λ³ + K₂λ² + K₁λ + K₀ and λ² + K₁ˢλ + K₀ˢ Hurwitz (eqs. 32-33), so that the errors
e = q_d − q and e_S = S_d − S obey those linear equations exactly. Gains come from poles or
from the CARE of the integrator chains with diagonal weights (:class:`FeedbackGains`). The
Lie derivatives are those of :mod:`elastic_pin.higher_order`, evaluated at the measured (or
estimated) state; Q is inverted joint by joint in closed form, and a singular Q raises
:class:`~elastic_pin.errors.SingularDecoupling` instead of returning a huge torque. The law
linearizes the smooth, friction-free model: viscous damping is in it, dry friction
(``joint_friction``, ``motor_friction``) only in the simulator, where it is a disturbance; so
are the simulator's joint stops (:mod:`elastic_pin.simulation.stops`): while a stop acts the
errors leave the designed dynamics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import solve_continuous_are

from elastic_pin._validation import FloatArray, complex_array, float_array, short_repr
from elastic_pin.errors import InvalidArgument
from elastic_pin.models.antagonistic import AntagonisticRobot
from elastic_pin.models.base import Measurement
from elastic_pin.models.output_dynamics import AntagonisticOutputDynamics, LieDerivatives

from .batch import batched_call
from .references import Reference, as_reference

_F64 = np.dtype(np.float64)

__all__ = ["FeedbackGains", "FeedbackLinearization", "TrackingErrors", "companion_matrix"]

#: Derivatives the references must be continuous up to (Palli §IV, after eq. 33).
POSITION_CONTINUITY = 4
STIFFNESS_CONTINUITY = 2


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


class FeedbackLinearization:
    """Palli's decoupled position-stiffness tracking law u = Q⁻¹(x)(v − L_f h) (eqs. 23, 30-31).

    Called as ``controller(t, measurement)`` by ``ep.simulate``; the measurement must carry
    link and motor positions and velocities (exact: ``sensors=("theta", "dtheta", "q", "dq")``,
    or estimated: ``sensors=control.FilteredSensors(...)``). :meth:`control` takes a state
    (exact or estimated) directly.

    Args:
        robot: The antagonistic robot.
        position_reference: q_d(t) as a :class:`~elastic_pin.control.references.Reference`
            continuous to the 4th derivative, or a constant ``(n,)`` in [rad].
        stiffness_reference: S_d(t), continuous to the 2nd derivative, or a constant ``(n,)``
            in [N·m/rad].
        gains: :class:`FeedbackGains`; default: poles at −10 rad/s (position, fourfold) and
            −20 rad/s (stiffness, twofold).
        singularity_tol: Relative threshold of the per-joint determinant of Q (see
            :class:`~elastic_pin.higher_order.DecouplingDeterminants`).

    Raises:
        InvalidArgument: Wrong sizes, or a reference not smooth enough (eqs. 30-31 use
            q_d⁽⁴⁾ and S̈_d; shape steps with ``FilteredSteps(order ≥ 5)``, resp. ≥ 3).
    """

    def __init__(
        self,
        robot: AntagonisticRobot,
        position_reference: Reference | ArrayLike,
        stiffness_reference: Reference | ArrayLike,
        gains: FeedbackGains | None = None,
        *,
        singularity_tol: float = 1e-9,
    ) -> None:
        if not isinstance(robot, AntagonisticRobot):
            raise InvalidArgument(
                f"`robot` must be an AntagonisticRobot, got {type(robot).__name__}"
            )
        n = robot.n
        self.robot = robot
        self._position_reference = as_reference("position_reference", position_reference, n)
        self._stiffness_reference = as_reference("stiffness_reference", stiffness_reference, n)
        for name, ref, need in (
            ("position_reference", self._position_reference, POSITION_CONTINUITY),
            ("stiffness_reference", self._stiffness_reference, STIFFNESS_CONTINUITY),
        ):
            if ref.continuity < need:
                raise InvalidArgument(
                    f"`{name}` {ref!r} is continuous only up to derivative {ref.continuity:g}; "
                    f"the law needs {need} (Palli §IV)"
                )
        if gains is None:
            gains = FeedbackGains.from_poles(n, [-10.0] * 4, [-20.0] * 2)
        if not isinstance(gains, FeedbackGains) or gains.n != n:
            raise InvalidArgument(f"`gains` must be FeedbackGains for {n} joints, got {gains!r}")
        self._gains = gains
        self.outputs = AntagonisticOutputDynamics(robot, singularity_tol=singularity_tol)
        self._Kq = np.ascontiguousarray(gains.position.T)  # (4, n)
        self._Ks = np.ascontiguousarray(gains.stiffness.T)  # (2, n)
        self._Z = np.zeros((4, n))
        self._Zs = np.zeros((2, n))
        self._tol2 = self.outputs.singularity_tol**2
        self._n = n
        self._batches: dict[int, Any] = {}  # ControllerBatch([self] * B) by B

    # Fixed at construction: the law and every ControllerBatch built from it precompute from
    # them (a law with other gains or references is a new law).
    @property
    def gains(self) -> FeedbackGains:
        """The :class:`FeedbackGains` of the outer law (read-only arrays)."""
        return self._gains

    @property
    def position_reference(self) -> Reference:
        """q_d(t), the link position reference."""
        return self._position_reference

    @property
    def stiffness_reference(self) -> Reference:
        """S_d(t), the joint stiffness reference."""
        return self._stiffness_reference

    # -- the law -------------------------------------------------------------------------------
    def state_from_measurement(self, m: Measurement) -> FloatArray:
        """x = [q, q̇, α, α̇, β, β̇] from a measurement with all four signals.

        Raises:
            InvalidArgument: A signal is missing.
        """
        if m.q is None or m.dq is None or m.dtheta is None:
            missing = [k for k in ("q", "dq", "dtheta") if getattr(m, k) is None]
            raise InvalidArgument(
                f"feedback linearization needs link and motor positions and velocities; the "
                f"measurement lacks {missing}: simulate with sensors=('theta', 'dtheta', 'q', "
                "'dq') or a control.FilteredSensors"
            )
        n = self._n
        th, dth = m.theta, m.dtheta
        return np.concatenate((m.q, m.dq, th[:n], dth[:n], th[n:], dth[n:]))

    def reset(self) -> None:
        """Nothing to forget: the law is static, u(t) depends on the measurement at t alone."""

    def __call__(self, t: float, m: Measurement) -> FloatArray:
        """Motor torques u = [τ_α, τ_β] in [N·m], shape ``(2n,)``; ``(B, 2n)`` when batched.

        A measurement whose arrays have a leading batch axis (``theta`` of shape ``(B, 2n)``)
        is served by ``ControllerBatch([self] * B)``: every row with this law's gains and
        references.
        """
        if getattr(m.theta, "ndim", 1) == 2:
            return batched_call(self, t, m, self._batches)
        return self.control(t, self.state_from_measurement(m))

    def control(self, t: float, x: ArrayLike) -> FloatArray:
        """Motor torques at time t [s] from a state x (exact or estimated), shape ``(2n,)``.

        Raises:
            SingularDecoupling: Q(x) is singular (state, joint and reason in the message).
        """
        xv = x if type(x) is np.ndarray and x.dtype == _F64 and x.shape == (6 * self._n,) else None
        if xv is None or not math.isfinite(xv.sum()):
            xv = self.robot.check_state(x)
        out = self.outputs
        ev = out.evaluate(xv, check=False)  # xv was checked above
        rq = self._position_reference.evaluate(t, 4)
        rs = self._stiffness_reference.evaluate(t, 2)
        Z = self._Z
        Z[0], Z[1], Z[2], Z[3] = ev.q, ev.dq, ev.ddq, ev.dddq
        Zs = self._Zs
        Zs[0], Zs[1] = ev.stiffness, ev.stiffness_rate
        v_q = rq[4] + (self._Kq * (rq[:4] - Z)).sum(axis=0)
        v_s = rs[2] + (self._Ks * (rs[:2] - Zs)).sum(axis=0)
        # Q = diag(M⁻¹, I)[[−a_α, a_β], [b_α, b_β]] (diagonal blocks): with M q⁽⁴⁾ = M L_f⁴h
        # − a_α τ_α + a_β τ_β and S̈ = L_f²h_S + b_α τ_α + b_β τ_β, solve joint by joint.
        r1 = ev.M @ v_q - ev.ddtau_drift_minus_c4
        r2 = v_s - ev.stiffness_acceleration
        aa, ab, ba, bb = ev.a_alpha, ev.a_beta, ev.b_alpha, ev.b_beta
        p, r = aa * bb, ab * ba
        det = -p - r
        # |p + r| ≤ tol(|p| + |r|) ⟺ (p + r)² ≤ tol²(p − r)² (equality of the two when
        # p·r ≤ 0; when p·r > 0 neither side can be small), see DecouplingDeterminants.
        pmr = p - r
        if not (det * det > self._tol2 * (pmr * pmr)).all():
            out.raise_if_singular(ev)
        u = np.empty(2 * self._n)
        u[: self._n] = (r1 * bb - ab * r2) / det
        u[self._n :] = (-aa * r2 - ba * r1) / det
        return u

    # -- analysis ------------------------------------------------------------------------------
    def lie_derivatives(self, x: ArrayLike) -> LieDerivatives:
        """The Lie derivatives and Q(x) the law uses at state x."""
        return self.outputs.lie_derivatives(x)

    def tracking_errors(self, t: float, x: ArrayLike) -> TrackingErrors:
        """The errors of the linearized coordinates at (t, x)."""
        lie = self.outputs.lie_derivatives(x)
        rq = self.position_reference.derivatives(t, 3)
        rs = self.stiffness_reference.derivatives(t, 1)
        zq = np.array([lie.q, lie.dq, lie.ddq, lie.dddq])
        zs = np.array([lie.stiffness, lie.stiffness_rate])
        return TrackingErrors(position=rq - zq, stiffness=rs - zs)

    def reference_state(self, t: float) -> FloatArray:
        """The state on the reference at time t [s]: Φ(x) = z_d(t) (eq. 35), zero errors.

        Started there with the exact state, the closed loop tracks with zero error.
        """
        rq = self.position_reference.derivatives(t, 3)
        rs = self.stiffness_reference.derivatives(t, 1)
        return self.outputs.state_from_outputs(rq[0], rq[1], rq[2], rq[3], rs[0], rs[1])

    def error_dynamics(self) -> tuple[FloatArray, FloatArray]:
        """Per-joint closed-loop matrices of [e, ė, ë, e⁽³⁾] and [e_S, ė_S], ``(n, 4, 4)`` and
        ``(n, 2, 2)``: with exact state the errors obey ż = A z exactly (eqs. 32-33)."""
        return (
            np.array([companion_matrix(k) for k in self.gains.position]),
            np.array([companion_matrix(k) for k in self.gains.stiffness]),
        )

    def __repr__(self) -> str:
        return (
            f"FeedbackLinearization({self.robot.name!r}, position poles "
            f"{short_repr(self.gains.position_poles[0])}, stiffness poles "
            f"{short_repr(self.gains.stiffness_poles[0])})"
        )
