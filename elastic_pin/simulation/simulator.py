"""Digital-control simulation of an actuated robot: ``simulate``.

The controller is sampled every ``dt_control`` and its torque held constant in between
(zero-order hold), as on a real digital controller; between samples the continuous plant
ẋ = f(x, u, h) is advanced by an integrator (:mod:`~elastic_pin.simulation.integrators`). The
controller sees only a :class:`~elastic_pin.models.base.Measurement` (by default the motor
positions and velocities). An environment adds the tool force h (Zollo eq. 40) and is recorded
like a load cell. Controllers and sensor pipelines are reset at the start of every run, unless
the run continues another (``t0``, ``reset=False``). A run that fails after it started keeps
what it computed: the error carries the record up to the last completed sample as ``.result``
(:mod:`~elastic_pin.simulation.records`).
"""

from __future__ import annotations

import math
import sys
import warnings
from collections.abc import Callable, Iterable
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike

from .._validation import (
    FloatArray,
    float_array,
    nonnegative_scalar,
    positive_scalar,
    short_repr,
)
from ..environment import Environment, as_environments
from ..errors import ControllerError, InvalidArgument, SimulationDiverged, WorkingRangeError
from ..models.base import ActuatedRobot, Measurement
from .contact import contact_force, external_torque_function
from .contact_step import contact_frequency
from .exponential import Exponential
from .friction_stepper import friction_stepper
from .integrators import RK4, Integrator, Plant, integrator_from
from .periods import period_stepper, sample_record
from .protocols import Controller, SensorModel, reset_if_stateful
from .records import attach_partial, sample_times
from .result import SimulationResult
from .saturation import saturation_from
from .sensors import sensor_model
from .stick_slip import has_friction
from .stops import (
    JointStops,
    StopTorques,
    joint_limit_options,
    pinned_joint_limits,
    stop_frequency_function,
    stop_torque_function,
)

__all__ = [
    "MAX_RECORD_BYTES",
    "pinned_step",
    "progress_reporter",
    "simulate",
    "stick_slip_advance",
]

#: Largest record a run may allocate in [bytes], for the times, states, inputs and contact forces.
MAX_RECORD_BYTES = 4 * 2**30

ControlLaw = Controller | Callable[[float, Measurement], ArrayLike]


