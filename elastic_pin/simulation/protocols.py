"""What the simulator asks of a controller and of a sensor pipeline: a call and a reset.

A controller maps a sampling instant and a :class:`~elastic_pin.models.base.Measurement` to
motor torques; a sensor model maps an instant and the true state to a measurement (a filter
that estimates velocities, say). Both may keep state between samples (an integrator, a filter's
memory): :func:`~elastic_pin.simulation.simulate` calls their ``reset()`` at the start of every
run, unless asked to continue (``reset=False``), so that a run never inherits the previous one's
state. Plain functions work too; they have nothing to reset.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from numpy.typing import ArrayLike

from .._validation import FloatArray
from ..models.base import Measurement

__all__ = ["Controller", "SensorModel", "reset_if_stateful"]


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
