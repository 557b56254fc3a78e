"""Output dynamics of an antagonistic robot for feedback linearization (Palli eqs. 14-22).

Static feedback linearization of an antagonistic arm (Palli et al. 2007, §III) takes the link
positions q (relative degree 4) and the joint stiffnesses S (relative degree 2) as outputs. This
module differentiates them along the robot's dynamics (eqs. 1-3, 37-39): the Lie derivatives
L_f h … L_f⁴ h of the link output and L_f h, L_f² h of the stiffness output (eqs. 14-20), the
decoupling matrix Q(x) of eqs. 21-22 with its per-joint determinants and singularities (which
raise :class:`~elastic_pin.errors.SingularDecoupling`, eqs. 45-46 and 52), and the inverse of
the linearizing coordinates (eq. 14). The rigid part, τ̇ and τ̈ of the arm, comes from the
jerk/snap pass of :mod:`~elastic_pin.models.higher_order`; the transmissions' F to F''' from
:meth:`~elastic_pin.transmissions.TransmissionElement.derivatives`, and the deflection map
(eqs. 37-38) from the robot's own :meth:`~elastic_pin.models.AntagonisticRobot.deflections`.
The derivatives are those of the smooth, friction-free model: viscous damping is in it, dry
friction (``joint_friction``, ``motor_friction``) only in the simulator.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_vector, nonnegative_scalar, short_repr
from ..errors import InvalidArgument, SingularDecoupling, WorkingRangeError
from .antagonistic import AntagonisticRobot
from .higher_order import HigherOrderDynamics
from .output_results import (
    DecouplingDeterminants,
    LieDerivatives,
    OutputDerivatives,
    OutputEvaluation,
)

__all__ = [
    "AntagonisticOutputDynamics",
    "DecouplingDeterminants",
    "LieDerivatives",
    "OutputDerivatives",
    "OutputEvaluation",
    "decoupling_matrix",
    "lie_derivatives",
]

_F64 = np.dtype(np.float64)


def _deflection_maps(robot: AntagonisticRobot) -> tuple[FloatArray, FloatArray]:
    """Matrices E, E_d with [ε_α; ε_β] = E x and [ε̇_α; ε̇_β] = E_d x, both ``(2n, 6n)``.

    The deflections (eqs. 37-38) are linear in the link and motor positions, so E is read off
    the robot's own map, :meth:`~elastic_pin.models.AntagonisticRobot.deflections`, at the unit
    states (the map is written once, in the model, and evaluated here by one product per
    call). Since ε does not depend on velocities, ε̇ is E applied to [q̇, α̇, β̇] in the position
    slots: E shifted by one block of n columns.
    """
    n, nx = robot.n, robot.nx

    def deflection(x: FloatArray) -> FloatArray:
        return np.concatenate(robot.deflections(x))

    offset = deflection(np.zeros(nx))
    E = np.column_stack([deflection(unit) - offset for unit in np.eye(nx)])
    velocity_columns = np.concatenate([np.arange(k * n, (k + 1) * n) for k in (1, 3, 5)])
    if np.any(offset) or np.any(E[:, velocity_columns]):
        raise InvalidArgument(
            f"`robot` {robot!r}: the output dynamics need deflections linear in the positions "
            "[q, α, β] (Palli eqs. 37-38)"
        )
    return E, np.roll(E, n, axis=1)


class AntagonisticOutputDynamics:
    """Lie derivatives, decoupling matrix and its singularities for an antagonistic robot.

    With the transmission torque φ = r_j(F(ε_α) − F(ε_β)) (eqs. 37-39), the link torque is
    τ = −φ − D q̇ and RNEA(q, q̇, q̈) = τ. Its derivatives follow from the element's F', F'',
    F''' and the motor equations J_m α̈ = τ_α − B_m α̇ − r_m F(ε_α) (eqs. 2-3): τ̇ = −φ̇ − D q̈
    with φ̇ = r_j(F'_α ε̇_α − F'_β ε̇_β), and τ̈ = −φ̈ − D q⁽³⁾ with φ̈ = r_j(F''_α ε̇_α² + F'_α ε̈_α −
    F''_β ε̇_β² − F'_β ε̈_β), where ε̈_α = r_m α̈ + r_j q̈ carries τ_α. Then q⁽³⁾ = M⁻¹(τ̇ − c₃) and
    q⁽⁴⁾ = M⁻¹(τ̈ − c₄) (:class:`~elastic_pin.models.higher_order.HigherOrderDynamics`),
    S = r_j²(F'_α + F'_β), Ṡ = r_j²(F''_α ε̇_α + F''_β ε̇_β) and S̈ = r_j²(F'''_α ε̇_α² + F''_α ε̈_α
    + F'''_β ε̇_β² + F''_β ε̈_β).

    The decoupling matrix is Q = [[−M⁻¹ diag(r_j r_m F'_α/J_α), M⁻¹ diag(r_j r_m F'_β/J_β)],
    [diag(r_j² r_m F''_α/J_α), diag(r_j² r_m F''_β/J_β)]], i.e. Palli's eq. 21 with
    ∂φ/∂α = r_j r_m F'_α, ∂φ/∂β = −r_j r_m F'_β, ∂S/∂α = r_j² r_m F''_α, ∂S/∂β = r_j² r_m F''_β,
    except for the sign of the link rows: eq. 1 puts +φ on the left, so q⁽⁴⁾ contains −M⁻¹φ_α α̈
    and eqs. 16-17 have lost a minus sign (re-derived here; eqs. 45 and 52 inherit it). The
    external tool wrench is not part of these outputs.

    :meth:`evaluate` computes everything one state gives in one pass (a controller's step calls
    it once); :meth:`lie_derivatives`, :meth:`decoupling_matrix`, :meth:`determinants` and
    :meth:`check_decoupling` present its results. An instance keeps work buffers: it is not
    thread-safe.

    Args:
        robot: The antagonistic robot (revolute, prismatic or helical joints).
        singularity_tol: Relative threshold of the per-joint determinant test, see
            :class:`DecouplingDeterminants`.
    """

    def __init__(self, robot: AntagonisticRobot, *, singularity_tol: float = 1e-9) -> None:
        if not isinstance(robot, AntagonisticRobot):
            raise InvalidArgument(
                f"`robot` must be an AntagonisticRobot, got {type(robot).__name__}"
            )
        tol = nonnegative_scalar("singularity_tol", singularity_tol)
        if not tol < 1.0:
            raise InvalidArgument(f"`singularity_tol` must be in [0, 1), got {singularity_tol!r}")
        self.robot = robot
        self.singularity_tol = tol
        self.dynamics = HigherOrderDynamics(robot.arm)
        n = robot.n
        self.n = n
        self._spring = robot.spring
        self._rj = np.array(robot.joint_radius, dtype=float)
        self._rm = np.array(robot.motor_radius, dtype=float)
        jm = np.array(robot.motor_inertia, dtype=float)
        bm = np.array(robot.motor_damping, dtype=float)
        self._inv_jm = (1.0 / jm).reshape(2, n)
        self._neg_bm_over_jm = -(bm / jm).reshape(2, n)
        self._damping = np.array(robot.link_damping, dtype=float)
        self._E, self._Ed = _deflection_maps(robot)
        self._E_Ed = np.vstack((self._E, self._Ed))  # [ε; ε̇] by one product
        self._sign = np.array([[1.0], [-1.0]])
        self._sign_rj = self._sign * self._rj
        self._rj2 = self._rj * self._rj
        # [a; b] = [r_j r_m / J_m; r_j² r_m / J_m] [F'; F''], the factors of Q, (2, 2, n).
        self._ab_coef = np.array(
            [(self._rj * self._rm) * self._inv_jm, (self._rj2 * self._rm) * self._inv_jm]
        )
        # The motor velocities [α̇; β̇] are rows 3 and 5 of the state as a (6, n) array.
        motor_velocities = np.asarray(robot.layout.motor_velocities)
        if not np.array_equal(motor_velocities, np.arange(6 * n).reshape(6, n)[3::2].ravel()):
            raise InvalidArgument(
                f"`robot` {robot!r}: the output dynamics need the state [q, q̇, α, α̇, β, β̇], "
                f"got motor velocities at indices {short_repr(motor_velocities)}"
            )
        # M⁻¹b by the articulated-body algorithm on a gravity-free copy with zero velocity.
        model0 = pin.Model(robot.arm.model)
        model0.gravity = pin.Motion.Zero()
        self._model0 = model0
        self._data0 = model0.createData()
        self._zero = np.zeros(n)

    # -- evaluation ------------------------------------------------------------------------------
    def _solve_M(self, q: FloatArray, b: FloatArray) -> FloatArray:
        return np.array(pin.aba(self._model0, self._data0, q, self._zero, b, pin.Convention.WORLD))

    def evaluate(self, x: ArrayLike, *, check: bool = True) -> OutputEvaluation:
        """Everything state x gives, in one pass: the hot path of a controller's step.

        Args:
            x: State ``[q, q̇, α, α̇, β, β̇]``, shape ``(6n,)``. A finite float64 array of that
                shape is used as is (the result's ``x``, ``q`` and ``dq`` refer to it);
                anything else goes through ``robot.check_state``.
            check: ``False`` skips that test, for a caller that has just checked ``x`` itself
                (a finite float64 ``(6n,)`` array); with anything else the result is undefined.

        Raises:
            InvalidArgument: ``x`` has the wrong shape or non-finite entries.
        """
        n = self.n
        xv: FloatArray
        if not check or (
            type(x) is np.ndarray
            and x.dtype == _F64
            and x.shape == (6 * n,)
            and np.isfinite(x).all()
        ):
            xv = x  # type: ignore[assignment]
        else:
            xv = self.robot.check_state(x)
        q, dq = xv[:n], xv[n : 2 * n]
        rj, rm, D = self._rj, self._rm, self._damping
        eps_deps = self._E_Ed.dot(xv).reshape(4, n)
        eps, deps = eps_deps[:2], eps_deps[2:]
        Fk = self._spring.derivatives(eps, check=False)  # F … F''' (ε of a checked state)
        F0, F1 = Fk[0], Fk[1]
        tau = rj * (F0[1] - F0[0])
        tau -= D * dq
        ho = self.dynamics
        ddq = ho.acceleration(q, dq, tau)
        # Motor accelerations without input (eqs. 2-3) and ε̈ without input.
        ddm = self._neg_bm_over_jm * xv.reshape(6, n)[3::2] - self._inv_jm * (rm * F0)
        dde = rm * ddm + self._sign_rj * ddq
        Fde = Fk[1:] * deps  # [F' ε̇, F'' ε̇, F''' ε̇]
        dtau = rj * (Fde[0, 1] - Fde[0, 0])
        dtau -= D * ddq
        _, M, c3 = ho.prepare(q, dq, ddq)
        dtau -= c3
        dddq = self._solve_M(q, dtau)
        c4 = ho.second_derivative(dddq)
        # Per element [φ̈ / r_j, S̈ / r_j²] = [F'' ε̇² + F' ε̈, F''' ε̇² + F'' ε̈].
        dd = Fde[1:] * deps
        dd += Fk[1:3] * dde
        ddtau = rj * (dd[0, 1] - dd[0, 0])
        ddtau -= D * dddq
        ddtau -= c4
        rj2 = self._rj2
        S = rj2 * (F1[0] + F1[1])
        dS = rj2 * (Fde[1, 0] + Fde[1, 1])
        ddS = rj2 * (dd[1, 0] + dd[1, 1])
        ab = self._ab_coef * Fk[1:3]
        a, b = ab[0], ab[1]
        return OutputEvaluation(
            x=xv,
            q=q,
            dq=dq,
            ddq=ddq,
            dddq=dddq,
            M=M,
            ddtau_drift_minus_c4=ddtau,
            stiffness=S,
            stiffness_rate=dS,
            stiffness_acceleration=ddS,
            a_alpha=a[0],
            a_beta=a[1],
            b_alpha=b[0],
            b_beta=b[1],
            eps=eps,
        )

    def raise_if_singular(self, evaluation: OutputEvaluation) -> DecouplingDeterminants:
        """The per-joint determinants of an :meth:`evaluate` result; raises where Q is singular.

        Raises:
            SingularDecoupling: Q(x) is singular; the message gives the state, the joint and
                the reason (eqs. 19-21, 45-46).
        """
        dets = _determinants(evaluation, self.singularity_tol)
        if np.any(dets.singular):
            raise SingularDecoupling(_singularity_message(self.robot, evaluation, dets))
        return dets

    # -- public -----------------------------------------------------------------------------------
    def lie_derivatives(self, x: ArrayLike, *, check: bool = False) -> LieDerivatives:
        """L_f h … L_f⁴ h of the link output, L_f h, L_f² h of the stiffness output, and Q(x).

        Args:
            x: State ``[q, q̇, α, α̇, β, β̇]``, shape ``(6n,)``.
            check: Raise :class:`~elastic_pin.errors.SingularDecoupling` where Q(x) is singular.
        """
        ev = self.evaluate(x)
        if check:
            self.raise_if_singular(ev)
        snap = self._solve_M(ev.q, ev.ddtau_drift_minus_c4)
        return LieDerivatives(
            q=ev.q.copy(),
            dq=ev.dq.copy(),
            ddq=ev.ddq,
            dddq=ev.dddq,
            snap=snap,
            stiffness=ev.stiffness,
            stiffness_rate=ev.stiffness_rate,
            stiffness_acceleration=ev.stiffness_acceleration,
            decoupling=_decoupling(ev),
        )

    def decoupling_matrix(self, x: ArrayLike) -> FloatArray:
        """Q(x) (eqs. 21-22 with the sign of eq. 1, see the class docstring), ``(2n, 2n)``."""
        return _decoupling(self.evaluate(x))

    def output_derivatives(self, x: ArrayLike, u: ArrayLike | None = None) -> OutputDerivatives:
        """q⁽⁴⁾ and S̈ at state x under motor torques u = [τ_α, τ_β] (``None``: zero)."""
        lie = self.lie_derivatives(x)
        uv = self.robot.check_input(u)
        out = lie.drift + lie.decoupling @ uv
        n = self.n
        return OutputDerivatives(out[:n], out[n:])

    def state_from_outputs(
        self,
        q: ArrayLike,
        dq: ArrayLike,
        ddq: ArrayLike,
        dddq: ArrayLike,
        stiffness: ArrayLike,
        stiffness_rate: ArrayLike,
    ) -> FloatArray:
        """The state x with Φ(x) = [q, q̇, q̈, q⁽³⁾, S, Ṡ]: the inverse of eq. 14.

        The link equation gives the transmission torque φ = −RNEA(q, q̇, q̈) − D q̇; with the
        stiffness S this fixes the two deflections of each joint (the element's
        ``antagonistic_deflections``), hence α and β (eqs. 37-38). Differentiating,
        φ̇ = −(M q⁽³⁾ + c₃) − D q̈ and Ṡ are linear in (ε̇_α, ε̇_β) with the 2×2 matrix
        [[r_j F'_α, −r_j F'_β], [r_j² F''_α, r_j² F''_β]], regular exactly where Q(x) is.

        Args:
            q: Link positions in [rad], shape ``(n,)``.
            dq: q̇ in [rad/s], shape ``(n,)``.
            ddq: q̈ in [rad/s²], shape ``(n,)``.
            dddq: q⁽³⁾ in [rad/s³], shape ``(n,)``.
            stiffness: S in [N·m/rad], positive, shape ``(n,)``.
            stiffness_rate: Ṡ in [N·m/(rad·s)], shape ``(n,)``.

        Raises:
            WorkingRangeError: No deflections in the working range give φ and S.
            SingularDecoupling: The velocity equations are singular there.
        """
        n = self.n
        named = (("q", q), ("dq", dq), ("ddq", ddq), ("dddq", dddq))
        qv, v, a, j = (as_vector(name, value, n) for name, value in named)
        S = as_vector("stiffness", stiffness, n)
        dS = as_vector("stiffness_rate", stiffness_rate, n)
        if np.any(S <= 0.0):
            raise InvalidArgument(f"`stiffness` must be positive, got {short_repr(S)}")
        rj, rm, D = self._rj, self._rm, self._damping
        tau, M, c3 = self.dynamics.prepare(qv, v, a)
        phi = -tau - D * v
        sol = self.robot.spring.antagonistic_deflections(phi / rj, S / rj**2)
        if np.any(sol.failed):
            bad = "; ".join(f"joint {i}: {sol.reason[i]}" for i in np.nonzero(sol.failed)[0])
            raise WorkingRangeError(
                f"no deflections of {self.robot.spring!r} give the torque {short_repr(phi)} N·m "
                f"and stiffness {short_repr(S)} N·m/rad: {bad}"
            )
        eps = np.array([sol.eps_alpha, sol.eps_beta])
        dphi = -(M @ j + c3) - D * a
        _, F1, F2 = self._spring.derivatives(eps, 2)
        # rj(F'_α ε̇_α − F'_β ε̇_β) = φ̇ and rj²(F''_α ε̇_α + F''_β ε̇_β) = Ṡ, joint by joint.
        a11, a12 = rj * F1[0], -rj * F1[1]
        a21, a22 = rj**2 * F2[0], rj**2 * F2[1]
        det = a11 * a22 - a12 * a21
        scale = np.abs(a11 * a22) + np.abs(a12 * a21)
        if np.any((np.abs(det) <= self.singularity_tol * scale) | (scale == 0.0)):
            raise SingularDecoupling(
                f"the stiffness and torque rates cannot be set independently at deflections "
                f"eps_alpha = {short_repr(eps[0])} m, eps_beta = {short_repr(eps[1])} m (Q(x) is "
                "singular there)"
            )
        de_alpha = (dphi * a22 - a12 * dS) / det
        de_beta = (a11 * dS - a21 * dphi) / det
        return np.concatenate(
            (
                qv,
                v,
                (eps[0] - rj * qv) / rm,
                (de_alpha - rj * v) / rm,
                (eps[1] + rj * qv) / rm,
                (de_beta + rj * v) / rm,
            )
        )

    def determinants(self, x: ArrayLike) -> DecouplingDeterminants:
        """The per-joint factors of det Q(x) and which of them vanish."""
        return _determinants(self.evaluate(x), self.singularity_tol)

    def check_decoupling(self, x: ArrayLike) -> DecouplingDeterminants:
        """The determinants of :meth:`determinants`; raises where Q(x) is singular.

        Raises:
            SingularDecoupling: Q(x) is singular; the message gives the state, the joint and
                the reason (eqs. 19-21, 45-46).
        """
        return self.raise_if_singular(self.evaluate(x))

    # -- names kept for one release ---------------------------------------------------------------
    def _evaluate(self, x: FloatArray) -> OutputEvaluation:
        """Deprecated: :meth:`evaluate`."""
        return self.evaluate(x)

    def _raise_if_singular(self, x: FloatArray, ev: OutputEvaluation) -> DecouplingDeterminants:
        """Deprecated: :meth:`raise_if_singular` (the state is the evaluation's own)."""
        del x
        return self.raise_if_singular(ev)


