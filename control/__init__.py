"""Controllers for elastic-joint and antagonistic robots, imported as ``elastic_pin.control``.

Each controller is a callable ``controller(t, measurement) -> u`` that reads only what the
robot's sensors give (a :class:`elastic_pin.Measurement`) and returns motor torques:

- :class:`CartesianCompliance`: Zollo et al. 2005, eq. 6 (constant gravity compensation) and
  eq. 26 (on-line compensation at the gravity-biased motor position, eq. 7);
- :class:`JointPD`: the joint-space counterparts (Tomei 1991; De Luca, Siciliano, Zollo 2005);
- :class:`GravityCompensation`: the gravity term both share (eqs. 6, 7, 26, or the static
  link estimate);
- :func:`solve_ik`, :func:`track_path`: pseudo-inverse inverse kinematics (Zollo §5);
- :class:`QuinticLine`: straight-line pose path with a quintic time law (a :class:`Reference`);
- :class:`FeedbackLinearization`: Palli et al. 2007, eqs. 23 and 30-36, decoupled position and
  stiffness tracking of antagonistic arms, with :class:`FeedbackGains` (poles or CARE);
- references with exact derivatives (:class:`FilteredSteps`, :class:`PolynomialSegments`,
  :class:`Sinusoid`, :class:`Constant`, and their sums) and the sampled state-variable
  filters (:class:`StateVariableFilter`, :class:`FilteredSensors`) of Palli §VI;
- :class:`ControllerBatch`: B controllers called as one on a batched measurement (rows of
  ``(B, …)`` arrays), vectorized over the batch for the three laws above.

Each law is written once: it takes one measurement (arrays ``(n,)``) or a batch (``(B, n)``,
every row with its gains), and ``Law.stack(members)`` is the same law over B members' own
gains and targets, what :class:`ControllerBatch` calls. A law without state between samples
says so (``stateless``): the simulator then calls one law for a whole batch of runs.
"""

if __name__ != "elastic_pin.control":
    # This folder is the source of `elastic_pin.control`; as a top-level package it would be a
    # second copy of the controllers under python-control's import name.
    raise ImportError(
        f"{__file__} is the source folder of `elastic_pin.control`, not the package `control` "
        "(that name belongs to python-control): install elastic-pin (`pip install -e .` in a "
        "checkout) and use `from elastic_pin import control`"
    )

from typing import TYPE_CHECKING

from .batch import ControllerBatch
from .compliance import CartesianCompliance
from .feedback_gains import FeedbackGains, TrackingErrors
from .feedback_linearization import FeedbackLinearization
from .filters import FilteredSensors, StateVariableFilter
from .gravity import GravityCompensation
from .ik import IKResult, default_task, solve_ik, task_error, track_path
from .joint_pd import JointPD
from .references import (
    Constant,
    FilteredSteps,
    PolynomialSegments,
    Reference,
    ReferenceSum,
    Sinusoid,
)
from .trajectory import QuinticLine, quintic_time_law

if TYPE_CHECKING:
    from elastic_pin.analysis import RegulationLaw

    def _regulation_law(law: CartesianCompliance | JointPD) -> RegulationLaw:
        # The type checker verifies here that both laws satisfy the analysis protocol.
        return law


__all__ = [
    "CartesianCompliance",
    "Constant",
    "ControllerBatch",
    "FeedbackGains",
    "FeedbackLinearization",
    "FilteredSensors",
    "FilteredSteps",
    "GravityCompensation",
    "IKResult",
    "JointPD",
    "PolynomialSegments",
    "QuinticLine",
    "Reference",
    "ReferenceSum",
    "Sinusoid",
    "StateVariableFilter",
    "TrackingErrors",
    "default_task",
    "quintic_time_law",
    "solve_ik",
    "task_error",
    "track_path",
]
