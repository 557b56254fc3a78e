"""The record of a simulation: samples at the control instants, with names and an outcome.

Modelled on python-control's ``TimeResponseData``: the sample times, states, inputs and contact
forces as arrays, the names of the state and input entries (from the robot's
:class:`~elastic_pin.models.base.StateLayout`), whether the run reached its end, and derived
signals (q, θ, the tool pose of Zollo eq. 5, the energy) computed from the states on demand.
A record can be saved and loaded (:mod:`~elastic_pin.simulation.storage`, npz arrays and JSON
metadata) and joined with its continuation (:mod:`~elastic_pin.simulation.records`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from .._validation import FloatArray
from ..models.base import ActuatedRobot
from .integrators import Integrator

__all__ = ["SimulationResult"]


@dataclass(frozen=True)
class SimulationResult:
    """Samples of a simulation at the control instants t_k = k·dt_control.

    Attributes:
        robot: The simulated robot.
        time: Sample times in [s], shape ``(N,)``.
        x: States, shape ``(N, nx)``.
        u: Motor torques applied from each sample on in [N·m], shape ``(N, nu)``.
        contact_force: Force of the environment on the tool in [N], world frame, ``(N, 3)``.
        method: The integrator's name, ``"rk4"`` or ``"adaptive"``.
        step: Integration step in [s] (``nan`` for the adaptive method).
        success: Whether the run reached ``t_final``.
        message: How the run ended.
        dt_control: Sampling period of the controller in [s] (``nan`` when not known).
        integrator: The integrator option object the run used, with the step it chose
            pinned (an :class:`~elastic_pin.simulation.integrators.RK4` with ``step`` set),
            so that ``method=result.integrator`` continues the run with the same step.

    Every array field holds one entry per sample along its first axis, unless its dataclass
    field is declared with ``metadata={"per_sample": False}``; cutting a record after a failure
    (:func:`~elastic_pin.simulation.records.truncated`), joining a continuation
    (:meth:`concatenate`) and saving (:meth:`save`) treat every array field so, whatever fields
    a later version adds.
    """

    robot: ActuatedRobot
    time: FloatArray
    x: FloatArray
    u: FloatArray
    contact_force: FloatArray
    method: str
    step: float
    success: bool = True
    message: str = ""
    dt_control: float = math.nan
    integrator: Integrator | None = None

    def save(self, path: str | Path) -> Path:
        """Write the record to one ``.npz`` file: every array, and JSON metadata (the robot
        and its parameters, the integrator, versions) as its member ``metadata.json``; no
        pickle. :func:`~elastic_pin.simulation.storage.load_result` reads it back.

        Args:
            path: The file; ``.npz`` is appended when it has another suffix.

        Returns:
            The path written.
        """
        from .storage import save_result

        return save_result(self, path)

    @classmethod
    def concatenate(cls, results: Sequence[SimulationResult]) -> SimulationResult:
        """Join a run and its continuations into one record (the sample each continuation
        starts with, a repeat of the previous record's last one, is dropped).

        Each record must start where the previous one ended (same time, same state), with the
        same robot and sampling period; ``method``, ``step``, ``integrator``, ``success`` and
        ``message`` are the last record's.

        Raises:
            InvalidArgument: The records do not follow each other.
        """
        from .records import concatenate

        return concatenate(results)

    @property
    def state_labels(self) -> tuple[str, ...]:
        """Names of the state entries, e.g. ``"q[joint1]"`` (the robot's layout)."""
        return self.robot.layout.state_labels

    @property
    def input_labels(self) -> tuple[str, ...]:
        """Names of the input entries, e.g. ``"u[joint1]"``."""
        return self.robot.layout.input_labels

    @property
    def q(self) -> FloatArray:
        """Link positions, shape ``(N, n)``."""
        return self.x[:, self.robot.layout.q]

    @property
    def dq(self) -> FloatArray:
        """Link velocities, shape ``(N, n)``."""
        return self.x[:, self.robot.layout.dq]

    @property
    def theta(self) -> FloatArray:
        """Motor positions, shape ``(N, nu)``."""
        return self.x[:, self.robot.layout.motor_positions]

    @property
    def dtheta(self) -> FloatArray:
        """Motor velocities, shape ``(N, nu)``."""
        return self.x[:, self.robot.layout.motor_velocities]

    @cached_property
    def tool_pose(self) -> FloatArray:
        """Tool pose ``[p, rpy]`` at each sample, shape ``(N, 6)``."""
        arm = self.robot.arm
        return np.array([arm.tool_pose(q) for q in self.q]).reshape(len(self.time), 6)

    @cached_property
    def energy(self) -> FloatArray:
        """Total energy at each sample in [J], shape ``(N,)``."""
        return np.array([self.robot.energy(x) for x in self.x], dtype=float)
