"""Many runs advanced together: ``simulate_batch``.

B members, each a run that :func:`~elastic_pin.simulation.simulate` could make (its own initial
state, and its own robot constants where given: stiffness, rotor inertia, damping,
transmission constants, on one arm), are sampled at the same instants. At every sample the
controller is called once for the batch (a batched controller) or once per member; between
samples the free-motion RK4 pass of every member is computed together
(:mod:`~elastic_pin.simulation.batch.batch_free`: one ``pin.abaInParallel`` per right-hand side),
and then each member whose nodes reach a joint stop or an environment redoes the period on its
own, exactly as its single run does
(:meth:`~elastic_pin.simulation.stepping.periods.PeriodStepper.complete`).
Members with dry friction, and every member under the adaptive method, are advanced by their
own steppers, one after the other. A member that diverges or meets an error stops (its status
and message say how, its rows after the last completed sample are NaN) and the others go on;
its message and record are those of the error ``simulate`` raises for it (the keywords, the
divergence test, the messages and the result builder are the single run's). Threads:
``threads`` (default: the ``ELASTIC_PIN_THREADS`` environment variable, else the machine's
cores) is the number of threads of the parallel Pinocchio calls;
:func:`~elastic_pin.sweeps.sweep` sets ``ELASTIC_PIN_THREADS=1`` in its workers, so that
workers × threads does not exceed the cores.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike
from threadpoolctl import threadpool_limits

from ..._validation import count, float_array
from ...environment import Environment
from ...errors import InvalidArgument, SimulationInterrupted
from ...models.base import ActuatedRobot
from ..hybrid.contact import contact_force
from ..hybrid.stops import JointStops
from ..messages import finished_message
from ..protocols import SensorModel, reset_if_stateful
from ..run_options import refuse_keywords, run_options
from ..saturation import saturation_from
from ..simulator import ControlLaw
from ..stepping.exponential import Exponential
from ..stepping.integrators import RK4, Adaptive
from .batch_members import (
    BatchSensors,
    as_members,
    batch_robots,
    input_terms,
    member_steppers,
)
from .batch_result import BatchResult
from .batch_run import BatchRun

__all__ = ["default_threads", "simulate_batch"]


def default_threads() -> int:
    """Threads of a batch's parallel Pinocchio calls: ``ELASTIC_PIN_THREADS`` when set (a
    positive integer), else the machine's cores."""
    value = os.environ.get("ELASTIC_PIN_THREADS")
    if value is None:
        return os.cpu_count() or 1
    try:
        threads = int(value)
    except ValueError:
        threads = 0
    if threads < 1:
        raise InvalidArgument(f"ELASTIC_PIN_THREADS must be a positive integer, got {value!r}")
    return threads


