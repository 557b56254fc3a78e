"""The model quantities the viewer and the plots draw, read from the model contract.

The ghost of the viewer and the motor-side curves of :mod:`elastic_pin.plots` show the link
position the motors command; the stiffness discs and the stiffness plots show the joint
stiffness. Both are part of the contract every actuated robot implements
(:class:`~elastic_pin.models.base.ActuatedRobot`: ``commanded_link_position(x)``,
``stiffness(x)`` and the class flag ``variable_stiffness``), so the functions here are thin
calls of it: they keep the names the viewer module had (``motor_side_configuration``,
``joint_stiffness``) and return fresh float arrays of shape ``(n,)``. This module needs neither
meshcat nor matplotlib.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray
from ..models.base import ActuatedRobot

__all__ = ["has_variable_stiffness", "joint_stiffness", "motor_side_configuration"]


def has_variable_stiffness(robot: Any) -> bool:
    """Whether ``robot``'s joint stiffness depends on its state (the viewer then draws discs).

    The contract's ``robot.variable_stiffness``: true for antagonistic joints (Palli eq. 5),
    false for elastic joints (constant K) and for a rigid :class:`~elastic_pin.arm.Arm`.
    """
    return isinstance(robot, ActuatedRobot) and bool(robot.variable_stiffness)


def motor_side_configuration(robot: ActuatedRobot, x: ArrayLike) -> FloatArray:
    """The link configuration the motors impose in [rad], shape ``(n,)``.

    A thin call of the contract, ``robot.commanded_link_position(x)``: for elastic joints the
    joint-side motor positions θ_j = Cθ (Zollo eqs. 1-2), for antagonistic joints the link
    position q̄ where the transmission torque vanishes, φ(q̄; α, β) = 0 (Palli eqs. 37-39),
    the equilibrium the motors set without gravity.

    Raises:
        InvalidArgument: ``x`` is not a state of ``robot``.
    """
    return np.array(robot.commanded_link_position(x), dtype=float).reshape(robot.n)


def joint_stiffness(robot: ActuatedRobot, x: ArrayLike) -> FloatArray:
    """Joint stiffness at state ``x`` in [N·m/rad], shape ``(n,)``.

    A thin call of the contract, ``robot.stiffness(x)``: K for elastic joints, S = ∂φ/∂q for
    antagonistic joints (Palli eq. 5).

    Raises:
        InvalidArgument: ``x`` is not a state of ``robot``.
    """
    return np.array(robot.stiffness(x), dtype=float).reshape(robot.n)
