"""The record of one run, built by the same code for a single run and for a batch member.

:func:`run_result` turns what a run's loop filled (sample times, states, inputs, contact
forces, the steppers' per-sample records) into its
:class:`~elastic_pin.simulation.record.result.SimulationResult`; :func:`ended_result` makes it the
record of how the run ended: whole when it reached its end, else cut after its last completed
sample (:func:`~elastic_pin.simulation.record.records.truncated`). ``simulate`` builds its result
(and the ``.result`` of its errors) with them, and ``simulate_batch`` each member of its
:class:`~elastic_pin.simulation.batch.batch_result.BatchResult`, so that a member equals the run
``simulate`` makes of its input, message included.
"""

from __future__ import annotations

import dataclasses

from ..._validation import FloatArray
from ...models.base import ActuatedRobot
from ..hybrid.stops import JointStops, joint_limit_options, joint_range
from ..stepping.integrators import Integrator
from .records import truncated
from .result import SimulationResult
from .step_records import StepRecord

__all__ = ["ended_result", "run_result"]


def run_result(
    robot: ActuatedRobot,
    times: FloatArray,
    xs: FloatArray,
    us: FloatArray,
    forces: FloatArray,
    *,
    integrator: Integrator,
    step: float,
    dt: float,
    joint_limits: str | JointStops,
    steps: StepRecord,
    success: bool = True,
    message: str = "",
) -> SimulationResult:
    """The record of one run, from its arrays (not copied).

    Args:
        robot: The plant.
        times: Sample times [s], shape ``(N,)``.
        xs: States, ``(N, nx)``.
        us: Inputs [N·m], ``(N, nu)``.
        forces: Contact forces [N], ``(N, 3)``.
        integrator: The option object the run used, its step pinned
            (:func:`~elastic_pin.simulation.simulator.pinned_step`).
        step: The free-motion step [s] (``nan`` for the adaptive method).
        dt: The control period [s].
        joint_limits: What the joint limits did (the stops with their stiffness pinned).
        steps: The steppers' per-sample records.
        success: Whether the run reached its end.
        message: How it ended.

    With exact stops a sample at a limit is at it: ``steps.at_joint_limit`` is set there (in
    place), whichever stepper ran (the stick-slip one leaves the samples alone).
    """
    mode, options = joint_limit_options(joint_limits)
    if mode == "stop" and options.exact:
        joint_range(robot.arm).mark_at_limit(xs[:, : robot.n], steps.at_joint_limit)
    return SimulationResult(
        robot=robot,
        time=times,
        x=xs,
        u=us,
        contact_force=forces,
        method=integrator.name,
        step=step,
        success=success,
        message=message,
        dt_control=dt,
        integrator=integrator,
        joint_limits=joint_limits,
        **steps._asdict(),
    )


def ended_result(
    record: SimulationResult, done: int, success: bool, message: str
) -> SimulationResult:
    """``record`` (allocated for the whole run) as the record of how the run ended: whole when
    it finished (``success``) or completed every sample, else cut after its ``done`` completed
    samples (copies)."""
    if success or done >= len(record.time):
        return dataclasses.replace(record, success=success, message=message)
    return truncated(record, done, message)
