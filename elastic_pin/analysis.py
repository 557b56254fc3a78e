"""Closed-loop analysis of the compliance laws (Zollo et al. 2005, eqs. 3-4, 8-22, 27-36).

- :func:`gravity_lipschitz`: the constant α of property P3, ‖∂g/∂q‖ ≤ α (eq. 3), both as a
  sampled estimate and as a certified upper bound computed from the kinematic chain and the
  masses (derivation in the function's docstring);
- :func:`uniqueness_margin`: λ_min(K̄) − α with K̄ of eq. 15 at (q_d, θ_d); positive means the
  closed-loop equilibrium is unique (eqs. 16-17, 31-33);
- :func:`find_equilibria`: multi-start solution of the equilibrium equations (8)-(9) / (27)-(28)
  in a box of joint space, with residuals and local stability of each solution;
- :func:`lyapunov`: V of eq. 18 / 35 with P(q_d, θ_d) subtracted, whose rate along the closed
  loop is −θ̇ᵀK_Dθ̇ (eqs. 22, 36) minus the mechanical damping losses.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TypeAlias

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike
from scipy.optimize import root

from ._validation import FloatArray, as_vector
from .arm import Arm
from .control import CartesianCompliance, JointPD
from .errors import InvalidArgument
from .models.base import Measurement
from .models.elastic_joint import ElasticJointRobot

__all__ = [
    "Equilibrium",
    "GravityBound",
    "UniquenessMargin",
    "closed_loop_eigenvalues",
    "find_equilibria",
    "gravity_lipschitz",
    "lyapunov",
    "uniqueness_margin",
]

RegulationLaw: TypeAlias = CartesianCompliance | JointPD


@dataclass(frozen=True)
class GravityBound:
    """α of property P3 (Zollo eq. 3) for one arm.

    Attributes:
        sampled: max ‖∂g/∂q‖₂ over the sampled configurations (a lower estimate of α).
        certified: An upper bound valid for every configuration, from the chain geometry.
        samples: Number of configurations sampled.
    """

    sampled: float
    certified: float
    samples: int


@dataclass(frozen=True)
class UniquenessMargin:
    """The sufficient condition λ_min(K̄) > α of Zollo eq. 16.

    Attributes:
        lambda_min: Smallest eigenvalue of K̄ (eq. 15) at (q_d, θ_d) in [N·m/rad].
        alpha: The certified gravity bound α in [N·m/rad].
        margin: ``lambda_min − alpha``; positive means the condition holds.
        redundant: Whether the task has fewer components than the arm has joints.
        note: Why the condition cannot hold, when it cannot.
    """

    lambda_min: float
    alpha: float
    margin: float
    redundant: bool
    note: str = ""


@dataclass(frozen=True)
class Equilibrium:
    """A closed-loop equilibrium (q̇ = θ̇ = 0).

    Attributes:
        q: Link positions in [rad], shape ``(n,)``.
        theta: Motor positions in [rad], shape ``(n,)``.
        residual: Max-norm of the equilibrium equations at (q, θ) in [N·m].
        eigenvalues: Of the closed loop linearized there, shape ``(4n,)``.
        stable: All eigenvalues have negative real part.
    """

    q: FloatArray
    theta: FloatArray
    residual: float
    eigenvalues: np.ndarray
    stable: bool


# -- property P3 ------------------------------------------------------------------------------
def gravity_lipschitz(
    arm: Arm, samples: int = 2000, rng: np.random.Generator | None = None
) -> GravityBound:
    """α with ‖∂g/∂q‖₂ ≤ α for all q: sampled estimate and certified bound.

    Derivation of the certified bound. With gravity vector γ (|γ| = g₀), U_g = −Σ_k m_k γᵀp_k,
    p_k the centre of mass of body k. For revolute joints i ⪯ j (i an ancestor of j, or i = j)
    ∂p_k/∂q_j = z_j × (p_k − o_j) for k in the subtree of j, and since a rotation about z_i
    turns z_j and p_k − o_j rigidly, ∂²p_k/∂q_i∂q_j = z_i × (z_j × (p_k − o_j)), of norm at
    most d_jk = |p_k − o_j|. By the triangle inequality d_jk is at most the sum of the joint
    offsets from j down to k plus k's centre-of-mass lever (plus the travel of prismatic joints
    in between), whatever q is. A prismatic j below a revolute i gives z_i × z_j (norm ≤ 1); a
    prismatic i does not change ∂p_k/∂q_j. Pairs with no common subtree give zero. Hence
    |H_ij| ≤ B_ij = g₀ Σ_{k ⪰ j} m_k b_ijk with b = d_jk or 1, and ‖H‖₂ ≤ ‖|H|‖₂ ≤ ‖B‖₂ (the
    spectral norm is monotone on non-negative matrices).

    Args:
        arm: The arm.
        samples: Random configurations within the limits for the sampled estimate.
        rng: Random generator (default: seeded, for repeatable numbers).
    """
    rng = np.random.default_rng(0) if rng is None else rng
    sampled = 0.0
    for _ in range(samples):
        H = arm.gravity_jacobian(arm.random_configuration(rng))
        sampled = max(sampled, float(np.max(np.abs(np.linalg.eigvalsh(0.5 * (H + H.T))))))
    return GravityBound(sampled=sampled, certified=_certified_gravity_bound(arm), samples=samples)


def _certified_gravity_bound(arm: Arm) -> float:
    model = arm.model
    n = model.njoints - 1  # joint ids 1..n, one coordinate each (checked by Arm)
    g0 = float(np.linalg.norm(model.gravity.linear))
    parents = list(model.parents)
    prismatic = [False] + [
        model.joints[i].shortname().startswith("JointModelP") for i in range(1, n + 1)
    ]
    travel = [0.0] + [
        max(
            abs(float(model.lowerPositionLimit[model.idx_qs[i]])),
            abs(float(model.upperPositionLimit[model.idx_qs[i]])),
        )
        if prismatic[i]
        else 0.0
        for i in range(1, n + 1)
    ]

    def ancestors(k: int) -> list[int]:
        chain = []
        while k > 0:
            chain.append(k)
            k = parents[k]
        return chain  # k, parent(k), ..., first joint

    def reach(j: int, k: int) -> float:
        # Upper bound of |p_k − o_j| for body k in the subtree of joint j.
        d = float(np.linalg.norm(model.inertias[k].lever))
        i = k
        while i != j:
            d += float(np.linalg.norm(model.jointPlacements[i].translation)) + travel[i]
            i = parents[i]
        return d + travel[j]

    B = np.zeros((n, n))
    for k in range(1, n + 1):
        mass = float(model.inertias[k].mass)
        if mass == 0.0:
            continue
        chain = ancestors(k)
        for j in chain:
            for i in chain:
                if i > j or prismatic[i]:
                    continue  # i must be j or an ancestor (ids grow down the tree)
                b = 1.0 if prismatic[j] else reach(j, k)
                vi, vj = model.idx_vs[i], model.idx_vs[j]
                B[vi, vj] += g0 * mass * b
                if vi != vj:
                    B[vj, vi] += g0 * mass * b
    return float(np.linalg.norm(B, 2))


# -- equilibrium uniqueness -------------------------------------------------------------------
def _check_law(controller: object) -> RegulationLaw:
    if not isinstance(controller, CartesianCompliance | JointPD):
        raise InvalidArgument(
            "`controller` must be a CartesianCompliance or JointPD law, got "
            f"{type(controller).__name__}"
        )
    return controller


def uniqueness_margin(
    robot: ElasticJointRobot, controller: RegulationLaw, alpha: float | None = None
) -> UniquenessMargin:
    """λ_min(K̄) − α with K̄ = [[K, −K], [−K, K + JᵀK_P J]] at q_d (Zollo eqs. 15-16).

    For the joint-space law J = I. For a redundant task (m < n), K̄ has the null space
    {(a, a) : J a = 0} of dimension n − m, so λ_min(K̄) = 0 < α: the condition cannot hold,
    which the result says in ``note``.

    Args:
        robot: The robot the law runs on.
        controller: A :class:`CartesianCompliance` or :class:`JointPD` law.
        alpha: Gravity bound to use; default the certified bound of :func:`gravity_lipschitz`.
    """
    law = _check_law(controller)
    n = robot.n
    K = np.diag(robot.joint_stiffness)
    if isinstance(law, CartesianCompliance):
        _, J = law.task_pose(law.q_d)
        KP = J.T @ law.K_P @ J
        m = len(law.task)
    else:
        KP = law.K_P
        m = n
    Kbar = np.block([[K, -K], [-K, K + KP]])
    lam = float(np.linalg.eigvalsh(Kbar).min())
    a = _certified_gravity_bound(robot.arm) if alpha is None else float(alpha)
    redundant = m < n
    note = ""
    if redundant:
        note = (
            f"the task has m = {m} < n = {n} components: K̄ has a {n - m}-dimensional null "
            "space {(a, a): J(q_d) a = 0}, so λ_min(K̄) = 0 and λ_min(K̄) > α cannot hold; "
            "uniqueness is not guaranteed by Zollo eq. 16 for a redundant arm"
        )
        lam = max(lam, 0.0) if lam > -1e-9 * np.abs(Kbar).max() else lam
    return UniquenessMargin(
        lambda_min=lam, alpha=a, margin=lam - a, redundant=redundant, note=note
    )


def _law_time(law: RegulationLaw) -> float:
    return float(getattr(law, "t_end", 0.0) or 0.0)


def find_equilibria(
    robot: ElasticJointRobot,
    controller: RegulationLaw,
    lower: ArrayLike | None = None,
    upper: ArrayLike | None = None,
    *,
    starts: int = 100,
    tol: float = 1e-9,
    distinct: float = 1e-6,
    rng: np.random.Generator | None = None,
) -> list[Equilibrium]:
    """All closed-loop equilibria found in the box ``lower ≤ q ≤ upper``.

    At rest the link equation gives Cθ = q + K⁻¹g(q) (eqs. 8 / 27); substituting it in the
    motor equation leaves n equations in q: u(θ(q)) − Cᵀg(q) = 0 (eqs. 9 / 28), solved from
    ``starts`` random points in the box plus q_d. Stability is read from the eigenvalues of
    the closed loop linearized at each solution (the law's Jacobian by central differences).

    Args:
        robot: The robot.
        controller: The regulation law (constant target).
        lower: Box lower corner in [rad], ``(n,)``; default the joint limits (clipped to ±π).
        upper: Box upper corner.
        starts: Number of random starting points.
        tol: Residual below which a root counts, in [N·m].
        distinct: Two solutions closer than this (max-norm, [rad]) are the same.
        rng: Random generator (default seeded).

    Returns:
        The distinct equilibria, sorted by distance from q_d.
    """
    law = _check_law(controller)
    n = robot.n
    arm = robot.arm
    lo = np.maximum(arm.lower_limits, -np.pi) if lower is None else as_vector("lower", lower, n)
    hi = np.minimum(arm.upper_limits, np.pi) if upper is None else as_vector("upper", upper, n)
    if np.any(lo >= hi):
        raise InvalidArgument(f"`lower` {lo} must be below `upper` {hi}")
    rng = np.random.default_rng(1) if rng is None else rng
    t = _law_time(law)
    zero = np.zeros(n)

    def motor_positions(q: FloatArray) -> FloatArray:
        return robot.rest_motor_position(q)

    def residual(q: FloatArray) -> FloatArray:
        theta = motor_positions(q)
        u = np.asarray(law(t, Measurement(theta=theta, dtheta=zero)), dtype=float)
        return u - robot.rest_torque(q)

    found: list[Equilibrium] = []
    guesses = [law.q_d] + [rng.uniform(lo, hi) for _ in range(starts)]
    for q0 in guesses:
        sol = root(residual, q0, method="hybr", tol=1e-14)
        q = np.asarray(sol.x, dtype=float)
        if not np.all(np.isfinite(q)) or np.any(q < lo - 1e-12) or np.any(q > hi + 1e-12):
            continue
        r = float(np.max(np.abs(residual(q))))
        if r > tol:
            continue
        if any(np.max(np.abs(e.q - q)) < distinct for e in found):
            continue
        theta = motor_positions(q)
        eig = closed_loop_eigenvalues(robot, law, robot.state(q, zero, theta, zero), t)
        found.append(
            Equilibrium(
                q=q, theta=theta, residual=r, eigenvalues=eig, stable=bool(np.max(eig.real) < 0.0)
            )
        )
    found.sort(key=lambda e: float(np.linalg.norm(e.q - law.q_d)))
    return found


def closed_loop_eigenvalues(
    robot: ElasticJointRobot, law: RegulationLaw, x: ArrayLike, t: float = 0.0
) -> np.ndarray:
    """Eigenvalues of the closed loop ``ẋ = f(x, law(t, measure(x)))`` linearized at ``x``.

    The plant's Jacobians are analytic (:meth:`ElasticJointRobot.linearization`); the law's
    Jacobian with respect to the motor positions and velocities it reads is taken by central
    differences. A real part above zero means the state ``x`` (an equilibrium) is unstable.

    Returns:
        The ``4n`` eigenvalues in [1/s].
    """
    x = robot.check_state(x)
    lin = robot.linearization(x, law(t, robot.measure(x)))
    n = robot.n
    # ∂u/∂x: the law reads θ and θ̇ only; central differences with h = 1e-7 are accurate to
    # ~1e-7 relative, far below what decides the sign of a real part here.
    h = 1e-7
    dudx = np.zeros((robot.nu, robot.nx))
    for i in range(2 * n, 4 * n):
        e = np.zeros(robot.nx)
        e[i] = h
        up = law(t, robot.measure(x + e))
        down = law(t, robot.measure(x - e))
        dudx[:, i] = (np.asarray(up) - np.asarray(down)) / (2 * h)
    return np.linalg.eigvals(lin.A + lin.B @ dudx)


# -- Lyapunov function --------------------------------------------------------------------------
def lyapunov(controller: RegulationLaw, x: ArrayLike, t: float | None = None) -> float:
    """V(x) of Zollo eq. 18 (constant gravity) or eq. 35 (on-line), minus P(q_d, θ_d), in [J].

    V = ½q̇ᵀMq̇ + ½θ̇ᵀBθ̇ + P(q, θ) − P(q_d, θ_d) with
    P = ½(q − θ)ᵀK(q − θ) + ½eᵀK_P e + U_g(q) − θᵀg(q_d)   (constant, eq. 18) or
    P = ½(q − θ)ᵀK(q − θ) + ½eᵀK_P e + U_g(q) − U_g(θ̃)     (on-line, eq. 34),
    θ in joint coordinates, e = x_d − x(θ̃) (Cartesian) or q_d − θ̃ (joint space).

    Raises:
        InvalidArgument: For ``gravity="static"``, for which the paper gives no V.
    """
    law = _check_law(controller)
    robot = law.robot
    if law.gravity == "static":
        raise InvalidArgument("`controller` uses gravity='static': Zollo gives no V for it")
    xv = robot.check_state(x)
    q, dq, theta, dtheta = robot.split(xv)
    tt = _law_time(law) if t is None else float(t)
    kinetic = robot.arm.kinetic_energy(q, dq) + 0.5 * float(
        dtheta @ (robot.motor_inertia * dtheta)
    )
    return (
        kinetic
        + _shaping_potential(law, q, robot.motor_to_joint(theta), tt)
        - _shaping_potential(law, law.q_d, law.theta_d, tt)
    )


def _shaping_potential(law: RegulationLaw, q: FloatArray, theta_j: FloatArray, t: float) -> float:
    robot = law.robot
    arm = robot.arm
    K = robot.joint_stiffness
    theta_tilde = law.gravity_biased_motor_position(theta_j)
    if isinstance(law, CartesianCompliance):
        e, _ = law.task_error(t, theta_tilde)
    else:
        e = law.q_d - theta_tilde
    d = q - theta_j
    P = 0.5 * float(d @ (K * d)) + 0.5 * float(e @ law.K_P @ e) + arm.potential_energy(q)
    if law.gravity == "constant":
        return P - float(theta_j @ law.g_d)
    return P - float(pin.computePotentialEnergy(arm.model, arm.data, theta_tilde))
