"""Value types of the robot parameter-file schema, and the error they raise.

Each :class:`Value` checks what one key of a parameter file may hold (a number with a sign, a
list with one number per joint, a matrix, a transmission element, ...) and says so in words for
the messages and the documentation; :class:`Context` carries the file's name and its number of
joints and raises :class:`~elastic_pin.errors.ParameterFileError` naming the file, the key path
and the bad value. :mod:`elastic_pin.robot_schema` builds the schema's versions from them.
"""

from __future__ import annotations

import json
import math
import re
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar, Literal, NoReturn

from .errors import InvalidArgument, ParameterFileError
from .transmissions import element_from_spec

__all__ = [
    "MAX_NESTING",
    "REASON",
    "Choice",
    "Context",
    "FrictionObject",
    "JointList",
    "Number",
    "PerJoint",
    "PerMotor",
    "Sign",
    "Spring",
    "SquareMatrix",
    "Text",
    "Value",
    "Version",
    "check_number",
    "check_reason",
    "is_number",
    "missing_reason",
    "nesting_depth",
    "show",
]

Sign = Literal["positive", "non-negative", "finite"]
REASON = "_reason"
"""Suffix of the key that gives a parameter's reason (``stiffness`` → ``stiffness_reason``)."""


# -- reporting -------------------------------------------------------------------------------
#: Deepest nesting of arrays and objects a parameter file may have (the format uses 4 levels);
#: deeper data is refused before anything walks it, so no check recurses without bound.
MAX_NESTING = 32


def show(value: object) -> str:
    """A value as the file spells it (JSON: ``true``, ``NaN``, ``"300"``), shortened."""
    if nesting_depth(value, MAX_NESTING) > MAX_NESTING:
        return f"a {type(value).__name__} nested more than {MAX_NESTING} levels deep"
    try:
        text = json.dumps(value, ensure_ascii=False)
    except (TypeError, ValueError):
        text = repr(value)
    return text if len(text) <= 160 else text[:157] + "..."


