"""A batch of B controllers called as one: torques of shape ``(B, nu)`` from one batched reading.

:class:`ControllerBatch` serves a simulator that advances B runs together (the
:class:`~elastic_pin.simulation.BatchController` protocol): it receives one
:class:`~elastic_pin.models.base.Measurement` whose arrays have a leading batch axis
(``theta`` of shape ``(B, n_motors)``, ``dtheta``, ``q``, ``dq``) and gives row i to member i.
When every member is a :class:`~elastic_pin.control.JointPD`, every one a
:class:`~elastic_pin.control.CartesianCompliance` (with the same task), or every one a
:class:`~elastic_pin.control.FeedbackLinearization`, the law is evaluated with NumPy over the
batch (stacked gain matrices, ``np.matmul`` over ``(B, n, n)``; the equations are the members'
own: Zollo et al. 2005 eqs. 6, 7, 26; Palli et al. 2007 eqs. 23, 30-31) and the on-line
gravity g(θ̃) of all members comes from one ``pin.rneaInParallel`` call; otherwise (mixed
types, other controllers, plain functions) each member is called on its own row.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from elastic_pin._validation import FloatArray, float_array
from elastic_pin.errors import ElasticPinError, InvalidArgument
from elastic_pin.models.base import Measurement
from elastic_pin.simulation.protocols import reset_if_stateful

__all__ = [
    "ControllerBatch",
    "batch_threads",
    "batched_call",
    "check_batched",
    "member_error",
    "row_measurement",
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
        add_note(f"raised by member {index} of the ControllerBatch")
    return exc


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
    m: Measurement, size: int, motors: int | None, joints: int | None, needs: Sequence[str]
) -> Measurement:
    """A batched measurement with float arrays of shape ``(size, …)``, or InvalidArgument.

    Args:
        m: The measurement.
        size: The batch size B.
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
        width = motors if name in ("theta", "dtheta") else joints
        if width is None:  # the widths of the first array of each pair set the other's
            width = out["theta"].shape[-1] if name == "dtheta" else None
            if name == "dq" and out["q"] is not None:
                width = out["q"].shape[-1]
        if arr.ndim != 2 or arr.shape[0] != size or (width is not None and arr.shape[1] != width):
            want = f"({size}, {'n' if width is None else width})"
            raise InvalidArgument(
                f"`measurement.{name}` must have shape {want} (one row per member of the "
                f"batch), got shape {arr.shape}"
            )
        out[name] = arr
    return Measurement(**out) if converted else m


def _robot_sizes(members: Sequence[object]) -> tuple[int | None, int | None]:
    """(n_motors, n) shared by every member's ``robot``, or ``None`` where they do not say."""
    robots = [getattr(c, "robot", None) for c in members]
    sizes = {(getattr(r, "nu", None), getattr(r, "n", None)) for r in robots}
    if len(sizes) == 1:
        nu, n = sizes.pop()
        if isinstance(nu, int) and isinstance(n, int):
            return nu, n
    return None, None


