"""Static feedback linearization with simultaneous position and stiffness tracking (Palli §III-IV).

For an antagonistic robot, the input u = Q⁻¹(x)(v − [L_f⁴h_q(x); L_f²h_S(x)]) (eq. 23) turns
the link positions and joint stiffnesses into decoupled chains of integrators, q⁽⁴⁾ = v_q and
S̈ = v_S (eqs. 24-29). The outer law (eqs. 30-31, equivalently 34-36) is
v_q = q_d⁽⁴⁾ + K₃(q_d⁽³⁾ − L_f³h) + K₂(q̈_d − L_f²h) + K₁(q̇_d − L_f h) + K₀(q_d − q) and
v_S = S̈_d + K₁ˢ(Ṡ_d − L_f h_S) + K₀ˢ(S_d − S), with diagonal gains that make
λ⁴ + K₃λ³ + K₂λ² + K₁λ + K₀ and λ² + K₁ˢλ + K₀ˢ Hurwitz (eqs. 32-33), so that the errors
e = q_d − q and e_S = S_d − S obey those linear equations exactly. Gains come from poles or
from the CARE of the integrator chains with diagonal weights (:class:`FeedbackGains`, in
:mod:`.feedback_gains`). The Lie derivatives are those of :mod:`elastic_pin.higher_order`,
evaluated at the measured (or estimated) state; Q is inverted joint by joint in closed form,
and a singular Q raises :class:`~elastic_pin.errors.SingularDecoupling` instead of returning a
huge torque. The law linearizes the smooth, friction-free model: viscous damping is in it,
dry friction (``joint_friction``, ``motor_friction``) only in the simulator, where it is a
disturbance; so are the simulator's joint stops (:mod:`elastic_pin.simulation.hybrid.stops`): while
a stop acts the errors leave the designed dynamics. One law serves one measurement or a batch of
B (every row with its gains and references); :meth:`FeedbackLinearization.stack` makes the law
of B members with their own, the same outer law and solve over a member axis.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from elastic_pin._validation import FloatArray, short_repr
from elastic_pin.errors import InvalidArgument
from elastic_pin.models.antagonistic import AntagonisticRobot
from elastic_pin.models.base import Measurement
from elastic_pin.models.output_dynamics import AntagonisticOutputDynamics, LieDerivatives

from .batching import check_batched, is_batch, matvec, member_error
from .feedback_gains import FeedbackGains, TrackingErrors, companion_matrix
from .references import Reference, as_reference

_F64 = np.dtype(np.float64)

__all__ = ["FeedbackGains", "FeedbackLinearization", "TrackingErrors", "companion_matrix"]

#: Derivatives the references must be continuous up to (Palli §IV, after eq. 33).
POSITION_CONTINUITY = 4
STIFFNESS_CONTINUITY = 2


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
        self._tol2: float | FloatArray = self.outputs.singularity_tol**2
        self._gains_tol = (self._Kq, self._Ks, self._tol2)  # what the outer law reads
        self._n = n
        self._outputs: Sequence[AntagonisticOutputDynamics] | None = None
        self._position_refs: Sequence[Reference] | None = None
        self._stiffness_refs: Sequence[Reference] | None = None
        self._members: tuple[FeedbackLinearization, ...] = ()

    #: ``None`` (any number of rows), or B for a :meth:`stack` of B laws.
    size: int | None = None
    #: The law keeps no state between samples (its references are closed-form functions of
    #: time): one object serves any number of runs at once (:func:`elastic_pin.is_batched`).
    #: A subclass that keeps state of its own sets ``stateless = False``.
    stateless = True

    @classmethod
    def stack(
        cls, members: Sequence[FeedbackLinearization], threads: int | None = None
    ) -> FeedbackLinearization | None:
        """The law of B members as one: row i of its torques is member i's answer to row i.

        Loops over the members (Pinocchio has no batched form of it): the output dynamics
        (``pin.computeRNEADerivatives``, ``pin.aba`` and the NumPy jerk/snap pass) and the
        references (once per distinct reference object). Over the batch: the state assembly,
        the outer law, the test of det Q and the solve.

        Args:
            members: The laws (their robots may differ, with the same n).
            threads: Unused (no batched Pinocchio call applies), for a uniform call.

        Returns:
            The stacked law (:attr:`size` B), or ``None`` when the robots differ in n.
        """
        del threads
        if len({law.robot.n for law in members}) != 1:
            return None
        first = members[0]
        law = object.__new__(cls)
        law.robot, law.outputs, law._n = first.robot, first.outputs, first._n
        law._members = tuple(members)
        law._outputs = [c.outputs for c in members]
        law._position_refs = [c.position_reference for c in members]
        law._stiffness_refs = [c.stiffness_reference for c in members]
        # The members' gains along the second axis, (4, B, n) and (2, B, n), as the rows of
        # every signal of the batch (see __call__).
        law._Kq = np.ascontiguousarray(np.array([c._Kq for c in members]).transpose(1, 0, 2))
        law._Ks = np.ascontiguousarray(np.array([c._Ks for c in members]).transpose(1, 0, 2))
        law._tol2 = np.array([c._tol2 for c in members])[:, None]
        law.size = len(members)
        return law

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
        gets every row with this law's gains and references (a :meth:`stack`: row i with
        member i's).

        Raises:
            SingularDecoupling: Q(x) is singular (for a batch, the message starts with the
                row: ``"member i: "``).
        """
        if not is_batch(m) and self.size is None:
            return self.control(t, self.state_from_measurement(m))
        n = self._n
        m = check_batched(m, self.size, 2 * n, n, ("dtheta", "q", "dq"))
        assert m.q is not None and m.dq is not None and m.dtheta is not None
        th, dth = m.theta, m.dtheta
        X = np.concatenate((m.q, m.dq, th[:, :n], dth[:, :n], th[:, n:], dth[:, n:]), axis=1)
        B = X.shape[0]
        finite = np.isfinite(X.sum(axis=1))
        # The rows of each signal along the second axis, (k, B, n), so that the outer law
        # indexes and sums a batch as it does one state, (k, n).
        Z, Zs, MT = np.empty((4, B, n)), np.empty((2, B, n)), np.empty((B, n, n))
        drift, ab, RQ, RS = (np.empty((k, B, n)) for k in (2, 4, 5, 3))
        outputs = self._outputs or [self.outputs] * B
        prefs = self._position_refs or [self._position_reference] * B
        srefs = self._stiffness_refs or [self._stiffness_reference] * B
        cache: dict[tuple[int, int], FloatArray] = {}  # one evaluation per reference object
        for i in range(B):
            try:
                if not finite[i]:
                    self._row_law(i).control(t, X[i])  # raises the row's own error
                ev = outputs[i].evaluate(X[i], check=False)
                for refs, order, out in ((prefs, 4, RQ), (srefs, 2, RS)):
                    r = cache.get((id(refs[i]), order))
                    if r is None:
                        r = cache[(id(refs[i]), order)] = refs[i].evaluate(t, order)
                    out[:, i] = r
            except Exception as exc:
                raise member_error(i, exc) from exc
            Z[0, i], Z[1, i], Z[2, i], Z[3, i] = ev.q, ev.dq, ev.ddq, ev.dddq
            Zs[0, i], Zs[1, i] = ev.stiffness, ev.stiffness_rate
            # Mᵀ row by row: Pinocchio's M is column-major, and its transposed stack
            # multiplies through the same BLAS path as each law's ``M @ v``.
            MT[i] = ev.M.T
            drift[0, i], drift[1, i] = ev.ddtau_drift_minus_c4, ev.stiffness_acceleration
            ab[0, i], ab[1, i], ab[2, i], ab[3, i] = ev.a_alpha, ev.a_beta, ev.b_alpha, ev.b_beta

        def singular(regular: Any) -> None:
            for i in np.nonzero(~regular)[0].tolist():
                try:  # evaluate again: a law in several rows reuses its work buffers
                    outputs[i].raise_if_singular(outputs[i].evaluate(X[i], check=False))
                except Exception as exc:
                    raise member_error(int(i), exc) from exc

        M = MT.transpose(0, 2, 1)
        # One law's gains (k, n) act on every row as (k, 1, n); a stack's are (k, B, n).
        stacked = self.size is not None
        Kq = self._Kq if stacked else self._Kq[:, None]
        Ks = self._Ks if stacked else self._Ks[:, None]
        return _solve((Kq, Ks, self._tol2), RQ, RS, Z, Zs, M, drift[0], drift[1], ab, singular)

    def _row_law(self, i: int) -> FeedbackLinearization:
        """The law of row i (a member of a stack, or this law)."""
        return self._members[i] if self._members else self

    def control(self, t: float, x: ArrayLike) -> FloatArray:
        """Motor torques at time t [s] from a state x (exact or estimated), shape ``(2n,)``.

        Raises:
            SingularDecoupling: Q(x) is singular (state, joint and reason in the message).
        """
        xv = x if type(x) is np.ndarray and x.dtype == _F64 and x.shape == (6 * self._n,) else None
        if xv is None or not math.isfinite(np.add.reduce(xv)):
            xv = self.robot.check_state(x)
        out = self.outputs
        ev = out.evaluate(xv, check=False)  # xv was checked above
        rq = self._position_reference.evaluate(t, 4)
        rs = self._stiffness_reference.evaluate(t, 2)
        Z = self._Z
        Z[0], Z[1], Z[2], Z[3] = ev.q, ev.dq, ev.ddq, ev.dddq
        Zs = self._Zs
        Zs[0], Zs[1] = ev.stiffness, ev.stiffness_rate
        ab = (ev.a_alpha, ev.a_beta, ev.b_alpha, ev.b_beta)

        def singular(regular: Any) -> None:
            out.raise_if_singular(ev)

        drift_q, drift_s = ev.ddtau_drift_minus_c4, ev.stiffness_acceleration
        return _solve(self._gains_tol, rq, rs, Z, Zs, ev.M, drift_q, drift_s, ab, singular)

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
        if self.size is not None:
            return f"FeedbackLinearization.stack({self.size} members)"
        return (
            f"FeedbackLinearization({self.robot.name!r}, position poles "
            f"{short_repr(self.gains.position_poles[0])}, stiffness poles "
            f"{short_repr(self.gains.stiffness_poles[0])})"
        )


