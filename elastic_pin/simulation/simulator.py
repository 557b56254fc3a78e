"""Digital-control simulation of an actuated robot: ``simulate``.

The controller is sampled every ``dt_control`` and its torque held constant in between
(zero-order hold), as on a real digital controller; between samples the continuous plant
ẋ = f(x, u, h) is advanced by an integrator (:mod:`~elastic_pin.simulation.stepping.integrators`).
The controller sees only a :class:`~elastic_pin.models.base.Measurement` (by default the motor
positions and velocities). An environment adds the tool force h (Zollo eq. 40) and is recorded
like a load cell. Controllers and sensor pipelines are reset at the start of every run, unless
the run continues another (``t0``, ``reset=False``). A run that fails after it started keeps
what it computed: the error carries the record up to the last completed sample as ``.result``
(:mod:`~elastic_pin.simulation.record.records`). What the run shares with a batch of runs
(:mod:`~elastic_pin.simulation.batch.runs`) lives once, beside both: the check of the keywords
(:mod:`~elastic_pin.simulation.run_options`), the divergence test
(:mod:`~elastic_pin.simulation.divergence`), the end messages
(:mod:`~elastic_pin.simulation.messages`), the result builder
(:mod:`~elastic_pin.simulation.record.run_result`) and the controller's checked command
(:func:`controller_command`).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterable
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, float_array
from ..environment import Environment
from ..errors import InvalidArgument
from ..models.base import ActuatedRobot, Measurement
from .friction.friction_stepper import friction_stepper
from .friction.stick_slip import has_friction
from .hybrid.contact import contact_force, external_torque_function
from .hybrid.contact_step import contact_frequency
from .hybrid.exact_stops import exact_stops
from .hybrid.stops import (
    JointStops,
    StopTorques,
    compliant_stops,
    joint_limit_options,
    joint_range,
    pinned_joint_limits,
)
from .messages import (
    bad_command,
    controller_error,
    finished_message,
    non_finite_torques,
    range_error,
    wrong_shape,
)
from .protocols import Controller, SensorModel, reset_if_stateful
from .record.records import attach_partial
from .record.result import SimulationResult
from .record.run_result import run_result
from .record.step_records import StepRecord, sample_record
from .run_options import MAX_RECORD_BYTES, progress_reporter, refuse_keywords, run_options
from .saturation import saturation_from
from .sensors import sensor_model
from .stepping.exponential import Exponential
from .stepping.integrators import RK4, Adaptive, Integrator, Plant
from .stepping.periods import period_stepper
from .stepping.stepper import Stepper

__all__ = [
    "MAX_RECORD_BYTES",
    "ControlLaw",
    "FrictionStepper",
    "controller_command",
    "pinned_step",
    "progress_reporter",
    "simulate",
    "stick_slip_advance",
]

ControlLaw = Controller | Callable[[float, Measurement], ArrayLike]


def simulate(
    robot: ActuatedRobot,
    controller: ControlLaw | None,
    x0: ArrayLike,
    t_final: float,
    dt_control: float = 1e-3,
    environment: Environment | Iterable[Environment] | None = None,
    *,
    method: str | Integrator = "auto",
    sensors: Iterable[str] | SensorModel = ("theta", "dtheta"),
    torque_limit: ArrayLike | str | None = None,
    divergence_limit: float = 1e6,
    on_range_violation: str = "error",
    progress: bool | Callable[[float, float], None] = False,
    reset: bool = True,
    t0: float = 0.0,
    friction: bool = True,
    joint_limits: str | JointStops = "stop",
    **unknown: object,
) -> SimulationResult:
    """Simulate ``robot`` under a sampled controller.

    Nothing computed is lost: every error raised once the run has started carries
    ``.result``, the :class:`SimulationResult` up to the last completed sample (``success``
    false, ``message`` saying what happened and when), and so does any other exception raised
    in the loop (e.g. by a user-defined spring law), with a note saying so. Save a record with
    ``result.save(path)``, read it back with
    :func:`~elastic_pin.simulation.record.storage.load_result`, and continue it with
    :func:`~elastic_pin.simulation.record.continuation.continue_simulation` (see ``t0``).

    Args:
        robot: The plant.
        controller: ``controller(t, measurement) -> u`` with u of shape ``(nu,)`` in [N·m]
            (a :class:`~elastic_pin.simulation.protocols.Controller`, or a plain function), or
            ``None`` for zero torque.
        x0: Initial state, shape ``(nx,)``, at time ``t0``.
        t_final: End time in [s] (the duration when ``t0`` is 0); ``t_final − t0`` must be a
            whole number of periods ``dt_control``.
        dt_control: Sampling period of the controller in [s].
        environment: An :class:`~elastic_pin.environment.Environment` (or several) pushing on
            the tool.
        method: ``"auto"`` (the default: the exponential method at step ratio 1.6 for
            elastic-joint robots stepped without dry friction, else RK4;
            :data:`~elastic_pin.simulation.stepping.integrators.AUTO`), ``"rk4"`` (fixed
            step), ``"exponential"`` (fixed-step exponential Runge-Kutta, elastic-joint robots
            without dry friction), ``"adaptive"`` (DOP853),
            or an option object :class:`~elastic_pin.simulation.stepping.integrators.RK4` /
            :class:`~elastic_pin.simulation.stepping.exponential.Exponential` /
            :class:`~elastic_pin.simulation.stepping.integrators.Adaptive`, which carries the
            method's settings (``ep.RK4(step_ratio=1.1, max_step=2e-4)``,
            ``ep.Adaptive(rtol=1e-8, atol=1e-10)``); a name stands for its defaults.
        sensors: Which signals the controller receives (``"theta"``, ``"dtheta"``, ``"q"``,
            ``"dq"``), or a sensor model ``sensors(t, x) -> Measurement`` (e.g. a filter).
        torque_limit: Motor saturation (:mod:`~elastic_pin.simulation.saturation`): ``None``
            for none, a torque in [N·m] (scalar or ``(nu,)``), ``"robot"`` for the robot's
            ``motor_torque_limit`` and ``motor_speed_limit`` (at its speed limit a motor gets
            no torque that would speed it up), or ``"urdf"`` for the URDF effort limits (one
            motor per joint).
        divergence_limit: A state entry beyond this magnitude counts as divergence.
        on_range_violation: ``"error"`` or ``"warn"`` when a transmission leaves its working
            range.
        progress: Print progress to stderr (``True``) or call ``progress(t, t_final)``.
        reset: Call ``reset()`` of the controller and the sensor model before the first
            sample (``False`` continues their state from an earlier run).
        t0: Start time in [s], finite and non-negative: the controller, its references and
            filters are sampled at t0 + k·dt_control (bit for bit the instants of one long
            run when ``t0`` is a sample time of it). To continue a run exactly, use
            :func:`~elastic_pin.simulation.record.continuation.continue_simulation`, or pass
            ``x0=result.x[-1], t0=result.time[-1], reset=False, method=result.integrator``
            (the integrator with the step the first run chose; the step is otherwise chosen
            anew from the plant at ``x0``). The controller is then sampled again at ``t0``,
            which ``continue_simulation`` avoids by holding the earlier run's last command.
        friction: Apply the robot's dry friction (``robot.joint_friction``,
            ``robot.motor_friction``) with stick-slip
            (:mod:`~elastic_pin.simulation.friction.stick_slip`); ``False`` simulates without it.
            Without friction, or with all of it zero, the plain integrators run unchanged.
        joint_limits: What the arm's position limits do: ``"stop"`` (hard stops, stiff,
            damped and unilateral, with the parameters of
            :class:`~elastic_pin.simulation.hybrid.stops.JointStops`; pass one to change them),
            ``"error"`` (raise at the first sample beyond a limit) or ``"ignore"``. Joints
            without finite limits have no stops. The step is refined in the control periods
            in which a stop or a contact acts (:mod:`~elastic_pin.simulation.stepping.periods`).
        **unknown: Refused (:class:`~elastic_pin.errors.UnknownOption`): the integrator
            settings ``step_ratio``, ``max_step``, ``rtol`` and ``atol`` are fields of the
            ``method`` object, e.g. ``method=ep.RK4(step_ratio=1.1)``, and the message says
            which.

    The keywords are those of :func:`~elastic_pin.simulation.batch.runs.simulate_batch`, checked
    by the same function (:func:`~elastic_pin.simulation.run_options.run_options`).

    Raises:
        InvalidArgument: An argument is not a real number or array of them, has the wrong
            shape or sign, or the robot's frequency (its stiffness over its inertias) needs
            more integrator steps per control period than ``max_substeps`` allows.
        SimulationDiverged: The state became non-finite or ran away (time and state given).
        ControllerError: The controller or the sensor model raised (chained as
            ``__cause__``), or the controller returned a wrong shape or non-finite torques.
        WorkingRangeError: A transmission left its working range (``on_range_violation``).
        JointLimitError: A joint passed a limit with ``joint_limits="error"``.
        StepLimitError: A stiff contact or stop needs more steps per period than
            ``RK4(max_substeps=...)`` allows.
        SimulationInterrupted: Ctrl-C (a ``KeyboardInterrupt``, not an ``Exception``).
    """
    refuse_keywords(simulate, unknown, method)
    if not isinstance(robot, ActuatedRobot):
        raise InvalidArgument(f"`robot` must be an elastic-pin robot, got {type(robot).__name__}")
    x = robot.check_state(x0, "x0")
    opts = run_options(
        t_final=t_final,
        dt_control=dt_control,
        environment=environment,
        method=method,
        divergence_limit=divergence_limit,
        on_range_violation=on_range_violation,
        progress=progress,
        reset=reset,
        t0=t0,
        friction=friction,
        joint_limits=joint_limits,
        robot=robot,
    )
    t_final, dt, t0, n_samples, times = opts.t_final, opts.dt, opts.t0, opts.n_samples, opts.times
    integrator, envs, report, divergence = opts.integrator, opts.envs, opts.report, opts.divergence
    bounded = divergence.bounded
    sense = sensor_model(robot, sensors)
    saturate = saturation_from(robot, torque_limit)
    external = external_torque_function(robot, envs)
    plant = Plant(robot, x, dt, external)
    if isinstance(integrator, Exponential):
        integrator.linear_part(robot)  # InvalidArgument for robots with nonlinear springs
    stepper: Stepper = (
        FrictionStepper(integrator, plant, envs, joint_limits, t0)
        if friction and has_friction(robot)
        else period_stepper(integrator, plant, envs, joint_limits)
    )
    advance, step = stepper.advance, stepper.step
    if reset:
        reset_if_stateful(controller)
        reset_if_stateful(sense)

    clock = times.tolist()
    xs = np.empty((n_samples + 1, robot.nx))
    us = np.empty((n_samples + 1, robot.nu))
    forces = np.zeros((n_samples + 1, 3))
    ran_with = pinned_step(integrator, step)
    stops_used = pinned_joint_limits(robot, x, joint_limits)

    def _record(success: bool, message: str) -> SimulationResult:
        return run_result(
            robot,
            times,
            xs,
            us,
            forces,
            integrator=ran_with,
            step=step,
            dt=dt,
            joint_limits=stops_used,
            steps=stepper.record(xs, forces, done),
            success=success,
            message=message,
        )

    u_zero = np.zeros(robot.nu)
    w_zero = robot.input_term(u_zero)
    warned = False

    k = done = 0  # done: samples recorded, kept in the error's `.result` if the run fails
    try:
        for k in range(n_samples + 1):
            t = clock[k]
            violation = robot.working_range_violation(x)
            if violation is not None:
                error = range_error(t, violation)
                if on_range_violation == "error":
                    raise error
                if not warned:
                    warnings.warn(str(error), RuntimeWarning, stacklevel=2)
                    warned = True
            # With no controller nothing reads the measurement: skip building it.
            u = (
                u_zero
                if controller is None
                else controller_command(controller, sense, t, x, robot.nu)
            )
            if saturate is not None:
                u = saturate(u, x)
            xs[k] = x
            us[k] = u
            if envs:
                forces[k] = contact_force(robot, envs, x)
            done = k + 1
            if k == n_samples:
                break
            w = w_zero if u is u_zero else robot.input_term(u)
            x = advance(x, w, t)
            if not bounded(x):
                raise divergence.error(clock[k + 1], x)
            if report is not None:
                report(clock[k + 1], t_final)
    except (Exception, KeyboardInterrupt) as exc:
        stopped = attach_partial(exc, _record(False, ""), done, clock[k])
        if stopped is exc:
            raise
        raise stopped from exc

    return _record(True, finished_message(t_final, n_samples))


def pinned_step(integrator: Integrator, step: float) -> Integrator:
    """The option object with the step a run chose pinned (fixed-step methods), so that
    ``method=result.integrator`` continues the run with the same step."""
    if isinstance(integrator, RK4 | Exponential):
        return replace(integrator, step=step)
    return integrator


class FrictionStepper:
    """The stick-slip stepper of one run of a robot with dry friction, as a
    :class:`~elastic_pin.simulation.stepping.stepper.Stepper` (:func:`stick_slip_advance`; its
    records are the samples').

    Args:
        integrator: The option object (RK4 or the adaptive method).
        plant: The plant, start state, period and contact torques.
        envs: The environments.
        joint_limits: ``"stop"``, ``"error"``, ``"ignore"`` or a :class:`JointStops`.
        t0: The run's start time [s].

    Attributes:
        step: Its step [s] (``nan`` for the adaptive method).
    """

    def __init__(
        self,
        integrator: RK4 | Adaptive | Exponential,
        plant: Plant,
        envs: list[Environment],
        joint_limits: str | JointStops,
        t0: float,
    ) -> None:
        self.robot = plant.robot
        self._advance, self.step = stick_slip_advance(integrator, plant, envs, joint_limits, t0)

    def advance(self, x: FloatArray, w: FloatArray, t: float) -> FloatArray:
        """The state one control period after ``x`` at ``t`` [s] under the input term ``w``."""
        return self._advance(x, w, t)

    def record(
        self, xs: FloatArray, forces: FloatArray, done: int | None = None, base: Any = None
    ) -> StepRecord:
        """The records of the samples (:func:`sample_record`, or ``base`` when computed)."""
        return sample_record(self.robot, xs, forces, done) if base is None else base


def stick_slip_advance(
    integrator: Integrator,
    plant: Plant,
    envs: list[Environment],
    joint_limits: str | JointStops,
    t0: float,
) -> tuple[Callable[[FloatArray, FloatArray, float], FloatArray], float]:
    """The stick-slip stepper of a run of a robot with dry friction and its step [s].

    Exact stops (the default) are unilateral constraints of the stepper, with impacts located
    inside its steps (:mod:`~elastic_pin.simulation.friction.stick_slip_stops`); compliant
    stops act on it as external joint torques. While a compliant stop or a wall acts, its steps
    are refined from their frequency; ``joint_limits="error"`` is checked at its samples.
    """
    robot, x, dt, external = plant
    mode, options = joint_limit_options(joint_limits)
    exact = (
        exact_stops(robot, options)
        if mode == "stop" and options.exact and joint_range(robot.arm).any_limited
        else None
    )
    compliant = compliant_stops(robot, x, joint_limits)
    with_stops = external if compliant is None else compliant.plus(external)
    advance, step, _ = friction_stepper(
        integrator,
        plant._replace(external=with_stops),
        _stiff_rate(robot, compliant, envs, external),
        exact,
    )
    return _limit_checked(robot, x, t0, dt, joint_limits, advance), step


def _limit_checked(
    robot: ActuatedRobot,
    x0: FloatArray,
    t0: float,
    dt: float,
    joint_limits: object,
    advance: Callable[[FloatArray, FloatArray, float], FloatArray],
) -> Callable[[FloatArray, FloatArray, float], FloatArray]:
    """``advance`` that raises :class:`~elastic_pin.errors.JointLimitError` at the first sample
    beyond a limit when ``joint_limits="error"`` (the friction stepper's samples; the period
    stepper checks its own nodes); ``advance`` itself for the other modes."""
    mode, _ = joint_limit_options(joint_limits)
    if mode != "error":
        return advance
    checker = joint_range(robot.arm)
    n = robot.n
    checker.check(x0[:n], t0)

    def checked(x: FloatArray, w: FloatArray, t: float) -> FloatArray:
        x_next = advance(x, w, t)
        checker.check(x_next[:n], t + dt)
        return x_next

    return checked


def _stiff_rate(
    robot: ActuatedRobot,
    compliant: StopTorques | None,
    envs: list[Environment],
    external: Callable[[FloatArray], FloatArray | None] | None,
) -> Callable[[FloatArray], float] | None:
    """The frequency [rad/s] of the engaged compliant stops and walls in contact at a state (0
    when nothing acts), or ``None`` when there are neither compliant stops nor environments."""
    stops = None if compliant is None else compliant.rate
    if stops is None and external is None:
        return None
    n = robot.n

    def rate(x: FloatArray) -> float:
        omega = 0.0 if stops is None else stops(x)
        if external is not None and external(x) is not None:
            omega = math.hypot(omega, contact_frequency(robot, envs, x[:n]))
        return omega

    return rate


def controller_command(
    controller: ControlLaw, sense: SensorModel, t: float, x: FloatArray, nu: int
) -> FloatArray:
    """The controller's torques at ``t`` [s] for the state ``x``, checked: shape ``(nu,)``,
    real and finite (the command of one run, or of one member of a batch).

    Raises:
        ControllerError: The sensor model or the controller raised (chained as the cause), or
            the controller returned a wrong shape, non-numeric, complex or non-finite torques.
    """
    try:
        m = sense(t, x)
    except Exception as exc:
        raise controller_error("the sensor model", exc, t) from exc
    try:
        raw = controller(t, m)
    except Exception as exc:
        raise controller_error("the controller", exc, t) from exc
    try:  # the rule of every numeric argument: real numbers only, no strings or bools
        u = float_array("u", raw)
    except InvalidArgument as exc:
        raise bad_command("controller", raw, t) from exc
    if u.shape != (nu,):
        raise wrong_shape("controller", u.shape, (nu,), t)
    if not np.all(np.isfinite(u)):
        raise non_finite_torques(u, t)
    return u