class ControllerBatch:
    """B controllers called as one batched controller, ``u = batch(t, m)`` of shape ``(B, nu)``.

    Member i receives row i of the measurement. The members are ordinary controllers, each
    built with its own gains and targets (for the same robot, or robots of the same
    structure); the batch's rows equal the members' own answers (to rounding: the products
    are the same BLAS calls, batched, so they agree to the last bit or to a few ulps).

    Vectorized kinds (:attr:`kind`):

    - ``"JointPD"``: every member a :class:`~elastic_pin.control.JointPD` (any mix of gravity
      modes, the same n, all coupled or none).
    - ``"CartesianCompliance"``: every member a
      :class:`~elastic_pin.control.CartesianCompliance` with the same task components.
    - ``"FeedbackLinearization"``: every member a
      :class:`~elastic_pin.control.FeedbackLinearization` on robots with the same n.

    What loops over the members, because Pinocchio has no batched call for it or the member
    keeps state: ``pin.computeFrameJacobian`` (with its forward kinematics),
    ``pin.rpy.matrixToRpy`` and ``pin.rpy.computeRpyJacobianInverse`` of the Cartesian law;
    the whole :meth:`~elastic_pin.models.output_dynamics.AntagonisticOutputDynamics.evaluate`
    of the feedback linearization (``pin.computeRNEADerivatives``, ``pin.aba`` and the NumPy
    jerk/snap pass of :mod:`~elastic_pin.models.higher_order`) and its references q_d(t),
    S_d(t) (one evaluation per distinct reference object); ``gravity="static"`` (the
    warm-started link estimate q̄(θ) of each member); and time-varying Cartesian targets
    x_d(t). The on-line gravity g(θ̃) is one ``pin.rneaInParallel(threads, pool, Θ̃, 0, 0,
    out)`` per robot model over the members that use it (a loop of
    ``pin.computeGeneralizedGravity`` where that binding is missing or a model has one such
    member; at most one thread per 64 members, since the threads' start-up costs more than a
    gravity pass); the rest (coupling, errors, gains, damping, Jᵀf, the decoupling solve) is
    NumPy over the batch. A batch of one member calls it directly.

    Args:
        members: The B ≥ 1 controllers, in row order (the same object may appear in several
            rows when it keeps no state).
        threads: Threads of the batched Pinocchio calls; ``None``: ``ELASTIC_PIN_THREADS`` or
            ``os.cpu_count()``.

    Attributes:
        members: The controllers, a tuple.
        size: B, the number of members.
        kind: ``"JointPD"``, ``"CartesianCompliance"``, ``"FeedbackLinearization"`` (vectorized)
            or ``"loop"`` (each member called on its row).
        threads: Threads of the batched Pinocchio calls.
        batched: ``True`` (the :class:`~elastic_pin.simulation.BatchController` protocol).

    Raises:
        InvalidArgument: No members, a member not callable, or bad ``threads``.
    """

    batched = True

    def __init__(
        self, members: Sequence[Callable[..., Any]], *, threads: int | None = None
    ) -> None:
        self.members: tuple[Callable[..., Any], ...] = tuple(members)
        if not self.members:
            raise InvalidArgument("`members` must hold at least one controller, got none")
        for i, c in enumerate(self.members):
            if not callable(c):
                raise InvalidArgument(f"`members[{i}]` must be callable, got {type(c).__name__}")
        self.size = len(self.members)
        self.threads = batch_threads(threads)
        from .batch_kernels import vectorized_kernel  # the kernels import the laws

        self._kernel = vectorized_kernel(self.members, self.threads)
        if self._kernel is None:
            self.kind = "loop"
            self._motors, self._joints = _robot_sizes(self.members)
            self._needs: tuple[str, ...] = ()
        else:
            self.kind = self._kernel.kind
            self._motors, self._joints = self._kernel.motors, self._kernel.joints
            self._needs = self._kernel.needs

    def reset(self) -> None:
        """Reset every member that has a ``reset()`` (warm starts, filters, integrators)."""
        seen: set[int] = set()
        for c in self.members:
            if id(c) not in seen:
                seen.add(id(c))
                reset_if_stateful(c)

    def __call__(self, t: float, measurement: Measurement) -> FloatArray:
        """Motor torques in [N·m], shape ``(B, nu)``: row i is member i's answer to row i.

        Raises:
            InvalidArgument: A signal of the wrong shape (the message names it and its shape),
                or missing though the members need it.
            ElasticPinError: What a member raised, its message starting with
                ``"member i: "`` (e.g. :class:`~elastic_pin.errors.SingularDecoupling`).
        """
        m = check_batched(measurement, self.size, self._motors, self._joints, self._needs)
        if self._kernel is not None and self.size > 1:  # one member: its own call is cheaper
            return self._kernel(float(t), m)
        out: FloatArray | None = None
        for i, c in enumerate(self.members):
            try:
                u = np.asarray(c(t, row_measurement(m, i)), dtype=float)
            except Exception as exc:
                raise member_error(i, exc) from exc
            if out is None and u.ndim == 1:
                out = np.empty((self.size, u.size))
            if out is None or u.shape != out.shape[1:]:
                want = "(nu,)" if out is None else out.shape[1:]
                raise InvalidArgument(
                    f"member {i} returned torques of shape {u.shape}, expected {want}"
                )
            out[i] = u
        assert out is not None
        return out

    def __len__(self) -> int:
        return self.size

    def __repr__(self) -> str:
        return f"ControllerBatch({self.size} members, kind={self.kind!r})"


def batched_call(
    law: Any, t: float, m: Measurement, cache: dict[int, ControllerBatch]
) -> FloatArray:
    """``law`` called on a batched measurement: ``ControllerBatch([law] * B)(t, m)``.

    The batch is built once per B and kept in ``cache`` (the law's own dictionary); it cannot go
    stale, since a law's gains and targets are read-only. A law with per-run state
    (``"static"`` gravity's warm start) cannot serve several rows at once.

    Args:
        law: A :class:`~elastic_pin.control.JointPD`,
            :class:`~elastic_pin.control.CartesianCompliance` or
            :class:`~elastic_pin.control.FeedbackLinearization`.
        t: The sampling instant in [s].
        m: The batched measurement.
        cache: The law's batches by size B.

    Returns:
        Torques, shape ``(B, nu)``.

    Raises:
        InvalidArgument: The law keeps per-run state, or the measurement is malformed.
    """
    if getattr(law, "gravity", None) == "static":
        raise InvalidArgument(
            f"{type(law).__name__} with gravity='static' keeps a warm start per run and cannot "
            "take a batched measurement: build control.ControllerBatch with one law per run"
        )
    size = int(np.shape(m.theta)[0])
    batch = cache.get(size)
    if batch is None:
        batch = cache[size] = ControllerBatch([law] * size)
    return batch(t, m)
