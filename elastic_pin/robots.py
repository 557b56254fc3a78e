"""Bundled robots: a URDF plus a declarative parameter sidecar, turned into a robot model.

Each bundled robot is ``urdf/<name>.urdf`` with ``urdf/<name>.json`` beside it. The JSON file
holds the elastic parameters (joint stiffness, reflected rotor inertia, damping, optional
coupling; or an antagonistic joint's transmission elements and pulleys; optional dry friction of
joints and motors; optionally the motors' peak torque and speed, set with
``robot.set_motor_limits``) with a one-line reason for each value, the tool frame and a start
configuration, in the versioned format of :mod:`elastic_pin.robot_schema`. :func:`robot_spec`
reads and checks a file; :func:`load_robot` builds the model it describes. A path to a user's
JSON file works too. A loaded robot remembers its :class:`RobotSpec` (``robot.spec``), so that a
saved simulation result can rebuild it
(:func:`~elastic_pin.simulation.record.storage.load_result`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ._validation import FloatArray
from .arm import Arm, load_arm, robot_names
from .errors import InvalidArgument, ParameterFileError, UnknownFrame, UnknownRobot
from .models.antagonistic import AntagonisticRobot
from .models.base import ActuatedRobot
from .models.elastic_joint import ElasticJointRobot
from .models.friction import Friction
from .robot_schema import check_joint_names, read_robot_file, validate_robot_file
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
        kind: ``"elastic_joint"`` or ``"antagonistic"``.
        start_configuration: Link positions the demos start from in [rad], shape ``(n,)``.
        raw: The whole parsed file, reasons included (``"urdf"`` made absolute).
        start_stiffness: Joint stiffness the demos of an antagonistic robot start with in
            [N·m/rad], shape ``(n,)``; ``None`` for elastic-joint robots.
        source: The parameter file itself.
    """

    name: str
    description: str
    urdf: Path
    tool_frame: str
    kind: str
    start_configuration: FloatArray
    raw: dict[str, Any] = field(repr=False)
    start_stiffness: FloatArray | None = None
    source: Path | None = None

    @classmethod
    def from_parameters(cls, data: dict[str, Any], source: str | Path) -> RobotSpec:
        """The spec of a parsed parameter file, checked against its schema.

        Args:
            data: The parsed JSON (as :attr:`raw` holds it, or as read from a file).
            source: The file it came from (or stands for): a relative ``"urdf"`` is relative
                to its folder; used in the messages.

        Raises:
            ParameterFileError: ``data`` does not follow its schema, or its URDF does not
                exist.
        """
        source = Path(source)
        validate_robot_file(data, source)
        raw = dict(data)
        # Relative URDF paths are relative to the parameter file, as for the bundled robots.
        urdf = (source.parent / raw["urdf"]).resolve()
        if not urdf.is_file():
            raise ParameterFileError(
                f"parameter file {source}: `urdf` names no file (looked for {urdf}), "
                f"got {raw['urdf']!r}",
                source=str(source),
                key="urdf",
                value=raw["urdf"],
            )
        raw["urdf"] = str(urdf)
        stiffness = raw.get("start_stiffness")
        return cls(
            name=raw["name"],
            description=raw.get("description", ""),
            urdf=urdf,
            tool_frame=raw["tool_frame"],
            kind=raw["kind"],
            start_configuration=np.array(raw["start_configuration"], dtype=float),
            raw=raw,
            start_stiffness=None if stiffness is None else np.array(stiffness, dtype=float),
            source=source,
        )


def _parameter_file(name_or_path: str | Path) -> Path:
    name = str(name_or_path)
    if name in robot_names():
        return Path(str(resources.files("elastic_pin.urdf"))) / f"{name}.json"
    path = Path(name).expanduser()
    if path.suffix != ".json" or not path.is_file():
        raise UnknownRobot(
            f"`name` {name!r} is not a bundled robot {robot_names()} nor a parameter file"
        )
    return path


def robot_spec(name_or_path: str | Path) -> RobotSpec:
    """Read and check a bundled robot's parameter file by name, or any parameter file by path.

    Args:
        name_or_path: Bundled name such as ``"two_link"``, or the path of a ``.json`` file in
            the format of :mod:`elastic_pin.robot_schema` (``docs/parameter_files.md``).

    Raises:
        UnknownRobot: Neither a bundled name nor an existing ``.json`` file.
        ParameterFileError: The file does not follow its schema, or its URDF does not exist;
            the message names the file, the key and the value.
    """
    source = _parameter_file(name_or_path)
    return RobotSpec.from_parameters(read_robot_file(source), source)


def load_robot(name_or_path: str | Path | RobotSpec) -> ActuatedRobot:
    """A bundled robot (see :func:`robot_names`) with its shipped parameters.

    The parameter file is checked against its schema before anything is built, and its joint
    entries against the URDF's moving joints. The robot keeps the spec it was built from as
    ``robot.spec``.

    Args:
        name_or_path: Bundled name such as ``"two_link"`` or ``"dexter"``, the path of a
            parameter JSON file in the same format (``docs/parameter_files.md``), or a
            :class:`RobotSpec` already read.

    Raises:
        UnknownRobot: Neither a bundled name nor an existing ``.json`` file.
        ParameterFileError: The file does not follow its schema, its tool frame is not in the
            URDF, its joints are not the URDF's, or the model rejects its parameters.
    """
    spec = name_or_path if isinstance(name_or_path, RobotSpec) else robot_spec(name_or_path)
    robot = _build(spec)
    robot.spec = spec
    return robot


