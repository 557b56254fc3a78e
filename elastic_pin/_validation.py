"""Argument checks shared by the public constructors and functions.

Each helper returns a fresh float array (never a view of the caller's data) or raises
:class:`~elastic_pin.errors.InvalidArgument` naming the argument and the bad value.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InvalidArgument

FloatArray = NDArray[np.float64]


def short_repr(value: object) -> str:
    """A printable form of ``value`` for error messages, at most 200 characters.

    Numbers print with 4 decimals, arrays of more than 12 entries are summarized with
    ``...``, strings are quoted.
    """
    text = (
        np.array2string(np.asarray(value), precision=4, threshold=12)
        if not isinstance(value, str)
        else repr(value)
    )
    return text if len(text) < 200 else text[:197] + "..."


def float_array(name: str, value: object, expected: str = "a numeric array") -> FloatArray:
    """``value`` as a fresh float array, or an error saying ``name`` must be ``expected``."""
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidArgument(f"`{name}` must be {expected}, got {short_repr(value)}") from exc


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
    arr = np.array(value, dtype=float) if np.ndim(value) > 0 else None
    if arr is None:
        try:
            scalar = float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError) as exc:
            raise InvalidArgument(f"`{name}` must be a number or ({size},) array") from exc
        arr = np.full(size, scalar)
    arr = as_vector(name, arr, size)
    if positive and not np.all(arr > 0.0):
        raise InvalidArgument(f"`{name}` must be positive, got {short_repr(arr)}")
    if nonnegative and not np.all(arr >= 0.0):
        raise InvalidArgument(f"`{name}` must be non-negative, got {short_repr(arr)}")
    return arr


def _real(name: str, value: object, kind: str) -> float:
    # bool is an int, and strings convert: neither is a number a caller means.
    if isinstance(value, bool | str | bytes):
        raise InvalidArgument(f"`{name}` must be a {kind} number, got {value!r}")
    try:
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise InvalidArgument(f"`{name}` must be a {kind} number, got {value!r}") from exc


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
