"""Enclosures of the gravity torque g(q) and of its Jacobian ∂g/∂q over boxes of joint space.

For a kinematic tree of revolute joints (Pinocchio's RX, RY, RZ and unaligned revolute joints),
with joint j's axis a_j in its own frame, world axis ω_j, origin p_j, and the potential
U(q) = −Σ_b m_b g₀·c_b(q) (c_b the centre of mass of body b, g₀ the gravity vector),

    g_j = ∂U/∂q_j = −g₀·(ω_j × r_j),    r_j = Σ_{b ⪰ j} m_b (c_b − p_j),

since moving q_j turns the subtree of j about ω_j through p_j. Turning joint a (an ancestor of,
or equal to, joint b) turns both ω_b and r_b, and turning b moves r_a by ω_b × r_b, so by the
Jacobi identity

    ∂g_a/∂q_b = ∂g_b/∂q_a = −g₀·(ω_a × (ω_b × r_b)),

and 0 when neither joint is an ancestor of the other. All vectors are carried in the frame of
the joint they are used in, which keeps the interval enclosures tight: γ_j = R_0jᵀg₀ by a
forward pass, ρ_j = R_0jᵀ r_j = m_j c_j + Σ_{children k} (M_k p_k + R_jk ρ_k) by a backward
pass (M_k the subtree mass, p_k and R_jk = R_k,placement·Rot(a_k, q_k) the child's placement),
ω_a in frame b by rotating a_a down the chain, so g_j = −γ_j·(a_j × ρ_j) and
∂g_a/∂q_b = −γ_b·(α_ab × (a_b × ρ_b)). A joint rotation acts on a vector as
Rot(a, q)v = aaᵀv + cos q (I − aaᵀ)v + sin q (a × v), which for axis-aligned joints has no
repeated interval operand. Arithmetic is :mod:`.intervals` (outward rounding), vectorized over
the boxes; the model's numbers are taken as exact.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .._validation import FloatArray
from ..errors import InvalidArgument
from .intervals import Interval, cross, dot, matvec, stack

__all__ = ["GravityEnclosure"]

_REVOLUTE = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")


def _skew(a: FloatArray) -> FloatArray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


class GravityEnclosure:
    """g(q) and ∂g/∂q enclosed over boxes of joint space, for a tree of revolute joints.

    Args:
        model: The Pinocchio model (e.g. ``robot.arm.model``); its joints must all be
            revolute with one coordinate (RX, RY, RZ or unaligned).

    Attributes:
        n: Number of joints.

    Raises:
        InvalidArgument: A joint that is not a one-coordinate revolute joint.
    """

    def __init__(self, model: pin.Model) -> None:
        data = model.createData()
        pin.forwardKinematics(model, data, pin.neutral(model))
        self.n = model.nv
        if model.nq != model.nv:
            raise InvalidArgument(f"`model` must have nq = nv, got nq {model.nq}, nv {model.nv}")
        self._parent: list[int] = []
        self._axis: list[FloatArray] = []
        self._rot: list[Interval] = []  # placement rotation of each joint in its parent
        self._trans: list[Interval] = []
        self._mass: list[Interval] = []
        self._mc: list[Interval] = []  # m_b c_b in the joint's frame
        self._aa: list[Interval] = []
        self._perp: list[Interval] = []
        self._skew: list[Interval] = []
        for i in range(1, model.njoints):
            joint = model.joints[i]
            if joint.shortname() not in _REVOLUTE or joint.nq != 1:
                raise InvalidArgument(
                    f"`model` joint {model.names[i]!r} must be revolute (RX, RY, RZ or "
                    f"unaligned), got {joint.shortname()}"
                )
            if joint.idx_v != i - 1:
                raise InvalidArgument(
                    f"`model` joint {model.names[i]!r} must be joint {i - 1} in the velocity "
                    f"vector, got index {joint.idx_v}"
                )
            S = np.array(data.joints[i].S, dtype=float).reshape(6, -1)[:, 0]
            a = S[3:]
            self._parent.append(int(model.parents[i]) - 1)
            self._axis.append(a)
            placement = model.jointPlacements[i]
            self._rot.append(Interval.point(np.array(placement.rotation)))
            self._trans.append(Interval.point(np.array(placement.translation)))
            inertia = model.inertias[i]
            mass = Interval.point(float(inertia.mass))
            self._mass.append(mass)
            self._mc.append(Interval.point(np.array(inertia.lever)) * mass)
            A = Interval.point(a)
            aa = Interval(A.lo[:, None], A.hi[:, None]) * Interval(A.lo[None, :], A.hi[None, :])
            self._aa.append(aa)
            self._perp.append(Interval.point(np.eye(3)) - aa)
            self._skew.append(Interval.point(_skew(a)))
        self._gravity = Interval.point(np.array(model.gravity.linear, dtype=float))
        # ancestors[j]: the joints from the root down to j, j included.
        self._ancestors: list[list[int]] = []
        for j in range(self.n):
            chain = [j]
            while self._parent[chain[0]] >= 0:
                chain.insert(0, self._parent[chain[0]])
            self._ancestors.append(chain)
        self._children: list[list[int]] = [[] for _ in range(self.n)]
        for j, p in enumerate(self._parent):
            if p >= 0:
                self._children[p].append(j)
        # subtree masses
        self._subtree_mass: list[Interval] = list(self._mass)
        for j in reversed(range(self.n)):
            for k in self._children[j]:
                self._subtree_mass[j] = self._subtree_mass[j] + self._subtree_mass[k]

    def _rotate(self, j: int, c: Interval, s: Interval, v: Interval, transpose: bool) -> Interval:
        """Rot(a_j, q_j) v (or its transpose) with cos, sin enclosures c, s of shape ``(B,)``."""
        along = matvec(self._aa[j], v)
        perp = matvec(self._perp[j], v)
        turn = matvec(self._skew[j], v)
        c3 = Interval(c.lo[..., None], c.hi[..., None])
        s3 = Interval(s.lo[..., None], s.hi[..., None])
        return along + c3 * perp - s3 * turn if transpose else along + c3 * perp + s3 * turn

    def __call__(self, box: Interval) -> tuple[Interval, Interval]:
        """Enclosures of g(q) ``(B, n)`` [N·m] and ∂g/∂q ``(B, n, n)`` [N·m/rad] over the boxes.

        Args:
            box: The boxes, an :class:`~elastic_pin.analysis.intervals.Interval` of shape
                ``(B, n)`` in [rad] (point intervals give rigorous values at points).
        """
        n = self.n
        batch = box.shape[0]
        cos = box.cos()
        sin = box.sin()
        cs = [(cos[:, j], sin[:, j]) for j in range(n)]
        ones = np.ones((batch, 3))
        gamma: list[Interval] = []
        # alpha[j][b]: the axis of ancestor j in the frame of b.
        alpha: list[dict[int, Interval]] = [{} for _ in range(n)]
        for j in range(n):
            p = self._parent[j]
            up = Interval(self._gravity.lo * ones, self._gravity.hi * ones) if p < 0 else gamma[p]
            R_T = Interval(self._rot[j].lo.T, self._rot[j].hi.T)
            gamma.append(self._rotate(j, *cs[j], matvec(R_T, up), transpose=True))
            for a in self._ancestors[j][:-1]:
                alpha[j][a] = self._rotate(j, *cs[j], matvec(R_T, alpha[p][a]), transpose=True)
            alpha[j][j] = Interval.point(self._axis[j] * ones)
        rho: list[Interval | None] = [None] * n
        for j in reversed(range(n)):
            r = Interval(self._mc[j].lo * ones, self._mc[j].hi * ones)
            for k in self._children[j]:
                rk = rho[k]
                assert rk is not None
                moved = matvec(self._rot[k], self._rotate(k, *cs[k], rk, transpose=False))
                r = r + moved + self._trans[k] * self._subtree_mass[k]
            rho[j] = r
        g_parts: list[Interval] = []
        torque_arm: list[Interval] = []
        for j in range(n):
            rj = rho[j]
            assert rj is not None
            w = matvec(Interval.point(_skew(self._axis[j])), rj)  # a_j × ρ_j
            torque_arm.append(w)
            g_parts.append(-dot(gamma[j], w))
        g = stack(g_parts, axis=-1)
        zero = Interval.point(np.zeros(batch))
        entries: list[list[Interval]] = [[zero] * n for _ in range(n)]
        for b in range(n):
            for a in self._ancestors[b]:
                value = -dot(gamma[b], cross(alpha[b][a], torque_arm[b]))
                entries[a][b] = value
                entries[b][a] = value
        G = stack([stack(row, axis=-1) for row in entries], axis=-2)
        return g, G
