"""The environment's push on the tool during a simulation (Zollo eq. 40).

An :class:`~elastic_pin.environment.Environment` gives a force on the tool from its position
and velocity; the simulator turns it into joint torques J_p(q)ᵀf through the translational part
of the tool's geometric Jacobian, skipping the Jacobian when no environment is in contact, and
records the force at every sample like a load cell.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from .._validation import FloatArray
from ..environment import Environment
from ..models.base import ActuatedRobot

__all__ = ["contact_force", "external_torque_function"]


def _tool_position_velocity(
    robot: ActuatedRobot, x: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    arm = robot.arm
    n = robot.n
    J = pin.computeFrameJacobian(
        arm.model, arm.data, x[:n], arm.tool_frame_id, pin.LOCAL_WORLD_ALIGNED
    ).reshape(6, n)[:3]
    p = arm.data.oMf[arm.tool_frame_id].translation
    return np.array(p), J @ x[n : 2 * n], np.array(J)


def contact_force(robot: ActuatedRobot, envs: list[Environment], x: FloatArray) -> FloatArray:
    """Total force of the environments on the tool at state ``x`` in [N], shape ``(3,)``."""
    p, v, _ = _tool_position_velocity(robot, x)
    return sum((e.force(p, v) for e in envs), np.zeros(3))


def external_torque_function(
    robot: ActuatedRobot, envs: list[Environment]
) -> Callable[[FloatArray], FloatArray | None] | None:
    """``torque(x)``: the joint torques J_p(q)ᵀf of the contact force, ``None`` out of contact;
    or ``None`` when there is no environment."""
    if not envs:
        return None
    arm = robot.arm
    n = robot.n
    fid = arm.tool_frame_id

    def torque(x: FloatArray) -> FloatArray | None:
        pin.forwardKinematics(arm.model, arm.data, x[:n])
        p = pin.updateFramePlacement(arm.model, arm.data, fid).translation
        if not any(e.in_contact(p) for e in envs):
            return None
        p, v, J = _tool_position_velocity(robot, x)
        f = sum((e.force(p, v) for e in envs), np.zeros(3))
        return J.T @ f

    return torque
