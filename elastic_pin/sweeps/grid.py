"""The grid of a parameter sweep, one point's outcome, and the dataset the points make.

A :class:`Grid` is the outer product of named 1-D value lists, in C order: the first name
varies slowest, the last fastest (as :func:`itertools.product` and ``numpy.ndindex``), so the
flat index of a point is ``numpy.ravel_multi_index(indices, grid.shape)``. An
:class:`Outcome` is what one call of the run function gave: its status, its error message and
its outputs as NumPy arrays. :func:`to_dataset` assembles the outcomes into an
:class:`xarray.Dataset` (xarray is imported there only).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InvalidArgument

__all__ = ["RESERVED", "Grid", "Layout", "Outcome", "normalize_outputs", "to_dataset"]

#: Names the grid parameters and the outputs may not take (the dataset's own variables).
RESERVED = ("status", "error")
# The dtype kinds an output may have: bool, integers, floats, complex, and (scalar) strings.
_KINDS = "biufcU"

#: Output name → (shape, dtype string) of a sweep's outputs.
Layout = dict[str, tuple[tuple[int, ...], str]]


@dataclass
class Outcome:
    """What one point of a sweep gave.

    Attributes:
        status: ``"ok"``, or ``"error"`` when the run raised (or returned something invalid).
        error: ``""``, or the exception's type and message, ``"TypeName: message"``.
        values: The outputs, name → array (empty for an error).
    """

    status: str
    error: str = ""
    values: dict[str, np.ndarray] = field(default_factory=dict)

    @classmethod
    def failure(cls, exc: BaseException) -> Outcome:
        """The outcome of a point whose run raised ``exc``."""
        return cls("error", f"{type(exc).__name__}: {exc}")


class Grid:
    """The outer product of named value lists, in C order (the last name varies fastest).

    Args:
        grid: Parameter name → 1-D sequence of values (numbers, booleans or strings; the
            values of one name are made one NumPy array, so ints mixed with floats become
            floats). Names must be Python identifiers other than ``status`` and ``error``;
            the values of a name must be distinct and not NaN.

    Attributes:
        names: The parameter names, in the given order.
        values: Name → the values as a 1-D NumPy array.
        shape: The number of values of each name.

    Raises:
        InvalidArgument: ``grid`` is empty, not a mapping, or a name or its values are not
            as described.
    """

    def __init__(self, grid: Mapping[str, Sequence[Any]]) -> None:
        if not isinstance(grid, Mapping) or not grid:
            raise InvalidArgument(
                f"`grid` must be a non-empty mapping name → values, got {type(grid).__name__}"
            )
        self.names: tuple[str, ...] = tuple(grid)
        self.values: dict[str, np.ndarray] = {}
        for name in self.names:
            if not isinstance(name, str) or not name.isidentifier() or name in RESERVED:
                raise InvalidArgument(
                    f"`grid` name {name!r} must be a Python identifier other than {RESERVED}"
                )
            values = np.asarray(grid[name])
            if values.ndim != 1 or values.size == 0 or values.dtype.kind not in "biufU":
                raise InvalidArgument(
                    f"`grid[{name!r}]` must be a non-empty 1-D sequence of numbers, booleans or "
                    f"strings, got shape {values.shape} and dtype {values.dtype}"
                )
            listed = values.tolist()
            if any(isinstance(v, float) and math.isnan(v) for v in listed):
                raise InvalidArgument(f"`grid[{name!r}]` holds NaN: {listed}")
            if len(set(listed)) != len(listed):
                raise InvalidArgument(f"`grid[{name!r}]` repeats a value: {listed}")
            self.values[name] = values
        self.shape: tuple[int, ...] = tuple(self.values[n].size for n in self.names)

    @property
    def size(self) -> int:
        """The number of points."""
        return math.prod(self.shape)

    def point(self, index: int) -> dict[str, Any]:
        """The keyword arguments of the point with flat index ``index`` (Python scalars)."""
        indices = np.unravel_index(index, self.shape)
        return {n: self.values[n][i].item() for n, i in zip(self.names, indices, strict=True)}

    def points(self) -> Iterator[tuple[int, dict[str, Any]]]:
        """Every point in C order: (flat index, keyword arguments)."""
        for index in range(self.size):
            yield index, self.point(index)

    def spec(self) -> dict[str, list[Any]]:
        """The grid as JSON-ready lists, name → values (the identity a store records)."""
        return {n: self.values[n].tolist() for n in self.names}


def normalize_outputs(values: object) -> dict[str, np.ndarray]:
    """The outputs of one run as arrays, checked.

    Args:
        values: What the run returned: a mapping of string names to scalars or arrays.

    Returns:
        Name → array (a copy).

    Raises:
        InvalidArgument: ``values`` is not a mapping, a name is not a string (or is reserved),
            or a value is not numbers, booleans or a single string.
    """
    if not isinstance(values, Mapping):
        raise InvalidArgument(
            f"the run returned {type(values).__name__}; it must return a mapping name → value"
        )
    out: dict[str, np.ndarray] = {}
    for key, value in values.items():
        if not isinstance(key, str) or not key.isidentifier() or key in RESERVED:
            raise InvalidArgument(
                f"output name {key!r} must be a Python identifier other than {RESERVED}"
            )
        array = np.array(value)
        if array.dtype.kind not in _KINDS or (array.dtype.kind == "U" and array.ndim):
            raise InvalidArgument(
                f"output {key!r} must be numbers, booleans or one string, got dtype "
                f"{array.dtype} and shape {array.shape}"
            )
        out[key] = array
    return out


def layout_of(values: Mapping[str, np.ndarray]) -> Layout:
    """The shapes and dtypes of one point's outputs (``"str"`` for a string, of any length)."""
    return {
        k: (tuple(int(s) for s in v.shape), "str" if v.dtype.kind == "U" else v.dtype.str)
        for k, v in values.items()
    }


