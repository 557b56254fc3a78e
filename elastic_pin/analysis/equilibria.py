"""Closed-loop equilibria of the regulation laws and their local stability (Zollo et al. 2005,
eqs. 8-9 and 27-28).

At rest (q̇ = θ̇ = 0) the link equation of the elastic-joint model gives Cθ = q + K⁻¹g(q)
(eqs. 8, 27), and substituting it in the motor equation leaves n equations in q alone,
u(θ(q)) − Cᵀg(q) = 0 (eqs. 9, 28). :func:`find_equilibria` solves them from many starts in a
box of joint space; :func:`closed_loop_eigenvalues` linearizes the closed loop
ẋ = f(x, law(t, measure(x))) at a state (the plant's Jacobians analytic, the law's by central
differences) and returns its eigenvalues, whose real parts decide local stability. The model is
the smooth, friction-free one (viscous damping in it, dry friction only in the simulator, where
a stuck joint can rest anywhere its holding torque stays below the breakaway torque), without
the simulator's joint stops (:mod:`elastic_pin.simulation.stops`) and contacts: an equilibrium
past a joint limit is reported as it is.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import root

from .._validation import FloatArray, as_vector, count
from ..errors import InvalidArgument
from ..models.base import Measurement
from ..models.elastic_joint import ElasticJointRobot
from .laws import RegulationLaw, as_regulation_law

__all__ = ["Equilibrium", "closed_loop_eigenvalues", "find_equilibria"]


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
        controller: The regulation law (a :class:`~elastic_pin.analysis.RegulationLaw`),
            evaluated at its ``t_end``, where its target is constant.
        lower: Box lower corner in [rad], ``(n,)``; default the joint limits (clipped to ±π).
        upper: Box upper corner.
        starts: Number of random starting points.
        tol: Residual below which a root counts, in [N·m].
        distinct: Two solutions closer than this (max-norm, [rad]) are the same.
        rng: Random generator (default seeded).

    Returns:
        The distinct equilibria, sorted by distance from q_d.
    """
    law = as_regulation_law(controller)
    n = robot.n
    arm = robot.arm
    lo = np.maximum(arm.lower_limits, -np.pi) if lower is None else as_vector("lower", lower, n)
    hi = np.minimum(arm.upper_limits, np.pi) if upper is None else as_vector("upper", upper, n)
    if np.any(lo >= hi):
        raise InvalidArgument(f"`lower` {lo} must be below `upper` {hi}")
    rng = np.random.default_rng(1) if rng is None else rng
    t = float(law.t_end)
    zero = np.zeros(n)

    def residual(q: FloatArray) -> FloatArray:
        theta = robot.rest_motor_position(q)
        u = np.asarray(law(t, Measurement(theta=theta, dtheta=zero)), dtype=float)
        return u - robot.rest_torque(q)

    found: list[Equilibrium] = []
    guesses = [law.q_d] + [rng.uniform(lo, hi) for _ in range(count("starts", starts))]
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
        theta = robot.rest_motor_position(q)
        eig = closed_loop_eigenvalues(robot, law, robot.state(q, zero, theta, zero), t)
        found.append(
            Equilibrium(
                q=q, theta=theta, residual=r, eigenvalues=eig, stable=bool(np.max(eig.real) < 0.0)
            )
        )
    found.sort(key=lambda e: float(np.linalg.norm(e.q - law.q_d)))
    return found


def closed_loop_eigenvalues(
    robot: ElasticJointRobot,
    law: Callable[[float, Measurement], ArrayLike],
    x: ArrayLike,
    t: float = 0.0,
) -> np.ndarray:
    """Eigenvalues of the closed loop ``ẋ = f(x, law(t, measure(x)))`` linearized at ``x``.

    The plant's Jacobians are analytic
    (:meth:`~elastic_pin.models.elastic_joint.ElasticJointRobot.linearize`); the law's
    Jacobian with respect to the motor positions and velocities it reads is taken by central
    differences. A real part above zero means the state ``x`` (an equilibrium) is unstable.

    Args:
        robot: The robot.
        law: A control law ``law(t, measurement) -> u`` reading motor positions and
            velocities (any such callable, not only a
            :class:`~elastic_pin.analysis.RegulationLaw`).
        x: The state, shape ``(4n,)``.
        t: The time at which the law is evaluated [s].

    Returns:
        The ``4n`` eigenvalues in [1/s].
    """
    x = robot.check_state(x)
    lin = robot.linearize(x, law(t, robot.measure(x)))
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
