"""Bundled robots: a URDF plus a declarative parameter sidecar, turned into a robot model.

Each bundled robot is ``urdf/<name>.urdf`` with ``urdf/<name>.json`` beside it. The JSON file
holds the elastic parameters (joint stiffness, reflected rotor inertia, damping, optional
coupling) with a one-line reason for each value, the tool frame and a start configuration.
:func:`load_robot` builds the model the file describes; a path to such a JSON file works too.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ._validation import FloatArray
from .arm import Arm, bundled_robot_file, load_arm, robot_names
from .errors import InvalidArgument, UnknownRobot
from .models.antagonistic import AntagonisticRobot
from .models.base import ActuatedRobot
from .models.elastic_joint import ElasticJointRobot
from .transmissions import element_from_spec

__all__ = ["RobotSpec", "load_robot", "robot_spec"]


@dataclass(frozen=True)
class RobotSpec:
    """The contents of a robot's parameter file.

    Attributes:
        name: Robot name.
        description: One line on what it is.
        urdf: Absolute path of its URDF file.
        tool_frame: Tool frame name.
        kind: ``"elastic_joint"`` (or ``"antagonistic"``).
        start_configuration: Link positions the demos start from in [rad], shape ``(n,)``.
        raw: The whole parsed file, reasons included.
        start_stiffness: Joint stiffness the demos of an antagonistic robot start with in
            [N·m/rad], shape ``(n,)``; ``None`` for elastic-joint robots.
    """

    name: str
    description: str
    urdf: Path
    tool_frame: str
    kind: str
    start_configuration: FloatArray
    raw: dict[str, Any] = field(repr=False)
    start_stiffness: FloatArray | None = None


def robot_spec(name_or_path: str | Path) -> RobotSpec:
    """Parse a bundled robot's sidecar by name, or any sidecar JSON file by path."""
    name = str(name_or_path)
    if name in robot_names():
        raw = bundled_robot_file(name)
    else:
        path = Path(name).expanduser()
        if path.suffix != ".json" or not path.is_file():
            raise UnknownRobot(
                f"`name` {name!r} is not a bundled robot {robot_names()} nor a parameter file"
            )
        try:
            raw = json.loads(path.read_text())
        except json.JSONDecodeError as exc:
            raise InvalidArgument(f"parameter file {path} is not valid JSON: {exc}") from exc
        raw["urdf"] = str((path.parent / raw["urdf"]).resolve())
    try:
        return RobotSpec(
            name=str(raw["name"]),
            description=str(raw.get("description", "")),
            urdf=Path(raw["urdf"]),
            tool_frame=str(raw["tool_frame"]),
            kind=str(raw["kind"]),
            start_configuration=np.array(raw["start_configuration"], dtype=float),
            raw=raw,
            start_stiffness=(
                None
                if raw.get("start_stiffness") is None
                else np.array(raw["start_stiffness"], dtype=float)
            ),
        )
    except KeyError as exc:
        raise InvalidArgument(f"parameter file of {name!r} lacks the entry {exc}") from exc


def _joint_values(spec: RobotSpec, key: str, joint_names: list[str]) -> FloatArray:
    joints = {j["name"]: j for j in spec.raw["joints"]}
    missing = [j for j in joint_names if j not in joints]
    if missing:
        raise InvalidArgument(f"parameter file of {spec.name!r} has no entry for joints {missing}")
    return np.array([float(joints[j][key]) for j in joint_names])


def load_robot(name_or_path: str | Path) -> ActuatedRobot:
    """A bundled robot (see :func:`robot_names`) with its shipped parameters.

    Args:
        name_or_path: Bundled name such as ``"two_link"`` or ``"dexter"``, or the path of a
            parameter JSON file in the same format.
    """
    spec = robot_spec(name_or_path)
    arm = load_arm(spec.urdf, tool_frame=spec.tool_frame)
    arm.name = spec.name
    names = arm.joint_names
    if spec.kind == "elastic_joint":
        coupling = spec.raw.get("coupling")
        return ElasticJointRobot(
            arm,
            stiffness=_joint_values(spec, "stiffness", names),
            motor_inertia=_joint_values(spec, "motor_inertia", names),
            motor_damping=_joint_values(spec, "motor_damping", names),
            link_damping=_joint_values(spec, "link_damping", names),
            coupling=None if coupling is None else np.array(coupling, dtype=float),
            name=spec.name,
        )
    if spec.kind == "antagonistic":
        return _antagonistic(spec, arm, names)
    raise InvalidArgument(f"robot {spec.name!r} has unknown kind {spec.kind!r}")


def _antagonistic(spec: RobotSpec, arm: Arm, names: list[str]) -> AntagonisticRobot:
    """An antagonistic robot from per-joint entries: ``spring`` (an object with ``law`` and its
    constants), ``motor_radius``, ``joint_radius``, ``link_damping`` and ``motor_inertia``,
    ``motor_damping`` (one number for both motors of the joint, or ``[α, β]``)."""
    joints = {j["name"]: j for j in spec.raw["joints"]}
    missing = [j for j in names if j not in joints or "spring" not in joints[j]]
    if missing:
        raise InvalidArgument(
            f"parameter file of {spec.name!r} has no spring for joints {missing}"
        )
    springs = [element_from_spec(joints[j]["spring"], f"{j}.spring") for j in names]

    def per_motor(key: str) -> FloatArray:
        pairs = np.array(
            [np.broadcast_to(np.asarray(joints[j][key], dtype=float), (2,)) for j in names]
        )
        return np.concatenate((pairs[:, 0], pairs[:, 1]))

    try:
        motor_inertia, motor_damping = per_motor("motor_inertia"), per_motor("motor_damping")
    except KeyError as exc:
        raise InvalidArgument(f"parameter file of {spec.name!r} lacks the entry {exc}") from exc
    return AntagonisticRobot(
        arm,
        spring=springs,
        motor_radius=_joint_values(spec, "motor_radius", names),
        joint_radius=_joint_values(spec, "joint_radius", names),
        motor_inertia=motor_inertia,
        motor_damping=motor_damping,
        link_damping=_joint_values(spec, "link_damping", names),
        name=spec.name,
    )
