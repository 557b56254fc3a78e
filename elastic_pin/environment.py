"""Elastic environments that push on the tool (Zollo §4.3, eqs. 40-43).

An environment maps the tool position p and velocity ṗ (world frame) to the force it exerts on
the tool. :class:`ElasticWall` is the paper's elastic contact h = K_e(x_e − x) along the normal
of a plane, with optional damping, active only while the tool is behind the plane and never
pulling. The simulator turns the force into joint torques J(q)ᵀh and records it like a load cell.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ._validation import FloatArray, as_vector, nonnegative_scalar, positive_scalar
from .errors import InvalidArgument

__all__ = ["ElasticWall", "Environment", "as_environments"]


class Environment(ABC):
    """Base class: something that exerts a force on the tool origin."""

    @abstractmethod
    def force(self, position: FloatArray, velocity: FloatArray) -> FloatArray:
        """Force on the tool in [N], world frame, shape ``(3,)``."""

    @abstractmethod
    def in_contact(self, position: FloatArray) -> bool:
        """Whether the tool at ``position`` touches the environment (no force otherwise)."""

    def stiffness_matrix(self) -> FloatArray | None:
        """−∂f/∂p in contact in [N/m], shape ``(3, 3)``, or ``None`` when unknown.

        The simulator's fixed-step integrator refines its step in contact from it (with the
        tool's effective mass); an environment that returns ``None`` is still detected between
        samples, but the step is not adapted to it.
        """
        return None

    def damping_matrix(self) -> FloatArray | None:
        """−∂f/∂ṗ in contact in [N·s/m], shape ``(3, 3)``, or ``None`` when unknown."""
        return None

    def clearance(self, position: FloatArray) -> float:
        """How far in [m] the tool may move from ``position``, in any direction, and stay out
        of contact: a lower bound, 0 when unknown (the default) or in contact.

        The simulator skips the forward kinematics of the integrator's nodes that the arm's
        joint motion since a known clearance cannot have brought into contact.
        """
        del position
        return 0.0


@dataclass(frozen=True)
class ElasticWall(Environment):
    """A plane that resists penetration like a spring-damper.

    The free side is the one the normal points to. With penetration δ = (p_w − p)·n > 0 the
    force on the tool is ``max(0, K_e δ − D_e ṗ·n) n``.

    Args:
        point: A point of the undeformed plane (x_e of eq. 42) in [m], shape ``(3,)``.
        normal: Normal pointing into free space, shape ``(3,)``; normalized here.
        stiffness: K_e in [N/m], positive.
        damping: D_e in [N·s/m], non-negative.
    """

    point: FloatArray
    normal: FloatArray
    stiffness: float
    damping: float = 0.0
    _unit: FloatArray = field(init=False, repr=False, compare=False)

    def __init__(
        self, point: ArrayLike, normal: ArrayLike, stiffness: float, damping: float = 0.0
    ) -> None:
        p = as_vector("point", point, 3)
        n = as_vector("normal", normal, 3)
        norm = float(np.linalg.norm(n))
        if norm < 1e-12:
            raise InvalidArgument(f"`normal` must be a non-zero vector, got {n}")
        k = positive_scalar("stiffness", stiffness)
        d = nonnegative_scalar("damping", damping)
        object.__setattr__(self, "point", p)
        object.__setattr__(self, "normal", n / norm)
        object.__setattr__(self, "stiffness", k)
        object.__setattr__(self, "damping", d)

    def penetration(self, position: FloatArray) -> float:
        """δ = (p_w − p)·n in [m]; positive inside the wall."""
        return float((self.point - position) @ self.normal)

    def in_contact(self, position: FloatArray) -> bool:
        """Whether the tool is behind the plane (δ > 0)."""
        return self.penetration(position) > 0.0

    def clearance(self, position: FloatArray) -> float:
        """The distance −δ to the plane on its free side in [m], 0 behind it."""
        return max(0.0, -self.penetration(position))

    def stiffness_matrix(self) -> FloatArray:
        """K_e n nᵀ in [N/m], shape ``(3, 3)``: the wall resists along its normal only."""
        return self.stiffness * np.outer(self.normal, self.normal)

    def damping_matrix(self) -> FloatArray:
        """D_e n nᵀ in [N·s/m], shape ``(3, 3)``."""
        return self.damping * np.outer(self.normal, self.normal)

    def force(self, position: FloatArray, velocity: FloatArray) -> FloatArray:
        """``max(0, K_e δ − D_e ṗ·n) n`` in [N] while δ > 0 (the wall never pulls), else 0."""
        delta = self.penetration(position)
        if delta <= 0.0:
            return np.zeros(3)
        magnitude = self.stiffness * delta - self.damping * float(velocity @ self.normal)
        return max(magnitude, 0.0) * self.normal


def as_environments(environment: Environment | Iterable[Environment] | None) -> list[Environment]:
    """``environment`` (one, several or ``None``) as a checked list."""
    if environment is None:
        return []
    envs = [environment] if isinstance(environment, Environment) else list(environment)
    for e in envs:
        if not isinstance(e, Environment):
            raise InvalidArgument(
                f"`environment` must be an Environment or a list of them, got {type(e).__name__}"
            )
    return envs
