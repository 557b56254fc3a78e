"""Spong's reduced elastic-joint model (Zollo et al. 2005, eqs. 1-2 and 40).

Link equation ``M(q)q̈ + S(q,q̇)q̇ + g(q) + K(q − Cθ) + D_q q̇ = J(q)ᵀh`` and motor equation
``Bθ̈ + Cᵀ K(Cθ − q) + D_θ θ̇ = u``, with K the diagonal joint stiffness, B the diagonal
(reflected) rotor inertia (the paper's I), D_q, D_θ viscous damping, and C a constant
motor-to-joint coupling matrix for cable-driven arms (C = I when motors act on their own
joint). The coupling is power-consistent: joint-side motor positions are θ_j = Cθ and the
elastic torque reaches the motors through Cᵀ, so q̇ᵀ τ_link + θ̇ᵀ τ_motor = −d/dt(elastic
energy). The state is ``x = [q, q̇, θ, θ̇]``. The module also gives the energy, the rest state
θ = C⁻¹(q + K⁻¹g(q)) and its inverse (the link position at rest for given motors).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_matrix, as_vector, per_joint, short_repr
from ..arm import Arm
from ..errors import ElasticPinError, InvalidArgument
from .base import ActuatedRobot, Linearization
from .friction import Friction

__all__ = ["ElasticJointRobot", "ElasticJointState"]

_aba = pin.aba
_WORLD = pin.Convention.WORLD


class ElasticJointState(NamedTuple):
    """The four blocks of an elastic-joint state, each shape ``(n,)``.

    Attributes:
        q: Link positions in [rad].
        dq: Link velocities in [rad/s].
        theta: Motor positions θ in [rad] (their joint-side positions are Cθ).
        dtheta: Motor velocities θ̇ in [rad/s].
    """

    q: FloatArray
    dq: FloatArray
    theta: FloatArray
    dtheta: FloatArray


class ElasticJointRobot(ActuatedRobot):
    """An arm with one elastic transmission and one motor per joint.

    Args:
        arm: The rigid arm (its ``model.armature`` must be zero).
        stiffness: Joint stiffness K in [N·m/rad], positive, scalar or shape ``(n,)``.
        motor_inertia: Rotor inertia B reflected through the gear in [kg·m²], positive,
            scalar or shape ``(n,)``.
        motor_damping: Viscous friction D_θ on the motors in [N·m·s/rad], non-negative.
        link_damping: Viscous friction D_q on the joints in [N·m·s/rad], non-negative.
        coupling: Constant motor-to-joint matrix C, shape ``(n, n)``, invertible; ``None``
            for the identity (no coupling).
        name: Label of the robot.
        joint_friction: Dry friction of the joint bearings on q
            (:class:`~elastic_pin.models.friction.Friction`, constants scalar or ``(n,)``), or
            ``None``. Only the simulator applies it, not :meth:`dynamics`.
        motor_friction: Dry friction of the motors on θ (constants scalar or ``(n,)``), or
            ``None``; simulator only, like ``joint_friction``.
    """

    record_kind = "ElasticJointRobot"
    variant_parameters = ("stiffness", "motor_inertia", "motor_damping", "link_damping")

    def __init__(
        self,
        arm: Arm,
        stiffness: ArrayLike,
        motor_inertia: ArrayLike,
        motor_damping: ArrayLike = 0.0,
        link_damping: ArrayLike = 0.0,
        coupling: ArrayLike | None = None,
        *,
        name: str | None = None,
        joint_friction: Friction | None = None,
        motor_friction: Friction | None = None,
    ) -> None:
        self.attach(arm, name, ("q", "dq", "theta", "dtheta"), ("theta",))
        self.attach_friction(joint_friction, motor_friction)
        n = arm.nv
        self.joint_stiffness = per_joint("stiffness", stiffness, n, positive=True)
        self.motor_inertia = per_joint("motor_inertia", motor_inertia, n, positive=True)
        self.motor_damping = per_joint("motor_damping", motor_damping, n, nonnegative=True)
        self.link_damping = per_joint("link_damping", link_damping, n, nonnegative=True)
        if coupling is None:
            self.coupling: FloatArray | None = None
            C = np.eye(n)
        else:
            C = as_matrix("coupling", coupling, (n, n))
            cond = np.linalg.cond(C)
            if not np.isfinite(cond) or cond > 1e12:
                raise InvalidArgument(f"`coupling` must be invertible, got condition {cond:.3g}")
            self.coupling = C
        self._C = C
        self._Cinv = np.linalg.inv(C)
        K = np.diag(self.joint_stiffness)
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            Binv = np.diag(1.0 / self.motor_inertia)
        # Everything in ẋ that is linear in x, laid out so one product gives
        # [q̇, τ_link (fed to ABA), θ̇, θ̈ without u].
        L = np.zeros((self.nx, self.nx))
        q, dq, th, dth = (slice(i * n, (i + 1) * n) for i in range(4))
        L[q, dq] = np.eye(n)
        L[dq, q] = -K
        L[dq, dq] = -np.diag(self.link_damping)
        L[dq, th] = K @ C
        L[th, dth] = np.eye(n)
        with np.errstate(over="ignore", invalid="ignore"):
            L[dth, q] = Binv @ C.T @ K
            L[dth, th] = -Binv @ C.T @ K @ C
            L[dth, dth] = -Binv @ np.diag(self.motor_damping)
        if not np.all(np.isfinite(L)):  # e.g. K = 1e300 over B = 1e-300
            raise InvalidArgument(
                f"`stiffness` {short_repr(self.joint_stiffness)} over `motor_inertia` "
                f"{short_repr(self.motor_inertia)} (with `motor_damping` and `coupling`) "
                "overflows the motor dynamics B⁻¹CᵀK: not a float; use SI units"
            )
        L.setflags(write=False)
        self._L = L
        self._inv_b = 1.0 / self.motor_inertia
        # Cached for state_derivative, the simulator's inner call (saves the `n` property and
        # attribute chains on every call).
        self._model = arm.model
        self._data = arm.data
        self._q_block = q
        self._v_block = dq
        self._motor_accelerations = dth

    # -- state ----------------------------------------------------------------------------
    def state(
        self,
        q: ArrayLike,
        dq: ArrayLike | None = None,
        theta: ArrayLike | None = None,
        dtheta: ArrayLike | None = None,
    ) -> FloatArray:
        """Stack ``[q, q̇, θ, θ̇]``; velocities default to zero, θ to the rest value for q."""
        n = self.n
        qv = as_vector("q", q, n)
        dqv = np.zeros(n) if dq is None else as_vector("dq", dq, n)
        thv = self.rest_motor_position(qv) if theta is None else as_vector("theta", theta, n)
        dthv = np.zeros(n) if dtheta is None else as_vector("dtheta", dtheta, n)
        return np.concatenate((qv, dqv, thv, dthv))

    def split(self, x: ArrayLike) -> ElasticJointState:
        """The blocks ``(q, q̇, θ, θ̇)`` of a state, as copies."""
        xv = self.check_state(x)
        n = self.n
        return ElasticJointState(xv[:n], xv[n : 2 * n], xv[2 * n : 3 * n], xv[3 * n :])

    def motor_to_joint(self, theta: ArrayLike) -> FloatArray:
        """Motor positions expressed in joint coordinates, θ_j = Cθ, shape ``(n,)``."""
        return self._C @ as_vector("theta", theta, self.n)

    def joint_to_motor(self, theta_joint: ArrayLike) -> FloatArray:
        """Motor positions for given joint-side positions, θ = C⁻¹θ_j, shape ``(n,)``."""
        return self._Cinv @ as_vector("theta_joint", theta_joint, self.n)

    def motor_torque(self, joint_torque: ArrayLike) -> FloatArray:
        """Motor torques u = Cᵀτ_j that deliver the joint-side torques τ_j (same power)."""
        return self._C.T @ as_vector("joint_torque", joint_torque, self.n)

    @property
    def motor_to_joint_matrix(self) -> FloatArray:
        """The coupling C, shape ``(n, n)`` (the identity without coupling), read-only copy."""
        C = self._C.copy()
        C.setflags(write=False)
        return C

    def model_parameters(self) -> dict[str, Any]:
        """``stiffness``, ``motor_inertia``, ``motor_damping``, ``link_damping``, ``coupling``."""
        return {
            "stiffness": self.joint_stiffness.copy(),
            "motor_inertia": self.motor_inertia.copy(),
            "motor_damping": self.motor_damping.copy(),
            "link_damping": self.link_damping.copy(),
            "coupling": None if self.coupling is None else self.coupling.copy(),
        }

    # -- dynamics (Zollo eqs. 1, 2, 40) -------------------------------------------------------
    @classmethod
    def batch_input_terms(
        cls, robots: Sequence[ActuatedRobot]
    ) -> Callable[[FloatArray], FloatArray]:
        """Every member's :meth:`input_term` at once, ``(B, n) → (B, 4n)`` (its u·(1/B))."""
        first = robots[0]
        n = first.n
        factor = 1.0 / np.array([r.motor_inertia for r in robots])
        w = np.zeros((len(robots), first.nx))

        def terms(u: FloatArray) -> FloatArray:
            w[:, 3 * n :] = u * factor
            return w

        return terms

    def input_term(self, u: FloatArray) -> FloatArray:
        """The input's contribution to ẋ: B⁻¹u on the motor accelerations, shape ``(4n,)``."""
        w = np.zeros(self.nx)
        np.multiply(u, self._inv_b, out=w[self._motor_accelerations])
        return w

    def state_derivative(
        self, x: FloatArray, w: FloatArray, tau_ext: FloatArray | None = None
    ) -> FloatArray:
        """ẋ = L x + w with the link accelerations from ABA (unchecked; see the base class)."""
        v = self._v_block
        dx = self._L.dot(x)  # the same product as `@`, with less call overhead
        dx += w
        if tau_ext is not None:
            dx[v] += tau_ext
        dx[v] = _aba(self._model, self._data, x[self._q_block], x[v], dx[v], _WORLD)
        return dx

    def unchecked_dynamics(
        self, x: FloatArray, u: FloatArray, tau_ext: FloatArray | None = None
    ) -> FloatArray:
        """ẋ = L x + B⁻¹u with the link accelerations from ABA: :meth:`state_derivative` with
        the input term added in place (unchecked; see the base class)."""
        v = self._v_block
        dx = self._L.dot(x)
        motor_accelerations = dx[self._motor_accelerations]  # a view: added to in place
        motor_accelerations += u * self._inv_b
        if tau_ext is not None:
            dx[v] += tau_ext
        dx[v] = _aba(self._model, self._data, x[self._q_block], x[v], dx[v], _WORLD)
        return dx

    def linear_part(self) -> FloatArray:
        """L of ẋ = L x + w (link accelerations from ABA): the model is linear but for M(q).

        The rows of q̇ hold the joint torque −K(q − Cθ) − D_q q̇ that ABA receives.
        """
        return self._L

    # -- the transmissions -------------------------------------------------------------------
    def joint_torque(self, x: ArrayLike) -> FloatArray:
        """Elastic torque in the link equation, K(q − Cθ) in [N·m], shape ``(n,)``.

        The sign is the papers' (Zollo eq. 1, Palli eq. 1): M q̈ + S q̇ + g + K(q − Cθ) = Jᵀh,
        so the spring pushes the links with −K(q − Cθ); at rest it equals −g(q).
        """
        q, _, theta, _ = self.split(x)
        return self.joint_stiffness * (q - self._C @ theta)

    def stiffness(self, x: ArrayLike) -> FloatArray:
        """Joint stiffness ∂(joint torque)/∂q = K in [N·m/rad], shape ``(n,)`` (constant)."""
        self.check_state(x)
        return self.joint_stiffness.copy()

    def commanded_link_position(self, x: ArrayLike) -> FloatArray:
        """The joint-side motor positions θ_j = Cθ in [rad], where the spring is unloaded."""
        return self._C @ self.split(x).theta

    def elastic_potential(self, x: ArrayLike) -> float:
        """½(q − Cθ)ᵀK(q − Cθ) in [J]."""
        q, _, theta, _ = self.split(x)
        deflection = q - self._C @ theta
        return 0.5 * float(deflection @ (self.joint_stiffness * deflection))

    def linearize(self, x: ArrayLike, u: ArrayLike | None = None) -> Linearization:
        """Analytic ∂ẋ/∂x and ∂ẋ/∂u from Pinocchio's ABA derivatives.

        Friction-free: the damping D_q, D_θ is in the model, dry friction only in the simulator.
        """
        xv = self.check_state(x)
        uv = self.check_input(u)
        n = self.n
        L = self._L
        tau = L[n : 2 * n] @ xv
        dq_q, dq_v, Minv = self.aba_derivatives(xv[:n], xv[n : 2 * n], tau)
        A = L.copy()
        # q̈ = ABA(q, q̇, τ(x)) with τ linear in x: chain rule through ∂q̈/∂τ = M⁻¹.
        A[n : 2 * n] = Minv @ L[n : 2 * n]
        A[n : 2 * n, :n] += dq_q
        A[n : 2 * n, n : 2 * n] += dq_v
        B = np.zeros((self.nx, self.nu))
        B[3 * n :] = np.diag(self._inv_b)
        del uv  # the dynamics are affine in u
        return Linearization(A=A, B=B)

    # -- static equilibria ------------------------------------------------------------------
    def rest_motor_position(self, q: ArrayLike) -> FloatArray:
        """Motor positions holding the link still at q: θ = C⁻¹(q + K⁻¹g(q)), shape ``(n,)``."""
        qv = as_vector("q", q, self.n)
        return self._Cinv @ (qv + self.arm.gravity(qv) / self.joint_stiffness)

    def rest_state(self, q: ArrayLike) -> FloatArray:
        """The static equilibrium state with links at q, zero velocities, shape ``(4n,)``.

        It is an equilibrium under the holding torque :meth:`rest_torque` (a motor must push
        against the spring that carries gravity).
        """
        return self.state(q)

    def rest_torque(self, q: ArrayLike) -> FloatArray:
        """Motor torques holding :meth:`rest_state`: u = Cᵀ g(q) in [N·m], shape ``(n,)``."""
        return self._C.T @ self.arm.gravity(as_vector("q", q, self.n))

    def rest_link_position(
        self,
        theta: ArrayLike,
        *,
        method: str = "newton",
        tol: float = 1e-12,
        max_iter: int = 100,
        initial_guess: ArrayLike | None = None,
    ) -> FloatArray:
        """Link position q̄ at rest for motor positions θ: solves q̄ + K⁻¹g(q̄) = Cθ.

        Args:
            theta: Motor positions in [rad], shape ``(n,)``.
            method: ``"newton"`` (quadratic convergence, uses ∂g/∂q) or ``"fixed_point"``
                (q̄ ← Cθ − K⁻¹g(q̄), a contraction when min K > α of Zollo eq. 3).
            tol: Stop when the residual's max-norm is below ``tol`` in [rad].
            max_iter: Iteration limit.
            initial_guess: Start of the iteration; default Cθ.

        Raises:
            ElasticPinError: The iteration did not converge (the rest position may not be
                unique when the stiffness is below the gravity bound α).
        """
        th = self._C @ as_vector("theta", theta, self.n)
        q = (
            th.copy()
            if initial_guess is None
            else as_vector("initial_guess", initial_guess, self.n)
        )
        if method not in ("newton", "fixed_point"):
            raise InvalidArgument(f"`method` must be 'newton' or 'fixed_point', got {method!r}")
        Kinv = 1.0 / self.joint_stiffness
        return _rest_iteration(self.arm, Kinv, th, q, method, tol, max_iter, theta)

    def stiff_limit_mass_matrix(self, q: ArrayLike) -> FloatArray:
        """Inertia of the rigid-joint limit K → ∞: M(q) + C⁻ᵀ B C⁻¹ in [kg·m²]."""
        return self.arm.mass_matrix(q) + self._Cinv.T @ np.diag(self.motor_inertia) @ self._Cinv

    def __repr__(self) -> str:
        return f"ElasticJointRobot({self.name!r}, n={self.n}, K={self.joint_stiffness})"


def _rest_iteration(
    arm: Arm,
    Kinv: FloatArray,
    th: FloatArray,
    q: FloatArray,
    method: str,
    tol: float,
    max_iter: int,
    theta: ArrayLike,
) -> FloatArray:
    """Solve q + K⁻¹g(q) = θ_j = Cθ from q (:meth:`ElasticJointRobot.rest_link_position`)."""
    eye = np.eye(len(q))
    residual = np.inf
    for _ in range(max_iter):
        r = q + Kinv * arm.gravity(q) - th
        residual = float(np.max(np.abs(r)))
        if residual < tol:
            return q
        if method == "newton":
            jac = eye + Kinv[:, None] * arm.gravity_jacobian(q)
            q = q - np.linalg.solve(jac, r)
        else:
            q = q - r
    raise ElasticPinError(
        f"rest_link_position did not converge for `theta` {np.asarray(theta)} with method "
        f"{method!r}: residual {residual:.3g} after {max_iter} iterations"
    )
