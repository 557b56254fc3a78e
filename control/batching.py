"""The batch axis of the control laws: batched measurements, row-wise products, member errors.

Every law of this package evaluates one measurement (arrays of shape ``(n,)``) or a batch of B
(a leading axis, ``(B, n)``) with the same code; its gains and targets are either its own
(``(n,)``, ``(n, n)``: the same law for every row) or, for a law stacked from B members by
:class:`~elastic_pin.control.ControllerBatch`, one per row (``(B, n)``, ``(B, n, n)``). The
helpers here make that code shape-agnostic: :func:`matvec` and :func:`vecmat` (``A @ x`` and
``x @ A`` for every row, with the BLAS call the single law makes), :class:`Gain` (a gain
matrix, applied as its diagonal when it is diagonal), :func:`check_batched` (the shapes of a
batched measurement), :func:`member_error` (an error that names the row that raised it) and
:func:`batch_threads` (the thread count of batched Pinocchio calls). This module imports no law.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from elastic_pin._validation import FloatArray, float_array
from elastic_pin.errors import ElasticPinError, InvalidArgument
from elastic_pin.models.base import Measurement

__all__ = [
    "Gain",
    "batch_threads",
    "check_batched",
    "is_batch",
    "matvec",
    "member_error",
    "row_measurement",
    "vecmat",
]

_SIGNALS = ("theta", "dtheta", "q", "dq")
_F64 = np.dtype(np.float64)


def batch_threads(threads: int | None) -> int:
    """The thread count of batched Pinocchio calls.

    Args:
        threads: A positive count, or ``None`` for the environment variable
            ``ELASTIC_PIN_THREADS``, or else ``os.cpu_count()``.

    Returns:
        The count, at least 1.

    Raises:
        InvalidArgument: ``threads`` (or the environment variable) is not a positive integer.
    """
    if threads is None:
        raw = os.environ.get("ELASTIC_PIN_THREADS", os.cpu_count() or 1)
        try:
            threads = int(raw)
        except ValueError:
            raise InvalidArgument(
                f"`ELASTIC_PIN_THREADS` must be a positive integer, got {raw!r}"
            ) from None
    if isinstance(threads, bool) or not isinstance(threads, int | np.integer) or threads < 1:
        raise InvalidArgument(f"`threads` must be a positive integer, got {threads!r}")
    return int(threads)


def member_error(index: int, exc: BaseException) -> BaseException:
    """``exc`` re-raised with the member that raised it: ``"member 3: …"``.

    A library error becomes a new error of the same class whose message starts with the
    index (its ``result`` kept); any other exception gets the index as a note.

    Args:
        index: The member's row in the batch.
        exc: What the member raised.

    Returns:
        The exception to raise (``from exc``).
    """
    if isinstance(exc, ElasticPinError):
        try:
            new = type(exc)(f"member {index}: {exc}")
        except TypeError:  # a subclass with a constructor of its own
            new = None
        if new is not None:
            new.result = exc.result
            return new
    add_note = getattr(exc, "add_note", None)  # Python >= 3.11
    if add_note is not None:
        add_note(f"raised by member {index} of the batch")
    return exc


def is_batch(m: Measurement) -> bool:
    """Whether ``m`` carries a batch axis (``theta`` of shape ``(B, n_motors)``)."""
    return getattr(m.theta, "ndim", 1) == 2


def row_measurement(m: Measurement, i: int) -> Measurement:
    """Row i of a batched measurement, as an ordinary one (views, not copies).

    Args:
        m: A measurement with a leading batch axis.
        i: The row.

    Returns:
        The measurement of run i.
    """
    return Measurement(
        theta=m.theta[i],
        dtheta=None if m.dtheta is None else m.dtheta[i],
        q=None if m.q is None else m.q[i],
        dq=None if m.dq is None else m.dq[i],
    )


def check_batched(
    m: Measurement, size: int | None, motors: int | None, joints: int | None, needs: Sequence[str]
) -> Measurement:
    """A batched measurement with float arrays of shape ``(size, …)``, or InvalidArgument.

    Args:
        m: The measurement.
        size: The batch size B, or ``None`` for the rows of ``theta``.
        motors: n_motors (the width of ``theta`` and ``dtheta``), or ``None`` for any.
        joints: n (the width of ``q`` and ``dq``), or ``None`` for any.
        needs: Signals that must be present, e.g. ``("dtheta",)``.

    Returns:
        The measurement with every present array as float64 (the caller's arrays when they
        already are).
    """
    if not isinstance(m, Measurement):
        raise InvalidArgument(f"`measurement` must be a Measurement, got {type(m).__name__}")
    out: dict[str, Any] = {}
    converted = False
    for name in _SIGNALS:
        value = getattr(m, name)
        if value is None:
            if name in needs:
                raise InvalidArgument(
                    f"`measurement.{name}` is None: these laws need {', '.join(needs)}"
                )
            out[name] = None
            continue
        arr = (
            value
            if type(value) is np.ndarray and value.dtype == _F64
            else float_array(f"measurement.{name}", value)
        )
        converted = converted or arr is not value
        if size is None:
            size = arr.shape[0] if arr.ndim == 2 else -1
        width = motors if name in ("theta", "dtheta") else joints
        if width is None:  # the widths of the first array of each pair set the other's
            width = out["theta"].shape[-1] if name == "dtheta" else None
            if name == "dq" and out["q"] is not None:
                width = out["q"].shape[-1]
        if arr.ndim != 2 or arr.shape[0] != size or (width is not None and arr.shape[1] != width):
            want = f"({'B' if size < 0 else size}, {'n' if width is None else width})"
            raise InvalidArgument(
                f"`measurement.{name}` must have shape {want} (one row per member of the "
                f"batch), got shape {arr.shape}"
            )
        out[name] = arr
    return Measurement(**out) if converted else m


def matvec(A: FloatArray, x: FloatArray) -> FloatArray:
    """``A @ x`` for one vector or every row: ``A`` ``(r, c)`` or ``(B, r, c)``, ``x`` ``(c,)``
    or ``(B, c)``; shape ``(r,)`` or ``(B, r)``.

    Every row is the product the single law makes (``np.matmul`` over a stack calls the same
    kernel per slice as ``A.dot(x)``).
    """
    if x.ndim == 1 and A.ndim == 2:
        return A.dot(x)
    return np.matmul(A, x[..., None])[..., 0]


def vecmat(x: FloatArray, A: FloatArray) -> FloatArray:
    """``x @ A`` for one vector or every row: ``x`` ``(r,)`` or ``(B, r)``, ``A`` ``(r, c)`` or
    ``(B, r, c)``; shape ``(c,)`` or ``(B, c)``."""
    if x.ndim == 1 and A.ndim == 2:
        return x.dot(A)
    return np.matmul(x[..., None, :], A)[..., 0, :]


class Gain:
    """A gain matrix of one law, ``(n, n)``, or of B stacked laws, ``(B, n, n)``, as a product.

    ``gain(x)`` is ``K @ x`` for ``x`` of shape ``(n,)`` or ``(B, n)``. When every matrix is
    diagonal it is the diagonal times x: the same numbers as ``K @ x`` (the off-diagonal
    products are exact zeros), with fewer operations.

    Args:
        matrices: The matrix or the stack.

    Attributes:
        matrices: The matrix or the stack.
        diagonal: Its diagonal, ``(n,)`` or ``(B, n)``, or ``None`` when not diagonal.
    """

    def __init__(self, matrices: FloatArray) -> None:
        self.matrices = matrices
        rows, cols = matrices.shape[-2:]
        off = matrices * (1.0 - np.eye(rows, cols))
        self.diagonal: FloatArray | None = (
            np.diagonal(matrices, axis1=-2, axis2=-1).copy()
            if rows == cols and not off.any()
            else None
        )

    def __call__(self, x: FloatArray) -> FloatArray:
        """``K @ x``, shape of ``x`` (``(n,)`` or ``(B, n)``)."""
        if self.diagonal is not None:
            return self.diagonal * x
        return matvec(self.matrices, x)