def _build(spec: RobotSpec) -> ActuatedRobot:
    source = str(spec.source)
    try:
        arm = load_arm(spec.urdf, tool_frame=spec.tool_frame)
    except UnknownFrame as exc:
        raise ParameterFileError(
            f"parameter file {source}: `tool_frame` is not a frame of {spec.urdf}, "
            f"got {spec.tool_frame!r}",
            source=source,
            key="tool_frame",
            value=spec.tool_frame,
        ) from exc
    arm.name = spec.name
    check_joint_names(spec.raw, source, arm.joint_names)
    try:
        robot: ActuatedRobot
        if spec.kind == "antagonistic":
            robot = _antagonistic(spec, arm)
        else:
            robot = _elastic_joint(spec, arm)
        robot.set_motor_limits(
            _motor_values(spec, "motor_torque_limit"), _motor_values(spec, "motor_speed_limit")
        )
        return robot
    except InvalidArgument as exc:
        # What the schema cannot see (an invertible coupling) the model's constructor checks;
        # its message names the argument, which is the file's key of that name.
        named = re.match(r"`(\w+)`", str(exc))
        key = named[1] if named and named[1] in spec.raw else None
        raise ParameterFileError(
            f"parameter file {source}: the model rejects the parameters: {exc}",
            source=source,
            key=key,
            value=None if key is None else spec.raw[key],
        ) from exc


def _per_joint(spec: RobotSpec, key: str) -> FloatArray:
    return np.array([float(j[key]) for j in spec.raw["joints"]])


def _per_motor(spec: RobotSpec, key: str) -> FloatArray:
    """An antagonistic joint's per-motor key (one number for both, or ``[α, β]``) in the order
    of u: every α motor, then every β motor."""
    joints = spec.raw["joints"]
    pairs = np.array([np.broadcast_to(np.asarray(j[key], dtype=float), (2,)) for j in joints])
    return np.concatenate((pairs[:, 0], pairs[:, 1]))


def _motor_values(spec: RobotSpec, key: str) -> FloatArray | None:
    """An optional motor key (the schema has it for every joint or for none), ``(nu,)``."""
    if key not in spec.raw["joints"][0]:
        return None
    return _per_motor(spec, key) if spec.kind == "antagonistic" else _per_joint(spec, key)


_FRICTION_FIELDS = ("coulomb", "static", "stribeck_velocity", "viscous")


def _friction(spec: RobotSpec, key: str, *, per_motor: bool = False) -> Friction | None:
    """The joints' ``key`` objects as one :class:`Friction` (joints without one: zero), or
    ``None`` when no joint gives it. ``per_motor``: pairs [α, β], in the order of u."""
    joints = spec.raw["joints"]
    if not any(key in j for j in joints):
        return None
    zero = dict.fromkeys(_FRICTION_FIELDS, 0.0) | {"stribeck_velocity": 1.0}
    values = {}
    for name in _FRICTION_FIELDS:
        entries = [j.get(key, zero)[name] for j in joints]
        if per_motor:
            pairs = np.array([np.broadcast_to(np.asarray(e, dtype=float), (2,)) for e in entries])
            values[name] = np.concatenate((pairs[:, 0], pairs[:, 1]))
        else:
            values[name] = np.array(entries, dtype=float)
    return Friction(**values)


def _elastic_joint(spec: RobotSpec, arm: Arm) -> ElasticJointRobot:
    coupling = spec.raw.get("coupling")
    return ElasticJointRobot(
        arm,
        stiffness=_per_joint(spec, "stiffness"),
        motor_inertia=_per_joint(spec, "motor_inertia"),
        motor_damping=_per_joint(spec, "motor_damping"),
        link_damping=_per_joint(spec, "link_damping"),
        coupling=None if coupling is None else np.array(coupling, dtype=float),
        name=spec.name,
        joint_friction=_friction(spec, "joint_friction"),
        motor_friction=_friction(spec, "motor_friction"),
    )


def _antagonistic(spec: RobotSpec, arm: Arm) -> AntagonisticRobot:
    """An antagonistic robot from per-joint entries: ``spring`` (an object with ``law`` and its
    constants), ``motor_radius``, ``joint_radius``, ``link_damping`` and ``motor_inertia``,
    ``motor_damping`` (one number for both motors of the joint, or ``[α, β]``), and the optional
    ``joint_friction``, ``motor_friction`` (its constants per motor like ``motor_damping``)."""
    joints = spec.raw["joints"]
    springs = [element_from_spec(j["spring"], f"joints[{i}].spring") for i, j in enumerate(joints)]
    return AntagonisticRobot(
        arm,
        spring=springs,
        motor_radius=_per_joint(spec, "motor_radius"),
        joint_radius=_per_joint(spec, "joint_radius"),
        motor_inertia=_per_motor(spec, "motor_inertia"),
        motor_damping=_per_motor(spec, "motor_damping"),
        link_damping=_per_joint(spec, "link_damping"),
        name=spec.name,
        joint_friction=_friction(spec, "joint_friction"),
        motor_friction=_friction(spec, "motor_friction", per_motor=True),
    )
