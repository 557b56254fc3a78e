"""The gravity bound α of property P3, ‖∂g/∂q‖ ≤ α for all q (Zollo et al. 2005, eq. 3).

α decides whether joint stiffness and gains are large enough for a unique equilibrium
(eqs. 16-17, 31-33) and whether the static link estimate converges. :func:`gravity_lipschitz`
gives a sampled lower estimate and a certified upper bound computed from the kinematic chain
and the masses alone (:func:`certified_gravity_bound`, derivation in the docstring of
:func:`gravity_lipschitz`). :func:`box_gravity_bound` bounds ‖∂g/∂q‖ over a box of joint space
only, from ∂g/∂q at the centres of cells and a certified bound of its rate ∂³U_g/∂q³: the α
that decides uniqueness among the equilibria in that box (with constant compensation; with
on-line compensation only near q_d), smaller than the whole space's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .._validation import as_vector, count
from ..arm import Arm
from ..errors import InvalidArgument

__all__ = [
    "BoxGravityBound",
    "GravityBound",
    "box_gravity_bound",
    "certified_gravity_bound",
    "gravity_hessian_rate_bounds",
    "gravity_lipschitz",
]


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
    # Joint ids 1..n, one coordinate each (checked by Arm).
    n, g0, parents, prismatic, travel = _chain_data(arm)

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


def _chain_data(arm: Arm) -> tuple[int, float, list[int], list[bool], list[float]]:
    model = arm.model
    n = model.njoints - 1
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
    return n, float(np.linalg.norm(model.gravity.linear)), list(model.parents), prismatic, travel


def gravity_hessian_rate_bounds(arm: Arm) -> np.ndarray:
    """T with abs(∂³U_g/∂q_i∂q_j∂q_l) ≤ T[i, j, l] for every configuration, in [N·m/rad²].

    Derivation, as for :func:`gravity_lipschitz`. Along the chain of body k, let c be the
    deepest of the joints i, j, l and a, b the other two. For revolute joints
    ∂p_k/∂q_c = z_c × (p_k − o_c), and a rotation about z_a or z_b turns z_c and p_k − o_c
    rigidly, so ∂³p_k/∂q_a∂q_b∂q_c = z_a × (z_b × (z_c × (p_k − o_c))), of norm at most the
    bound d_ck of ‖p_k − o_c‖ (joint offsets plus lever plus prismatic travel); a prismatic c
    gives z_a × (z_b × z_c) (norm ≤ 1); a prismatic a or b translates p_k and o_c together and
    gives zero. Hence abs(T_ijl) ≤ g₀ Σ_k m_k b_ijlk, and ‖∂H/∂q_l‖₂ ≤ ‖T[:, :, l]‖₂ with
    H = ∂g/∂q.
    """
    model = arm.model
    n, g0, parents, prismatic, travel = _chain_data(arm)

    def reach(j: int, k: int) -> float:
        d = float(np.linalg.norm(model.inertias[k].lever))
        i = k
        while i != j:
            d += float(np.linalg.norm(model.jointPlacements[i].translation)) + travel[i]
            i = parents[i]
        return d + travel[j]

    T = np.zeros((n, n, n))
    for k in range(1, n + 1):
        mass = float(model.inertias[k].mass)
        if mass == 0.0:
            continue
        chain = []
        i = k
        while i > 0:
            chain.append(i)
            i = parents[i]
        for i in chain:
            for j in chain:
                for m in chain:
                    triple = sorted((i, j, m))  # ids grow down the tree: triple[2] deepest
                    if prismatic[triple[0]] or prismatic[triple[1]]:
                        continue
                    c = triple[2]
                    b = 1.0 if prismatic[c] else reach(c, k)
                    T[model.idx_vs[i], model.idx_vs[j], model.idx_vs[m]] += g0 * mass * b
    return T


@dataclass(frozen=True)
class BoxGravityBound:
    """α over a box, max ‖∂g/∂q‖₂ for lower ≤ q ≤ upper (Zollo eq. 3 restricted to the box).

    Attributes:
        sampled: max ‖∂g/∂q‖₂ at the cell centres and samples (a lower estimate).
        certified: An upper bound valid in the whole box, never above the whole space's
            :func:`certified_gravity_bound`.
        cells: Number of cells the box was divided into.
        rate: ‖T[:, :, l]‖₂ per joint l in [N·m/rad²], the certified rate of ∂g/∂q.
    """

    sampled: float
    certified: float
    cells: int
    rate: np.ndarray


def box_gravity_bound(
    arm: Arm,
    lower: ArrayLike,
    upper: ArrayLike,
    *,
    max_cells: int = 4096,
    samples: int = 200,
    rng: np.random.Generator | None = None,
) -> BoxGravityBound:
    """α with ‖∂g/∂q(q)‖₂ ≤ α for every q in the box ``lower ≤ q ≤ upper``: sampled and certified.

    Derivation of the certified bound. The box is cut into cells (each joint l into d_l equal
    parts, the joints with the largest h_l·r_l split first, at most ``max_cells`` cells), with
    half-widths h_l, centres c and r_l = ‖T[:, :, l]‖₂ from
    :func:`gravity_hessian_rate_bounds`. For q in a cell, H(q) − H(c) = ∫₀¹ Σ_l (q_l − c_l)
    ∂H/∂q_l(c + s(q − c)) ds, so ‖H(q)‖₂ ≤ ‖H(c)‖₂ + Σ_l h_l r_l. The bound is the largest of
    these over the cells, plus an explicit margin of 1e-9 times the whole space's bound for the
    rounding of ‖H(c)‖₂ (Pinocchio's ∂g/∂q and the eigenvalues are accurate to ~1e-13
    relative), and at most :func:`certified_gravity_bound`. α of a convex box is what
    :func:`~elastic_pin.analysis.uniqueness_margin` and
    :func:`~elastic_pin.analysis.joint_space_margin` need to prove uniqueness among the
    equilibria inside the box (the mean-value inequality on the segment joining two of them);
    for on-line compensation the segment to θ̃ = q + K⁻¹(g(q) − g(q_d)) must lie in the box
    too, which is not guaranteed, and the margin then proves q_d isolated only (its ``scope``
    is ``"local"``).

    Args:
        arm: The arm.
        lower: Box lower corner in [rad] (prismatic joints [m]), ``(n,)``.
        upper: Box upper corner, ``(n,)``, above ``lower``.
        max_cells: Most cells (centres where ∂g/∂q is evaluated).
        samples: Extra random configurations in the box for the sampled estimate.
        rng: Random generator (default: seeded, for repeatable numbers).
    """
    n = arm.nv
    lo = as_vector("lower", lower, n)
    hi = as_vector("upper", upper, n)
    if np.any(lo >= hi):
        raise InvalidArgument(f"`lower` {lo} must be below `upper` {hi}")
    budget = count("max_cells", max_cells)
    if budget < 1:
        raise InvalidArgument(f"`max_cells` must be at least 1, got {max_cells}")
    rng = np.random.default_rng(0) if rng is None else rng
    T = gravity_hessian_rate_bounds(arm)
    rate = np.array([np.linalg.norm(T[:, :, j], 2) for j in range(n)])
    divisions = np.ones(n, dtype=int)
    while True:
        j = int(np.argmax((hi - lo) / divisions * rate))
        if np.prod(divisions) // divisions[j] * (divisions[j] + 1) > budget:
            break
        divisions[j] += 1
    half = (hi - lo) / (2 * divisions)
    axes = [lo[j] + (2 * np.arange(divisions[j]) + 1) * half[j] for j in range(n)]
    centres = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, n)

    def norm(q: np.ndarray) -> float:
        H = arm.gravity_jacobian(q)
        return float(np.max(np.abs(np.linalg.eigvalsh(0.5 * (H + H.T)))))

    at_centres = max(norm(c) for c in centres)
    extra = [norm(rng.uniform(lo, hi)) for _ in range(count("samples", samples))]
    sampled = max([at_centres, *extra])
    whole = certified_gravity_bound(arm)
    certified = min(whole, at_centres + float(half @ rate) + 1e-9 * whole)
    return BoxGravityBound(sampled=sampled, certified=certified, cells=len(centres), rate=rate)
