"""The versioned schema of robot parameter files, and the check that a file follows it.

A robot parameter file is one JSON object beside (or pointing to) a URDF: it gives the tool
frame, a start configuration and every constant the model needs (joint stiffness, rotor inertia,
damping and coupling of elastic joints; transmission elements, pulley radii, inertia and damping
of antagonistic joints; optional dry friction of joints and motors), each number with a
``<key>_reason`` string saying where it comes from. The file names the version of the format
it follows (``"schema": 1``). :data:`SCHEMAS` holds one :class:`Schema` per version this
release reads, each a table of :class:`Key` entries (value type
from :mod:`elastic_pin.schema_types`, sign, unit, required or optional, reason required or not,
robot kinds it belongs to); a later version is one more entry there. :func:`validate_robot_file`
checks a parsed file against the version it declares; keys not in the table are errors, so a
typo is caught. Every error is a :class:`~elastic_pin.errors.ParameterFileError` whose message
names the file, the key with its path (``joints[1].stiffness``) and the bad value.
``docs/parameter_files.md`` describes the format for users.
"""

from __future__ import annotations

import difflib
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, NoReturn

from .errors import ParameterFileError
from .regular_files import read_bounded
from .schema_types import (
    MAX_NESTING,
    REASON,
    Choice,
    Context,
    FrictionObject,
    JointList,
    Number,
    PerJoint,
    PerMotor,
    Spring,
    SquareMatrix,
    Text,
    Value,
    Version,
    check_reason,
    is_number,
    missing_reason,
    nesting_depth,
    show,
)

__all__ = [
    "KINDS",
    "MAX_FILE_BYTES",
    "SCHEMAS",
    "Key",
    "Schema",
    "check_joint_names",
    "read_robot_file",
    "validate_robot_file",
]

KINDS = ("elastic_joint", "antagonistic")
"""The robot kinds a parameter file can describe (its ``kind`` key)."""


# -- the schema ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Key:
    """One key of a parameter file (top level or joint entry).

    Attributes:
        name: The key as written in the file.
        value: Its value type, sign and shape.
        unit: Physical unit of the numbers, e.g. ``"N·m/rad"``; ``""`` for none.
        required: Whether a file of the key's kinds must give it.
        reason: Whether ``<name>_reason`` (a string) must accompany it.
        kinds: The robot kinds whose files have this key.
        doc: What the key means, in one line.
        every_joint: Whether an optional joint key is given for every joint or for none.
    """

    name: str
    value: Value
    unit: str = ""
    required: bool = True
    reason: bool = False
    kinds: tuple[str, ...] = KINDS
    doc: str = ""
    every_joint: bool = False


