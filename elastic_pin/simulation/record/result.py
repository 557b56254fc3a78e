"""The record of a simulation: samples at the control instants, with names and an outcome.

Modelled on python-control's ``TimeResponseData``: the sample times, states, inputs and contact
forces as arrays, the names of the state and input entries (from the robot's
:class:`~elastic_pin.models.base.StateLayout`), whether the run reached its end, and derived
signals (q, θ, the tool pose of Zollo eq. 5, the energy) computed from the states on demand.
A record can be saved and loaded (:mod:`~elastic_pin.simulation.record.storage`, npz arrays and
JSON metadata) and joined with its continuation (:mod:`~elastic_pin.simulation.record.records`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from ..._validation import FloatArray
from ...models.base import ActuatedRobot
from ..hybrid.stops import JointStops
from ..stepping.integrators import Integrator
from .limit_contacts import JointLimitContact, joint_limit_contacts
from .step_records import sample_penetration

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
        method: The integrator's name, ``"rk4"``, ``"exponential"`` or ``"adaptive"``.
        step: The free-motion integration step in [s] (``nan`` for the adaptive method); in
            control periods with an engaged joint stop or contact the step is finer (see
            ``min_step``).
        success: Whether the run reached ``t_final``.
        message: How the run ended.
        dt_control: Sampling period of the controller in [s] (``nan`` when not known).
        integrator: The integrator option object the run used, with the step it chose
            pinned (an :class:`~elastic_pin.simulation.stepping.integrators.RK4` or
            :class:`~elastic_pin.simulation.stepping.exponential.Exponential` with ``step`` set),
            so that ``method=result.integrator`` continues the run with the same step.
        at_joint_limit: +1 where a joint was beyond its upper limit, −1 beyond its lower
            limit (with exact stops: at it, resting or hitting it), at the sample or at an
            integration node of the control period ending there, else 0, shape ``(N, n)``
            (int8); default from the sampled q.
        joint_limit_penetration: The signed largest penetration beyond a limit in the same
            sense in [rad] (or [m]), shape ``(N, n)``; default from the sampled q.
        peak_contact_force: Largest magnitude of the contact force over the control period
            ending at each sample, its integration nodes included, in [N], shape ``(N,)``
            (a contact shorter than a period is not lost); default from the samples.
        min_step: The smallest integration step used in [s] (``nan`` for the adaptive
            method, ``step`` when no period was refined).
        joint_limits: What the joint limits did in the run (``"error"``, ``"ignore"``, or the
            :class:`~elastic_pin.simulation.hybrid.stops.JointStops` with the stop stiffness it
            used pinned); ``simulate(..., joint_limits=result.joint_limits)`` continues with the
            same stops.

    Every array field holds one entry per sample along its first axis, unless its dataclass
    field is declared with ``metadata={"per_sample": False}``; cutting a record after a failure
    (:func:`~elastic_pin.simulation.record.records.truncated`), joining a continuation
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
    at_joint_limit: np.ndarray | None = None
    joint_limit_penetration: FloatArray | None = None
    peak_contact_force: FloatArray | None = None
    min_step: float = math.nan
    joint_limits: str | JointStops | None = None

    def __post_init__(self) -> None:
        # Records built from the samples alone when the simulator gives none (plain arrays, so
        # that a saved result keeps them).
        if self.joint_limit_penetration is None:
            pen = sample_penetration(self.robot, self.x[:, : self.robot.n])
            object.__setattr__(self, "joint_limit_penetration", pen)
        if self.at_joint_limit is None:
            at = np.sign(np.asarray(self.joint_limit_penetration)).astype(np.int8)
            object.__setattr__(self, "at_joint_limit", at)
        if self.peak_contact_force is None:
            peak = np.linalg.norm(self.contact_force, axis=1)
            peak[1:] = np.maximum(peak[1:], peak[:-1])
            object.__setattr__(self, "peak_contact_force", peak)
        if math.isnan(self.min_step) and not math.isnan(self.step):
            object.__setattr__(self, "min_step", self.step)

    def __repr__(self) -> str:
        """A summary, not the arrays: samples, time span, outcome, robot, method."""
        n = len(self.time)
        span = f"t = {float(self.time[0]):g} to {float(self.time[-1]):g} s" if n else "no time"
        message = self.message if len(self.message) <= 120 else self.message[:117] + "..."
        return (
            f"SimulationResult({n} samples, {span}, dt_control = {self.dt_control:g} s, "
            f"success={self.success}, message={message!r}, robot={self.robot.name!r} "
            f"({type(self.robot).__name__}, nx = {self.robot.nx}, nu = {self.robot.nu}), "
            f"method={self.method!r})"
        )

    def save(self, path: str | Path) -> Path:
        """Write the record to one ``.npz`` file: every array, and JSON metadata (the robot
        and its parameters, the integrator, versions) as its member ``metadata.json``; no
        pickle. :func:`~elastic_pin.simulation.record.storage.load_result` reads it back.

        Args:
            path: The file; ``.npz`` is appended when it has another suffix. Its folder must
                exist; a directory is refused (name the file in it).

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
    def joint_limit_contacts(self) -> list[JointLimitContact]:
        """The stretches of samples in which a joint was at one of its limits, in time order
        (from :attr:`at_joint_limit` and :attr:`joint_limit_penetration`)."""
        assert self.at_joint_limit is not None and self.joint_limit_penetration is not None
        return joint_limit_contacts(
            self.robot.arm.joint_names,
            self.time,
            self.at_joint_limit,
            self.joint_limit_penetration,
        )

    @cached_property
    def tool_pose(self) -> FloatArray:
        """Tool pose ``[p, rpy]`` at each sample, shape ``(N, 6)``."""
        arm = self.robot.arm
        return np.array([arm.tool_pose(q) for q in self.q]).reshape(len(self.time), 6)

    @cached_property
    def energy(self) -> FloatArray:
        """Total energy at each sample in [J], shape ``(N,)``."""
        return np.array([self.robot.energy(x) for x in self.x], dtype=float)
