"""The one concept every run's stepper implements: advance a control period, leave the records.

A :class:`Stepper` advances the state of one run over one control period under the input term
held over it (``advance(x, w, t)``), names its free-motion step (``step``, ``nan`` for the
adaptive method) and gives the run's per-sample records from its samples and what it saw
between them (``record(xs, forces, done, base)``,
:class:`~elastic_pin.simulation.record.step_records.StepRecord`). Three kinds implement it: the
period stepper (:class:`~elastic_pin.simulation.stepping.periods.PeriodStepper`: the method's
free or locked pass, the refined pass where a stop or contact acts), the stick-slip stepper of a
robot with dry friction (:class:`~elastic_pin.simulation.simulator.FrictionStepper`) and a
member of a batch (:class:`~elastic_pin.simulation.batch.batch_members.MemberStepper`, which
holds one of the other two); ``simulate`` and a batch's own loop ask nothing else of them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

from ..._validation import FloatArray

if TYPE_CHECKING:
    from ..record.step_records import StepRecord

__all__ = ["Stepper"]


@runtime_checkable
class Stepper(Protocol):
    """What advances one run (module docstring).

    Attributes:
        step: The free-motion step [s] (``nan`` for the adaptive method).
    """

    step: float

    def advance(self, x: FloatArray, w: FloatArray, t: float) -> FloatArray:
        """The state one control period after ``x`` at time ``t`` [s] under the input term
        ``w`` (a fresh array)."""
        ...

    def record(
        self, xs: FloatArray, forces: FloatArray, done: int | None = None, base: Any = None
    ) -> StepRecord:
        """The per-sample records of the first ``done`` samples ``xs`` (all by default) and the
        contact forces ``forces``; ``base``, when given, is their ``sample_record`` computed
        already."""
        ...
