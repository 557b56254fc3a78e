"""The Lyapunov function of the regulation laws (Zollo et al. 2005, eqs. 18-22 and 34-36).

V = ½q̇ᵀMq̇ + ½θ̇ᵀBθ̇ + P(q, θ) − P(q_d, θ_d), with the potential P of eq. 18 for constant
gravity compensation and of eq. 34 for on-line compensation at θ̃. Along the closed loop its
rate is −θ̇ᵀK_Dθ̇ (eqs. 22, 36) minus the mechanical damping losses; LaSalle's principle then
gives convergence to (q_d, θ_d) when it is the unique equilibrium. The model is friction-free:
viscous damping is in it, dry friction only in the simulator (its power is never positive, so V
still does not rise there, but a joint may stick short of (q_d, θ_d)).
"""

from __future__ import annotations

import pinocchio as pin
from numpy.typing import ArrayLike

from .._validation import FloatArray
from ..errors import InvalidArgument
from .laws import RegulationLaw, as_regulation_law

__all__ = ["lyapunov", "shaping_potential"]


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
