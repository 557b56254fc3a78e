"""Pieces shared by the regulation laws of Zollo et al. 2005: gains, gravity terms, pose errors.

The laws of this package act in joint coordinates: with a motor-to-joint coupling C the motor
reading θ becomes θ_j = Cθ, the law computes a joint-side torque τ_j, and the motors receive
u = Cᵀτ_j, so that the power θ̇ᵀu = θ̇_jᵀτ_j and the Lyapunov arguments are unchanged. The
gravity-biased motor position of eq. 7, θ̃ = θ_j − K⁻¹g(q_d), and the static link-position
estimate q̄(θ) (the solution of q̄ + K⁻¹g(q̄) = θ_j) are computed here.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from elastic_pin._validation import FloatArray, as_matrix, per_joint
from elastic_pin.errors import ElasticPinError, InvalidArgument
from elastic_pin.models.elastic_joint import ElasticJointRobot

GRAVITY_MODES = ("constant", "online", "static")


def gain_matrix(name: str, value: ArrayLike, size: int) -> FloatArray:
    """A symmetric positive-definite gain from a scalar, a diagonal ``(size,)`` or a matrix."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 2:
        G = as_matrix(name, arr, (size, size))
        if not np.allclose(G, G.T, rtol=0, atol=1e-12 * max(1.0, np.abs(G).max())):
            raise InvalidArgument(f"`{name}` must be symmetric, got {G}")
        if np.linalg.eigvalsh(G).min() <= 0.0:
            raise InvalidArgument(f"`{name}` must be positive definite, got {G}")
        return G
    return np.diag(per_joint(name, value, size, positive=True))


def check_gravity_mode(gravity: str) -> str:
    if gravity not in GRAVITY_MODES:
        raise InvalidArgument(f"`gravity` must be one of {GRAVITY_MODES}, got {gravity!r}")
    return gravity


def check_robot(robot: object) -> ElasticJointRobot:
    if not isinstance(robot, ElasticJointRobot):
        raise InvalidArgument(
            f"`robot` must be an ElasticJointRobot for this law, got {type(robot).__name__}"
        )
    return robot


def wrap_angle(a: FloatArray) -> FloatArray:
    """Angles mapped to [−π, π)."""
    return (a + np.pi) % (2.0 * np.pi) - np.pi


class StaticLinkEstimate:
    """q̄(θ): the link position at rest for motor positions θ_j, by warm-started fixed point.

    The iteration q̄ ← θ_j − K⁻¹g(q̄) contracts when min K > α (Zollo eq. 3); started from the
    previous sample's solution it converges in a few steps (Ott, Albu-Schäffer et al. 2004).
    """

    def __init__(self, robot: ElasticJointRobot, tol: float = 1e-10, max_iter: int = 50) -> None:
        self._arm = robot.arm
        self._kinv = 1.0 / robot.joint_stiffness
        self._tol = tol
        self._max_iter = max_iter
        self._last: FloatArray | None = None

    def __call__(
        self, theta_joint: FloatArray, gravity: Callable[[FloatArray], FloatArray]
    ) -> FloatArray:
        """Solve with ``gravity(q) -> g(q)`` supplied by the caller (its own pin.Data)."""
        q = theta_joint.copy() if self._last is None else self._last
        for _ in range(self._max_iter):
            q_next = theta_joint - self._kinv * gravity(q)
            if float(np.max(np.abs(q_next - q))) < self._tol:
                self._last = q_next
                return q_next
            q = q_next
        raise ElasticPinError(
            f"static link estimate q̄(θ) did not converge for θ = {theta_joint}: the joint "
            "stiffness may be below the gravity bound α (Zollo eq. 3)"
        )

    def reset(self) -> None:
        self._last = None
