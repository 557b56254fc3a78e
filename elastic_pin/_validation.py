"""Argument checks shared by the public constructors and functions.

Each helper returns a fresh float array (never a view of the caller's data) or raises
:class:`~elastic_pin.errors.InvalidArgument` naming the argument and the bad value. Every
numeric argument follows one rule (:func:`float_array`): real numbers and arrays of them are
accepted, strings, bools, complex numbers and other objects are refused.
"""

from __future__ import annotations

import numbers

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InvalidArgument

FloatArray = NDArray[np.float64]


def short_repr(value: object) -> str:
    """A printable form of ``value`` for error messages, at most 200 characters.

    Numbers print with 4 decimals, arrays of more than 12 entries are summarized with
    ``...``; strings are quoted, and anything else (bools, objects, mixed lists) prints as its
    ``repr``.
    """
    plain = _plain_nesting(value)
    if plain is None:
        return f"a {type(value).__name__} nested more than {MAX_DIMS} levels deep"
    try:
        text = repr(value)
    except RecursionError:  # a container nested without bound (a dict of dicts of ...)
        return f"a {type(value).__name__} nested too deep to print"
    if plain and not isinstance(value, str | bytes):
        try:
            arr = np.asarray(value)
        except (TypeError, ValueError):  # ragged nesting: its repr says it
            arr = None
        if arr is not None and arr.dtype.kind in REAL_KINDS | {"c"}:
            text = np.array2string(arr, precision=4, threshold=12)
    return text if len(text) < 200 else text[:197] + "..."


#: dtype kinds of real numbers: signed and unsigned integers, floats.
REAL_KINDS = frozenset("iuf")


#: Most axes of an array (NumPy's limit): deeper nested lists are refused unread.
MAX_DIMS = 64


def _plain_nesting(value: object) -> bool | None:
    """For (nested) lists and tuples: ``None`` if they nest deeper than :data:`MAX_DIMS`, else
    whether they hold no bool (NumPy would make ``[1, True]`` ints). Found without recursion."""
    stack: list[tuple[object, int]] = [(value, 0)]
    plain = True
    while stack:
        item, depth = stack.pop()
        if isinstance(item, list | tuple):
            if depth >= MAX_DIMS:
                return None
            stack.extend((v, depth + 1) for v in item)
        elif isinstance(item, bool | np.bool_):
            plain = False
    return plain


def float_array(name: str, value: object, expected: str = "a numeric array") -> FloatArray:
    """``value`` as a fresh float array, or an error saying ``name`` must be ``expected``.

    The one rule for numeric arguments: real numbers and (nested) sequences or arrays of them,
    Python's or NumPy's integers and floats, are accepted; strings, bools, complex numbers,
    ``None`` and other objects are refused, so ``"150"`` is refused like ``"1e-3"`` and
    ``1 + 0j`` is never cut to its real part. For an ndarray the check is one look at its
    dtype; an object array is accepted only if every entry is a real number.
    """
    return np.array(_numeric(name, value, expected, REAL_KINDS), dtype=float)


def complex_array(
    name: str, value: object, expected: str = "an array of numbers"
) -> NDArray[np.complex128]:
    """``value`` as a fresh complex array (poles, eigenvalues): :func:`float_array`'s rule,
    with complex numbers accepted too."""
    return np.array(_numeric(name, value, expected, REAL_KINDS | {"c"}), dtype=complex)


def _numeric(name: str, value: object, expected: str, kinds: frozenset[str]) -> np.ndarray:
    """``value`` as an array whose dtype kind is in ``kinds`` (an object array of accepted
    numbers is converted entry by entry), or an error naming ``name``."""
    arr: np.ndarray
    if isinstance(value, np.ndarray):
        arr = value
    elif isinstance(value, str | bytes) or not _plain_nesting(value):
        raise InvalidArgument(f"`{name}` must be {expected}, got {short_repr(value)}")
    else:
        try:
            arr = np.array(value)
        except (TypeError, ValueError) as exc:  # ragged nesting, a failing __array__
            raise InvalidArgument(f"`{name}` must be {expected}, got {short_repr(value)}") from exc
    kind = arr.dtype.kind
    if kind in kinds:
        return arr
    number = numbers.Real if "c" not in kinds else numbers.Number
    if kind == "O" and all(
        isinstance(v, number) and not isinstance(v, bool | np.bool_) for v in arr.flat
    ):
        return np.array(list(arr.flat)).reshape(arr.shape)
    raise InvalidArgument(f"`{name}` must be {expected}, got {short_repr(value)}")


def as_vector(name: str, value: ArrayLike, size: int) -> FloatArray:
    """Return ``value`` as a finite float vector of shape ``(size,)``."""
    arr = float_array(name, value)
    if arr.shape != (size,):
        raise InvalidArgument(f"`{name}` must have shape ({size},), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidArgument(f"`{name}` must be finite, got {short_repr(arr)}")
    return arr


def as_matrix(name: str, value: ArrayLike, shape: tuple[int, int]) -> FloatArray:
    """Return ``value`` as a finite float matrix of the given shape."""
    arr = float_array(name, value, "a numeric matrix")
    if arr.shape != shape:
        raise InvalidArgument(f"`{name}` must have shape {shape}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidArgument(f"`{name}` must be finite, got {short_repr(arr)}")
    return arr


def per_joint(
    name: str, value: ArrayLike, size: int, *, positive: bool = False, nonnegative: bool = False
) -> FloatArray:
    """Broadcast a scalar or check a vector of per-joint constants, with a sign condition."""
    arr = float_array(name, value, f"a number or ({size},) array")
    if arr.ndim == 0:
        arr = np.full(size, arr)
    arr = as_vector(name, arr, size)
    if positive and not np.all(arr > 0.0):
        raise InvalidArgument(f"`{name}` must be positive, got {short_repr(arr)}")
    if nonnegative and not np.all(arr >= 0.0):
        raise InvalidArgument(f"`{name}` must be non-negative, got {short_repr(arr)}")
    return arr


def _real(name: str, value: object, kind: str) -> float:
    """``value`` as a float: a real number (:func:`float_array`'s rule), not an array."""
    arr = float_array(name, value, f"a {kind} number")
    if arr.ndim != 0:
        raise InvalidArgument(f"`{name}` must be a {kind} number, got {short_repr(value)}")
    return float(arr)


def real_number(name: str, value: object) -> float:
    """Return ``value`` as a finite float (a time, an offset: any sign)."""
    val = _real(name, value, "finite")
    if not np.isfinite(val):
        raise InvalidArgument(f"`{name}` must be a finite number, got {val!r}")
    return val


def positive_scalar(name: str, value: object) -> float:
    """Return ``value`` as a finite positive float."""
    val = _real(name, value, "positive")
    if not np.isfinite(val) or val <= 0.0:
        raise InvalidArgument(f"`{name}` must be a positive number, got {val!r}")
    return val


def nonnegative_scalar(name: str, value: object) -> float:
    """Return ``value`` as a finite non-negative float."""
    val = _real(name, value, "non-negative")
    if not np.isfinite(val) or val < 0.0:
        raise InvalidArgument(f"`{name}` must be a non-negative number, got {val!r}")
    return val


def count(name: str, value: object, minimum: int = 0) -> int:
    """Return ``value`` as an integer of at least ``minimum`` (bools and floats refused)."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise InvalidArgument(f"`{name}` must be an integer >= {minimum}, got {value!r}")
    return int(value)
