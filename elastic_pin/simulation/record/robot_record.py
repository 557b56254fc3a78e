"""A robot as a saved simulation result records it: its parameters, and how to rebuild it.

:func:`describe_robot` writes down what defines a robot's dynamics as JSON values: the arm's
inertial fingerprint (joint names and types, body inertias, joint placements, limits, gravity,
tool frame), the model constants its kind declares
(:meth:`~elastic_pin.models.kinds.ModelKind.model_parameters`: elastic joints' stiffness K,
rotor inertia B, damping, coupling C; antagonistic joints' transmission element (its law and
constants), pulley radii, inertia, damping; any other kind's constructor arguments), and for
every kind the motor limits and the joint and motor friction. The record names the kind by its
declared ``record_kind`` (:func:`~elastic_pin.models.kinds.robot_kinds`); a robot whose class
declares none cannot be saved. Floats are written by ``repr`` (exact round trip), non-finite
ones as the strings ``"inf"``, ``"-inf"``, ``"nan"``. It also records the robot's origin: a
bundled name, a parameter file (its whole parsed content, so the robot can be rebuilt after the
file moved), or the URDF and constructor arguments of a robot built in code.
:func:`rebuild_robot` builds the robot again from that record (the kind's
:meth:`~elastic_pin.models.kinds.ModelKind.from_model_parameters`) and :func:`check_robot`
proves that a robot has exactly the recorded parameters.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..._validation import short_repr
from ...arm import Arm, load_arm, robot_names
from ...errors import ElasticPinError, InvalidArgument
from ...models.base import ActuatedRobot
from ...models.friction import Friction
from ...models.kinds import robot_kinds
from ...robots import RobotSpec, load_robot, robot_spec
from ...transmissions import TransmissionElement
from ...transmissions.jointwise import JointwiseElement
from ...transmissions.laws import BUILTIN_LAWS

__all__ = ["RobotRecord", "check_robot", "describe_robot", "from_json", "rebuild_robot", "to_json"]

_LAWS: dict[str, type[TransmissionElement]] = {cls.law: cls for cls in BUILTIN_LAWS}


def to_json(value: Any) -> Any:
    """``value`` as JSON data: arrays as nested lists, non-finite floats as strings."""
    if isinstance(value, np.ndarray):
        return to_json(value.tolist())
    if isinstance(value, dict):
        return {str(k): to_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_json(v) for v in value]
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        f = float(value)
        return f if math.isfinite(f) else str(f)  # "inf", "-inf", "nan"
    if value is None or isinstance(value, str):
        return value
    raise InvalidArgument(f"cannot store a {type(value).__name__} as JSON: {value!r}")


def from_json(value: Any) -> Any:
    """A number (or nested list of numbers) written by :func:`to_json` as floats."""
    if isinstance(value, list):
        return [from_json(v) for v in value]
    if value in ("inf", "-inf", "nan"):
        return float(value)
    return value


@dataclass(frozen=True)
class RobotRecord:
    """What a saved result records about its robot.

    Attributes:
        kind: The kind's declared ``record_kind``, e.g. ``"ElasticJointRobot"`` (for a class
            that declares none, its class name: such a record cannot be saved).
        name: The robot's name.
        parameters: Its arm fingerprint and model constants as JSON data; ``None`` when this
            release cannot write them down (see ``unsupported``).
        origin: How it was made, as JSON data. Its ``"how"`` is ``"bundled"`` (with
            ``"name"``), ``"parameter_file"`` (``"path"`` and the parsed ``"content"``),
            ``"urdf"`` (the arm's file, tool frame, kept joints and package folders) or
            ``"code"`` (an arm built from a bare ``pin.Model``).
        unsupported: Why the robot cannot be rebuilt from the record (empty when it can).
    """

    kind: str
    name: str
    parameters: dict[str, Any] | None
    origin: dict[str, Any]
    unsupported: str = ""

    def as_json(self) -> dict[str, Any]:
        """The record as JSON data.

        Raises:
            InvalidArgument: The kind is not a declared one (:func:`robot_kinds`): a file
                holding the record could never be loaded.
        """
        if self.kind not in robot_kinds():
            raise InvalidArgument(
                f"`result` cannot be saved: its robot {self.name!r} is a {self.kind}, and "
                f"{self.unsupported}"
            )
        return {
            "kind": self.kind,
            "name": self.name,
            "parameters": self.parameters,
            "origin": self.origin,
            "unsupported": self.unsupported,
        }

    @classmethod
    def from_json(cls, data: Any, where: str = "`robot`") -> RobotRecord:
        """The record from :meth:`as_json`'s data, its entries' types checked.

        Args:
            data: The JSON data.
            where: What the data is, to start the messages with.

        Raises:
            InvalidArgument: An entry is missing or of the wrong type (the message names it).
        """
        if not isinstance(data, dict):
            raise InvalidArgument(f"{where} must be a JSON object, got {short_repr(data)}")
        wanted: dict[str, tuple[type, ...]] = {
            "kind": (str,),
            "name": (str,),
            "parameters": (dict, type(None)),
            "origin": (dict,),
            "unsupported": (str,),
        }
        for key, types in wanted.items():
            if key not in data and key != "unsupported":
                raise InvalidArgument(f"{where}: `{key}` is missing")
            if key in data and not isinstance(data[key], types):
                raise InvalidArgument(f"{where}: `{key}` is {short_repr(data[key])}")
        kinds = robot_kinds()
        if data["kind"] not in kinds:
            raise InvalidArgument(
                f"{where}: `kind` {data['kind']!r} is not one of {sorted(kinds)} (a kind defined "
                "outside elastic-pin is known once the module defining it is imported)"
            )
        how = data["origin"].get("how")
        if how not in _ORIGINS:
            raise InvalidArgument(
                f"{where}: `origin.how` {short_repr(how)} is not one of {_ORIGINS}"
            )
        return cls(
            kind=data["kind"],
            name=data["name"],
            parameters=data["parameters"],
            origin=data["origin"],
            unsupported=data.get("unsupported", ""),
        )


#: The ways a robot can have been made.
_ORIGINS = ("bundled", "parameter_file", "urdf", "code")


class _NotDescribable(Exception):
    pass


def _arm_fingerprint(arm: Arm) -> dict[str, Any]:
    model = arm.model
    joints = range(1, model.njoints)
    return to_json(
        {
            "joint_names": list(arm.joint_names),
            "joint_types": [model.joints[i].shortname() for i in joints],
            "tool_frame": arm.tool_frame,
            "tool_placement": model.frames[arm.tool_frame_id].placement.homogeneous,
            "gravity": model.gravity.linear,
            "inertias": [
                [
                    float(model.inertias[i].mass),
                    *model.inertias[i].lever,
                    *model.inertias[i].inertia.ravel(),
                ]
                for i in joints
            ],
            "placements": [model.jointPlacements[i].homogeneous for i in joints],
            "lower_limits": model.lowerPositionLimit,
            "upper_limits": model.upperPositionLimit,
            "velocity_limits": model.velocityLimit,
            "effort_limits": model.effortLimit,
        }
    )


def _element(e: TransmissionElement) -> dict[str, Any]:
    if type(e) is JointwiseElement:
        return {"law": "jointwise", "elements": [_element(el) for el in e.elements]}
    if type(e) not in BUILTIN_LAWS:
        raise _NotDescribable(
            f"its transmission element {e!r} is a {type(e).__name__}, not one of the built-in "
            f"laws {sorted(_LAWS)} whose constants a record can hold"
        )
    lo, hi = e.working_range
    return to_json({"law": e.law, "constants": dict(e.parameters()), "working_range": [lo, hi]})


def _element_from(data: dict[str, Any]) -> TransmissionElement:
    if data["law"] == "jointwise":
        return JointwiseElement([_element_from(d) for d in data["elements"]])
    constants = {k: np.array(from_json(v), dtype=float) for k, v in data["constants"].items()}
    lo, hi = (np.array(from_json(b), dtype=float) for b in data["working_range"])
    return _LAWS[data["law"]](**constants, working_range=(lo, hi))


def _constants(robot: ActuatedRobot) -> dict[str, Any]:
    return {**_model_constants(robot), **_drive_constants(robot)}


def _drive_constants(robot: ActuatedRobot) -> dict[str, Any]:
    """What every robot kind carries beside its model: the motors' limits, the friction."""
    return to_json(
        {
            "motor_torque_limit": robot.motor_torque_limit,
            "motor_speed_limit": robot.motor_speed_limit,
            "joint_friction": _friction_constants(robot.joint_friction),
            "motor_friction": _friction_constants(robot.motor_friction),
        }
    )


_FRICTION_FIELDS = ("coulomb", "static", "stribeck_velocity", "viscous")


def _friction_constants(friction: Friction | None) -> dict[str, Any] | None:
    return None if friction is None else {k: getattr(friction, k) for k in _FRICTION_FIELDS}


def _friction_from(data: dict[str, Any] | None) -> Friction | None:
    if data is None:
        return None
    return Friction(**{k: np.array(from_json(data[k]), dtype=float) for k in _FRICTION_FIELDS})


def _set_drive_constants(robot: ActuatedRobot, p: dict[str, Any]) -> ActuatedRobot:
    def optional(key: str) -> Any:
        value = p.get(key)
        return None if value is None else from_json(value)

    robot.set_motor_limits(optional("motor_torque_limit"), optional("motor_speed_limit"))
    return robot


#: What the record holds beside the model parameters (the arm and the drive constants).
_NOT_MODEL = frozenset(
    ("arm", "motor_torque_limit", "motor_speed_limit", "joint_friction", "motor_friction")
)


def _encoded(value: Any, where: str) -> Any:
    """A model parameter as JSON data: transmission elements by law and constants, arrays as
    lists (:func:`to_json`)."""
    if isinstance(value, TransmissionElement):
        return _element(value)
    if isinstance(value, dict):
        return {str(k): _encoded(v, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_encoded(v, f"{where}[{i}]") for i, v in enumerate(value)]
    try:
        return to_json(value)
    except InvalidArgument as exc:
        raise _NotDescribable(f"its parameter `{where}` cannot be written down: {exc}") from exc


def _is_numbers(value: Any) -> bool:
    if isinstance(value, list):
        return all(_is_numbers(v) for v in value)
    return (isinstance(value, int | float) and not isinstance(value, bool)) or value in (
        "inf",
        "-inf",
        "nan",
    )


def _decoded(value: Any) -> Any:
    """A model parameter from :func:`_encoded`'s data: lists of numbers as float arrays,
    transmission elements as elements, everything else as JSON gives it."""
    if isinstance(value, dict):
        if "law" in value:
            return _element_from(value)
        return {k: _decoded(v) for k, v in value.items()}
    if isinstance(value, list):
        if _is_numbers(value):
            return np.array(from_json(value), dtype=float)
        return [_decoded(v) for v in value]
    return from_json(value)


def _model_constants(robot: ActuatedRobot) -> dict[str, Any]:
    parameters = robot.model_parameters()
    clash = sorted(_NOT_MODEL & set(parameters))
    if clash:
        raise _NotDescribable(
            f"its model_parameters() name {clash}, which the record keeps for the arm and "
            "the drive constants"
        )
    return {str(k): _encoded(v, str(k)) for k, v in parameters.items()}


def _bundled_name(spec: RobotSpec) -> str | None:
    if spec.source is None or spec.source.stem not in robot_names():
        return None
    shipped = robot_spec(spec.source.stem).source
    same = shipped is not None and shipped.resolve() == spec.source.resolve()
    return spec.source.stem if same else None


def _origin(robot: ActuatedRobot) -> dict[str, Any]:
    spec = robot.spec
    if spec is not None:
        bundled = _bundled_name(spec)
        if bundled is not None:
            return {"how": "bundled", "name": bundled, "content": spec.raw}
        return {"how": "parameter_file", "path": str(spec.source), "content": spec.raw}
    arm = robot.arm
    if arm.urdf_path is None:
        return {"how": "code"}
    return {
        "how": "urdf",
        "urdf": str(Path(arm.urdf_path).resolve()),
        "arm_name": arm.name,
        "tool_frame": arm.tool_frame,
        "joints": None if arm.kept_joints is None else list(arm.kept_joints),
        "package_dirs": [str(d) for d in arm.package_dirs],
    }


def _kind(robot: ActuatedRobot) -> str | None:
    return type(robot).declared_kind()


def describe_robot(robot: ActuatedRobot) -> RobotRecord:
    """The record of ``robot``: its parameters and where it came from.

    For a robot whose class declares no ``record_kind`` the record has no parameters and says
    so in ``unsupported``; saving it (:meth:`RobotRecord.as_json`) raises.
    """
    origin = _origin(robot)
    kind = _kind(robot)
    if kind is None:
        name = type(robot).__name__
        return RobotRecord(
            name,
            robot.name,
            None,
            origin,
            f"the class {name} declares no `record_kind` (the name saved results give the kind) "
            "and `model_parameters()` (its constructor's arguments): declare both to save "
            "results of this kind (elastic_pin.models.ModelKind)",
        )
    try:
        parameters: dict[str, Any] | None = {
            "arm": _arm_fingerprint(robot.arm),
            **_constants(robot),
        }
        unsupported = ""
    except _NotDescribable as exc:
        parameters, unsupported = None, f"the robot cannot be written down: {exc}"
    if not unsupported and origin["how"] == "code":
        unsupported = "its arm was built in code from a pin.Model, not loaded from a URDF file"
    return RobotRecord(kind, robot.name, parameters, origin, unsupported)


def _differences(a: Any, b: Any, path: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for key in sorted(set(a) | set(b)):
            where = f"{path}.{key}" if path else key
            if key not in a or key not in b:
                out.append(f"`{where}` is in only one of them")
            else:
                out.extend(_differences(a[key], b[key], where))
        return out
    return [] if a == b else [f"`{path}` is {_short(b)}, recorded {_short(a)}"]


def _short(value: Any) -> str:
    text = json.dumps(value)
    return text if len(text) <= 80 else text[:77] + "..."


def check_robot(robot: ActuatedRobot, record: RobotRecord) -> None:
    """Check that ``robot`` has exactly the parameters in ``record``.

    Raises:
        InvalidArgument: Another model class, or parameters that differ (each named).
    """
    kind = _kind(robot)
    if kind != record.kind:
        this = type(robot).__name__ if kind is None else kind
        raise InvalidArgument(
            f"`robot` is a {this}, the result was simulated with a {record.kind}"
        )
    if record.parameters is None:
        return  # nothing recorded to compare with (the class and the sizes are checked)
    mine = describe_robot(robot).parameters
    diff = _differences(record.parameters, json.loads(json.dumps(mine)))
    if diff:
        raise InvalidArgument(
            f"`robot` {robot.name!r} differs from the robot the result was simulated with: "
            + "; ".join(diff[:5])
            + (f" (and {len(diff) - 5} more)" if len(diff) > 5 else "")
        )


def _from_code_record(record: RobotRecord) -> ActuatedRobot:
    origin, p = record.origin, record.parameters
    assert p is not None
    arm = load_arm(
        origin["urdf"],
        tool_frame=origin["tool_frame"],
        joints=origin["joints"],
        package_dirs=origin["package_dirs"],
    )
    arm.name = origin["arm_name"]
    parameters = {k: _decoded(v) for k, v in p.items() if k not in _NOT_MODEL}
    robot = robot_kinds()[record.kind].from_model_parameters(
        arm,
        parameters,
        name=record.name,
        joint_friction=_friction_from(p.get("joint_friction")),
        motor_friction=_friction_from(p.get("motor_friction")),
    )
    return _set_drive_constants(robot, p)


def rebuild_robot(record: RobotRecord, where: str) -> ActuatedRobot:
    """Build the recorded robot again and check it against the record.

    A bundled robot is rebuilt from the recorded content of its parameter file with the
    installed URDF; a robot from a parameter file, from the recorded content (the file may
    have moved; its URDF must still be where the file named it); a robot built in code, from
    its URDF and the recorded constants.

    Args:
        record: The record.
        where: The saved file, for the messages.

    Raises:
        InvalidArgument: The robot cannot be rebuilt (the message says why, and that
            ``load_result(path, robot=...)`` loads the record with a robot the caller builds),
            or the rebuilt robot's parameters differ from the recorded ones.
    """
    how = "`load_result(path, robot=...)` with the robot built as before"
    if record.unsupported:
        raise InvalidArgument(
            f"{where}: cannot rebuild the recorded `robot` {record.name!r}: {record.unsupported}; "
            f"load it with "
            f"{how} (its recorded parameters are checked where they exist), or read the arrays "
            "with numpy.load"
        )
    origin = record.origin
    try:
        if origin["how"] in ("bundled", "parameter_file"):
            content = dict(origin["content"])
            if origin["how"] == "bundled":
                source = robot_spec(origin["name"]).source
                assert source is not None
                content["urdf"] = Path(content["urdf"]).name
            else:
                source = Path(origin["path"])
            robot = load_robot(RobotSpec.from_parameters(content, source))
        else:
            robot = _from_code_record(record)
    except ElasticPinError as exc:
        raise InvalidArgument(
            f"{where}: cannot rebuild the recorded `robot` {record.name!r} ({origin['how']}): "
            f"{exc}; load it with {how}"
        ) from exc
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
        # A record that this library did not write (edited, truncated, another program's).
        raise InvalidArgument(
            f"{where}: the recorded `robot` {record.name!r} is malformed "
            f"({type(exc).__name__}: {exc}); load it with {how}"
        ) from exc
    try:
        check_robot(robot, record)
    except InvalidArgument as exc:
        raise InvalidArgument(
            f"{where}: the robot rebuilt from the record is not the one simulated ({exc}); its "
            f"files changed since: load it with {how}"
        ) from exc
    return robot
