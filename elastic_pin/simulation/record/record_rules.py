"""The rules a saved simulation record follows, and its JSON entries read back.

:data:`ARRAY_MEMBERS` says, for every array field of
:class:`~elastic_pin.simulation.record.result.SimulationResult`, its dtype kind, its shape against
the sample count and the robot's sizes, and which values it may hold; :data:`SCALAR_FIELDS` the
JSON type of every other field. :func:`check_record` applies them: the same rules refuse a
record before it is saved and a file after it is read
(:mod:`~elastic_pin.simulation.record.storage`), so that what the library writes loads and what it
loads is a record it could have computed. :func:`integrator_from` and :func:`joint_limits_from`
read the integrator and joint-limit entries back, refusing unknown names and fields.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..._validation import short_repr
from ...errors import InvalidArgument
from ...models.base import ActuatedRobot
from ..hybrid.stops import JOINT_LIMIT_MODES, JointStops
from ..stepping.exponential import Exponential
from ..stepping.integrators import RK4, Adaptive, Integrator
from .result import SimulationResult
from .robot_record import from_json, to_json

__all__ = [
    "ARRAY_MEMBERS",
    "SCALAR_FIELDS",
    "SPECIAL_FIELDS",
    "ArrayMember",
    "check_record",
    "integrator_from",
    "integrator_json",
    "joint_limits_from",
    "joint_limits_json",
    "required_fields",
]

#: Fields of a result stored in their own metadata entries, not among its ``"fields"``.
SPECIAL_FIELDS = ("robot", "integrator", "joint_limits")

_INTEGRATORS: dict[str, type[RK4] | type[Adaptive] | type[Exponential]] = {
    "rk4": RK4,
    "adaptive": Adaptive,
    "exponential": Exponential,
}


@dataclass(frozen=True)
class ArrayMember:
    """What an array field of a saved result must be, in the file and in memory.

    Attributes:
        name: The field of :class:`~elastic_pin.simulation.record.result.SimulationResult` (the
            member ``<name>.npy``).
        kind: ``"float"`` (a real floating-point dtype) or ``"int"`` (a signed integer dtype).
        shape: Each axis: ``"N"`` (the samples, ``len(time)``), ``"nx"``, ``"nu"``, ``"n"``
            (the robot's state, input and joint counts) or a fixed length.
        rule: ``"finite"``, ``"increasing"`` (finite, strictly increasing), ``"nonnegative"``
            (finite, ≥ 0) or ``"sign"`` (each entry −1, 0 or +1).
    """

    name: str
    kind: str
    shape: tuple[str | int, ...]
    rule: str = "finite"

    def problem(self, value: np.ndarray, sizes: Mapping[str, int]) -> str | None:
        """What is wrong with ``value`` for this member (``None`` when nothing), given the
        sizes ``N``, ``nx``, ``nu``, ``n``."""
        dtype = value.dtype
        if dtype.hasobject:
            return f"`{self.name}` is an object array, which is not read or written without pickle"
        wanted = {"float": "f", "int": "i"}[self.kind]
        if dtype.kind != wanted:
            return f"`{self.name}` has dtype {dtype.str} ({dtype.name}), expected " + (
                "real floating-point numbers" if self.kind == "float" else "signed integers"
            )
        expected = tuple(sizes[a] if isinstance(a, str) else a for a in self.shape)
        if value.shape != expected:
            axes = ", ".join(str(a) for a in self.shape) + ("," if len(self.shape) == 1 else "")
            return f"`{self.name}` has shape {value.shape}, expected ({axes}) = {expected}"
        if self.rule == "sign":
            if value.size and not np.isin(value, (-1, 0, 1)).all():
                return f"`{self.name}` holds values other than -1, 0 and +1"
            return None
        bad = ~np.isfinite(value)
        if bad.any():
            first = tuple(int(i) for i in np.argwhere(bad)[0])
            return (
                f"`{self.name}` is not finite at {int(bad.sum())} of {value.size} entries "
                f"(first at index {first}: {value[first]})"
            )
        if self.rule == "increasing" and value.size > 1 and not (np.diff(value) > 0).all():
            return f"`{self.name}` is not strictly increasing"
        if self.rule == "nonnegative" and value.size and value.min() < 0:
            return f"`{self.name}` has negative entries (smallest {float(value.min())!r})"
        return None


#: The rules of every array field of a saved result, in the order they are checked (``time``
#: first: it gives the sample count N).
ARRAY_MEMBERS: tuple[ArrayMember, ...] = (
    ArrayMember("time", "float", ("N",), "increasing"),
    ArrayMember("x", "float", ("N", "nx")),
    ArrayMember("u", "float", ("N", "nu")),
    ArrayMember("contact_force", "float", ("N", 3)),
    ArrayMember("at_joint_limit", "int", ("N", "n"), "sign"),
    ArrayMember("joint_limit_penetration", "float", ("N", "n")),
    ArrayMember("peak_contact_force", "float", ("N",), "nonnegative"),
)

#: The JSON type of every other field of a saved result in ``metadata.json``'s ``"fields"``:
#: ``"str"``, ``"bool"``, or ``"step"`` (a positive number, or ``"nan"`` when not known).
SCALAR_FIELDS: dict[str, str] = {
    "method": "str",
    "step": "step",
    "success": "bool",
    "message": "str",
    "dt_control": "step",
    "min_step": "step",
}


def required_fields() -> set[str]:
    """The fields of a result without a default: a file must hold them."""
    return {
        f.name
        for f in dataclasses.fields(SimulationResult)
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    }


def scalar_problem(name: str, value: Any) -> str | None:
    """What is wrong with the JSON ``value`` of field ``name`` of :data:`SCALAR_FIELDS`
    (``None`` when nothing)."""
    kind = SCALAR_FIELDS[name]
    if kind == "str" and not isinstance(value, str):
        return f"`{name}` must be a string, got {short_repr(value)}"
    if kind == "bool" and not isinstance(value, bool):
        return f"`{name}` must be true or false, got {short_repr(value)}"
    if kind == "step":
        number = from_json(value)
        if isinstance(number, bool) or not isinstance(number, int | float):
            return f"`{name}` must be a number, got {short_repr(value)}"
        if not (math.isnan(number) or (math.isfinite(number) and number > 0)):
            return f"`{name}` must be positive (or nan when not known), got {number!r}"
    return None


def _sizes(robot: ActuatedRobot, time: np.ndarray) -> dict[str, int]:
    samples = time.shape[0] if time.ndim else 0
    return {"N": samples, "nx": robot.nx, "nu": robot.nu, "n": robot.n}


def check_record(
    arrays: Mapping[str, np.ndarray], fields: Mapping[str, Any], robot: ActuatedRobot, where: str
) -> None:
    """Refuse a record whose arrays or fields break :data:`ARRAY_MEMBERS` or
    :data:`SCALAR_FIELDS`.

    Args:
        arrays: The array fields by name (``time`` among them).
        fields: The other fields by name, as JSON data (:func:`to_json`'s form).
        robot: The robot, whose sizes the shapes must fit.
        where: The start of the messages (the file, or the record being saved).

    Raises:
        InvalidArgument: A required field is missing, or one breaks its rule (named).
    """
    missing = sorted(required_fields() - set(SPECIAL_FIELDS) - set(arrays) - set(fields))
    if missing:
        raise InvalidArgument(f"{where}: `{missing[0]}` is missing")
    sizes = _sizes(robot, arrays["time"])
    for member in ARRAY_MEMBERS:
        if member.name in arrays:
            problem = member.problem(arrays[member.name], sizes)
            if problem:
                raise InvalidArgument(f"{where}: {problem}")
    for name, value in fields.items():
        if name in SCALAR_FIELDS:
            problem = scalar_problem(name, value)
            if problem:
                raise InvalidArgument(f"{where}: {problem}")


def integrator_json(integrator: Integrator | None) -> dict[str, Any] | None:
    """The integrator option object as JSON data: its ``name`` and fields."""
    if integrator is None:
        return None
    return {"name": integrator.name, **to_json(dataclasses.asdict(integrator))}


def joint_limits_json(joint_limits: str | JointStops | None) -> Any:
    """A result's ``joint_limits`` as JSON data: the mode, or ``{"stops": fields}``."""
    if joint_limits is None or isinstance(joint_limits, str):
        return joint_limits
    return {"stops": to_json(dataclasses.asdict(joint_limits))}


def integrator_from(data: Any, shown: str) -> Integrator | None:
    """The integrator option object from :func:`integrator_json`'s data.

    Raises:
        InvalidArgument: An unknown name or field, or a value the option object refuses
            (the message starts with ``shown`` and names ``integrator``).
    """
    if data is None:
        return None
    name = data.get("name") if isinstance(data, dict) else None
    if not isinstance(name, str) or name not in _INTEGRATORS:
        raise InvalidArgument(
            f"{shown}: `integrator` must name one of {sorted(_INTEGRATORS)}, got "
            f"{short_repr(data)}"
        )
    cls = _INTEGRATORS[name]
    fields = {k: from_json(v) for k, v in data.items() if k != "name"}
    unknown = sorted(set(fields) - {f.name for f in dataclasses.fields(cls)})
    if unknown:
        raise InvalidArgument(f"{shown}: `integrator` {name!r} has no fields {unknown}")
    try:
        return cls(**fields)
    except (InvalidArgument, TypeError, ValueError) as exc:
        raise InvalidArgument(f"{shown}: `integrator` {short_repr(data)}: {exc}") from exc


def joint_limits_from(data: Any, shown: str) -> str | JointStops | None:
    """A result's ``joint_limits`` from :func:`joint_limits_json`'s data.

    Raises:
        InvalidArgument: An unknown mode or field, or a value the stops refuse (the message
            starts with ``shown`` and names ``joint_limits``).
    """
    if data is None:
        return None
    if isinstance(data, str):
        if data not in JOINT_LIMIT_MODES:
            raise InvalidArgument(
                f"{shown}: `joint_limits` must be one of {list(JOINT_LIMIT_MODES)} or stops, got "
                f"{data!r}"
            )
        return data
    stops = data.get("stops") if isinstance(data, dict) else None
    if not isinstance(stops, dict):
        raise InvalidArgument(
            f"{shown}: `joint_limits` must be a mode or {{'stops': {{...}}}}, got "
            f"{short_repr(data)}"
        )
    unknown = sorted(set(stops) - {f.name for f in dataclasses.fields(JointStops)})
    if unknown:
        raise InvalidArgument(f"{shown}: `joint_limits` stops have no fields {unknown}")
    try:
        return JointStops(**{k: from_json(v) for k, v in stops.items()})
    except (InvalidArgument, TypeError, ValueError) as exc:
        raise InvalidArgument(f"{shown}: `joint_limits` {short_repr(data)}: {exc}") from exc
