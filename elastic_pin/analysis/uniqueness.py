"""The sufficient condition λ_min(K̄) > α of Zollo et al. 2005 (eqs. 14-17, 31-33), and what it
proves.

With K̄ = [[K, −K], [−K, K + JᵀK_P J]] (eq. 15) at (q_d, θ_d) and α the gravity bound of
property P3 (eq. 3), :func:`uniqueness_margin` returns λ_min(K̄) − α. A positive margin proves
(q_d, θ_d) is the only closed-loop equilibrium in the whole joint space for the joint-space laws
(task map x(q) = q: eq. 14 is then exact), but for a Cartesian law (m = n) only that it is an
*isolated* equilibrium, unique in some neighbourhood whose size the condition does not give
(eq. 14 drops a second-order term, and K̄ is taken at q_d): other inverse-kinematics branches
and configurations near singularities can hold further equilibria, some of them stable. For a
redundant task (m < n) K̄ is singular and the condition cannot hold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import nonnegative_scalar
from ..models.elastic_joint import ElasticJointRobot
from .conditions import is_joint_space_law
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
        scope: What a positive margin proves. ``"global"`` for a joint-space law (no other
            equilibrium anywhere; with a box's ``alpha`` and constant compensation, none other
            in that box), ``"local"`` for a task-space law, and for the on-line joint-space
            law with a box's ``alpha`` ((q_d, θ_d) is isolated, other equilibria may exist
            away from it), ``"none"`` for a redundant task.
    """

    lambda_min: float
    alpha: float
    margin: float
    redundant: bool
    note: str = ""
    scope: str = "local"


def uniqueness_margin(
    robot: ElasticJointRobot, controller: RegulationLaw, alpha: float | None = None
) -> UniquenessMargin:
    """λ_min(K̄) − α with K̄ = [[K, −K], [−K, K + JᵀK_P J]] at q_d (Zollo eqs. 15-16).

    J is the law's task Jacobian at q_d (the identity for the joint-space law). What a positive
    margin proves depends on the task map (``scope`` in the result):

    - Joint-space law (x(q) = q, e.g. ``control.JointPD``), global. With a = q − q_d and
      b = θ̃ − q_d the rest equations (8)-(9) read exactly K̄ (a, b) = (g(q_d) − g(q), r) with
      r = 0 for constant compensation (eq. 6) and r = g(θ̃) − g(q_d) for on-line compensation
      (eq. 26); ‖(g(q_d) − g(q), r)‖ ≤ α‖(a, b)‖, so λ_min(K̄) > α forces a = b = 0 anywhere in
      joint space. :func:`~elastic_pin.analysis.joint_space_margin` is a sharper condition for
      constant compensation.
    - Task-space law with m = n (``control.CartesianCompliance``), local. Eq. 14 holds only up
      to the term o₁(‖θ − θ_d‖²) that Zollo drops, and J(θ̃) varies with θ̃ while K̄ is taken at
      q_d. A positive margin proves that (q_d, θ_d) is an isolated equilibrium, the only one in
      a neighbourhood whose size the condition does not bound; it does not exclude the
      equilibria near the other inverse-kinematics solutions of x_d (stable ones: Zollo's
      "same class of inverse kinematics solutions" assumption) or near singular configurations,
      nor does it prove stability (see :func:`~elastic_pin.analysis.lyapunov_hessian`). Zollo's
      remark that uniqueness holds where q_d is the only inverse-kinematics solution is not
      proved by the margin either. Example: ``two_link`` with the Cartesian law at K_P = 3000
      has margin +108 and six equilibria in [−π, π]², two of them stable (q_d and the other
      elbow branch; ``tests/test_uniqueness.py``). Use
      ``analysis.find_equilibria`` on a box (or a certified search) to know more.
    - Redundant task (m < n), none: K̄ has the null space {(a, a) : J a = 0} of dimension
      n − m, so λ_min(K̄) = 0 < α and the condition cannot hold, which the result says in
      ``note``; :func:`~elastic_pin.analysis.null_space_stiffness` tells whether the
      self-motion is held.

    All on the smooth, friction-free model without joint stops; α bounds ‖∂g/∂q‖ over all of
    joint space unless a smaller ``alpha`` (e.g. :func:`~elastic_pin.analysis.box_gravity_bound`
    over a convex box holding q_d) is passed. Then the argument holds only where the
    mean-value inequality does, on segments inside the box: with constant compensation
    "global" reads "among the equilibria in that box" (the segment from q_d to q); with on-line
    compensation it also needs θ̃ = q + K⁻¹(g(q) − g(q_d)) in the box, which q in the box does
    not guarantee, so the scope is ``"local"`` (q_d isolated: near q_d, θ̃ stays in the box),
    unless ``alpha`` is at least the certified bound over all joint space.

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
    if redundant:
        scope = "none"
    elif not is_joint_space_law(law):
        scope = "local"
    elif alpha is None or law.gravity != "online":
        scope = "global"
    else:
        # A box's α bounds g(θ̃) − g(q_d) only while θ̃ stays in the box (docstring).
        scope = "global" if a >= certified_gravity_bound(robot.arm) else "local"
    return UniquenessMargin(
        lambda_min=lam, alpha=a, margin=lam - a, redundant=redundant, note=note, scope=scope
    )