@dataclass(frozen=True)
class Schema:
    """One version of the parameter-file format.

    Attributes:
        version: The number a file gives as ``"schema"``.
        top_level: Keys of the file's top-level object.
        joint: Keys of each entry of ``joints``.
    """

    version: int
    top_level: tuple[Key, ...]
    joint: tuple[Key, ...]

    def keys(self, level: Literal["top_level", "joint"], kind: str) -> dict[str, Key]:
        """The keys a file of robot kind ``kind`` may have at ``level``, by name."""
        return {k.name: k for k in getattr(self, level) if kind in k.kinds}

    def validate(self, data: dict[str, Any], source: str) -> None:
        """Check ``data`` (whose ``"schema"`` is this version) against this schema."""
        # The kind decides which keys exist, and the number of joints the length of the
        # per-joint lists: both are checked first.
        ctx = Context(source)
        for name in ("kind", "joints"):
            key = next(k for k in self.top_level if k.name == name)
            if name not in data:
                ctx.missing(name, f"{key.doc}: {key.value.description}")
            key.value.check(data[name], name, ctx)
        kind = data["kind"]
        ctx = Context(source, n=len(data["joints"]))
        self._check_object(data, "", "top_level", kind, ctx)
        names: dict[str, int] = {}
        for i, joint in enumerate(data["joints"]):
            self._check_object(joint, f"joints[{i}].", "joint", kind, ctx)
            if joint["name"] in names:
                ctx.fail(
                    f"joints[{i}].name",
                    joint["name"],
                    f"must differ from the other joints' names (joints[{names[joint['name']]}] "
                    "has it too)",
                )
            names[joint["name"]] = i
        for key in self.keys("joint", kind).values():
            if not key.every_joint:
                continue
            given = [key.name in joint for joint in data["joints"]]
            if any(given) and not all(given):
                i = given.index(False)
                j = given.index(True)
                ctx.missing(
                    f"joints[{i}].{key.name}",
                    f"joints[{j}] gives it: {key.doc} is given for every joint or for none",
                )

    def _check_object(
        self,
        obj: dict[str, Any],
        prefix: str,
        level: Literal["top_level", "joint"],
        kind: str,
        ctx: Context,
    ) -> None:
        keys = self.keys(level, kind)
        where = (
            f'a joint entry of kind "{kind}"' if level == "joint" else f'a file of kind "{kind}"'
        )
        # Unknown keys first: a misspelt key also shows up as a missing one, and the spelling
        # is the helpful message.
        for name, value in obj.items():
            base = name[: -len(REASON)] if name.endswith(REASON) else name
            if base not in keys:
                self._unknown(prefix + name, name, value, keys, level, where, ctx)
        for key in keys.values():
            path = prefix + key.name
            if key.name not in obj:
                if key.required:
                    unit = f" in [{key.unit}]" if key.unit else ""
                    ctx.missing(path, f"{key.doc}{unit}: {key.value.description}")
                continue
            key.value.check(obj[key.name], path, ctx)
            if key.reason and key.name + REASON not in obj:
                missing_reason(path, obj[key.name], ctx)
        for name in obj:
            if name.endswith(REASON):
                check_reason(obj, name, prefix + name, ctx)

    def _unknown(
        self,
        path: str,
        name: str,
        value: object,
        keys: dict[str, Key],
        level: Literal["top_level", "joint"],
        where: str,
        ctx: Context,
    ) -> NoReturn:
        base = name[: -len(REASON)] if name.endswith(REASON) else name
        other = [k for k in getattr(self, level) if k.name == base]
        if other:
            hint = "it belongs to kind " + " and ".join(f'"{k}"' for k in other[0].kinds)
        else:
            close = difflib.get_close_matches(
                name, list(keys) + [k + REASON for k in keys], n=1, cutoff=0.6
            )
            hint = f"did you mean `{close[0]}`?" if close else f"known keys: {', '.join(keys)}"
        ctx.fail(path, value, f"is not a key of {where} in schema {self.version} ({hint})")


_ELASTIC = ("elastic_joint",)
_ANTAGONISTIC = ("antagonistic",)

