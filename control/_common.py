"""Argument checks shared by the regulation laws of Zollo et al. 2005: gains, robot, angles.

The laws of this package act in joint coordinates: with a motor-to-joint coupling C the motor
reading θ becomes θ_j = Cθ, the law computes a joint-side torque τ_j, and the motors receive
u = Cᵀτ_j, so that the power θ̇ᵀu = θ̇_jᵀτ_j and the Lyapunov arguments are unchanged. Their
gain matrices (K_P, K_D of eqs. 6, 26) are checked symmetric positive definite here, and
angle differences are wrapped to [−π, π); the gravity terms are in :mod:`.gravity`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from elastic_pin._validation import FloatArray, as_matrix, float_array, per_joint
from elastic_pin.errors import InvalidArgument
from elastic_pin.models.elastic_joint import ElasticJointRobot


def read_only(arr: FloatArray) -> FloatArray:
    """``arr`` (a fresh array the caller owns) marked read-only, and returned.

    A law's gains and targets are fixed when it is built: the law, and every
    :class:`~elastic_pin.control.ControllerBatch` made of it, precompute from them, so a change
    in place would reach some of these and not others. A law with other gains is a new law.
    """
    arr.flags.writeable = False
    return arr


def gain_matrix(name: str, value: ArrayLike, size: int) -> FloatArray:
    """A symmetric positive-definite gain from a scalar, a diagonal ``(size,)`` or a matrix."""
    arr = float_array(name, value, f"a number, a ({size},) diagonal or a ({size}, {size}) matrix")
    if arr.ndim == 2:
        G = as_matrix(name, arr, (size, size))
        if not np.allclose(G, G.T, rtol=0, atol=1e-12 * max(1.0, np.abs(G).max())):
            raise InvalidArgument(f"`{name}` must be symmetric, got {G}")
        if np.linalg.eigvalsh(G).min() <= 0.0:
            raise InvalidArgument(f"`{name}` must be positive definite, got {G}")
        return G
    return np.diag(per_joint(name, arr, size, positive=True))


def check_robot(robot: object) -> ElasticJointRobot:
    if not isinstance(robot, ElasticJointRobot):
        raise InvalidArgument(
            f"`robot` must be an ElasticJointRobot for this law, got {type(robot).__name__}"
        )
    return robot


def wrap_angle(a: FloatArray) -> FloatArray:
    """Angles mapped to [−π, π)."""
    return (a + np.pi) % (2.0 * np.pi) - np.pi
