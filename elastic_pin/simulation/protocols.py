"""What the simulator asks of a controller and of a sensor pipeline: a call and a reset.

A controller maps a sampling instant and a :class:`~elastic_pin.models.base.Measurement` to
motor torques; a sensor model maps an instant and the true state to a measurement (a filter
that estimates velocities, say). Both may keep state between samples (an integrator, a filter's
memory): :func:`~elastic_pin.simulation.simulate` calls their ``reset()`` at the start of every
run, unless asked to continue (``reset=False``), so that a run never inherits the previous one's
state. Plain functions work too; they have nothing to reset.

A :class:`BatchController` serves B runs advanced together: it receives one measurement whose
arrays carry a leading batch axis (``theta`` of shape ``(B, n_motors)``, …) and returns the
torques of all runs, shape ``(B, nu)``. A controller declares itself batched by the class or
instance attribute ``batched = True`` (:func:`is_batched`); ``size`` is the batch size it was
built for, or ``None`` when it accepts any B.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from numpy.typing import ArrayLike

from .._validation import FloatArray
from ..models.base import Measurement

__all__ = ["BatchController", "Controller", "SensorModel", "is_batched", "reset_if_stateful"]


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
class BatchController(Protocol):
    """A control law for B runs at once: ``u = controller(t, measurement)``, shape ``(B, nu)``.

    The measurement's arrays have a leading batch axis: ``theta`` ``(B, n_motors)``,
    ``dtheta`` ``(B, n_motors)`` or ``None``, ``q`` and ``dq`` ``(B, n)`` or ``None``. A
    ``reset()`` method is optional: when present, it is called at the start of every run, as
    for a :class:`Controller`. :class:`elastic_pin.control.ControllerBatch` is one; a user's own
    batched controller sets ``batched = True`` (see :func:`is_batched`).

    Attributes:
        batched: ``True``: the controller takes batched measurements.
        size: The batch size B it was built for, or ``None`` if it accepts any B.
    """

    batched: bool
    size: int | None

    def __call__(self, t: float, measurement: Measurement) -> FloatArray:
        """Motor torques in [N·m], shape ``(B, nu)``, for the measurements taken at ``t`` [s]."""
        ...


def is_batched(controller: object) -> bool:
    """Whether ``controller`` takes batched measurements: its ``batched`` attribute is ``True``.

    Args:
        controller: Any controller (a plain function too).

    Returns:
        ``True`` exactly when ``getattr(controller, "batched", False) is True``.
    """
    return getattr(controller, "batched", False) is True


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