def _decoupling(ev: OutputEvaluation) -> FloatArray:
    """Q = diag(M⁻¹, I)·[[−diag(a_α), diag(a_β)], [diag(b_α), diag(b_β)]], ``(2n, 2n)``."""
    n = ev.q.size
    Minv = np.linalg.inv(ev.M)
    Q = np.zeros((2 * n, 2 * n))
    Q[:n, :n] = -Minv * ev.a_alpha[None, :]
    Q[:n, n:] = Minv * ev.a_beta[None, :]
    idx = np.arange(n)
    Q[n + idx, idx] = ev.b_alpha
    Q[n + idx, n + idx] = ev.b_beta
    return Q


def _determinants(ev: OutputEvaluation, tol: float) -> DecouplingDeterminants:
    p = ev.a_alpha * ev.b_beta
    r = ev.a_beta * ev.b_alpha
    det = -p - r
    scale = np.abs(p) + np.abs(r)
    singular = (np.abs(det) <= tol * scale) | (scale == 0.0)
    return DecouplingDeterminants(det=det, scale=scale, singular=singular)


def _singularity_message(
    robot: AntagonisticRobot, ev: OutputEvaluation, dets: DecouplingDeterminants
) -> str:
    """Which joints make Q(x) singular, at which deflections, and why (eqs. 45-46)."""
    names = robot.arm.joint_names
    _, F1, F2 = robot.spring.derivatives(ev.eps, 2)
    parts = []
    for i in np.nonzero(dets.singular)[0]:
        head = (
            f"joint {names[i]!r} (index {i}) at eps_alpha = {ev.eps[0, i]:.6g} m, "
            f"eps_beta = {ev.eps[1, i]:.6g} m, S = {ev.stiffness[i]:.6g} N·m/rad, "
            f"F' = ({F1[0, i]:.6g}, {F1[1, i]:.6g}) N/m, "
            f"F'' = ({F2[0, i]:.6g}, {F2[1, i]:.6g}) N/m^2"
        )
        if F2[0, i] == 0.0 and F2[1, i] == 0.0:
            why = (
                "dS/dalpha = dS/dbeta = 0: the motors cannot change this joint's "
                "stiffness (a linear element, k2 = 0 in eq. 40)"
            )
        else:
            why = (
                "F'(eps_alpha) F''(eps_beta) + F'(eps_beta) F''(eps_alpha) = 0: the motors "
                "cannot set link torque and stiffness independently (for the quadratic "
                "law this is S = 0, eq. 46)"
            )
        parts.append(f"{head}: {why} (det = {dets.det[i]:.3g}, scale {dets.scale[i]:.3g})")
    return f"decoupling matrix Q(x) is singular at x = {short_repr(ev.x)}: " + "; ".join(parts)


def lie_derivatives(robot: AntagonisticRobot, x: ArrayLike) -> LieDerivatives:
    """:meth:`AntagonisticOutputDynamics.lie_derivatives` of a one-off evaluator."""
    return AntagonisticOutputDynamics(robot).lie_derivatives(x)


def decoupling_matrix(robot: AntagonisticRobot, x: ArrayLike) -> FloatArray:
    """:meth:`AntagonisticOutputDynamics.decoupling_matrix` of a one-off evaluator."""
    return AntagonisticOutputDynamics(robot).decoupling_matrix(x)