def simulate(
    robot: ActuatedRobot,
    controller: ControlLaw | None,
    x0: ArrayLike,
    t_final: float,
    dt_control: float = 1e-3,
    environment: Environment | Iterable[Environment] | None = None,
    *,
    method: str | Integrator = "rk4",
    sensors: Iterable[str] | SensorModel = ("theta", "dtheta"),
    torque_limit: ArrayLike | str | None = None,
    divergence_limit: float = 1e6,
    on_range_violation: str = "error",
    progress: bool | Callable[[float, float], None] = False,
    reset: bool = True,
    t0: float = 0.0,
    friction: bool = True,
    step_ratio: float | None = None,
    max_step: float | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    joint_limits: str | JointStops = "stop",
) -> SimulationResult:
    """Simulate ``robot`` under a sampled controller.

    Nothing computed is lost: every error raised once the run has started carries
    ``.result``, the :class:`SimulationResult` up to the last completed sample (``success``
    false, ``message`` saying what happened and when), and so does any other exception raised
    in the loop (e.g. by a user-defined spring law), with a note saying so. Save a record with
    ``result.save(path)``, read it back with
    :func:`~elastic_pin.simulation.storage.load_result`, and continue it with
    :func:`~elastic_pin.simulation.continuation.continue_simulation` (see ``t0``).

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
        method: ``"rk4"`` (fixed step), ``"exponential"`` (fixed-step exponential
            Runge-Kutta, elastic-joint robots without dry friction), ``"adaptive"`` (DOP853),
            or an option object :class:`~elastic_pin.simulation.integrators.RK4` /
            :class:`~elastic_pin.simulation.exponential.Exponential` /
            :class:`~elastic_pin.simulation.integrators.Adaptive`.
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
            :func:`~elastic_pin.simulation.continuation.continue_simulation`, or pass
            ``x0=result.x[-1], t0=result.time[-1], reset=False, method=result.integrator``
            (the integrator with the step the first run chose; the step is otherwise chosen
            anew from the plant at ``x0``). The controller is then sampled again at ``t0``,
            which ``continue_simulation`` avoids by holding the earlier run's last command.
        friction: Apply the robot's dry friction (``robot.joint_friction``,
            ``robot.motor_friction``) with stick-slip
            (:mod:`~elastic_pin.simulation.stick_slip`); ``False`` simulates without it. Without
            friction, or with all of it zero, the plain integrators run unchanged.
        step_ratio: Shorthand for ``method=RK4(step_ratio=...)`` (or ``Exponential(...)``
            with ``method="exponential"``).
        max_step: Shorthand for ``method=RK4(max_step=...)`` [s] (or ``Exponential(...)``).
        rtol: Shorthand for ``method=Adaptive(rtol=...)``.
        atol: Shorthand for ``method=Adaptive(atol=...)``.
        joint_limits: What the arm's position limits do: ``"stop"`` (hard stops, stiff,
            damped and unilateral, with the parameters of
            :class:`~elastic_pin.simulation.stops.JointStops`; pass one to change them),
            ``"error"`` (raise at the first sample beyond a limit) or ``"ignore"``. Joints
            without finite limits have no stops. The step is refined in the control periods
            in which a stop or a contact acts (:mod:`~elastic_pin.simulation.periods`).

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
    if not isinstance(robot, ActuatedRobot):
        raise InvalidArgument(f"`robot` must be an elastic-pin robot, got {type(robot).__name__}")
    x = robot.check_state(x0, "x0")
    t_final = positive_scalar("t_final", t_final)
    dt = positive_scalar("dt_control", dt_control)
    t0 = nonnegative_scalar("t0", t0)
    if not t_final > t0:
        raise InvalidArgument(f"`t_final` {t_final:g} must be after `t0` {t0:g}")
    integrator = integrator_from(
        method, step_ratio=step_ratio, max_step=max_step, rtol=rtol, atol=atol
    )
    if on_range_violation not in ("error", "warn"):
        raise InvalidArgument(
            f"`on_range_violation` must be 'error' or 'warn', got {on_range_violation!r}"
        )
    limit_state = positive_scalar("divergence_limit", divergence_limit)
    # (Past 1e150 the square would overflow to inf, which an inf state's norm would pass.)
    limit_squared = limit_state * limit_state if limit_state < 1e150 else 0.0
    n_samples = round((t_final - t0) / dt)
    if n_samples < 1 or abs(t0 + n_samples * dt - t_final) > 1e-9 * max(1.0, t_final):
        what = "a positive multiple of" if t0 == 0.0 else f"`t0` {t0} plus a positive multiple of"
        raise InvalidArgument(f"`t_final` {t_final} must be {what} `dt_control` {dt}")
    # States, inputs, contact forces, and the joint-limit and peak-force records.
    record = (n_samples + 1) * (robot.nx + robot.nu + 4 + 2 * robot.n) * 8
    if record > MAX_RECORD_BYTES:
        raise InvalidArgument(
            f"`t_final` {t_final:g} s at `dt_control` {dt:g} s records {n_samples + 1} samples, "
            f"{record / 2**30:.1f} GiB (limit {MAX_RECORD_BYTES / 2**30:.0f} GiB): simulate "
            "shorter pieces, or sample the controller less often"
        )
    sense = sensor_model(robot, sensors)
    saturate = saturation_from(robot, torque_limit)
    envs = as_environments(environment)
    external = external_torque_function(robot, envs)
    report = progress_reporter(progress, t0)
    if not isinstance(friction, bool):
        raise InvalidArgument(f"`friction` must be True or False, got {friction!r}")
    plant = Plant(robot, x, dt, external)
    stepping = None
    if isinstance(integrator, Exponential):
        integrator.linear_part(robot)  # InvalidArgument for robots with nonlinear springs
    if friction and has_friction(robot):
        advance, step = stick_slip_advance(integrator, plant, envs, joint_limits, t0)
    else:
        stepping = period_stepper(integrator, plant, envs, joint_limits)
        advance, step = stepping.advance, stepping.step
    if reset:
        reset_if_stateful(controller)
        reset_if_stateful(sense)

    times: FloatArray = sample_times(t0, dt, n_samples)
    clock = times.tolist()
    xs = np.empty((n_samples + 1, robot.nx))
    us = np.empty((n_samples + 1, robot.nu))
    forces = np.zeros((n_samples + 1, 3))
    ran_with = pinned_step(integrator, step)
    stops_used = pinned_joint_limits(robot, x, joint_limits)

    def _record(success: bool, message: str) -> SimulationResult:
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
            integrator=ran_with,
            joint_limits=stops_used,
            **(
                sample_record(robot, xs, forces, done)
                if stepping is None
                else stepping.record(xs, forces, done)
            )._asdict(),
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
                message = f"at t = {t:.6g} s: {violation}"
                if on_range_violation == "error":
                    raise WorkingRangeError(message)
                if not warned:
                    warnings.warn(message, RuntimeWarning, stacklevel=2)
                    warned = True
            # With no controller nothing reads the measurement: skip building it.
            u = u_zero if controller is None else _command(controller, sense, t, x, robot.nu)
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
            # |x|_max <= |x|_2, so a state whose squared norm (one dot product) is within
            # limit² is within the limit; only the others take the exact test. NaN fails both
            # comparisons, inf exceeds any limit.
            if not float(x @ x) <= limit_squared and not float(np.abs(x).max()) <= limit_state:
                raise SimulationDiverged(
                    f"simulation diverged at t = {clock[k + 1]:.6g} s: state "
                    f"{np.array2string(x, precision=4)} (limit {limit_state:g}); check gains, "
                    "torque limits or the step",
                    time=clock[k + 1],
                    state=x,
                )
            if report is not None:
                report(clock[k + 1], t_final)
    except (Exception, KeyboardInterrupt) as exc:
        stopped = attach_partial(exc, _record(False, ""), done, clock[k])
        if stopped is exc:
            raise
        raise stopped from exc

    return _record(True, f"reached t_final = {t_final:g} s ({n_samples} samples)")


def pinned_step(integrator: Integrator, step: float) -> Integrator:
    """The option object with the step a run chose pinned (fixed-step methods), so that
    ``method=result.integrator`` continues the run with the same step."""
    if isinstance(integrator, RK4 | Exponential):
        return replace(integrator, step=step)
    return integrator


def stick_slip_advance(
    integrator: Integrator,
    plant: Plant,
    envs: list[Environment],
    joint_limits: str | JointStops,
    t0: float,
) -> tuple[Callable[[FloatArray, FloatArray, float], FloatArray], float]:
    """The stick-slip stepper of a run of a robot with dry friction and its step [s].

    The stops act on it as external joint torques; while a stop or a wall acts, its steps are
    refined from their frequency; ``joint_limits="error"`` is checked at its samples.
    """
    robot, x, dt, external = plant
    with_stops = stop_torque_function(robot, x, joint_limits, external)
    advance, step, _ = friction_stepper(
        integrator,
        plant._replace(external=with_stops),
        _stiff_rate(robot, x, joint_limits, envs, external),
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
    mode, options = joint_limit_options(joint_limits)
    if mode != "error":
        return advance
    checker = StopTorques(robot, x0, options)
    n = robot.n
    checker.check(x0[:n], t0)

    def checked(x: FloatArray, w: FloatArray, t: float) -> FloatArray:
        x_next = advance(x, w, t)
        checker.check(x_next[:n], t + dt)
        return x_next

    return checked


def _stiff_rate(
    robot: ActuatedRobot,
    x0: FloatArray,
    joint_limits: object,
    envs: list[Environment],
    external: Callable[[FloatArray], FloatArray | None] | None,
) -> Callable[[FloatArray], float] | None:
    """The frequency [rad/s] of the engaged stops and walls in contact at a state (0 when
    nothing acts), or ``None`` when there are neither stops nor environments."""
    stops = stop_frequency_function(robot, x0, joint_limits)
    if stops is None and external is None:
        return None
    n = robot.n

    def rate(x: FloatArray) -> float:
        omega = 0.0 if stops is None else stops(x)
        if external is not None and external(x) is not None:
            omega = math.hypot(omega, contact_frequency(robot, envs, x[:n]))
        return omega

    return rate


def _command(
    controller: ControlLaw, sense: SensorModel, t: float, x: FloatArray, nu: int
) -> FloatArray:
    # What the controller or its sensors raise is a controller error at this instant; the
    # original stays attached as the cause.
    try:
        m = sense(t, x)
    except Exception as exc:
        raise ControllerError(
            f"the sensor model raised {type(exc).__name__} at t = {t:.6g} s: {exc}"
        ) from exc
    try:
        raw = controller(t, m)
    except Exception as exc:
        raise ControllerError(
            f"the controller raised {type(exc).__name__} at t = {t:.6g} s: {exc}"
        ) from exc
    try:  # the rule of every numeric argument: real numbers only, no strings or bools
        u = float_array("u", raw)
    except InvalidArgument as exc:
        what = "complex torques" if np.iscomplexobj(raw) else "a non-numeric command"
        raise ControllerError(
            f"controller returned {what} {short_repr(raw)} at t = {t:.6g} s"
        ) from exc
    if u.shape != (nu,):
        raise ControllerError(
            f"controller returned shape {u.shape} at t = {t:.6g} s, expected ({nu},)"
        )
    if not np.all(np.isfinite(u)):
        raise ControllerError(f"controller returned non-finite torques {u} at t = {t:.6g} s")
    return u


def progress_reporter(
    progress: bool | Callable[[float, float], None], t0: float = 0.0
) -> Callable[[float, float], None] | None:
    """The progress callback of a run's ``progress=`` option (shared by single runs and batches).

    Args:
        progress: ``True`` for lines on stderr at every tenth of the run, ``False`` for none, or
            the user's own callback ``f(t, t_final)``, returned as it is.
        t0: Start time of the run [s] (a continued run reports tenths of its own span).

    Returns:
        The callback ``report(t, t_final)``, or ``None`` when nothing is to be reported.
    """
    if callable(progress):
        return progress
    if not progress:
        return None
    state = {"next": 0.1}
    # On a terminal one line is rewritten in place; redirected, every report is a line of its
    # own (carriage returns would run the reports together in a log file). A continued run
    # (t0 > 0) reports tenths of its own span.
    terminal = sys.stderr.isatty()

    def report(t: float, t_final: float) -> None:
        if t - t0 >= state["next"] * (t_final - t0) - 1e-12:
            line = f"  simulated {t:7.3f} / {t_final:.3f} s"
            if terminal:
                end = "\n" if t >= t_final - 1e-12 else ""
                print("\r" + line, end=end, file=sys.stderr, flush=True)
            else:
                print(line, file=sys.stderr, flush=True)
            while state["next"] * (t_final - t0) <= t - t0 + 1e-12:
                state["next"] += 0.1

    return report
