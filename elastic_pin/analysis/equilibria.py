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
the simulator's joint stops (:mod:`elastic_pin.simulation.hybrid.stops`) and contacts: an
equilibrium past a joint limit is reported as it is.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import root

from .._validation import FloatArray, as_vector, count
from ..errors import InvalidArgument
from ..models.base import Measurement
from ..models.elastic_joint import ElasticJointRobot
from .laws import RegulationLaw, as_regulation_law

__all__ = ["Equilibrium", "EquilibriumSearch", "closed_loop_eigenvalues", "find_equilibria"]


@dataclass(frozen=True)
class Equilibrium:
    """A closed-loop equilibrium (q̇ = θ̇ = 0).

    Attributes:
        q: Link positions in [rad], shape ``(n,)``.
        theta: Motor positions in [rad], shape ``(n,)``.
        residual: Max-norm of the equilibrium equations at (q, θ) in [N·m].
        eigenvalues: Of the closed loop linearized there, shape ``(4n,)``.
        stable: All eigenvalues have negative real part.
        hits: How many starts of the search converged to it.
    """

    q: FloatArray
    theta: FloatArray
    residual: float
    eigenvalues: np.ndarray
    stable: bool
    hits: int = 1


class EquilibriumSearch(list[Equilibrium]):
    """The equilibria :func:`find_equilibria` found in its box (a list), and its coverage.

    Attributes:
        starts: Starting points tried (all repeats).
        late: Roots first reached in the last ``late_fraction`` of the starts of a repeat; more
            than zero means the search has probably not found every root.
        outside: Roots the solver reached outside the box (after wrapping the periodic joints
            into it), reported rather than dropped.
        repeats_agree: Whether the repeats (independent sets of starts) found the same roots,
            ``None`` for one repeat.
    """

    def __init__(
        self,
        equilibria: Iterable[Equilibrium] = (),
        *,
        starts: int = 0,
        late: int = 0,
        outside: Iterable[Equilibrium] = (),
        repeats_agree: bool | None = None,
    ) -> None:
        super().__init__(equilibria)
        self.starts = starts
        self.late = late
        self.outside: list[Equilibrium] = list(outside)
        self.repeats_agree = repeats_agree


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
    repeats: int = 1,
    late_fraction: float = 0.2,
) -> EquilibriumSearch:
    """All closed-loop equilibria found in the box ``lower ≤ q ≤ upper``, with the coverage.

    At rest the link equation gives Cθ = q + K⁻¹g(q) (eqs. 8 / 27); substituting it in the
    motor equation leaves n equations in q: u(θ(q)) − Cᵀg(q) = 0 (eqs. 9 / 28), solved from
    ``starts`` random points in the box plus q_d. Stability is read from the eigenvalues of
    the closed loop linearized at each solution (the law's Jacobian by central differences).
    A multi-start search proves nothing; it reports how well it covered the box:

    - each root's ``hits``, the number of starts that reached it;
    - a :class:`RuntimeWarning` (and ``late > 0``) when roots are still first reached in the
      last ``late_fraction`` of the starts;
    - revolute joints without finite limits (continuous joints) are periodic: a root reached
      outside the box is shifted by multiples of 2π into it and kept when it is still a root
      there (a task-space law is 2π-periodic in such a joint, a joint-space law is not); the
      others outside the box are listed in ``outside``, not silently dropped;
    - with ``repeats`` > 1, independent sets of ``starts`` starts (each its own generator
      spawned from ``rng``) are run, their roots merged, and a :class:`RuntimeWarning` is
      raised when the sets disagree (``repeats_agree``).

    Args:
        robot: The robot.
        controller: The regulation law (a :class:`~elastic_pin.analysis.RegulationLaw`),
            evaluated at its ``t_end``, where its target is constant.
        lower: Box lower corner in [rad], ``(n,)``; default the joint limits (clipped to ±π).
        upper: Box upper corner.
        starts: Number of random starting points per repeat.
        tol: Residual below which a root counts, in [N·m].
        distinct: Two solutions closer than this (max-norm, [rad]) are the same.
        rng: Random generator (default seeded).
        repeats: Independent sets of starts whose roots are compared.
        late_fraction: Last part of each set of starts in which a new root raises the warning.

    Returns:
        The distinct equilibria in the box, sorted by distance from q_d (an
        :class:`EquilibriumSearch`, a list with the coverage attributes).
    """
    law = as_regulation_law(controller)
    n = robot.n
    arm = robot.arm
    lo = np.maximum(arm.lower_limits, -np.pi) if lower is None else as_vector("lower", lower, n)
    hi = np.minimum(arm.upper_limits, np.pi) if upper is None else as_vector("upper", upper, n)
    if np.any(lo >= hi):
        raise InvalidArgument(f"`lower` {lo} must be below `upper` {hi}")
    nstarts = count("starts", starts)
    nrepeats = count("repeats", repeats)
    if nrepeats < 1:
        raise InvalidArgument(f"`repeats` must be at least 1, got {repeats}")
    late_fraction = float(late_fraction)
    if not 0.0 <= late_fraction <= 1.0:
        raise InvalidArgument(f"`late_fraction` must be in [0, 1], got {late_fraction}")
    rng = np.random.default_rng(1) if rng is None else rng
    t = float(law.t_end)
    zero = np.zeros(n)
    periodic = _periodic_joints(robot)

    def residual(q: FloatArray) -> FloatArray:
        theta = robot.rest_motor_position(q)
        u = np.asarray(law(t, Measurement(theta=theta, dtheta=zero)), dtype=float)
        return u - robot.rest_torque(q)

    def into_box(q: FloatArray) -> FloatArray:
        # Shift periodic joints by multiples of 2π towards the box (the smallest shift that
        # puts them at or above lo); the caller checks the box and the residual.
        shifted = q.copy()
        k = np.ceil((lo - q) / (2 * np.pi))
        shifted[periodic] = q[periodic] + 2 * np.pi * k[periodic]
        return shifted

    def inside(q: FloatArray) -> bool:
        return bool(np.all(q >= lo - 1e-12) and np.all(q <= hi + 1e-12))

    def solve(q0: FloatArray) -> tuple[FloatArray, bool] | None:
        sol = root(residual, q0, method="hybr", tol=1e-14)
        q = np.asarray(sol.x, dtype=float)
        if not np.all(np.isfinite(q)) or float(np.max(np.abs(residual(q)))) > tol:
            return None
        if inside(q):
            return q, True
        wrapped = into_box(q)
        if inside(wrapped) and float(np.max(np.abs(residual(wrapped)))) <= tol:
            return wrapped, True
        return q, False

    roots: list[FloatArray] = []  # inside the box, and the starts that reached each
    hits: list[int] = []
    outside_q: list[FloatArray] = []
    per_repeat: list[list[FloatArray]] = []
    late = 0
    first_late = int(np.floor((1.0 - late_fraction) * nstarts))
    generators = [rng] if nrepeats == 1 else rng.spawn(nrepeats)
    for gen in generators:
        mine: list[FloatArray] = []
        guesses = [law.q_d] + [gen.uniform(lo, hi) for _ in range(nstarts)]
        for index, q0 in enumerate(guesses):
            found = solve(np.asarray(q0, dtype=float))
            if found is None:
                continue
            q, ok = found
            if not ok:
                if not any(np.max(np.abs(p - q)) < distinct for p in outside_q):
                    outside_q.append(q)
                continue
            if not any(np.max(np.abs(p - q)) < distinct for p in mine):
                mine.append(q)
                if index > first_late:
                    late += 1
            for k, p in enumerate(roots):
                if np.max(np.abs(p - q)) < distinct:
                    hits[k] += 1
                    break
            else:
                roots.append(q)
                hits.append(1)
        per_repeat.append(mine)

    def make(q: FloatArray, hits: int) -> Equilibrium:
        theta = robot.rest_motor_position(q)
        eig = closed_loop_eigenvalues(robot, law, robot.state(q, zero, theta, zero), t)
        r = float(np.max(np.abs(residual(q))))
        stable = bool(np.max(eig.real) < 0.0)
        return Equilibrium(q=q, theta=theta, residual=r, eigenvalues=eig, stable=stable, hits=hits)

    counts = [len(m) for m in per_repeat]
    result = EquilibriumSearch(
        sorted(
            (make(q, h) for q, h in zip(roots, hits, strict=True)),
            key=lambda e: float(np.linalg.norm(e.q - law.q_d)),
        ),
        starts=nrepeats * (nstarts + 1),
        late=late,
        outside=[make(q, 0) for q in outside_q],
        # Each repeat's roots are among the merged ones: equal counts mean equal sets.
        repeats_agree=None if nrepeats == 1 else all(c == len(roots) for c in counts),
    )
    if nrepeats > 1 and not result.repeats_agree:
        warnings.warn(
            f"find_equilibria: the {nrepeats} sets of {nstarts} starts found different "
            f"roots ({counts} of {len(result)} in all): the search is incomplete, "
            "raise `starts`",
            RuntimeWarning,
            stacklevel=2,
        )
    if late:
        warnings.warn(
            f"find_equilibria: {late} root(s) were first reached in the last "
            f"{late_fraction:.0%} of the starts: the search has probably missed roots, "
            "raise `starts`",
            RuntimeWarning,
            stacklevel=2,
        )
    return result


def _periodic_joints(robot: ElasticJointRobot) -> np.ndarray:
    """Mask of the revolute joints without finite limits (continuous joints), ``(n,)``."""
    arm = robot.arm
    model = arm.model
    revolute = np.zeros(robot.n, dtype=bool)
    for i in range(1, model.njoints):
        if model.joints[i].shortname().startswith("JointModelR"):
            revolute[model.idx_vs[i]] = True
    unlimited = ~np.isfinite(arm.lower_limits) | ~np.isfinite(arm.upper_limits)
    return np.asarray(revolute & unlimited)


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
