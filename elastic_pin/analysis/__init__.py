"""Closed-loop analysis of the compliance laws (Zollo et al. 2005, eqs. 3-4, 8-22, 27-36).

- :func:`gravity_lipschitz`: the constant α of property P3, ‖∂g/∂q‖ ≤ α (eq. 3), both as a
  sampled estimate and as a certified upper bound computed from the kinematic chain and the
  masses (:mod:`.gravity_bound`);
- :func:`uniqueness_margin`: λ_min(K̄) − α with K̄ of eq. 15 at (q_d, θ_d); positive proves the
  equilibrium unique in all joint space for the joint-space laws, only isolated (locally
  unique) for a Cartesian law (eqs. 14-17, 31-33; :mod:`.uniqueness`);
- sharper conditions (:mod:`.conditions`): :func:`joint_space_margin` (Tomei's law with θ
  eliminated), :func:`box_gravity_bound` (α over a box), :func:`null_space_stiffness` (the
  self-motion of a redundant task), :func:`lyapunov_hessian` (V positive definite, eq. 21);
- :func:`find_equilibria`: multi-start solution of the equilibrium equations (8)-(9) / (27)-(28)
  in a box of joint space, with residuals and local stability of each solution, and
  :func:`closed_loop_eigenvalues` of the linearized closed loop (:mod:`.equilibria`);
- :func:`certify_equilibria` and :func:`assert_unique_equilibrium`: a branch and bound with the
  Krawczyk operator on interval enclosures of g(q), ∂g/∂q and the tool kinematics that proves,
  box by box, where the equilibria of the joint-space and Cartesian (position) laws are, how
  many there are, and what it could not decide (:mod:`.certify`, :mod:`.intervals`,
  :mod:`.gravity_enclosure`, :mod:`.tool_enclosure`);
- :func:`lyapunov`: V of eq. 18 / 35 with P(q_d, θ_d) subtracted, whose rate along the closed
  loop is −θ̇ᵀK_Dθ̇ (eqs. 22, 36) minus the mechanical damping losses (:mod:`.lyapunov_function`).

The laws are taken through the :class:`RegulationLaw` protocol (:mod:`.laws`; the certified
search also needs the declared task and target of :class:`DeclaredTaskLaw`, which it checks
against the law's output): the analysis never imports ``elastic_pin.control``, whose
``CartesianCompliance`` and ``JointPD`` satisfy both.
Every analysis uses the smooth, friction-free model: viscous damping is in it, dry friction
(``joint_friction``, ``motor_friction``) only in the simulator.
"""

from .certify import (
    CertifiedEquilibria,
    CertifiedRoot,
    assert_unique_equilibrium,
    certify_equilibria,
)
from .conditions import (
    JointSpaceMargin,
    NullSpaceStiffness,
    is_joint_space_law,
    joint_space_margin,
    null_space_stiffness,
)
from .equilibria import (
    Equilibrium,
    EquilibriumSearch,
    closed_loop_eigenvalues,
    find_equilibria,
)
from .gravity_bound import (
    BoxGravityBound,
    GravityBound,
    box_gravity_bound,
    certified_gravity_bound,
    gravity_hessian_rate_bounds,
    gravity_lipschitz,
)
from .laws import (
    GRAVITY_MODES,
    DeclaredTaskLaw,
    RegulationLaw,
    as_declared_task_law,
    as_regulation_law,
)
from .lyapunov_function import LyapunovHessian, lyapunov, lyapunov_hessian, shaping_potential
from .uniqueness import UniquenessMargin, uniqueness_margin

__all__ = [
    "GRAVITY_MODES",
    "BoxGravityBound",
    "CertifiedEquilibria",
    "CertifiedRoot",
    "DeclaredTaskLaw",
    "Equilibrium",
    "EquilibriumSearch",
    "GravityBound",
    "JointSpaceMargin",
    "LyapunovHessian",
    "NullSpaceStiffness",
    "RegulationLaw",
    "UniquenessMargin",
    "as_declared_task_law",
    "as_regulation_law",
    "assert_unique_equilibrium",
    "box_gravity_bound",
    "certified_gravity_bound",
    "certify_equilibria",
    "closed_loop_eigenvalues",
    "find_equilibria",
    "gravity_hessian_rate_bounds",
    "gravity_lipschitz",
    "is_joint_space_law",
    "joint_space_margin",
    "lyapunov",
    "lyapunov_hessian",
    "null_space_stiffness",
    "shaping_potential",
    "uniqueness_margin",
]
