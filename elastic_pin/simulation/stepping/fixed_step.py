"""The step rule that the fixed-step methods share.

:class:`~elastic_pin.simulation.stepping.integrators.RK4` and
:class:`~elastic_pin.simulation.stepping.exponential.Exponential` split each control period dt into
equal steps: the step bound is ``step_ratio``/ω for a frequency ω of the plant at the initial
state that each method names (all eigenvalues for RK4, the link side for the exponential
method), or a pinned ``step``, capped by ``max_step``; the count is ceil(dt/h_max), at most
``max_substeps``: a plant whose frequency (from its stiffness and inertias) or a step that would
need more is refused before the run, with the count it would need.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

from ..._validation import FloatArray, count, positive_scalar
from ...errors import InvalidArgument
from ...models.base import ActuatedRobot

__all__ = ["FixedStep"]


@dataclass(frozen=True)
class FixedStep(ABC):
    """Fields and step count of a fixed-step method.

    Attributes:
        step_ratio: Step bound h ≤ step_ratio/ω, ω = :meth:`frequency` at the initial state.
        max_step: Optional further upper bound on the step in [s].
        step: A fixed step bound in [s] that replaces the one from ``step_ratio``; the step
            used is dt/ceil(dt/step).
        max_substeps: Most steps per control period: for the plant itself (:meth:`substeps`)
            and for a stiff contact or an engaged joint stop
            (:mod:`~elastic_pin.simulation.hybrid.contact_step`).
    """

    step_ratio: float
    max_step: float | None = None
    step: float | None = None
    max_substeps: int = 1000

    def __post_init__(self) -> None:
        positive_scalar("step_ratio", self.step_ratio)
        if self.max_step is not None:
            positive_scalar("max_step", self.max_step)
        if self.step is not None:
            positive_scalar("step", self.step)
        count("max_substeps", self.max_substeps, minimum=1)

    @abstractmethod
    def frequency(self, robot: ActuatedRobot, x0: FloatArray) -> float:
        """The plant frequency [rad/s] at ``x0`` that ``step_ratio`` divides."""

    def substeps(self, robot: ActuatedRobot, x0: FloatArray, dt: float) -> int:
        """Number of equal steps per control period ``dt`` [s] for the plant at ``x0``."""
        return self.substeps_for(None if self.step is not None else self.frequency(robot, x0), dt)

    def substeps_for(self, omega: float | None, dt: float) -> int:
        """:meth:`substeps` for a plant of frequency ``omega`` [rad/s] (:meth:`frequency`;
        ``None`` when the step is pinned).

        Raises:
            InvalidArgument: ``omega`` is not finite, or the count exceeds ``max_substeps``;
                the message gives the frequency, the step and the count it needs.
        """
        if self.step is not None:
            h_max = self.step
            cause = f"`step` {self.step:.3g} s needs"
            remedy = "a longer `step`, a shorter `dt_control`"
        else:
            assert omega is not None
            if not math.isfinite(omega):
                raise InvalidArgument(
                    f"the robot's stiffness and inertias give a plant frequency of {omega} "
                    "rad/s (its linearized dynamics overflow): check `stiffness` and "
                    "`motor_inertia`"
                )
            h_max = self.step_ratio / omega if omega > 0 else dt
            cause = (
                f"the robot's stiffness and inertias give a plant frequency ω = {omega:.4g} "
                f"rad/s, whose steps h <= step_ratio/ω = {h_max:.3g} s need"
            )
            remedy = (
                "check `stiffness` and `motor_inertia` (ω² ≈ stiffness/inertia), shorten "
                "`dt_control`"
            )
        if self.max_step is not None:
            h_max = min(h_max, self.max_step)
        m = max(1, math.ceil(dt / h_max - 1e-9))
        if m > self.max_substeps:
            raise InvalidArgument(
                f"{cause} {m:.4g} steps per control period `dt_control` {dt:g} s, more than "
                f"`max_substeps` {self.max_substeps}: {remedy}, or allow more steps with "
                "`max_substeps` (slower)"
            )
        return m