SCHEMA_1 = Schema(
    version=1,
    top_level=(
        Key("schema", Version(1), doc="version of this file format"),
        Key("name", Text(), doc="robot name"),
        Key("description", Text(), required=False, doc="one line on what the robot is"),
        Key("urdf", Text(), doc="URDF file, relative to the parameter file's folder or absolute"),
        Key("tool_frame", Text(), doc="URDF frame of the tool (end effector)"),
        Key("kind", Choice(KINDS), doc="robot kind: which model the file describes"),
        Key(
            "start_configuration",
            PerJoint("finite"),
            unit="rad (m for prismatic joints)",
            reason=True,
            doc="link positions the demos start from",
        ),
        Key(
            "start_stiffness",
            PerJoint("positive"),
            unit="N·m/rad",
            reason=True,
            kinds=_ANTAGONISTIC,
            doc="joint stiffness the demos start with",
        ),
        Key("joints", JointList(), doc="one entry per moving URDF joint, in the URDF's order"),
        Key(
            "coupling",
            SquareMatrix(),
            required=False,
            reason=True,
            kinds=_ELASTIC,
            doc="motor-to-joint coupling matrix C (θ_joint = Cθ); null for none",
        ),
    ),
    joint=(
        Key("name", Text(), doc="the URDF joint's name"),
        Key(
            "stiffness",
            Number("positive"),
            unit="N·m/rad",
            reason=True,
            kinds=_ELASTIC,
            doc="joint (spring) stiffness K",
        ),
        Key(
            "spring",
            Spring(),
            kinds=_ANTAGONISTIC,
            doc="the transmission element of both motors of the joint",
        ),
        Key(
            "motor_radius",
            Number("positive"),
            unit="m",
            reason=True,
            kinds=_ANTAGONISTIC,
            doc="motor pulley radius r_m",
        ),
        Key(
            "joint_radius",
            Number("positive"),
            unit="m",
            reason=True,
            kinds=_ANTAGONISTIC,
            doc="joint pulley radius r_j",
        ),
        Key(
            "motor_inertia",
            Number("positive"),
            unit="kg·m²",
            reason=True,
            kinds=_ELASTIC,
            doc="rotor inertia reflected through the gear, B",
        ),
        Key(
            "motor_inertia",
            PerMotor("positive"),
            unit="kg·m²",
            reason=True,
            kinds=_ANTAGONISTIC,
            doc="rotor inertia of the motors at their pulleys",
        ),
        Key(
            "motor_damping",
            Number("non-negative"),
            unit="N·m·s/rad",
            reason=True,
            kinds=_ELASTIC,
            doc="viscous friction of motor and gear, motor side",
        ),
        Key(
            "motor_damping",
            PerMotor("non-negative"),
            unit="N·m·s/rad",
            reason=True,
            kinds=_ANTAGONISTIC,
            doc="viscous friction of each motor and its gear",
        ),
        Key(
            "link_damping",
            Number("non-negative"),
            unit="N·m·s/rad",
            reason=True,
            doc="viscous friction of the joint bearing, link side",
        ),
        Key(
            "joint_friction",
            FrictionObject(),
            required=False,
            doc="dry friction of the joint bearing on q (simulator only), no friction if absent",
        ),
        Key(
            "motor_friction",
            FrictionObject(),
            required=False,
            kinds=_ELASTIC,
            doc="dry friction of motor and gear on θ (simulator only), no friction if absent",
        ),
        Key(
            "motor_friction",
            FrictionObject(per_motor=True),
            required=False,
            kinds=_ANTAGONISTIC,
            doc="dry friction of each motor and its gear (simulator only), none if absent",
        ),
        Key(
            "motor_torque_limit",
            Number("positive"),
            unit="N·m",
            required=False,
            reason=True,
            kinds=_ELASTIC,
            doc="peak torque of the joint's motor, reflected through the gear",
            every_joint=True,
        ),
        Key(
            "motor_torque_limit",
            PerMotor("positive"),
            unit="N·m",
            required=False,
            reason=True,
            kinds=_ANTAGONISTIC,
            doc="peak torque of each motor at its pulley",
            every_joint=True,
        ),
        Key(
            "motor_speed_limit",
            Number("positive"),
            unit="rad/s",
            required=False,
            reason=True,
            kinds=_ELASTIC,
            doc="speed limit of the joint's motor, reflected through the gear",
            every_joint=True,
        ),
        Key(
            "motor_speed_limit",
            PerMotor("positive"),
            unit="rad/s",
            required=False,
            reason=True,
            kinds=_ANTAGONISTIC,
            doc="speed limit of each motor at its pulley",
            every_joint=True,
        ),
    ),
)

SCHEMAS: dict[int, Schema] = {1: SCHEMA_1}
"""Every schema version this release reads, by number."""