def simulate_batch(
    robot: ActuatedRobot | Sequence[ActuatedRobot],
    controller: ControlLaw | Sequence[ControlLaw] | None,
    x0: ArrayLike,
    t_final: float,
    dt_control: float = 1e-3,
    environment: Environment | Iterable[Environment] | None = None,
    *,
    method: str | RK4 | Adaptive | Exponential = "auto",
    sensors: Iterable[str] | SensorModel | Sequence[SensorModel] = ("theta", "dtheta"),
    torque_limit: ArrayLike | str | None = None,
    divergence_limit: float = 1e6,
    on_range_violation: str = "error",
    progress: bool | Callable[[float, float], None] = False,
    reset: bool = True,
    t0: float = 0.0,
    friction: bool = True,
    joint_limits: str | JointStops = "stop",
    threads: int | None = None,
    **unknown: object,
) -> BatchResult:
    """Simulate B runs together; member i is the run ``simulate`` makes of its input.

    With a fixed-step method every member equals ``simulate`` on the same robot, controller
    and initial state to round-off (tested to 1e-12), and a member that stops has the message
    and the record that ``simulate``'s error carries. The arguments are those of
    :func:`~elastic_pin.simulation.simulate` (the same names, defaults and order, checked by
    the same function, :func:`~elastic_pin.simulation.run_options.run_options`), with a
    leading member axis, and ``threads``:

    Args:
        robot: One robot for every member, or a sequence of B robots on one arm (the same
            Pinocchio model) whose drive constants may differ, e.g. from
            :func:`~elastic_pin.models.variants.robot_variants`.
        controller: A batched controller (``batched = True``: ``controller(t, m)`` with
            measurement arrays of shape ``(B, ·)`` returns ``(B, nu)`` torques, e.g.
            :class:`~elastic_pin.control.ControllerBatch`), a sequence of B controllers, one
            ordinary controller (each member gets its own copy, so that no state is shared),
            or ``None`` for zero torque.
        x0: Initial states, shape ``(B, nx)``.
        t_final: End time in [s]; ``t_final − t0`` a whole number of periods.
        dt_control: Sampling period of the controller in [s].
        environment: Environments pushing on every member's tool.
        method: As for ``simulate``: ``"auto"`` (the default, chosen for the first member's
            robot), ``"rk4"``, ``"exponential"``, ``"adaptive"`` or an option object; the batch
            computes the free-motion passes of fixed-step members.
        sensors: Names of ideal sensors (read for the batch at once), one sensor model (each
            member gets a copy), or a sequence of B.
        torque_limit: As for ``simulate`` (applied member by member).
        divergence_limit: A state entry beyond this magnitude stops the member.
        on_range_violation: ``"error"`` (stops the member) or ``"warn"``.
        progress: Print progress to stderr (``True``) or call ``progress(t, t_final)``.
        reset: Reset the controllers and sensor models before the first sample.
        t0: Start time in [s].
        friction: Apply the robots' dry friction (those members step on their own).
        joint_limits: As for ``simulate``.
        threads: Threads of the parallel Pinocchio calls (default :func:`default_threads`).
        **unknown: Refused as by ``simulate`` (the integrator settings ``step_ratio``,
            ``max_step``, ``rtol``, ``atol`` are fields of the ``method`` object).

    Returns:
        The :class:`~elastic_pin.simulation.batch.batch_result.BatchResult`; ``result[i]`` is
        member i's :class:`~elastic_pin.simulation.SimulationResult`.

    Raises:
        InvalidArgument: Bad shapes or options (before anything runs).
        SimulationInterrupted: Ctrl-C, with the batch so far as ``.result`` (its arrays end
            at the last sample reached).
    """
    refuse_keywords(simulate_batch, unknown, method)
    xs0 = float_array("x0", x0)
    if xs0.ndim != 2:
        raise InvalidArgument(f"`x0` must have shape (B, nx), got shape {np.shape(x0)}")
    size = xs0.shape[0]
    count("x0 rows", size, minimum=1)
    robots = batch_robots(robot, size)
    xs = np.array(
        [r.check_state(x, f"x0[{i}]") for i, (r, x) in enumerate(zip(robots, xs0, strict=True))]
    )
    first = robots[0]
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
        robot=first,
        members=size,
    )
    t_final, dt, t0, n_samples, times = opts.t_final, opts.dt, opts.t0, opts.n_samples, opts.times
    integrator, envs, report = opts.integrator, opts.envs, opts.report
    threads = default_threads() if threads is None else count("threads", threads, minimum=1)
    sense = BatchSensors(robots, sensors)
    controllers = None if controller is None else as_members(controller, size, "controller")
    saturations = [saturation_from(r, torque_limit) for r in robots]
    saturated = any(s is not None for s in saturations)
    steppers = member_steppers(robots, xs, dt, integrator, envs, joint_limits, friction, t0)
    run = BatchRun(robots, steppers, opts, threads)
    if reset:
        for c in [controller] if controllers is None else controllers:
            reset_if_stateful(c)
        sense.reset()

    clock = times.tolist()
    # Rows after a member's last sample become NaN when the result is built.
    X = np.empty((size, n_samples + 1, first.nx))
    U = np.empty((size, n_samples + 1, first.nu))
    F = np.zeros((size, n_samples + 1, 3))
    to_w = input_terms(robots)
    x = xs.copy()
    k = 0
    # The batch's parallelism is Pinocchio's threads; BLAS threads on the batch's small
    # matrix products would compete with them (measured: 10x slower products under load).
    blas = threadpool_limits(limits=1, user_api="blas")
    try:
        for k in range(n_samples + 1):
            t = clock[k]
            run.check_range(t, x)
            u = run.commands(controller, controllers, sense, t, x)
            if saturated:
                for i in np.flatnonzero(run.active):
                    if saturations[i] is not None:
                        u[i] = saturations[i](u[i], x[i])  # type: ignore[misc]
            live = run.active
            if run.all_active:
                X[:, k] = x
                U[:, k] = u
                run.samples[:] = k + 1
            else:
                X[live, k] = x[live]
                U[live, k] = u[live]
                run.samples[live] = k + 1
            if envs:
                for i in np.flatnonzero(live):
                    F[i, k] = contact_force(robots[i], envs, x[i])
            if k == n_samples or (not run.all_active and not live.any()):
                break
            x = run.advance(x, to_w(u), t, clock[k + 1])
            if report is not None:
                report(clock[k + 1], t_final)
    except KeyboardInterrupt as exc:
        for i in np.flatnonzero(run.active):
            run.fail(i, exc, clock[k])
        # The record up to the last sample reached (copies), not the whole allocation:
        # building the result from every row of a long run took seconds after the Ctrl-C.
        reached = max(1, int(run.samples.max()))
        X, U, F = (np.array(a[:, :reached]) for a in (X, U, F))
        partial = run.result(reached, X, U, F, "")
        raise SimulationInterrupted(
            f"batch interrupted at t = {clock[k]:.6g} s", result=partial
        ) from exc
    finally:
        blas.restore_original_limits()
    return run.result(n_samples + 1, X, U, F, finished_message(t_final, n_samples))
