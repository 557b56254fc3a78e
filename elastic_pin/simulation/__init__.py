"""Simulation of actuated robots under digital control (DESIGN.md layer 6).

:func:`simulate` samples a controller with zero-order hold and advances the plant between
samples with an integrator chosen by an option object (:class:`RK4`, :class:`Exponential`,
:class:`Adaptive`); it returns a :class:`SimulationResult`; :func:`simulate_batch` advances
many runs together with parallel Pinocchio calls and returns a :class:`BatchResult`. The arm's
position limits act as hard stops (:class:`JointStops`), and the step is refined where a stop
or a contact acts. Controllers and sensor pipelines follow the :class:`Controller` and
:class:`SensorModel` protocols (a call and a ``reset()``); a controller of B runs at once
follows :class:`BatchedLaw` (:func:`is_batched`). A result is saved with
``result.save(path)`` and read back by :func:`load_result`; a run is continued by
:func:`continue_simulation` (or ``simulate(..., t0=..., reset=False)``).
"""

from . import protocols as _protocols
from .batch import default_threads, simulate_batch
from .batch_result import BatchResult
from .continuation import continue_simulation
from .exponential import Exponential
from .integrators import RK4, Adaptive, Integrator, Plant
from .protocols import BatchedLaw, Controller, SensorModel, is_batched
from .result import SimulationResult
from .sensors import IdealSensors
from .simulator import simulate
from .stops import JointLimitContact, JointStops
from .storage import load_result

__all__ = [
    "RK4",
    "Adaptive",
    "BatchResult",
    "BatchedLaw",
    "Controller",
    "Exponential",
    "IdealSensors",
    "Integrator",
    "JointLimitContact",
    "JointStops",
    "Plant",
    "SensorModel",
    "SimulationResult",
    "continue_simulation",
    "default_threads",
    "is_batched",
    "load_result",
    "simulate",
    "simulate_batch",
]


def __getattr__(name: str) -> object:
    # Former names of the protocols: a DeprecationWarning, then the new object.
    return _protocols.former_name(name, __name__)
