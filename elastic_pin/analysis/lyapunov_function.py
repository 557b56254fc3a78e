"""The Lyapunov function of the regulation laws (Zollo et al. 2005, eqs. 18-22 and 34-36).

V = ½q̇ᵀMq̇ + ½θ̇ᵀBθ̇ + P(q, θ) − P(q_d, θ_d), with the potential P of eq. 18 for constant
gravity compensation and of eq. 34 for on-line compensation at θ̃. Along the closed loop its
rate is −θ̇ᵀK_Dθ̇ (eqs. 22, 36) minus the mechanical damping losses; LaSalle's principle then
gives convergence to (q_d, θ_d) when it is the unique equilibrium. The model is friction-free:
viscous damping is in it, dry friction only in the simulator (its power is never positive, so V
still does not rise there, but a joint may stick short of (q_d, θ_d)). :func:`lyapunov_hessian`
checks what the paper assumes of V (eq. 21): that it is positive definite at the equilibrium.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._validation import FloatArray
from ..errors import InvalidArgument
from .laws import RegulationLaw, as_regulation_law

__all__ = ["LyapunovHessian", "lyapunov", "lyapunov_hessian", "shaping_potential"]


def lyapunov(controller: RegulationLaw, x: ArrayLike, t: float | None = None) -> float:
    """V(x) of Zollo eq. 18 (constant gravity) or eq. 35 (on-line), minus P(q_d, θ_d), in [J].

    V = ½q̇ᵀMq̇ + ½θ̇ᵀBθ̇ + P(q, θ) − P(q_d, θ_d) with
    P = ½(q − θ)ᵀK(q − θ) + ½eᵀK_P e + U_g(q) − θᵀg(q_d)   (constant, eq. 18) or
    P = ½(q − θ)ᵀK(q − θ) + ½eᵀK_P e + U_g(q) − U_g(θ̃)     (on-line, eq. 34),
    θ in joint coordinates, e = x_d − x(θ̃) (Cartesian) or q_d − θ̃ (joint space): the law's
    task error at θ̃.

    Args:
        controller: A :class:`~elastic_pin.analysis.RegulationLaw` (its robot is used).
        x: The state, shape ``(4n,)``.
        t: Time at which the law's target is read [s]; default its ``t_end``.

    Raises:
        InvalidArgument: For ``gravity="static"``, for which the paper gives no V.
    """
    law = as_regulation_law(controller)
    robot = law.robot
    if law.gravity == "static":
        raise InvalidArgument("`controller` uses gravity='static': Zollo gives no V for it")
    xv = robot.check_state(x)
    q, dq, theta, dtheta = robot.split(xv)
    tt = float(law.t_end) if t is None else float(t)
    kinetic = robot.arm.kinetic_energy(q, dq) + 0.5 * float(
        dtheta @ (robot.motor_inertia * dtheta)
    )
    return (
        kinetic
        + shaping_potential(law, q, robot.motor_to_joint(theta), tt)
        - shaping_potential(law, law.q_d, law.theta_d, tt)
    )


def shaping_potential(
    law: RegulationLaw, q: FloatArray, theta_joint: FloatArray, t: float
) -> float:
    """P(q, θ) of Zollo eq. 18 (constant compensation) or eq. 34 (on-line), in [J].

    Args:
        law: The regulation law, ``gravity`` ``"constant"`` or ``"online"``.
        q: Link positions in [rad], shape ``(n,)``.
        theta_joint: Motor positions in joint coordinates θ_j = Cθ in [rad], shape ``(n,)``.
        t: Time at which the law's target is read [s].
    """
    robot = law.robot
    arm = robot.arm
    K = robot.joint_stiffness
    theta_tilde = law.gravity_biased_motor_position(theta_joint)
    e, _ = law.task_error(t, theta_tilde)
    d = q - theta_joint
    P = 0.5 * float(d @ (K * d)) + 0.5 * float(e @ law.K_P @ e) + arm.potential_energy(q)
    if law.gravity == "constant":
        return P - float(theta_joint @ law.g_d)
    return P - float(pin.computePotentialEnergy(arm.model, arm.data, theta_tilde))


@dataclass(frozen=True)
class LyapunovHessian:
    """The Hessian of V at the desired equilibrium (q_d, 0, θ_d, 0) (Zollo eq. 21).

    Attributes:
        hessian: ∂²V/∂x² in the state coordinates x = (q, q̇, θ, θ̇), shape ``(4n, 4n)``.
        potential: ∂²P/∂(q, θ_j)² with θ_j = Cθ, shape ``(2n, 2n)`` [N·m/rad].
        min_eigenvalue: Smallest eigenvalue of ``potential`` in [N·m/rad] (the kinetic blocks
            M(q_d) and B are always positive definite).
        positive_definite: ``min_eigenvalue > 0``, V has a strict minimum there.
    """

    hessian: FloatArray
    potential: FloatArray
    min_eigenvalue: float
    positive_definite: bool


def lyapunov_hessian(controller: RegulationLaw) -> LyapunovHessian:
    """Hessian of :func:`lyapunov` at (q_d, 0, θ_d, 0), analytic, and whether V is positive
    definite there (what Zollo's eq. 21 assumes, derived from eq. 16 only for m = n).

    Derivation. At the equilibrium e = 0 and the velocities vanish, so ∂²V/∂x² is block
    diagonal in (q, θ) and (q̇, θ̇): M(q_d), B and the Hessian of P. With θ_j = Cθ,
    θ̃ = θ_j − K⁻¹g(q_d) and G = ∂g/∂q(q_d) = ∂²U_g/∂q², the terms of eq. 18 / 34 give
    ∂²P/∂(q, θ_j)² = [[K + G, −K], [−K, K + JᵀK_P J − G']] (the Hessian of ½eᵀK_P e at e = 0
    is JᵀK_P J, the second derivatives of x multiply e; θᵀg(q_d) is linear), G' = 0 for
    constant compensation and G' = G (at θ̃_d = q_d) for on-line; in motor coordinates the θ
    blocks are multiplied by C. A negative eigenvalue means V is not a Lyapunov function
    there and, with positive definite damping, that the equilibrium is unstable (see
    :func:`~elastic_pin.analysis.null_space_stiffness`).

    Args:
        controller: A :class:`~elastic_pin.analysis.RegulationLaw`, ``gravity`` ``"constant"``
            or ``"online"``.

    Raises:
        InvalidArgument: For ``gravity="static"``, for which the paper gives no V.
    """
    law = as_regulation_law(controller)
    robot = law.robot
    if law.gravity == "static":
        raise InvalidArgument("`controller` uses gravity='static': Zollo gives no V for it")
    n = robot.n
    q_d = np.asarray(law.q_d, dtype=float)
    K = np.diag(robot.joint_stiffness)
    G = robot.arm.gravity_jacobian(q_d)
    G = 0.5 * (G + G.T)
    _, J = law.task_error(float(law.t_end), q_d)
    J = np.asarray(J, dtype=float)
    theta_block = K + J.T @ law.K_P @ J - (G if law.gravity == "online" else 0.0)
    potential = np.block([[K + G, -K], [-K, theta_block]])
    C = np.eye(n) if robot.coupling is None else np.asarray(robot.coupling, dtype=float)
    H = np.zeros((4 * n, 4 * n))
    q_, dq_, th_, dth_ = (slice(i * n, (i + 1) * n) for i in range(4))
    H[q_, q_] = K + G
    H[q_, th_] = -K @ C
    H[th_, q_] = -(C.T @ K)
    H[th_, th_] = C.T @ theta_block @ C
    H[dq_, dq_] = robot.arm.mass_matrix(q_d)
    H[dth_, dth_] = np.diag(robot.motor_inertia)
    lam = float(np.linalg.eigvalsh(0.5 * (potential + potential.T)).min())
    return LyapunovHessian(
        hessian=H, potential=potential, min_eigenvalue=lam, positive_definite=lam > 0.0
    )
