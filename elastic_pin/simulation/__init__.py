"""Simulation of actuated robots under digital control (DESIGN.md layer 6).

:func:`simulate` samples a controller with zero-order hold and advances the plant between samples
with an integrator chosen by an option object (:class:`RK4`, :class:`Exponential`,
:class:`Adaptive`); it returns a :class:`SimulationResult`; :func:`simulate_batch` advances many
runs together with parallel Pinocchio calls and returns a :class:`BatchResult`. The arm's position
limits act as exact stops (:class:`JointStops`: unilateral constraints with an impact law, or
compliant springs), and the step is refined where an impact or a contact acts. Controllers and
sensor pipelines follow the :class:`Controller` and :class:`SensorModel` protocols (a call and a
``reset()``); a controller of B runs at once follows :class:`BatchedLaw` (:func:`is_batched`). A
result is saved with ``result.save(path)`` and read back by :func:`load_result`; a run is continued
by :func:`continue_simulation` (or ``simulate(..., t0=..., reset=False)``).

The sub-packages name the concepts. :mod:`~elastic_pin.simulation.stepping` advances the plant
between two samples: the one stepper concept every run's stepper implements (the period, the
stick-slip and a batch member's), the method objects and their one step rule, the one RK4 step and
DOP853 helper, the fused stage maps and the exponential maps, and the period stepper that runs one
control period, and the locked periods of a link resting on its stop.
:mod:`~elastic_pin.simulation.hybrid` holds what makes the dynamics hybrid: joint stops (their
options and the one test of link positions against the limits; the exact stops' impacts, locks and
releases; the compliant stops), environment contact and walls, event location.
:mod:`~elastic_pin.simulation.friction` is dry friction's stick-slip law and stepper.
:mod:`~elastic_pin.simulation.record` is what a run leaves: the result, its construction, the rules
a record follows, saving and loading. :mod:`~elastic_pin.simulation.batch` advances many runs
together. Beside them, the pieces a single run and a batch share: the keyword check
(:mod:`~elastic_pin.simulation.run_options`), the divergence test
(:mod:`~elastic_pin.simulation.divergence`), the end messages
(:mod:`~elastic_pin.simulation.messages`), the protocols
(:mod:`~elastic_pin.simulation.protocols`), sensors and saturation; and
:mod:`~elastic_pin.simulation.simulator`, the single run's sample loop.
"""

from . import protocols as _protocols
from .batch.batch_result import BatchResult
from .batch.runs import default_threads, simulate_batch
from .hybrid.stops import JointStops
from .protocols import BatchedLaw, Controller, SensorModel, is_batched
from .record.continuation import continue_simulation
from .record.limit_contacts import JointLimitContact
from .record.result import SimulationResult
from .record.storage import load_result
from .sensors import IdealSensors
from .simulator import simulate
from .stepping.exponential import Exponential
from .stepping.integrators import RK4, Adaptive, Integrator, Plant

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