def nesting_depth(value: object, limit: int) -> int:
    """How deep lists, tuples and dicts nest in ``value`` (a number is 0, ``[1]`` is 1), found
    without recursion; the count stops at ``limit + 1``, so the cost is bounded by the size of
    the first ``limit + 1`` levels."""
    deepest = 0
    stack: list[tuple[object, int]] = [(value, 0)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            item = list(item.values())
        if not isinstance(item, list | tuple):
            continue
        deepest = max(deepest, depth + 1)
        if deepest > limit:
            return deepest
        stack.extend((v, depth + 1) for v in item)
    return deepest


@dataclass(frozen=True)
class Context:
    """What a value check needs to know besides the value.

    Attributes:
        source: The file being checked, as the messages name it.
        n: Number of joint entries of the file (the length of per-joint vectors).
    """

    source: str
    n: int = 0

    def fail(self, path: str | None, value: object, problem: str) -> NoReturn:
        """Raise the error for ``value`` at ``path``: ``problem`` says what it must be."""
        where = "the file" if path is None else f"`{path}`"
        raise ParameterFileError(
            f"parameter file {self.source}: {where} {problem}, got {show(value)}",
            source=self.source,
            key=path,
            value=value,
        )

    def missing(self, path: str, what: str) -> NoReturn:
        """Raise the error for a required key that is absent."""
        raise ParameterFileError(
            f"parameter file {self.source}: `{path}` is missing ({what})",
            source=self.source,
            key=path,
        )


# -- value types -----------------------------------------------------------------------------
def is_number(value: object) -> bool:
    """Whether a parsed JSON value is a number (an int or float, not a bool)."""
    # JSON true/false parse as bool, a subclass of int: they are not numbers here.
    return isinstance(value, int | float) and not isinstance(value, bool)


def _sign_ok(value: float, sign: Sign) -> bool:
    if not math.isfinite(value):
        return False
    if sign == "positive":
        return value > 0.0
    if sign == "non-negative":
        return value >= 0.0
    return True


def check_number(value: object, path: str, ctx: Context, sign: Sign) -> None:
    """Raise unless ``value`` is a finite number with the given sign."""
    if not is_number(value) or not _sign_ok(float(value), sign):  # type: ignore[arg-type]
        ctx.fail(path, value, f"must be a {sign} number")


class Value(ABC):
    """A value type of the schema: what one key may hold."""

    @property
    @abstractmethod
    def description(self) -> str:
        """The type in words, as the messages and the documentation give it."""

    @abstractmethod
    def check(self, value: object, path: str, ctx: Context) -> None:
        """Raise :class:`~elastic_pin.errors.ParameterFileError` unless ``value`` fits."""


@dataclass(frozen=True)
class Version(Value):
    """The schema's own number.

    Attributes:
        version: The number a file must give.
    """

    version: int

    @property
    def description(self) -> str:
        return f"the number {self.version}"

    def check(self, value: object, path: str, ctx: Context) -> None:
        if not (is_number(value) and isinstance(value, int)) or value != self.version:
            ctx.fail(path, value, f"must be {self.description}")


class Text(Value):
    """A non-empty string."""

    description = "a non-empty string"

    def check(self, value: object, path: str, ctx: Context) -> None:
        if not isinstance(value, str) or not value.strip():
            ctx.fail(path, value, f"must be {self.description}")


@dataclass(frozen=True)
class Choice(Value):
    """One string of a fixed set.

    Attributes:
        options: The accepted strings.
    """

    options: tuple[str, ...]

    @property
    def description(self) -> str:
        return "one of " + ", ".join(f'"{o}"' for o in self.options)

    def check(self, value: object, path: str, ctx: Context) -> None:
        if not isinstance(value, str) or value not in self.options:
            ctx.fail(path, value, f"must be {self.description}")


@dataclass(frozen=True)
class Number(Value):
    """One finite number with a sign condition.

    Attributes:
        sign: The condition, ``"positive"``, ``"non-negative"`` or ``"finite"``.
    """

    sign: Sign

    @property
    def description(self) -> str:
        return f"a {self.sign} number"

    def check(self, value: object, path: str, ctx: Context) -> None:
        check_number(value, path, ctx, self.sign)


@dataclass(frozen=True)
class PerJoint(Value):
    """A list of finite numbers, one per joint entry, in the order of ``joints``.

    Attributes:
        sign: The condition on each number, ``"positive"``, ``"non-negative"`` or ``"finite"``.
    """

    sign: Sign

    @property
    def description(self) -> str:
        return f"a list of n {self.sign} numbers (one per joint)"

    def check(self, value: object, path: str, ctx: Context) -> None:
        if not isinstance(value, list) or len(value) != ctx.n:
            ctx.fail(path, value, f"must be a list of {ctx.n} {self.sign} numbers (one per joint)")
        for i, entry in enumerate(value):
            check_number(entry, f"{path}[{i}]", ctx, self.sign)


@dataclass(frozen=True)
class PerMotor(Value):
    """One number for both motors of an antagonistic joint, or the pair ``[α, β]``.

    Attributes:
        sign: The condition on each number, ``"positive"``, ``"non-negative"`` or ``"finite"``.
    """

    sign: Sign

    @property
    def description(self) -> str:
        return f"a {self.sign} number (both motors) or a pair [α, β] of them"

    def check(self, value: object, path: str, ctx: Context) -> None:
        if isinstance(value, list):
            if len(value) != 2:
                ctx.fail(path, value, f"must be {self.description}")
            for i, entry in enumerate(value):
                check_number(entry, f"{path}[{i}]", ctx, self.sign)
        elif not is_number(value):
            ctx.fail(path, value, f"must be {self.description}")
        else:
            check_number(value, path, ctx, self.sign)


@dataclass(frozen=True)
class FrictionObject(Value):
    """Friction of a joint or a motor: ``coulomb``, ``static``, ``stribeck_velocity``,
    ``viscous`` (:class:`~elastic_pin.models.friction.Friction`), each with a reason.

    Attributes:
        per_motor: Whether each constant may also be a pair ``[α, β]`` (the two motors of an
            antagonistic joint).
    """

    per_motor: bool = False

    #: The constants, their sign and unit, in the order the messages list them.
    FIELDS: ClassVar[tuple[tuple[str, Sign, str], ...]] = (
        ("coulomb", "non-negative", "N·m"),
        ("static", "non-negative", "N·m"),
        ("stribeck_velocity", "positive", "rad/s"),
        ("viscous", "non-negative", "N·m·s/rad"),
    )

    @property
    def description(self) -> str:
        each = "a number or a pair [α, β]" if self.per_motor else "a number"
        return (
            'an object {"coulomb": F_c, "static": F_s, "stribeck_velocity": v_s, "viscous": '
            f"b_v}}, each {each}, with static >= coulomb"
        )

    def check(self, value: object, path: str, ctx: Context) -> None:
        if not isinstance(value, dict):
            ctx.fail(path, value, f"must be {self.description}")
        names = [f for f, _, _ in self.FIELDS]
        for key, entry in value.items():
            base = key[: -len(REASON)] if key.endswith(REASON) else key
            if base not in names:
                known = ", ".join(names)
                ctx.fail(f"{path}.{key}", entry, f"is not a friction constant ({known})")
        pairs: dict[str, list[float]] = {}
        for name, sign, unit in self.FIELDS:
            sub = f"{path}.{name}"
            if name not in value:
                ctx.missing(sub, f"in [{unit}], a {sign} number")
            entry = value[name]
            if self.per_motor:
                PerMotor(sign).check(entry, sub, ctx)
            else:
                check_number(entry, sub, ctx, sign)
            pairs[name] = [float(e) for e in entry] if isinstance(entry, list) else [entry] * 2
            if name + REASON not in value:
                missing_reason(sub, entry, ctx)
        if any(s < c for s, c in zip(pairs["static"], pairs["coulomb"], strict=True)):
            ctx.fail(
                f"{path}.static",
                value["static"],
                f"must be at least `{path}.coulomb` {show(value['coulomb'])} (the breakaway "
                "torque is not below the sliding one)",
            )
        for key in value:
            if key.endswith(REASON):
                check_reason(value, key, f"{path}.{key}", ctx)


class SquareMatrix(Value):
    """``null`` or an n × n matrix of finite numbers, as a list of n rows."""

    description = "null or an n × n matrix (a list of n rows of n finite numbers)"

    def check(self, value: object, path: str, ctx: Context) -> None:
        if value is None:
            return
        n = ctx.n
        if not (
            isinstance(value, list)
            and len(value) == n
            and all(isinstance(row, list) and len(row) == n for row in value)
        ):
            ctx.fail(path, value, f"must be null or a {n} × {n} matrix ({n} rows of {n} numbers)")
        for i, row in enumerate(value):
            for j, entry in enumerate(row):
                check_number(entry, f"{path}[{i}][{j}]", ctx, "finite")


class JointList(Value):
    """A non-empty list of joint objects (their keys are the schema's joint table)."""

    description = "a non-empty list of objects, one per moving joint of the URDF, in its order"

    def check(self, value: object, path: str, ctx: Context) -> None:
        if not isinstance(value, list) or not value:
            ctx.fail(path, value, f"must be {self.description}")
        for i, entry in enumerate(value):
            if not isinstance(entry, dict):
                ctx.fail(f"{path}[{i}]", entry, "must be an object (one joint's parameters)")


class Spring(Value):
    """A transmission element: ``law`` and its constants, each constant with a reason.

    The law and the constants' names and signs are checked by building the element with
    :func:`~elastic_pin.transmissions.element_from_spec`, the one place that knows the laws.
    """

    description = (
        'an object {"law": ..., <the law\'s constants>}, with an optional "working_range": '
        "[lower, upper]"
    )

    def check(self, value: object, path: str, ctx: Context) -> None:
        if not isinstance(value, dict):
            ctx.fail(path, value, f"must be {self.description}")
        if "law" not in value:
            ctx.missing(f"{path}.law", 'the element\'s force law, e.g. "exponential"')
        for key, entry in value.items():
            sub = f"{path}.{key}"
            if key.endswith(REASON):
                continue
            if key == "law":
                if not isinstance(entry, str):
                    ctx.fail(sub, entry, "must be a string naming the force law")
            elif key == "working_range":
                if not (
                    isinstance(entry, list)
                    and len(entry) == 2
                    and all(e is None or is_number(e) for e in entry)
                ):
                    ctx.fail(sub, entry, "must be a pair [lower, upper] in [m] (null for ±∞)")
            else:
                check_number(entry, sub, ctx, "finite")
        # The law's name, its constants' names and their signs.
        try:
            element_from_spec(value, path)
        except InvalidArgument as exc:
            _invalid_element(value, path, ctx, exc)
        for key, entry in value.items():
            if key.endswith(REASON):
                check_reason(value, key, f"{path}.{key}", ctx)
            elif key != "law" and key + REASON not in value:
                missing_reason(f"{path}.{key}", entry, ctx)


def _invalid_element(spring: dict[str, Any], path: str, ctx: Context, exc: Exception) -> NoReturn:
    # The element's constructor names a constant alone (`k`, or 'c' in Python's message for an
    # unexpected keyword): give it its path in the file, and report that key and its value.
    def key_of(token: str) -> str | None:
        token = token.removeprefix(path + ".")
        return token if token in spring else None

    pattern = r"`([\w.\[\]]+)`|'(\w+)'"
    named = {k for m in re.finditer(pattern, str(exc)) if (k := key_of(m[1] or m[2]))}
    message = re.sub(
        pattern,
        lambda m: f"`{path}.{k}`" if (k := key_of(m[1] or m[2])) else m[0],
        str(exc),
    )
    key, value = (path, spring)
    if len(named) == 1:
        (name,) = named
        key, value = f"{path}.{name}", spring[name]
        if not re.search(r"\bgot (?!an unexpected)", message):
            message += f", got {show(value)}"
    raise ParameterFileError(
        f"parameter file {ctx.source}: `{path}` is not a valid transmission element: {message}",
        source=ctx.source,
        key=key,
        value=value,
    ) from exc


def check_reason(obj: dict[str, Any], key: str, path: str, ctx: Context) -> None:
    """Raise unless ``obj[key]`` (a ``*_reason`` key) is a non-empty string and explains a key
    that ``obj`` gives."""
    base = key[: -len(REASON)]
    if base not in obj:
        ctx.fail(path, obj[key], f"explains `{base}`, which this object does not give")
    if not isinstance(obj[key], str) or not obj[key].strip():
        ctx.fail(path, obj[key], "must be a non-empty string saying why the value was chosen")


def missing_reason(path: str, value: object, ctx: Context) -> NoReturn:
    """Raise the error for a parameter at ``path`` given without its reason."""
    raise ParameterFileError(
        f"parameter file {ctx.source}: `{path}{REASON}` is missing: every parameter says why "
        f"it has its value (`{path}` is {show(value)})",
        source=ctx.source,
        key=path + REASON,
    )
