"""Motor saturation in the simulator: what ``simulate(..., torque_limit=...)`` clips u to.

The drive delivers at most its peak torque, and near its speed limit it cannot drive the motor
faster. :func:`saturation_from` turns the ``torque_limit`` argument into a :class:`Saturation`
applied to every command at its sample, before the zero-order hold:

- a number or an ``(nu,)`` array: u is clipped to ±limit;
- ``"robot"``: the robot's :attr:`~elastic_pin.models.base.ActuatedRobot.motor_torque_limit`
  (peak torques, from the parameter file's ``motor_torque_limit``), and its
  :attr:`~elastic_pin.models.base.ActuatedRobot.motor_speed_limit` when given;
- ``"urdf"``: the URDF's ``effort`` limits, for robots whose motors each drive their own joint
  (:attr:`~elastic_pin.models.kinds.ModelKind.motor_to_joint_matrix` the identity: the URDF
  gives joint torques; an unlimited continuous joint stays unlimited).

The speed limit is a sampled model of a drive whose voltage is exhausted: a motor whose speed
``|θ̇ᵢ|`` is at or beyond its limit ωᵢ at a sample gets no torque in the direction of its motion
(uᵢθ̇ᵢ > 0 becomes uᵢ = 0); torque against the motion, braking, passes. The torque is held
over the sample, so a motor can overshoot its limit by at most one sample of acceleration,
``dt·|θ̈|`` (the springs and the load may also drive it faster; the drive does not).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._validation import FloatArray, per_joint, short_repr
from ..errors import InvalidArgument
from ..models.base import ActuatedRobot

__all__ = ["Saturation", "saturation_from"]


@dataclass(frozen=True)
class Saturation:
    """The motor limits a run applies to each command.

    Attributes:
        torque: Largest ``|uᵢ|`` in [N·m], shape ``(nu,)`` (``inf`` for none).
        speed: Motor speed limits in [rad/s], shape ``(nu,)``, or ``None`` for none.
        velocity_index: Where the motor velocities θ̇ sit in the state, in the order of u.
        source: What the limits came from (``"robot"``, ``"urdf"`` or ``"argument"``).
    """

    torque: FloatArray
    speed: FloatArray | None
    velocity_index: NDArray[np.intp]
    source: str

    def __call__(self, u: FloatArray, x: FloatArray) -> FloatArray:
        """The command the drives deliver for the command ``u`` in the state ``x``, ``(nu,)``."""
        u = np.clip(u, -self.torque, self.torque)
        if self.speed is None:
            return u
        speed = x[self.velocity_index]
        # At or beyond its speed limit a drive can only brake.
        return np.where((np.abs(speed) >= self.speed) & (u * speed > 0.0), 0.0, u)


def saturation_from(robot: ActuatedRobot, torque_limit: object) -> Saturation | None:
    """The :class:`Saturation` that ``torque_limit`` asks for, or ``None`` for none.

    Args:
        robot: The plant.
        torque_limit: ``None``, ``"robot"``, ``"urdf"``, or a positive number or ``(nu,)``
            array in [N·m].

    Raises:
        InvalidArgument: An unknown string or a non-positive limit; ``"robot"`` for a robot
            without ``motor_torque_limit``; ``"urdf"`` for a robot with more motors than
            joints or a coupling matrix, or a URDF joint with effort limit 0.
    """
    if torque_limit is None:
        return None
    index = np.asarray(robot.layout.motor_velocities, dtype=np.intp)
    if isinstance(torque_limit, str):
        if torque_limit == "robot":
            if robot.motor_torque_limit is None:
                raise InvalidArgument(
                    f"`torque_limit` 'robot' applies the robot's motor limits, but robot "
                    f"{robot.name!r} has no `motor_torque_limit`: give `motor_torque_limit` "
                    "(and `motor_speed_limit`) for every joint in its parameter file, or call "
                    "robot.set_motor_limits(torque_limit=..., speed_limit=...)"
                )
            speed = robot.motor_speed_limit
            return Saturation(
                np.array(robot.motor_torque_limit),
                None if speed is None else np.array(speed),
                index,
                "robot",
            )
        if torque_limit == "urdf":
            return Saturation(_urdf_efforts(robot), None, index, "urdf")
        raise InvalidArgument(
            f"`torque_limit` must be None, 'robot', 'urdf', a positive number or an array of "
            f"shape ({robot.nu},), got {torque_limit!r}"
        )
    if isinstance(torque_limit, bool):
        raise InvalidArgument(f"`torque_limit` must be a number or an array, got {torque_limit!r}")
    limit = per_joint("torque_limit", torque_limit, robot.nu, positive=True)  # type: ignore[arg-type]
    return Saturation(limit, None, index, "argument")


def _urdf_efforts(robot: ActuatedRobot) -> FloatArray:
    if robot.nu != robot.n:
        raise InvalidArgument(
            f"`torque_limit` 'urdf' takes the URDF's effort limits, one per joint, but robot "
            f"{robot.name!r} has {robot.nu} motors for {robot.n} joints (antagonistic "
            "joints): give each motor's limit, with `motor_torque_limit` in the parameter file "
            f"and torque_limit='robot', or an array of shape ({robot.nu},)"
        )
    C = robot.motor_to_joint_matrix
    if C is None:
        raise InvalidArgument(
            f"`torque_limit` 'urdf' takes the URDF's effort limits, which are joint torques, "
            f"but robot {robot.name!r} (a {type(robot).__name__}) does not say that each motor "
            "drives its own joint (its `motor_to_joint_matrix` is None): give each motor's "
            "limit, with torque_limit='robot' or an array of shape "
            f"({robot.nu},)"
        )
    if not np.array_equal(C, np.eye(robot.n)):
        raise InvalidArgument(
            f"`torque_limit` 'urdf' takes the URDF's effort limits, which are joint torques, "
            f"but the motors of robot {robot.name!r} are coupled to several joints "
            "(`coupling`): give each motor's limit, with `motor_torque_limit` in the parameter "
            f"file and torque_limit='robot', or an array of shape ({robot.nu},)"
        )
    effort = np.array(robot.arm.model.effortLimit, dtype=float)
    bad = [name for name, e in zip(robot.arm.joint_names, effort, strict=True) if not e > 0.0]
    if bad:
        raise InvalidArgument(
            f"`torque_limit` 'urdf': the URDF of robot {robot.name!r} gives joints {bad} the "
            f"effort limit {short_repr(effort)} [N·m], which allows no torque at all: set "
            "their effort in the URDF, or pass the limits as an array"
        )
    return effort
