"""Robots that differ in their drive constants: the members of a parameter study.

:func:`robot_variants` builds B robots on one arm (the same Pinocchio model, so that a batch of
runs shares one ``pin.ModelPool``) from a robot and per-member values of the constants its kind
lets vary (:attr:`~elastic_pin.models.kinds.ModelKind.variant_parameters`): for elastic joints
(Spong's model, Zollo eqs. 1-2) the joint stiffness K, the rotor inertia B and the motor and
link damping; for antagonistic joints (Palli eqs. 1-3) the pulley radii, the motor inertias and
damping, the link damping and the transmission element of each member. Each member is the
kind's :meth:`~elastic_pin.models.kinds.ModelKind.from_model_parameters` of the robot's own
:meth:`~elastic_pin.models.kinds.ModelKind.model_parameters` with the named constants replaced;
everything not named (the coupling, the friction, the motor limits) is the robot's own.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from .._validation import float_array, short_repr
from ..errors import InvalidArgument
from .base import ActuatedRobot

__all__ = ["robot_variants"]


def _per_member(key: str, value: Any) -> list[Any]:
    """``value``'s entries along its leading member axis: the rows of a numeric array, or the
    entries of a sequence of other values (transmission elements, lists of them)."""
    try:
        array = float_array(key, value, "an array of per-member values")
    except InvalidArgument:
        if isinstance(value, Sequence) and not isinstance(value, str):
            return list(value)
        raise
    if array.ndim == 0:
        raise InvalidArgument(
            f"`{key}` must have a leading member axis, shape (B,) or (B, n), got the scalar "
            f"{short_repr(value)}"
        )
    return list(array)


def robot_variants(robot: ActuatedRobot, **constants: Any) -> list[ActuatedRobot]:
    """One robot per member, each with its own values of the named drive constants.

    Args:
        robot: The robot the members are built from.
        **constants: Per-member values with a leading member axis of one length B, of the
            constants ``robot.variant_parameters`` names: shape ``(B,)`` (one value for every
            joint or motor) or ``(B, n)`` / ``(B, nu)`` (per joint or motor), or a sequence
            of B values. Elastic joints take ``stiffness``, ``motor_inertia``,
            ``motor_damping``, ``link_damping``; antagonistic joints ``motor_radius``,
            ``joint_radius``, ``motor_inertia``, ``motor_damping``, ``link_damping`` and
            ``spring`` (a sequence of B transmission elements, or of per-joint lists).

    Returns:
        B robots on ``robot.arm``, with its name, coupling, friction and motor limits.

    Raises:
        InvalidArgument: A robot whose kind lets nothing vary, an unknown constant, no
            constant, lengths that differ, or a value the robot's constructor refuses (it
            names the argument).
    """
    if not isinstance(robot, ActuatedRobot):
        raise InvalidArgument(f"`robot` must be an elastic-pin robot, got {type(robot).__name__}")
    kind = type(robot)
    known = tuple(kind.variant_parameters)
    if not known:
        raise InvalidArgument(
            f"a {kind.__name__} names no constants a parameter study may vary (its "
            "`variant_parameters` is empty)"
        )
    unknown = sorted(set(constants) - set(known))
    if unknown:
        raise InvalidArgument(
            f"{unknown} are not drive constants of a {kind.__name__}; known: {list(known)}"
        )
    if not constants:
        raise InvalidArgument(f"name at least one of {list(known)} with per-member values")
    values = {key: _per_member(key, value) for key, value in constants.items()}
    sizes = {key: len(v) for key, v in values.items()}
    if len(set(sizes.values())) != 1:
        raise InvalidArgument(f"the constants must have one member count, got {sizes}")
    size = next(iter(sizes.values()))
    if size < 1:
        raise InvalidArgument("the constants must give at least one member")
    base = robot.model_parameters()
    members: list[ActuatedRobot] = []
    for i in range(size):
        parameters = dict(base)
        parameters.update({key: v[i] for key, v in values.items()})
        member = kind.from_model_parameters(
            robot.arm,
            parameters,
            name=robot.name,
            joint_friction=robot.joint_friction,
            motor_friction=robot.motor_friction,
        )
        member.set_motor_limits(robot.motor_torque_limit, robot.motor_speed_limit)
        members.append(member)
    return members
