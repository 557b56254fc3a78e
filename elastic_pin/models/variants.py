"""Robots that differ in their drive constants: the members of a parameter study.

:func:`robot_variants` builds B robots on one arm (the same Pinocchio model, so that a batch of
runs shares one ``pin.ModelPool``) from a robot and per-member values of its drive constants:
for elastic joints (Spong's model, Zollo eqs. 1-2) the joint stiffness K, the rotor inertia B
and the motor and link damping; for antagonistic joints (Palli eqs. 1-3) the pulley radii,
the motor inertias and damping, the link damping and the transmission element of each member.
Everything not named (the coupling, the friction, the motor limits) is the robot's own.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from .._validation import float_array
from ..errors import InvalidArgument
from .antagonistic import AntagonisticRobot
from .base import ActuatedRobot
from .elastic_joint import ElasticJointRobot

__all__ = ["robot_variants"]

_ELASTIC = ("stiffness", "motor_inertia", "motor_damping", "link_damping")
_ANTAGONISTIC = (
    "spring",
    "motor_radius",
    "joint_radius",
    "motor_inertia",
    "motor_damping",
    "link_damping",
)


def _current(robot: ActuatedRobot) -> dict[str, Any]:
    if isinstance(robot, ElasticJointRobot):
        return {
            "stiffness": robot.joint_stiffness,
            "motor_inertia": robot.motor_inertia,
            "motor_damping": robot.motor_damping,
            "link_damping": robot.link_damping,
        }
    assert isinstance(robot, AntagonisticRobot)
    return {
        "spring": robot.spring,
        "motor_radius": robot.motor_radius,
        "joint_radius": robot.joint_radius,
        "motor_inertia": robot.motor_inertia,
        "motor_damping": robot.motor_damping,
        "link_damping": robot.link_damping,
    }


def robot_variants(robot: ActuatedRobot, **constants: Any) -> list[ActuatedRobot]:
    """One robot per member, each with its own values of the named drive constants.

    Args:
        robot: The robot the members are built from.
        **constants: Per-member values with a leading member axis of one length B: shape
            ``(B,)`` (one value for every joint or motor) or ``(B, n)`` / ``(B, nu)`` (per
            joint or motor). Elastic joints take ``stiffness``, ``motor_inertia``,
            ``motor_damping``, ``link_damping``; antagonistic joints ``motor_radius``,
            ``joint_radius``, ``motor_inertia``, ``motor_damping``, ``link_damping`` and
            ``spring`` (a sequence of B transmission elements, or of per-joint lists).

    Returns:
        B robots on ``robot.arm``, with its name, coupling, friction and motor limits.

    Raises:
        InvalidArgument: An unknown constant, no constant, lengths that differ, or a value
            the robot's constructor refuses (it names the argument).
    """
    known: tuple[str, ...]
    if isinstance(robot, ElasticJointRobot):
        known = _ELASTIC
    elif isinstance(robot, AntagonisticRobot):
        known = _ANTAGONISTIC
    else:
        raise InvalidArgument(
            f"`robot` must be an ElasticJointRobot or an AntagonisticRobot, got "
            f"{type(robot).__name__}"
        )
    unknown = sorted(set(constants) - set(known))
    if unknown:
        raise InvalidArgument(
            f"{unknown} are not drive constants of a {type(robot).__name__}; known: {list(known)}"
        )
    if not constants:
        raise InvalidArgument(f"name at least one of {list(known)} with per-member values")
    values: dict[str, Sequence[Any]] = {}
    for key, value in constants.items():
        if key == "spring":
            if not isinstance(value, Sequence) or isinstance(value, str):
                raise InvalidArgument("`spring` must be a sequence of one element per member")
            values[key] = list(value)
            continue
        array = float_array(key, value, "an array of per-member values")
        if array.ndim not in (1, 2):
            raise InvalidArgument(
                f"`{key}` must have shape (B,) or (B, n) with a leading member axis, got "
                f"shape {array.shape}"
            )
        values[key] = list(array)
    sizes = {key: len(v) for key, v in values.items()}
    if len(set(sizes.values())) != 1:
        raise InvalidArgument(f"the constants must have one member count, got {sizes}")
    size = next(iter(sizes.values()))
    if size < 1:
        raise InvalidArgument("the constants must give at least one member")
    base = _current(robot)
    members: list[ActuatedRobot] = []
    for i in range(size):
        kwargs = dict(base)
        kwargs.update({key: v[i] for key, v in values.items()})
        member: ActuatedRobot
        if isinstance(robot, ElasticJointRobot):
            member = ElasticJointRobot(
                robot.arm,
                coupling=robot.coupling,
                name=robot.name,
                joint_friction=robot.joint_friction,
                motor_friction=robot.motor_friction,
                **kwargs,
            )
        else:
            member = AntagonisticRobot(
                robot.arm,
                name=robot.name,
                joint_friction=robot.joint_friction,
                motor_friction=robot.motor_friction,
                **kwargs,
            )
        member.set_motor_limits(robot.motor_torque_limit, robot.motor_speed_limit)
        members.append(member)
    return members