def check_layout(values: Mapping[str, np.ndarray], layout: Layout) -> None:
    """Check one point's outputs against the sweep's layout.

    Raises:
        InvalidArgument: The names, shapes or dtypes differ (the message says how).
    """
    got = layout_of(values)
    if got != layout:
        raise InvalidArgument(
            f"the run returned outputs {_describe(got)}, but earlier points returned "
            f"{_describe(layout)}; every point must return the same names, shapes and dtypes"
        )


def _describe(layout: Layout) -> str:
    return "{" + ", ".join(f"{k}: {s} {np.dtype(d)}" for k, (s, d) in layout.items()) + "}"


def _missing(dtype: np.dtype) -> tuple[np.dtype, Any]:
    """The dtype a variable takes when some points failed, and the value they get."""
    if dtype.kind in "fcO":
        return dtype, np.nan if dtype.kind != "O" else ""
    return np.dtype(np.float64), np.nan


def to_dataset(
    grid: Grid, outcomes: Mapping[int, Outcome], layout: Layout | None, attrs: dict[str, Any]
) -> Any:
    """The sweep's :class:`xarray.Dataset`.

    Args:
        grid: The grid.
        outcomes: Flat index → outcome, for every point.
        layout: The outputs' shapes and dtypes (``None`` when no point succeeded).
        attrs: The dataset's attributes.

    Returns:
        The dataset: one variable per output, dims the grid names then ``<name>_dim0``, ...;
        ``status`` and ``error`` over the grid dims.
    """
    import xarray as xr

    size = grid.size
    statuses = [outcomes[i].status for i in range(size)]
    width = max(5, *map(len, statuses))  # "ok", "error"; "interrupted" in a partial sweep
    status = np.array(statuses, dtype=f"U{width}").reshape(grid.shape)
    error = np.array([outcomes[i].error for i in range(size)], dtype=str).reshape(grid.shape)
    failed = status != "ok"
    data_vars: dict[str, Any] = {}
    for key, (shape, dtype_str) in (layout or {}).items():
        dtype, fill = np.dtype(object if dtype_str == "str" else dtype_str), None
        if failed.any():
            dtype, fill = _missing(dtype)
        flat = np.empty((size, *shape), dtype=dtype)
        for i in range(size):
            outcome = outcomes[i]
            flat[i] = outcome.values[key] if outcome.status == "ok" else fill
        if dtype_str == "str":
            flat = flat.astype(str)
        dims = (*grid.names, *(f"{key}_dim{d}" for d in range(len(shape))))
        data_vars[key] = (dims, flat.reshape(*grid.shape, *shape))
    data_vars["status"] = (grid.names, status)
    data_vars["error"] = (grid.names, error)
    coords = {n: grid.values[n] for n in grid.names}
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)
