"""The gravity bound α of property P3, ‖∂g/∂q‖ ≤ α for all q (Zollo et al. 2005, eq. 3).

α decides whether joint stiffness and gains are large enough for a unique equilibrium
(eqs. 16-17, 31-33) and whether the static link estimate converges. :func:`gravity_lipschitz`
gives a sampled lower estimate and a certified upper bound computed from the kinematic chain
and the masses alone (:func:`certified_gravity_bound`, derivation in the docstring of
:func:`gravity_lipschitz`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..arm import Arm

__all__ = ["GravityBound", "certified_gravity_bound", "gravity_lipschitz"]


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


def gravity_lipschitz(
    arm: Arm, samples: int = 2000, rng: np.random.Generator | None = None
) -> GravityBound:
    """α with ‖∂g/∂q‖₂ ≤ α for all q: sampled estimate and certified bound.

    Derivation of the certified bound. With gravity vector γ (‖γ‖ = g₀), U_g = −Σ_k m_k γᵀp_k,
    p_k the centre of mass of body k. For revolute joints i ⪯ j (i an ancestor of j, or i = j)
    ∂p_k/∂q_j = z_j × (p_k − o_j) for k in the subtree of j, and since a rotation about z_i
    turns z_j and p_k − o_j rigidly, ∂²p_k/∂q_i∂q_j = z_i × (z_j × (p_k − o_j)), of norm at
    most d_jk = ‖p_k − o_j‖. By the triangle inequality d_jk is at most the sum of the joint
    offsets from j down to k plus k's centre-of-mass lever (plus the travel of prismatic joints
    in between), whatever q is. A prismatic j below a revolute i gives z_i × z_j (norm ≤ 1); a
    prismatic i does not change ∂p_k/∂q_j. Pairs with no common subtree give zero. Hence
    abs(H_ij) ≤ B_ij = g₀ Σ_{k ⪰ j} m_k b_ijk with b = d_jk or 1, and ‖H‖₂ ≤ ‖abs(H)‖₂ ≤ ‖B‖₂
    (the spectral norm is monotone on non-negative matrices; abs entrywise).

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
    return GravityBound(sampled=sampled, certified=certified_gravity_bound(arm), samples=samples)


def certified_gravity_bound(arm: Arm) -> float:
    """The certified α ≥ ‖∂g/∂q‖₂ for every configuration, in [N·m/rad] (see
    :func:`gravity_lipschitz` for the derivation)."""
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
