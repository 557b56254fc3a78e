"""A batch of B controllers called as one: torques of shape ``(B, nu)`` from one batched reading.

:class:`ControllerBatch` serves a simulator that advances B runs together (the
:class:`~elastic_pin.simulation.BatchedLaw` protocol): it receives one
:class:`~elastic_pin.models.base.Measurement` whose arrays have a leading batch axis
(``theta`` of shape ``(B, n_motors)``, ``dtheta``, ``q``, ``dq``) and gives row i to member i.
When every member is a law of one class with a ``stack`` class method
(:class:`~elastic_pin.control.JointPD`, :class:`~elastic_pin.control.CartesianCompliance` with
the same task, :class:`~elastic_pin.control.FeedbackLinearization`), the batch is that law's
own evaluation over a member axis (its gains and targets stacked: Zollo et al. 2005 eqs. 6,
7, 26; Palli et al. 2007 eqs. 23, 30-31), with the on-line gravity g(θ̃) of all members from
one ``pin.rneaInParallel`` call; otherwise (mixed types, other controllers, plain functions)
each member is called on its own row. This module imports no law: it asks the members' class.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from elastic_pin._validation import FloatArray
from elastic_pin.errors import InvalidArgument
from elastic_pin.models.base import Measurement
from elastic_pin.simulation.protocols import reset_if_stateful

from .batching import batch_threads, check_batched, member_error, row_measurement

__all__ = ["ControllerBatch"]


def _robot_sizes(members: Sequence[object]) -> tuple[int | None, int | None]:
    """(n_motors, n) shared by every member's ``robot``, or ``None`` where they do not say."""
    robots = [getattr(c, "robot", None) for c in members]
    sizes = {(getattr(r, "nu", None), getattr(r, "n", None)) for r in robots}
    if len(sizes) == 1:
        nu, n = sizes.pop()
        if isinstance(nu, int) and isinstance(n, int):
            return nu, n
    return None, None


def _stacked(members: Sequence[Any], threads: int) -> Any:
    """The members' own law stacked over the batch (their class's ``stack``), or ``None``."""
    kinds = {type(c) for c in members}
    if len(kinds) != 1:
        return None
    stack = getattr(kinds.pop(), "stack", None)
    if not callable(stack):
        return None
    return stack(members, threads)


class ControllerBatch:
    """B controllers called as one batched controller, ``u = batch(t, m)`` of shape ``(B, nu)``.

    Member i receives row i of the measurement. The members are ordinary controllers, each
    built with its own gains and targets (for the same robot, or robots of the same
    structure); the batch's rows equal the members' own answers (to rounding: the products
    are the same BLAS calls, batched, so they agree to the last bit or to a few ulps).

    Vectorized kinds (:attr:`kind`, the members' class name; the batch calls the law that the
    class's ``stack`` builds):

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
        batched: ``True`` (the :class:`~elastic_pin.simulation.BatchedLaw` protocol).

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
        self._law = _stacked(self.members, self.threads)
        self.kind = "loop" if self._law is None else type(self.members[0]).__name__
        self._motors, self._joints = _robot_sizes(self.members)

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
        if self._law is not None and self.size > 1:  # one member: its own call is cheaper
            return np.asarray(self._law(float(t), measurement))
        m = check_batched(measurement, self.size, self._motors, self._joints, ())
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


def __getattr__(name: str) -> object:
    if name == "batched_call":  # the laws take batched measurements themselves
        raise AttributeError(
            "`batched_call` is gone: a law takes a batched measurement itself, law(t, m)",
            name=name,
        )
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}", name=name)