def _solve(
    gains: tuple[FloatArray, FloatArray, float | FloatArray],
    rq: FloatArray,
    rs: FloatArray,
    Z: FloatArray,
    Zs: FloatArray,
    M: FloatArray,
    drift_q: FloatArray,
    drift_s: FloatArray,
    ab: FloatArray | tuple[FloatArray, ...],
    singular: Callable[[Any], None],
) -> FloatArray:
    """The outer law (eqs. 30-31) and u = Q⁻¹(v − L_f h) (eq. 23), for one state or a batch.

    Args:
        gains: K_q ``(4, n)``, K_S ``(2, n)`` (for a batch ``(4, B, n)``, ``(2, B, n)`` or
            broadcasting ``(4, 1, n)``…) and the squared singularity tolerance.
        rq: [q_d, …, q_d⁽⁴⁾], ``(5, n)`` or ``(5, B, n)``.
        rs: [S_d, Ṡ_d, S̈_d], ``(3, n)`` or ``(3, B, n)``.
        Z: [q, L_f h, L_f²h, L_f³h], ``(4, n)`` or ``(4, B, n)``.
        Zs: [S, L_f h_S], ``(2, n)`` or ``(2, B, n)``.
        M: The link inertia, ``(n, n)`` or ``(B, n, n)``.
        drift_q: M L_f⁴h − (the snap's drift), ``(n,)`` or ``(B, n)``.
        drift_s: L_f²h_S, ``(n,)`` or ``(B, n)``.
        ab: a_α, a_β, b_α, b_β, each ``(n,)`` or ``(B, n)``.
        singular: ``singular(regular)`` raises for the states whose Q is singular.

    Returns:
        u = [τ_α, τ_β], ``(2n,)`` or ``(B, 2n)``.
    """
    Kq, Ks, tol2 = gains
    # np.add.reduce is ndarray.sum without its Python-level wrapper (the same sums).
    v_q = rq[4] + np.add.reduce(Kq * (rq[:4] - Z), 0)
    v_s = rs[2] + np.add.reduce(Ks * (rs[:2] - Zs), 0)
    # Q = diag(M⁻¹, I)[[−a_α, a_β], [b_α, b_β]] (diagonal blocks): with M q⁽⁴⁾ = M L_f⁴h
    # − a_α τ_α + a_β τ_β and S̈ = L_f²h_S + b_α τ_α + b_β τ_β, solve joint by joint.
    r1 = matvec(M, v_q) - drift_q
    r2 = v_s - drift_s
    aa, ab_, ba, bb = ab
    p, r = aa * bb, ab_ * ba
    det = -p - r
    # |p + r| ≤ tol(|p| + |r|) ⟺ (p + r)² ≤ tol²(p − r)² (equality of the two when
    # p·r ≤ 0; when p·r > 0 neither side can be small), see DecouplingDeterminants.
    pmr = p - r
    regular = det * det > tol2 * (pmr * pmr)
    if not np.logical_and.reduce(regular, axis=None):
        singular(regular.all(axis=-1))
    n = det.shape[-1]
    if det.ndim == 1:
        u = np.empty(2 * n)
        u[:n] = (r1 * bb - ab_ * r2) / det
        u[n:] = (-aa * r2 - ba * r1) / det
        return u
    u = np.empty((det.shape[0], 2 * n))
    u[:, :n] = (r1 * bb - ab_ * r2) / det
    u[:, n:] = (-aa * r2 - ba * r1) / det
    return u
