"""Robots with antagonistic variable-stiffness joints (Palli et al. 2007, eqs. 1-11, 37-52).

Each of the n joints is driven by two motors α and β through nonlinear transmission elements
(:mod:`elastic_pin.transmissions`) with deflections ε_α = r_m α + r_j q and ε_β = r_m β − r_j q
(eqs. 37-38; Palli's θ is the library's q). The link equation is M(q)q̈ + C(q,q̇)q̇ + D q̇ +
g(q) + φ = J(q)ᵀh (eq. 1 plus the tool wrench h) with the joint torque φ = r_j(F(ε_α) −
F(ε_β)) (eq. 39), the motor equations are J_m α̈ + B_m α̇ + r_m F(ε_α) = τ_α and J_m β̈ +
B_m β̇ + r_m F(ε_β) = τ_β (eqs. 2-3 with 41-42, 48-49), the state is x = [q, q̇, α, α̇, β, β̇]
(eq. 6) and the input u = [τ_α, τ_β] (eq. 4). These are the Euler-Lagrange equations of the
potential U_g(q) + Σ P(ε_α) + P(ε_β), so the energy is conserved without damping and input.
The module gives the joint torque, motor loads, joint stiffness S = ∂φ/∂q = r_j²(F'(ε_α) +
F'(ε_β)) (eqs. 5, 44, 51) and its derivatives (eqs. 19-21), the analytic linearization, and
the static presets: motor positions that hold the link at q with a prescribed stiffness.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_vector, float_array, per_joint, short_repr
from ..arm import Arm
from ..errors import InvalidArgument
from ..transmissions import TransmissionElement, combine_elements
from .antagonistic_fused import batch_evaluate, fused_terms
from .antagonistic_presets import AntagonisticPresets, MotorPositions, StiffnessRange
from .base import ActuatedRobot, Linearization
from .friction import Friction
from .kinds import BatchDerivative

_WORLD = pin.Convention.WORLD

__all__ = [
    "AntagonisticRobot",
    "AntagonisticState",
    "Deflections",
    "JointTorqueDerivatives",
    "MotorLoads",
    "MotorPositions",
    "StiffnessDerivatives",
    "StiffnessRange",
]

_F64 = np.dtype(np.float64)


class AntagonisticState(NamedTuple):
    """The six blocks of an antagonistic state (Palli eq. 6), each shape ``(n,)``.

    Attributes:
        q: Link positions in [rad].
        dq: Link velocities in [rad/s].
        alpha: Positions of the α motors in [rad].
        dalpha: Velocities of the α motors in [rad/s].
        beta: Positions of the β motors in [rad].
        dbeta: Velocities of the β motors in [rad/s].
    """

    q: FloatArray
    dq: FloatArray
    alpha: FloatArray
    dalpha: FloatArray
    beta: FloatArray
    dbeta: FloatArray


class MotorLoads(NamedTuple):
    """Torques of the transmissions on the two motor groups in [N·m] (Palli's ϕ and ψ).

    Attributes:
        alpha: r_m F(ε_α) on the α motors (eq. 41), shape ``(n,)``.
        beta: r_m F(ε_β) on the β motors (eq. 42), shape ``(n,)``.
    """

    alpha: FloatArray
    beta: FloatArray


class Deflections(NamedTuple):
    """Deflections ε_α, ε_β of the transmission elements in [m] (Palli eqs. 37-38).

    Attributes:
        alpha: ε_α = r_m α + r_j q of the α elements, shape ``(n,)``.
        beta: ε_β = r_m β − r_j q of the β elements, shape ``(n,)``.
    """

    alpha: FloatArray
    beta: FloatArray


class StiffnessDerivatives(NamedTuple):
    """Partial derivatives of the joint stiffness S, each shape ``(n,)`` (S_i depends only on
    q_i, α_i, β_i, so the Jacobians are diagonal).

    Attributes:
        d_alpha: ∂S/∂α in [N·m/rad²].
        d_beta: ∂S/∂β in [N·m/rad²].
        d_q: ∂S/∂q in [N·m/rad²].
    """

    d_alpha: FloatArray
    d_beta: FloatArray
    d_q: FloatArray


class JointTorqueDerivatives(NamedTuple):
    """Partial derivatives of the joint torque φ (diagonal), each shape ``(n,)`` in [N·m/rad].

    Attributes:
        d_q: ∂φ/∂q, the joint stiffness S.
        d_alpha: ∂φ/∂α = r_j r_m F'(ε_α) (eq. 16).
        d_beta: ∂φ/∂β = −r_j r_m F'(ε_β) (eq. 17).
    """

    d_q: FloatArray
    d_alpha: FloatArray
    d_beta: FloatArray


def _per_motor(
    name: str, value: ArrayLike, n: int, *, positive: bool = False, nonnegative: bool = False
) -> FloatArray:
    """A constant per motor, shape ``(2n,)`` ordered [α motors, β motors]."""
    arr = float_array(name, value, "a number or array")
    if arr.ndim == 0:
        arr = np.full(2 * n, float(arr))
    elif arr.shape == (n,):
        arr = np.concatenate((arr, arr))
    elif arr.shape != (2 * n,):
        raise InvalidArgument(
            f"`{name}` must be a number, shape ({n},) (per joint, both motors) or ({2 * n},) "
            f"(per motor, α then β), got shape {arr.shape}"
        )
    return per_joint(name, arr, 2 * n, positive=positive, nonnegative=nonnegative)


def _joint_element(spring: object, n: int) -> TransmissionElement:
    if isinstance(spring, TransmissionElement):
        shapes = [p.shape for p in spring.parameters().values()]
        shapes += [spring.working_range.lower.shape, spring.working_range.upper.shape]
        bad = [s for s in shapes if s not in ((), (n,))]
        if bad:
            raise InvalidArgument(
                f"`spring` {spring!r} has constants of shape {bad[0]}; they must be scalars or "
                f"one per joint, shape ({n},)"
            )
        return spring
    if isinstance(spring, Sequence) and not isinstance(spring, str):
        if len(spring) != n:
            raise InvalidArgument(
                f"`spring` must be one element or a sequence of {n} (one per joint), got "
                f"{len(spring)}"
            )
        return combine_elements(spring)
    raise InvalidArgument(
        "`spring` must be a TransmissionElement or a sequence of them, got "
        f"{type(spring).__name__}"
    )


class AntagonisticRobot(AntagonisticPresets, ActuatedRobot):
    """An arm whose joints are each driven by two antagonistic motors through elastic elements.

    The state is ``x = [q, q̇, α, α̇, β, β̇]`` (shape ``(6n,)``), the input ``u = [τ_α, τ_β]``
    (shape ``(2n,)``); :class:`~elastic_pin.models.base.Measurement` ``.theta`` is ``[α, β]``.
    Like :class:`~elastic_pin.arm.Arm`, a robot is not thread-safe (it shares the arm's
    ``pin.Data`` and keeps work buffers).

    Args:
        arm: The rigid arm (its ``model.armature`` must be zero).
        spring: One transmission element for all joints (its constants scalars or one per
            joint), or a sequence of n elements, one per joint; the α and β elements of a joint
            are equal (Palli §V).
        motor_radius: Motor pulley radius r_m in [m], positive, scalar or ``(n,)``.
        joint_radius: Joint pulley radius r_j in [m], positive, scalar or ``(n,)``.
        motor_inertia: Motor inertia J_m in [kg·m²] (Palli's J), positive: scalar, ``(n,)``
            (both motors of a joint) or ``(2n,)`` (α motors, then β motors).
        motor_damping: Motor viscous friction B_m in [N·m·s/rad] (Palli's B), non-negative,
            same shapes as ``motor_inertia``.
        link_damping: Joint viscous friction D in [N·m·s/rad], non-negative, scalar or ``(n,)``.
        name: Label of the robot.
        joint_friction: Dry friction of the joint bearings on q
            (:class:`~elastic_pin.models.friction.Friction`, constants scalar or ``(n,)``), or
            ``None``. Only the simulator applies it, not :meth:`dynamics`.
        motor_friction: Dry friction of each motor (constants scalar, ``(n,)`` for both motors
            of a joint, or ``(2n,)``, α motors then β motors), or ``None``; simulator only.
    """

    variable_stiffness = True
    record_kind = "AntagonisticRobot"
    variant_parameters = (
        "spring",
        "motor_radius",
        "joint_radius",
        "motor_inertia",
        "motor_damping",
        "link_damping",
    )

    def __init__(
        self,
        arm: Arm,
        spring: TransmissionElement | Sequence[TransmissionElement],
        motor_radius: ArrayLike,
        joint_radius: ArrayLike,
        motor_inertia: ArrayLike,
        motor_damping: ArrayLike = 0.0,
        link_damping: ArrayLike = 0.0,
        *,
        name: str | None = None,
        joint_friction: Friction | None = None,
        motor_friction: Friction | None = None,
    ) -> None:
        self.attach(arm, name, ("q", "dq", "alpha", "dalpha", "beta", "dbeta"), ("alpha", "beta"))
        n = arm.nv
        self.attach_friction(joint_friction, motor_friction, motor_pairs=n)
        self.spring = _joint_element(spring, n)
        self.motor_radius = per_joint("motor_radius", motor_radius, n, positive=True)
        self.joint_radius = per_joint("joint_radius", joint_radius, n, positive=True)
        self.motor_inertia = _per_motor("motor_inertia", motor_inertia, n, positive=True)
        self.motor_damping = _per_motor("motor_damping", motor_damping, n, nonnegative=True)
        self.link_damping = per_joint("link_damping", link_damping, n, nonnegative=True)
        fused = self._fused = fused_terms(self)
        self._E = fused.E
        self._hot_rhs = fused.rhs
        self._hot_dyn = fused.dynamics
        self._n = n
        self._lower = np.broadcast_to(self.spring.working_range.lower, (2, n)).copy()
        self._upper = np.broadcast_to(self.spring.working_range.upper, (2, n)).copy()

    # -- state ----------------------------------------------------------------------------------
    def state(
        self,
        q: ArrayLike,
        dq: ArrayLike | None = None,
        alpha: ArrayLike | None = None,
        dalpha: ArrayLike | None = None,
        beta: ArrayLike | None = None,
        dbeta: ArrayLike | None = None,
        *,
        stiffness: ArrayLike | None = None,
    ) -> FloatArray:
        """Stack ``[q, q̇, α, α̇, β, β̇]`` (Palli eq. 6), shape ``(6n,)``.

        Velocities default to zero. Motor positions left out are the rest positions of
        :meth:`motor_positions_for` for ``stiffness`` [N·m/rad], which is then required.
        """
        n = self.n
        qv = as_vector("q", q, n)
        dqv = np.zeros(n) if dq is None else as_vector("dq", dq, n)
        if alpha is None or beta is None:
            if stiffness is None:
                raise InvalidArgument(
                    "`alpha` and `beta` default to the rest positions for a joint stiffness: "
                    "give both, or give `stiffness`"
                )
            rest = self.motor_positions_for(qv, stiffness)
        alv = rest.alpha if alpha is None else as_vector("alpha", alpha, n)
        bev = rest.beta if beta is None else as_vector("beta", beta, n)
        dalv = np.zeros(n) if dalpha is None else as_vector("dalpha", dalpha, n)
        dbev = np.zeros(n) if dbeta is None else as_vector("dbeta", dbeta, n)
        return np.concatenate((qv, dqv, alv, dalv, bev, dbev))

    def split(self, x: ArrayLike) -> AntagonisticState:
        """The blocks ``(q, q̇, α, α̇, β, β̇)`` of a state, as copies."""
        xv = self.check_state(x)
        n = self.n
        return AntagonisticState(*(xv[i * n : (i + 1) * n] for i in range(6)))

    # -- transmissions (eqs. 37-42, 47-51) -----------------------------------------------------
    def _eps(self, xv: FloatArray) -> FloatArray:
        """[ε_α; ε_β] of a checked state, shape ``(2, n)``."""
        return (self._E @ xv).reshape(2, self._n)

    def deflections(self, x: ArrayLike) -> Deflections:
        """Deflections ε_α = r_m α + r_j q, ε_β = r_m β − r_j q in [m] (eqs. 37-38)."""
        eps = self._eps(self.check_state(x))
        return Deflections(eps[0].copy(), eps[1].copy())

    def joint_torque(self, x: ArrayLike) -> FloatArray:
        """The term φ = r_j(F(ε_α) − F(ε_β)) of the link equation in [N·m] (eq. 39)."""
        F = self.spring.derivatives(self._eps(self.check_state(x)), 0, check=False)[0]
        return np.asarray(self.joint_radius * (F[0] - F[1]))

    def motor_loads(self, x: ArrayLike) -> MotorLoads:
        """Transmission torques on the motors r_m F(ε_α), r_m F(ε_β) in [N·m] (eqs. 41-42)."""
        F = self.spring.derivatives(self._eps(self.check_state(x)), 0, check=False)[0]
        return MotorLoads(self.motor_radius * F[0], self.motor_radius * F[1])

    def stiffness(self, x: ArrayLike) -> FloatArray:
        """Joint stiffness S = ∂φ/∂q = r_j²(F'(ε_α) + F'(ε_β)) in [N·m/rad] (eqs. 5, 44, 51)."""
        F1 = self.spring.derivatives(self._eps(self.check_state(x)), 1, check=False)[1]
        return np.asarray(self.joint_radius**2 * (F1[0] + F1[1]))

    def stiffness_derivatives(self, x: ArrayLike) -> StiffnessDerivatives:
        """∂S/∂α = r_j² r_m F''(ε_α), ∂S/∂β = r_j² r_m F''(ε_β), ∂S/∂q = r_j³(F''(ε_α) −
        F''(ε_β)), in [N·m/rad²] (the entries of eqs. 19-21)."""
        F2 = self.spring.derivatives(self._eps(self.check_state(x)), 2, check=False)[2]
        rj2 = self.joint_radius**2
        return StiffnessDerivatives(
            d_alpha=rj2 * self.motor_radius * F2[0],
            d_beta=rj2 * self.motor_radius * F2[1],
            d_q=rj2 * self.joint_radius * (F2[0] - F2[1]),
        )

    def joint_torque_derivatives(self, x: ArrayLike) -> JointTorqueDerivatives:
        """∂φ/∂q = S, ∂φ/∂α = r_j r_m F'(ε_α), ∂φ/∂β = −r_j r_m F'(ε_β) in [N·m/rad]."""
        F1 = self.spring.derivatives(self._eps(self.check_state(x)), 1, check=False)[1]
        rj, rm = self.joint_radius, self.motor_radius
        return JointTorqueDerivatives(
            d_q=rj**2 * (F1[0] + F1[1]), d_alpha=rj * rm * F1[0], d_beta=-rj * rm * F1[1]
        )

    def commanded_link_position(self, x: ArrayLike) -> FloatArray:
        """Link position q̄ the motors command, where φ(q̄; α, β) = 0, in [rad], ``(n,)``.

        For a strictly increasing law (every built-in one in its working range) F(ε_α) =
        F(ε_β) only when ε_α = ε_β, so by eqs. 37-38 q̄ = r_m(β − α)/(2r_j): the equilibrium
        the motors set without gravity or load.
        """
        s = self.split(x)
        return np.asarray(self.motor_radius * (s.beta - s.alpha) / (2.0 * self.joint_radius))

    def working_range_violation(self, x: FloatArray) -> str | None:
        """Which joint, motor and deflection leave the elements' working range, or ``None``."""
        eps = self._eps(np.asarray(x, dtype=float))
        inside = (eps > self._lower) & (eps < self._upper)
        if inside.all():
            return None
        names = self.arm.joint_names
        meaning = self.spring.bound_meaning
        parts = []
        for side, j in zip(*np.nonzero(~inside), strict=True):
            lo, hi, e = self._lower[side, j], self._upper[side, j], eps[side, j]
            motor = "αβ"[side]
            why = meaning[0] if e <= lo else meaning[1]
            parts.append(
                f"joint {names[j]!r} (index {j}), motor {motor}: deflection ε_{motor} = "
                f"{e:.6g} m outside the working range ({lo:.6g}, {hi:.6g}) m ({why})"
            )
        return "; ".join(parts) + f" of {self.spring!r}"

    # -- dynamics (eqs. 1-3, 7-10) -------------------------------------------------------------
    def dynamics(
        self, x: ArrayLike, u: ArrayLike | None = None, wrench: ArrayLike | None = None
    ) -> FloatArray:
        """State derivative ẋ = f(x) + g(x)u (Palli eqs. 7-10) plus the tool wrench, ``(6n,)``.

        Args:
            x: State ``[q, q̇, α, α̇, β, β̇]``, shape ``(6n,)``.
            u: Motor torques ``[τ_α, τ_β]`` in [N·m], shape ``(2n,)``; ``None`` for zero.
            wrench: External wrench h = ``[f, τ]`` in [N] and [N·m] at the tool frame origin,
                world-aligned axes, shape ``(6,)``.
        """
        # Same contract as ActuatedRobot.dynamics, fused: x and u are copied into the work
        # vector y, and one matrix product gives the state and input terms of ẋ and, in its
        # last entry, the finiteness check of x and u.
        n, nx, yx, yu, edot, z, func, z2, yh2, hdot, y, aba, model, data = self._hot_dyn
        if not (type(x) is np.ndarray and x.dtype == _F64 and x.shape == (nx,)):
            x = as_vector("x", x, nx)
        yx[...] = x
        if u is None:
            yu[...] = 0.0
        else:
            if not (type(u) is np.ndarray and u.dtype == _F64 and u.shape == (2 * n,)):
                u = as_vector("u", u, 2 * n)
            yu[...] = u
        if func is not None:
            edot(x, out=z)
            func(z2, yh2)
        dx_check = hdot(y)
        if not math.isfinite(dx_check[nx]):
            as_vector("x", x, nx)  # name the argument that carried the non-finite value
            if u is not None:
                as_vector("u", u, 2 * n)
            raise InvalidArgument(
                f"`x` {short_repr(x)} gives non-finite transmission forces (the elements "
                "overflow): a runaway state"
            )
        dx = dx_check[:nx]
        tau = dx[n : 2 * n]
        if wrench is not None:
            tau = tau + self.external_torque(x[:n], wrench)
        dx[n : 2 * n] = aba(model, data, x[:n], x[n : 2 * n], tau, _WORLD)
        return dx

    def state_derivative(
        self, x: FloatArray, w: FloatArray, tau_ext: FloatArray | None = None
    ) -> FloatArray:
        """ẋ for a checked state (unchecked, see the base class): one fused product and ABA."""
        n, yx, edot, z, func, z2, yh2, hdot, y, aba, model, data = self._hot_rhs
        yx[...] = x
        if func is not None:
            edot(x, out=z)
            func(z2, yh2)
        dx = hdot(y)
        dx += w
        tau = dx[n : 2 * n]
        if tau_ext is not None:
            tau = tau + tau_ext
        dx[n : 2 * n] = aba(model, data, x[:n], x[n : 2 * n], tau, _WORLD)
        return dx

    def batch_derivative(self) -> BatchDerivative:
        """The fused product of :meth:`state_derivative` for many states (Palli eqs. 1-3, 37-42),
        the link accelerations left to the caller's ABA."""
        return BatchDerivative(batch_evaluate(self._fused), True)

    def model_parameters(self) -> dict[str, Any]:
        """``spring`` and the arrays of ``variant_parameters`` (``motor_inertia`` and
        ``motor_damping`` per motor, ``(2n,)``)."""
        arrays = {k: getattr(self, k).copy() for k in self.variant_parameters[1:]}
        return {"spring": self.spring, **arrays}

    def linearize(self, x: ArrayLike, u: ArrayLike | None = None) -> Linearization:
        """Analytic ∂ẋ/∂x and ∂ẋ/∂u (Pinocchio's ABA derivatives and F', chain rule).

        Friction-free: the damping D, B_m is in the model, dry friction only in the simulator.
        """
        xv = self.check_state(x)
        self.check_input(u)  # the dynamics are affine in u: B does not depend on it
        n = self.n
        q, dq, al, dal, be, dbe = (slice(i * n, (i + 1) * n) for i in range(6))
        eps = self._eps(xv)
        F, F1 = self.spring.derivatives(eps, 1, check=False)
        rj, rm, jm = self.joint_radius, self.motor_radius, self.motor_inertia
        tau = -rj * (F[0] - F[1]) - self.link_damping * xv[dq]
        ddq_dq, ddq_dv, Minv = self.aba_derivatives(xv[q], xv[dq], tau)
        S = rj**2 * (F1[0] + F1[1])
        A = np.zeros((self.nx, self.nx))
        A[q, dq] = np.eye(n)
        # q̈ = ABA(q, q̇, τ) with τ = −φ(q, α, β) − D q̇: ∂q̈/∂τ = M⁻¹ and ∂τ/∂q = −S (diagonal).
        A[dq, q] = ddq_dq - Minv * S[None, :]
        A[dq, dq] = ddq_dv - Minv * self.link_damping[None, :]
        A[dq, al] = -Minv * (rj * rm * F1[0])[None, :]
        A[dq, be] = Minv * (rj * rm * F1[1])[None, :]
        A[al, dal] = np.eye(n)
        A[dal, q] = np.diag(-rm * rj * F1[0] / jm[:n])
        A[dal, al] = np.diag(-(rm**2) * F1[0] / jm[:n])
        A[dal, dal] = np.diag(-self.motor_damping[:n] / jm[:n])
        A[be, dbe] = np.eye(n)
        A[dbe, q] = np.diag(rm * rj * F1[1] / jm[n:])
        A[dbe, be] = np.diag(-(rm**2) * F1[1] / jm[n:])
        A[dbe, dbe] = np.diag(-self.motor_damping[n:] / jm[n:])
        B = np.zeros((self.nx, self.nu))
        B[dal, :n] = np.diag(1.0 / jm[:n])
        B[dbe, n:] = np.diag(1.0 / jm[n:])
        return Linearization(A=A, B=B)

    def elastic_potential(self, x: ArrayLike) -> float:
        """Σ P(ε_α) + P(ε_β) over the joints in [J] (P = ∫F, the elements' potential)."""
        return float(np.sum(self.spring.potential(self._eps(self.check_state(x)))))

    def __repr__(self) -> str:
        return f"AntagonisticRobot({self.name!r}, n={self.n}, spring={self.spring!r})"
