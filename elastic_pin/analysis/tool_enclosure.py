"""Enclosures of the tool position x(q), its Jacobian J(q) and the curvature term Σ_i f_i ∂²x_i/∂q²
over boxes of joint space, for the Cartesian regulation law's certified equilibria.

On the chain of revolute joints from the base to the tool frame (the same tree as
:mod:`.gravity_enclosure`), with ρ_b the tool point seen from joint b in b's frame (backward
pass ρ_parent = p_b + R_b,placement Rot(a_b, q_b) ρ_b, ending in the world position x), the world
Jacobian column of joint b is J_b = ω_b × (x − p_b) = R_0b(a_b × ρ_b), and for a joint a that is
an ancestor of, or equal to, b, ∂J_a/∂q_b = ∂J_b/∂q_a = ω_a × J_b (turning a turns J_b rigidly;
turning b moves x by J_b). So for a world vector f,

    (Σ_i f_i ∂²x_i/∂q_a∂q_b) = f·(ω_a × J_b),

the term the Cartesian law's Jacobian needs (f = K_P e). Vectors are brought to the world frame
by rotating them up the chain, one joint at a time (no interval rotation matrices are
multiplied); the arithmetic is :mod:`.intervals`.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .gravity_enclosure import GravityEnclosure, _skew
from .intervals import Interval, cross, dot, matvec, stack

__all__ = ["ToolEnclosure"]


class ToolEnclosure(GravityEnclosure):
    """Tool position, Jacobian and curvature enclosed over boxes, besides g and ∂g/∂q.

    Args:
        model: The Pinocchio model (revolute joints, as :class:`GravityEnclosure`).
        frame_id: The tool frame's id in ``model``.
    """

    def __init__(self, model: pin.Model, frame_id: int) -> None:
        super().__init__(model)
        frame = model.frames[frame_id]
        self._tool_joint = int(frame.parentJoint) - 1
        self._tool_point = Interval.point(np.array(frame.placement.translation, dtype=float))
        self._tool_rotation = np.array(frame.placement.rotation, dtype=float)
        self._chain = self._ancestors[self._tool_joint] if self._tool_joint >= 0 else []

    def _up(self, b: int, v: Interval, cs: list[tuple[Interval, Interval]]) -> Interval:
        """A vector in joint b's frame, expressed in the world frame."""
        for j in reversed(self._ancestors[b]):
            v = matvec(self._rot[j], self._rotate(j, *cs[j], v, transpose=False))
        return v

    def tool(self, box: Interval) -> tuple[Interval, Interval, list[Interval]]:
        """x ``(B, 3)`` [m], J ``(B, 3, n)`` (world axes) and the world joint axes ω_b
        ``(B, 3)`` over the boxes ``(B, n)``."""
        n = self.n
        batch = box.shape[0]
        cos, sin = box.cos(), box.sin()
        cs = [(cos[:, j], sin[:, j]) for j in range(n)]
        ones = np.ones((batch, 3))
        zero3 = Interval.point(np.zeros((batch, 3)))
        rho = Interval(self._tool_point.lo * ones, self._tool_point.hi * ones)
        columns = [zero3] * n
        axes = [zero3] * n
        for b in reversed(self._chain):
            w = matvec(Interval.point(_skew(self._axis[b])), rho)  # a_b × ρ_b
            columns[b] = self._up(b, w, cs)
            axes[b] = self._up(b, Interval.point(self._axis[b] * ones), cs)
            rho = self._trans[b] + matvec(self._rot[b], self._rotate(b, *cs[b], rho, False))
        return rho, stack(columns, axis=-1), axes

    def curvature(self, f: Interval, J: Interval, axes: list[Interval]) -> Interval:
        """Σ_i f_i ∂²x_i/∂q_a∂q_b ``(B, n, n)`` for world vectors f ``(B, 3)``, from
        :meth:`tool`'s J and axes."""
        n = self.n
        zero = Interval.point(np.zeros(f.shape[0]))
        entries = [[zero] * n for _ in range(n)]
        for b in self._chain:
            Jb = J[..., b]
            for a in self._ancestors[b]:
                value = dot(f, cross(axes[a], Jb))
                entries[a][b] = value
                entries[b][a] = value
        return stack([stack(row, axis=-1) for row in entries], axis=-2)

    def rotation(self, box: Interval) -> Interval:
        """The tool's rotation matrix in the world frame ``(B, 3, 3)`` over the boxes ``(B, n)``
        (its columns, the tool axes, rotated up the chain)."""
        batch = box.shape[0]
        cos, sin = box.cos(), box.sin()
        cs = [(cos[:, j], sin[:, j]) for j in range(self.n)]
        columns = []
        for k in range(3):
            v = Interval.point(np.tile(self._tool_rotation[:, k], (batch, 1)))
            columns.append(v if self._tool_joint < 0 else self._up(self._tool_joint, v, cs))
        return stack(columns, axis=-1)

    def angular_curvature(self, w: Interval, axes: list[Interval]) -> Interval:
        """∂(J_ωᵀw)/∂q at fixed world vector w ``(B, 3)``: entry (a, b) is (ω_b × ω_a)·w for b
        an ancestor of a (∂ω_a/∂q_b = ω_b × ω_a), 0 otherwise; ``(B, n, n)``."""
        n = self.n
        zero = Interval.point(np.zeros(w.shape[0]))
        entries = [[zero] * n for _ in range(n)]
        for a in self._chain:
            for b in self._ancestors[a][:-1]:
                entries[a][b] = dot(w, cross(axes[b], axes[a]))
        return stack([stack(row, axis=-1) for row in entries], axis=-2)
