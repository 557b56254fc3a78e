"""Simulation of actuated robots under digital control (DESIGN.md layer 6).

:func:`simulate` samples a controller with zero-order hold and advances the plant between
samples with an integrator chosen by an option object (:class:`RK4`, :class:`Adaptive`); it
returns a :class:`SimulationResult`. The arm's position limits act as hard stops
(:class:`JointStops`), and the step is refined where a stop or a contact acts. Controllers
and sensor pipelines follow the :class:`Controller` and :class:`SensorModel` protocols (a
call and a ``reset()``).
"""

from .integrators import RK4, Adaptive, Integrator, Plant
from .protocols import Controller, SensorModel
from .result import SimulationResult
from .sensors import IdealSensors
from .simulator import simulate
from .stops import JointLimitContact, JointStops

__all__ = [
    "RK4",
    "Adaptive",
    "Controller",
    "IdealSensors",
    "Integrator",
    "JointLimitContact",
    "JointStops",
    "Plant",
    "SensorModel",
    "SimulationResult",
    "simulate",
]
