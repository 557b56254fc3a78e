"""What the simulator asks of a controller and of a sensor pipeline: a call and a reset.

A controller maps a sampling instant and a :class:`~elastic_pin.models.base.Measurement` to
motor torques; a sensor model maps an instant and the true state to a measurement (a filter
that estimates velocities, say). Both may keep state between samples (an integrator, a filter's
memory): :func:`~elastic_pin.simulation.simulate` calls their ``reset()`` at the start of every
run, unless asked to continue (``reset=False``), so that a run never inherits the previous one's
state. Plain functions work too; they have nothing to reset.

A :class:`BatchedLaw` serves B runs advanced together: it receives one measurement whose
arrays carry a leading batch axis (``theta`` of shape ``(B, n_motors)``, …) and returns the
torques of all runs, shape ``(B, nu)``. A law says so in one of two ways (:func:`is_batched`):
``batched = True``, a law built for B runs (``size`` B, e.g. a
:class:`elastic_pin.control.ControllerBatch`), or ``stateless = True``, one law that takes a
single measurement or a batch alike and keeps no state between samples (``size`` ``None``:
any B; the laws of :mod:`elastic_pin.control` but those that keep a warm start). The
simulator calls a batched law once per sample for all its runs; any other law is copied for
every run, so that no state is shared between runs.
"""

from __future__ import annotations

import warnings
from typing import Protocol, runtime_checkable

from numpy.typing import ArrayLike

from .._validation import FloatArray
from ..models.base import Measurement

__all__ = [
    "BatchedLaw",
    "Controller",
    "SensorModel",
    "is_batched",
    "members_of",
    "reset_if_stateful",
]


@runtime_checkable
class Controller(Protocol):
    """A digital control law: ``u = controller(t, measurement)``, and ``reset()``."""

    def __call__(self, t: float, measurement: Measurement) -> ArrayLike:
        """Motor torques in [N·m], shape ``(nu,)``, for the measurement taken at ``t`` [s]."""
        ...

    def reset(self) -> None:
        """Forget everything remembered from earlier samples (integrators, filters)."""
        ...


@runtime_checkable
class BatchedLaw(Protocol):
    """A control law that serves B runs in one call: ``u = law(t, measurement)``, ``(B, nu)``.

    The measurement's arrays have a leading batch axis: ``theta`` ``(B, n_motors)``,
    ``dtheta`` ``(B, n_motors)`` or ``None``, ``q`` and ``dq`` ``(B, n)`` or ``None``. A
    ``reset()`` method is optional: when present, it is called at the start of every run, as
    for a :class:`Controller`. :class:`elastic_pin.control.ControllerBatch` is one
    (``batched = True``, built for B runs); so is a stateless law such as
    ``control.JointPD(...)`` (``stateless = True``, any B, the same gains for every row). A
    user's own law declares one of the two (see :func:`is_batched`).

    Attributes:
        batched: ``True``: a law built for ``size`` runs (or give ``stateless = True``).
        size: The batch size B it was built for, or ``None`` if it accepts any B.
    """

    batched: bool
    size: int | None

    def __call__(self, t: float, measurement: Measurement) -> FloatArray:
        """Motor torques in [N·m], shape ``(B, nu)``, for the measurements taken at ``t`` [s]."""
        ...


def is_batched(controller: object) -> bool:
    """Whether the simulator calls ``controller`` once per sample for all runs of a batch.

    True when ``controller.batched is True`` (a law built for B runs, such as a
    ``control.ControllerBatch``) or ``controller.stateless is True`` (one law that takes a
    single measurement or a batch alike, ``(B, ·)`` arrays, and keeps no state between
    samples, so that one object can serve every run: ``control.JointPD`` and
    ``control.CartesianCompliance`` unless ``gravity="static"``, whose warm start is per run,
    and ``control.FeedbackLinearization``). Any other controller (a plain function too) is
    copied for every run of a batch.

    Args:
        controller: Any controller.

    Returns:
        ``True`` exactly when one of the two attributes is ``True``.
    """
    return (
        getattr(controller, "batched", False) is True
        or getattr(controller, "stateless", False) is True
    )


def members_of(controller: object, size: int) -> list[object] | None:
    """The law of each of ``size`` runs that a batched law stands for, or ``None``.

    What a simulator calls run by run when the batched call raises, so that only the run
    whose row failed stops: a ``control.ControllerBatch``'s ``members`` (when there are
    ``size``), or a stateless law itself for every run (it keeps no state, so one object
    serves each row alone as it serves all of them).

    Args:
        controller: A batched law (:func:`is_batched`).
        size: The number of runs B.

    Returns:
        ``size`` controllers, or ``None`` when ``controller`` says nothing about its runs.
    """
    members = getattr(controller, "members", None)
    if isinstance(members, tuple | list) and len(members) == size:
        return list(members)
    if getattr(controller, "stateless", False) is True:
        return [controller] * size
    return None


#: Former names of this module's protocols, kept for one release: old name → new name.
FORMER_NAMES = {"BatchController": "BatchedLaw"}


def former_name(name: str, module: str, stacklevel: int = 3) -> object:
    """The object a former name stands for, with a :class:`DeprecationWarning`; what the
    module ``__getattr__`` of ``elastic_pin``, ``elastic_pin.simulation`` and this module
    return for a name of :data:`FORMER_NAMES`.

    Args:
        name: The name asked for.
        module: The module asked (for the error message).
        stacklevel: The caller's frame for the warning, counted from here.

    Raises:
        AttributeError: ``name`` is no former name.
    """
    new = FORMER_NAMES.get(name)
    if new is None:
        raise AttributeError(f"module {module!r} has no attribute {name!r}")
    warnings.warn(
        f"`{name}` is renamed `{new}` (it was easily mistaken for `control.ControllerBatch`); "
        "the old name goes in the next release",
        DeprecationWarning,
        stacklevel=stacklevel,
    )
    return globals()[new]


def __getattr__(name: str) -> object:
    return former_name(name, __name__)


@runtime_checkable
class SensorModel(Protocol):
    """What the controller receives: ``measurement = sensors(t, x)``, and ``reset()``."""

    def __call__(self, t: float, x: FloatArray) -> Measurement:
        """The measurement at ``t`` [s] of the true state ``x``, shape ``(nx,)``."""
        ...

    def reset(self) -> None:
        """Forget the memory of earlier samples (a filter's state)."""
        ...


def reset_if_stateful(obj: object) -> None:
    """Call ``obj.reset()`` when ``obj`` implements the protocol's ``reset`` (plain functions
    have no state to forget)."""
    if isinstance(obj, Controller | SensorModel):
        obj.reset()
