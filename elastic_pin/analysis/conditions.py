"""Sharper conditions on the closed-loop equilibria than Zollo's eq. 16 (Zollo et al. 2005,
eqs. 8-9, 14-18; Tomei 1991).

- :func:`joint_space_margin`: for the joint-space law with constant gravity compensation
  (Tomei's law, Zollo eq. 6 with x(q) = q) θ is eliminated from the rest equations, which leave
  K_s (q_d − q) = g(q) − g(q_d) with the series stiffness K_s = (K_P⁻¹ + K⁻¹)⁻¹; λ_min(K_s) > α
  proves the equilibrium unique, a condition weaker than λ_min(K̄) > α;
- :func:`null_space_stiffness`: for a redundant task (m < n) the closed-loop stiffness along the
  self-motion J(q_d) v = 0 is NᵀGN (constant compensation) with G = ∂g/∂q(q_d), or zero
  (on-line compensation); a negative eigenvalue proves the desired equilibrium unstable.

Both are on the smooth, friction-free model without joint stops.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import null_space

from .._validation import FloatArray, nonnegative_scalar
from ..errors import InvalidArgument
from ..models.elastic_joint import ElasticJointRobot
from .gravity_bound import certified_gravity_bound
from .laws import RegulationLaw, as_regulation_law

__all__ = [
    "JointSpaceMargin",
    "NullSpaceStiffness",
    "is_joint_space_law",
    "joint_space_margin",
    "null_space_stiffness",
]


def is_joint_space_law(controller: RegulationLaw) -> bool:
    """Whether the law's task map is x(q) = q: e(q) = q_d − q with Jacobian the identity.

    Checked on the law's :meth:`~elastic_pin.analysis.RegulationLaw.task_error` at q_d and at
    one displaced configuration (to 1e-12 relative).
    """
    law = as_regulation_law(controller)
    n = law.robot.n
    t = float(law.t_end)
    eye = np.eye(n)
    delta = np.linspace(0.1, 0.2, n)
    for q in (law.q_d, law.q_d + delta):
        e, J = law.task_error(t, np.asarray(q, dtype=float))
        e = np.asarray(e, dtype=float)
        J = np.asarray(J, dtype=float)
        if e.shape != (n,) or J.shape != (n, n) or not np.allclose(J, eye, rtol=0, atol=1e-12):
            return False
        if not np.allclose(e, law.q_d - q, rtol=0, atol=1e-12 * (1 + np.abs(q).max())):
            return False
    return True


@dataclass(frozen=True)
class JointSpaceMargin:
    """The condition λ_min(K_s) > α for the joint-space law with constant compensation.

    Attributes:
        series_stiffness: K_s = (K_P⁻¹ + K⁻¹)⁻¹ in [N·m/rad], shape ``(n, n)``.
        lambda_min: Smallest eigenvalue of K_s in [N·m/rad].
        alpha: The gravity bound used in [N·m/rad].
        margin: ``lambda_min − alpha``; positive proves the equilibrium unique.
    """

    series_stiffness: FloatArray
    lambda_min: float
    alpha: float
    margin: float


def joint_space_margin(
    robot: ElasticJointRobot, controller: RegulationLaw, alpha: float | None = None
) -> JointSpaceMargin:
    """λ_min(K_s) − α for Tomei's law u = K_P(q_d − θ̃) − K_D θ̇ + g(q_d), θ̃ = θ_j − K⁻¹g(q_d).

    Derivation. At rest the link equation gives θ_j = q + K⁻¹g(q) (eq. 8) and the motor
    equation u = Cᵀg(q) (eq. 9), i.e. K_P(q_d − θ̃) + g(q_d) = g(q) with
    θ̃ = q + K⁻¹(g(q) − g(q_d)). With e = q_d − q and Δ = g(q) − g(q_d) this is
    K_P e = (I + K_P K⁻¹) Δ, so K_s e = Δ with K_s = (I + K_P K⁻¹)⁻¹K_P = (K_P⁻¹ + K⁻¹)⁻¹, the
    stiffness of K_P and K in series (symmetric positive definite). Two equilibria q₁, q₂ give
    K_s (q₂ − q₁) = g(q₁) − g(q₂), so λ_min(K_s)‖q₁ − q₂‖ ≤ α‖q₁ − q₂‖: when λ_min(K_s) > α,
    q₁ = q₂, and q_d is the only equilibrium. This is Tomei's (1991) condition with the motor
    position eliminated; it is weaker than Zollo's λ_min(K̄) > α (eq. 16): for scalar k and p,
    k p/(k + p) ≥ λ_min([[k, −k], [−k, k + p]]) (0.5p against (3 − √5)p/2 ≈ 0.38p when k = p,
    p against p/2 when k ≫ p), and in general, since K_s = K − K(K + K_P)⁻¹K is the Schur
    complement of K̄, λ_min(K_s) ≥ λ_min(K̄). With α the bound over a convex box
    (:func:`~elastic_pin.analysis.box_gravity_bound`), uniqueness holds among the equilibria in
    that box.

    Args:
        robot: The robot the law runs on.
        controller: A joint-space :class:`~elastic_pin.analysis.RegulationLaw` with
            ``gravity="constant"`` (``control.JointPD``).
        alpha: Gravity bound to use; default :func:`~elastic_pin.analysis.certified_gravity_bound`.

    Raises:
        InvalidArgument: The law is not joint-space or does not use constant compensation.
    """
    law = as_regulation_law(controller)
    if law.gravity != "constant":
        raise InvalidArgument(
            f"`controller` must use gravity='constant' (Tomei's law), got {law.gravity!r}; "
            "uniqueness_margin is global for the on-line joint-space law"
        )
    if not is_joint_space_law(law):
        raise InvalidArgument(
            "`controller` must be a joint-space law (e = q_d − q, Jacobian the identity), got "
            f"{type(controller).__name__}"
        )
    K = np.diag(robot.joint_stiffness)
    KP = np.asarray(law.K_P, dtype=float)
    Ks = np.linalg.inv(np.linalg.inv(KP) + np.linalg.inv(K))
    Ks = 0.5 * (Ks + Ks.T)
    lam = float(np.linalg.eigvalsh(Ks).min())
    a = certified_gravity_bound(robot.arm) if alpha is None else nonnegative_scalar("alpha", alpha)
    return JointSpaceMargin(series_stiffness=Ks, lambda_min=lam, alpha=a, margin=lam - a)


@dataclass(frozen=True)
class NullSpaceStiffness:
    """The closed-loop stiffness along the self-motion of a redundant task at q_d.

    Attributes:
        basis: N, an orthonormal basis of the null space of J(q_d), shape ``(n, n − m)``.
        gravity_hessian: Eigenvalues of NᵀGN in [N·m/rad], G = ∂g/∂q(q_d), ascending.
        stiffness: Eigenvalues of the stiffness the closed loop has along N in [N·m/rad]:
            NᵀGN for constant compensation, zeros for on-line compensation.
        prediction: ``"unstable"`` (a negative stiffness), ``"marginal"`` (zero to first
            order), ``"held"`` (all positive) or ``"no self-motion"`` (m = n).
    """

    basis: FloatArray
    gravity_hessian: FloatArray
    stiffness: FloatArray
    prediction: str


def null_space_stiffness(
    robot: ElasticJointRobot, controller: RegulationLaw, tol: float = 1e-9
) -> NullSpaceStiffness:
    """Whether the self-motion J(q_d) v = 0 is held at the desired equilibrium.

    Derivation. The closed loop of eqs. 6 / 26 is a mechanical system with the potential P of
    eq. 18 / 34 and damping diag(link_damping, motor_damping + K_D). At (q_d, θ_d), where e = 0,
    the Hessian of P in (q, θ_j) is H = [[K + G, −K], [−K, K + JᵀK_P J − G']] with G = ∂g/∂q at
    q_d (``robot.arm.gravity_jacobian``, the Hessian of U_g) and G' = G for on-line
    compensation (the −U_g(θ̃) term of eq. 34), G' = 0 for constant compensation. For v with
    J v = 0 the direction (v, v) (links and motors moving together along the self-motion)
    gives (v, v)ᵀH(v, v) = vᵀGv − vᵀG'v: NᵀGN with constant compensation, 0 on-line. A
    negative eigenvalue of NᵀGN makes H indefinite, and with positive definite damping a
    mechanical system has as many eigenvalues with positive real part as its stiffness has
    negative eigenvalues (the inertia theorem of damped systems; Kelvin-Tait-Chetaev), so
    (q_d, θ_d) is unstable: Zollo's law adds no null-space stiffness to hold a self-motion that
    gravity pulls down. "held" is necessary for stability, not sufficient (H may have other
    negative directions: see :func:`~elastic_pin.analysis.lyapunov_hessian`); "marginal" says
    the linearization decides nothing along N.

    Args:
        robot: The robot the law runs on.
        controller: A :class:`~elastic_pin.analysis.RegulationLaw` with ``gravity``
            ``"constant"`` or ``"online"``.
        tol: Stiffness below ``-tol`` [N·m/rad] counts as negative, within ``tol`` as zero.

    Raises:
        InvalidArgument: For ``gravity="static"`` (no potential P in the paper).
    """
    law = as_regulation_law(controller)
    if law.gravity == "static":
        raise InvalidArgument("`controller` uses gravity='static': Zollo gives no P for it")
    tol = nonnegative_scalar("tol", tol)
    _, J = law.task_error(float(law.t_end), law.q_d)
    N = null_space(np.asarray(J, dtype=float))
    G = robot.arm.gravity_jacobian(law.q_d)
    NGN = N.T @ (0.5 * (G + G.T)) @ N
    hess = np.linalg.eigvalsh(NGN) if N.shape[1] else np.zeros(0)
    stiffness = hess if law.gravity == "constant" else np.zeros_like(hess)
    if N.shape[1] == 0:
        prediction = "no self-motion"
    elif stiffness.min() < -tol:
        prediction = "unstable"
    elif stiffness.min() <= tol:
        prediction = "marginal"
    else:
        prediction = "held"
    return NullSpaceStiffness(
        basis=N, gravity_hessian=hess, stiffness=stiffness, prediction=prediction
    )
