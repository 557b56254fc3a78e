"""The sufficient condition for a unique closed-loop equilibrium (Zollo et al. 2005, eqs. 15-17,
31-33).

For a regulation law with task Jacobian J at q_d, the equilibrium (q_d, θ_d) is the only one
when λ_min(K̄) > α with K̄ = [[K, −K], [−K, K + JᵀK_P J]] (eq. 15) and α the gravity bound of
property P3 (eq. 3). :func:`uniqueness_margin` returns λ_min(K̄) − α, and says why the
condition cannot hold for a redundant task (m < n: K̄ is singular).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import nonnegative_scalar
from ..models.elastic_joint import ElasticJointRobot
from .gravity_bound import certified_gravity_bound
from .laws import RegulationLaw, as_regulation_law

__all__ = ["UniquenessMargin", "uniqueness_margin"]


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


def uniqueness_margin(
    robot: ElasticJointRobot, controller: RegulationLaw, alpha: float | None = None
) -> UniquenessMargin:
    """λ_min(K̄) − α with K̄ = [[K, −K], [−K, K + JᵀK_P J]] at q_d (Zollo eqs. 15-16).

    J is the law's task Jacobian at q_d (the identity for the joint-space law). For a
    redundant task (m < n), K̄ has the null space {(a, a) : J a = 0} of dimension n − m, so
    λ_min(K̄) = 0 < α: the condition cannot hold, which the result says in ``note``.

    Args:
        robot: The robot the law runs on.
        controller: A :class:`~elastic_pin.analysis.RegulationLaw` (e.g.
            ``control.CartesianCompliance`` or ``control.JointPD``).
        alpha: Gravity bound to use; default the certified bound of
            :func:`~elastic_pin.analysis.gravity_lipschitz`.
    """
    law = as_regulation_law(controller)
    n = robot.n
    K = np.diag(robot.joint_stiffness)
    _, J = law.task_error(law.t_end, law.q_d)
    KP = J.T @ law.K_P @ J
    m = J.shape[0]
    Kbar = np.block([[K, -K], [-K, K + KP]])
    lam = float(np.linalg.eigvalsh(Kbar).min())
    a = certified_gravity_bound(robot.arm) if alpha is None else nonnegative_scalar("alpha", alpha)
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