# -- entry points ----------------------------------------------------------------------------
def validate_robot_file(data: object, source: str | Path) -> None:
    """Check a parsed parameter file against the schema version it declares.

    Args:
        data: The parsed JSON (``json.load`` of the file).
        source: The file's path or another name for it, used in the messages.

    Raises:
        ParameterFileError: ``data`` does not follow its schema: the message names ``source``,
            the key with its path (``joints[1].stiffness``) and the bad value. A missing
            ``"schema"`` or a version this release does not read is an error too.
    """
    ctx = Context(str(source))
    if nesting_depth(data, MAX_NESTING) > MAX_NESTING:
        raise _too_deep(source)
    if not isinstance(data, dict):
        ctx.fail(None, data, "must be a JSON object")
    readable = ", ".join(str(v) for v in sorted(SCHEMAS))
    if "schema" not in data:
        ctx.missing(
            "schema",
            f'the version of the format the file follows, e.g. "schema": {max(SCHEMAS)};'
            f" this release reads versions {readable}",
        )
    version = data["schema"]
    if not (is_number(version) and isinstance(version, int)) or version not in SCHEMAS:
        ctx.fail(
            "schema",
            version,
            f"must be a schema version this release reads ({readable}); a newer file needs a "
            "newer elastic-pin",
        )
    SCHEMAS[version].validate(data, ctx.source)


def _too_deep(source: str | Path) -> ParameterFileError:
    return ParameterFileError(
        f"parameter file {source}: arrays and objects nest more than {MAX_NESTING} levels "
        "deep (the format uses 4)",
        source=str(source),
    )


MAX_FILE_BYTES = 1 << 20  #: Largest parameter file read [bytes]; the bundled ones are < 25 kB.


def read_robot_file(path: str | Path) -> dict[str, Any]:
    """Read a parameter file and check it (:func:`validate_robot_file`).

    Besides the schema, the JSON itself must be well formed with no key given twice in one
    object (JSON parsers keep the last silently, which would hide an edit). The file must be a
    regular file of at most :data:`MAX_FILE_BYTES`, nested at most
    :data:`~elastic_pin.schema_types.MAX_NESTING` levels deep.

    Args:
        path: The ``.json`` file.

    Returns:
        The parsed file.

    Raises:
        ParameterFileError: The file cannot be read, is not JSON, repeats a key, or does not
            follow its schema.
    """
    source = str(path)

    def no_repeats(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        seen: dict[str, Any] = {}
        for key, value in pairs:
            if key in seen:
                raise ParameterFileError(
                    f"parameter file {source}: `{key}` is given twice in one object, got "
                    f"{show(seen[key])} and {show(value)}",
                    source=source,
                    key=key,
                    value=value,
                )
            seen[key] = value
        return seen

    try:
        raw = read_bounded(
            path,
            MAX_FILE_BYTES,
            label=f"parameter file {source}",
            limit=f"{MAX_FILE_BYTES} bytes: larger than any parameter file",
            error=lambda message: ParameterFileError(message, source=source),
        )
        data = json.loads(raw.decode("utf-8"), object_pairs_hook=no_repeats)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ParameterFileError(
            f"parameter file {source} cannot be read as JSON: {exc}", source=source
        ) from exc
    except RecursionError as exc:  # the decoder nests one call per level
        raise _too_deep(source) from exc
    validate_robot_file(data, source)
    return data


def check_joint_names(
    data: dict[str, Any], source: str | Path, joint_names: Sequence[str]
) -> None:
    """Check that a valid file's joint entries are the URDF's moving joints, in its order.

    Args:
        data: A parsed file that passed :func:`validate_robot_file`.
        source: The file, for the messages.
        joint_names: The moving joints of the URDF (``arm.joint_names``).

    Raises:
        ParameterFileError: A joint entry is missing, extra, or out of the URDF's order.
    """
    ctx = Context(str(source))
    names = [j["name"] for j in data["joints"]]
    expected = list(joint_names)
    urdf = f"the URDF {data['urdf']}, {show(expected)}"
    for i, (got, want) in enumerate(zip(names, expected, strict=False)):
        if got != want:
            ctx.fail(
                f"joints[{i}].name",
                got,
                f"must be {show(want)}: the entries follow the moving joints of {urdf}",
            )
    if len(names) != len(expected):
        ctx.fail("joints", names, f"must have one entry per moving joint of {urdf}")
