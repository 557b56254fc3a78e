"""The record of a simulation: samples at the control instants, with names and an outcome.

Modelled on python-control's ``TimeResponseData``: the sample times, states, inputs and contact
forces as arrays, the names of the state and input entries (from the robot's
:class:`~elastic_pin.models.base.StateLayout`), whether the run reached its end, and derived
signals (q, θ, the tool pose of Zollo eq. 5, the energy) computed from the states on demand.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .._validation import FloatArray
from ..models.base import ActuatedRobot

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
        return np.array([arm.tool_pose(q) for q in self.q])

    @cached_property
    def energy(self) -> FloatArray:
        """Total energy at each sample in [J], shape ``(N,)``."""
        return np.array([self.robot.energy(x) for x in self.x])
