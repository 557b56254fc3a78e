"""The state of a batch of runs while it runs: who is running, and how each member ended.

:class:`BatchRun` holds what :func:`~elastic_pin.simulation.batch.runs.simulate_batch` keeps
between samples: the members still running, their completed samples, statuses and messages, and the
free-motion pass of the members the batch advances together
(:class:`~elastic_pin.simulation.batch.batch_free.FreePass`). Per period it advances every running
member, lets the members whose RK4 nodes reach a joint stop or an environment redo the period
(:meth:`~elastic_pin.simulation.stepping.periods.PeriodStepper.complete`), checks divergence, and
stops a member whose step, controller or transmission fails, leaving the others running; at the end
it builds the :class:`~elastic_pin.simulation.batch.batch_result.BatchResult`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..._validation import FloatArray, float_array
from ...errors import ElasticPinError, InvalidArgument, SimulationDiverged
from ...models.base import ActuatedRobot
from ..hybrid.contact import ClearanceScreen, external_torque_function
from ..hybrid.stops import joint_limit_options, joint_range
from ..messages import (
    bad_command,
    controller_error,
    non_finite_torques,
    range_error,
    stopped_message,
    wrong_shape,
)
from ..protocols import members_of
from ..record.result import SimulationResult
from ..record.run_result import ended_result, run_result
from ..record.step_records import sample_records
from ..run_options import RunOptions
from ..simulator import controller_command
from ..stepping.exponential import Exponential, exponential_maps_many
from .batch_free import FreePass, MapsFunction
from .batch_members import BatchSensors
from .batch_result import BatchResult, stacked

__all__ = ["BatchRun", "MemberReader"]


def _stage_maps(integrator: object) -> MapsFunction | None:
    """The stage maps of ``integrator``'s free-motion step (``None``: RK4's)."""
    if not isinstance(integrator, Exponential):
        return None
    scheme = integrator.scheme

    def maps(
        robots: Sequence[ActuatedRobot], steps: Sequence[float]
    ) -> list[tuple[list[FloatArray], FloatArray]]:
        out: list[tuple[list[FloatArray], FloatArray] | None] = [None] * len(robots)
        for h in set(steps):  # the robots of one step size in one stacked computation
            rows = [i for i, s in enumerate(steps) if s == h]
            made = exponential_maps_many([robots[i] for i in rows], h, scheme)
            for i, maps_i in zip(rows, made, strict=True):
                out[i] = maps_i
        return [m for m in out if m is not None]

    return maps


class BatchRun:
    """The state of a batch run: who is still running, and how each member ended.

    Args:
        robots: The members' robots.
        steppers: Their steppers
            (:func:`~elastic_pin.simulation.batch.batch_members.member_steppers`).
        options: The batch's checked keywords (its environments, period, sample times,
            divergence test, working-range rule and integrator).
        threads: Threads of the parallel ABA calls.
    """

    def __init__(
        self,
        robots: list[ActuatedRobot],
        steppers: list[Any],
        options: RunOptions,
        threads: int,
    ) -> None:
        size = len(robots)
        envs, dt, integrator = options.envs, options.dt, options.integrator
        self.robots, self.steppers, self.envs, self.dt = robots, steppers, envs, dt
        self.times, self.divergence = options.times, options.divergence
        self.threads, self.on_range = threads, options.on_range_violation
        self.active = np.ones(size, dtype=bool)
        #: Whether no member has stopped (the loop's fast path).
        self.all_active = True
        self.samples = np.zeros(size, dtype=int)
        self.status = np.array(["ok"] * size, dtype=object)
        self.message = np.array([""] * size, dtype=object)
        self.period = 0
        self.warned = False
        self.ranged = (
            type(robots[0]).working_range_violation is not ActuatedRobot.working_range_violation
        )
        self.in_batch = np.array([s.in_batch for s in steppers])
        idx = np.flatnonzero(self.in_batch)
        self.batch_idx = idx
        self.free = (
            FreePass(
                [robots[i] for i in idx],
                [steppers[i].step for i in idx],
                dt,
                threads,
                maps=_stage_maps(integrator),
            )
            if idx.size
            else None
        )
        self.has_stops = np.array([steppers[i].has_stops for i in idx], dtype=bool)
        self.checked = np.array([steppers[i].checked for i in idx], dtype=bool)
        self.limits = joint_range(robots[0].arm) if self.has_stops.any() else None
        # Exact stops: a member starting at a limit (a joint may rest there, locked) or ending
        # its free pass beyond one is finished by its own stepper.
        self.exact = self.limits is not None and any(
            joint_limit_options(steppers[i].joint_limits)[1].exact
            for i in idx
            if steppers[i].has_stops
        )
        self.own_loop = np.flatnonzero(~self.in_batch)
        self._all_in_batch = bool(self.in_batch.all())
        if self.free is not None:  # the substeps each member takes, (S, members in the batch)
            self._valid = np.arange(self.free.s_max)[:, None] < self.free.substeps[None, :]
        made: dict[int, Any] = {}
        for r in robots:
            if id(r) not in made:
                made[id(r)] = external_torque_function(r, envs) if envs else None
        self._externals = [made[id(r)] for r in robots]
        self._screen = ClearanceScreen(self._externals, robots[0].n)

    def stop(self, i: int | np.integer, status: str, message: str) -> None:
        """Stop member ``i`` with ``status`` and ``message``."""
        if self.active[i]:
            self.active[i] = False
            self.all_active = False
            self.status[i] = status
            self.message[i] = message

    def fail(self, i: int | np.integer, exc: BaseException, t: float) -> None:
        """Stop member ``i`` for the library error (or the interrupt) ``exc`` in the sample at
        ``t`` [s], with the message a single run's record gets
        (:func:`~elastic_pin.simulation.messages.stopped_message`)."""
        if isinstance(exc, KeyboardInterrupt):
            status = "interrupted"
        else:
            status = "diverged" if isinstance(exc, SimulationDiverged) else "error"
        self.stop(i, status, stopped_message(exc, t, int(self.samples[i]), self.times))

    def check_range(self, t: float, x: FloatArray) -> None:
        """Stop (or warn about) the members whose transmissions left their working range."""
        if not self.ranged:
            return
        for i in np.flatnonzero(self.active):
            violation = self.robots[i].working_range_violation(x[i])
            if violation is None:
                continue
            error = range_error(t, violation)
            if self.on_range == "error":
                self.fail(i, error, t)
            elif not self.warned:
                warnings.warn(f"member {i}: {error}", RuntimeWarning, stacklevel=3)
                self.warned = True

    def commands(
        self,
        controller: Any,
        controllers: list[Any] | None,
        sense: BatchSensors,
        t: float,
        x: FloatArray,
    ) -> FloatArray:
        """Every member's torques at ``t`` ``(B, nu)``; a member whose controller fails stops."""
        size, nu = x.shape[0], self.robots[0].nu
        if controller is None:
            return np.zeros((size, nu))
        if controllers is not None:
            u = np.zeros((size, nu))
            for i in np.flatnonzero(self.active):
                try:
                    u[i] = controller_command(controllers[i], MemberReader(sense, i), t, x[i], nu)
                except ElasticPinError as exc:
                    self.fail(i, exc, t)
            return u
        who = "the batched controller"
        try:
            raw = controller(t, sense.batch(t, x))
        except Exception as exc:
            # Run by run, so that only the members whose rows fail stop.
            members = members_of(controller, size)
            if members is not None:
                return self.commands(controller, members, sense, t, x)
            return self._fail_running(controller_error(who, exc, t), t)
        try:  # the single run's rule: real numbers only, of the right shape
            u = float_array("u", raw)
        except InvalidArgument:
            return self._fail_running(bad_command(who, raw, t), t)
        if u.shape != (size, nu):
            return self._fail_running(wrong_shape(who, u.shape, (size, nu), t), t)
        if np.isfinite(u.sum()):  # the common case in one reduction (inf or NaN: look)
            return u
        bad = ~np.isfinite(u).all(axis=1) & self.active
        for i in np.flatnonzero(bad):
            self.fail(i, non_finite_torques(u[i], t), t)
        return u

    def _fail_running(self, error: ElasticPinError, t: float) -> FloatArray:
        """Stop every running member for ``error`` at ``t``; their (zero) torques."""
        for i in np.flatnonzero(self.active):
            self.fail(i, error, t)
        return np.zeros((len(self.robots), self.robots[0].nu))

    def advance(self, x: FloatArray, w: FloatArray, t: float, t_next: float) -> FloatArray:
        """All running members over one period from ``x`` at ``t``; returns the new states
        (stopped members keep their last state)."""
        self.period += 1
        x_next = np.empty_like(x) if self._all_in_batch else x.copy()
        if self.free is not None:
            self._batch_period(x, w, t, x_next)
        for i in self.own_loop:
            if self.active[i]:
                try:
                    x_next[i] = self.steppers[i].advance(x[i], w[i], t)
                except ElasticPinError as exc:
                    self.fail(i, exc, t)
        test = self.divergence
        if not test.all_bounded(x_next):  # one dot product while all are bounded
            for i in np.flatnonzero(test.runaway(x_next) & self.active):
                self.fail(i, test.error(t_next, x_next[i]), t)
        if not self.all_active:
            keep = ~self.active
            x_next[keep] = x[keep]
        return x_next

    def _batch_period(self, x: FloatArray, w: FloatArray, t: float, x_next: FloatArray) -> None:
        idx = self.batch_idx
        free = self.free
        assert free is not None
        if self._all_in_batch:
            step = free.run(x, w)
            np.copyto(x_next, step.x)
        else:
            step = free.run(x[idx], w[idx])
            x_next[idx] = step.x
        flagged = self.checked.copy()
        limits = self.limits
        # q_columns (S, stages, n, rows): each joint's row contiguous, fast to compare; then,
        # with some node past a limit, which members' nodes, q_nodes (S, stages, rows, n)
        if limits is not None and limits.engaged(step.q_columns, joint_axis=-2):
            over = np.asarray(limits.beyond(step.q_nodes).any(axis=(1, 3)))
            flagged |= (over[:, step.row] & self._valid).any(axis=0) & self.has_stops
        if self.exact:
            assert limits is not None
            n = self.robots[0].n
            start = x if self._all_in_batch else x[idx]
            ends = limits.beyond(step.x[:, :n]).any(axis=1)
            flagged |= (limits.near(start[:, :n]) | ends) & self.has_stops
        contact = np.zeros(idx.size, dtype=bool)
        if self.envs:
            contact = self._contact(step, idx)
            flagged |= contact
        for j in np.flatnonzero(flagged):
            i = idx[j]
            if not self.active[i]:
                continue
            s, r = int(free.substeps[j]), int(step.row[j])
            try:
                periods = self.steppers[i].periods
                assert periods is not None
                x_next[i] = periods.complete(
                    self.period,
                    x[i],
                    w[i],
                    t,
                    step.x[j].copy(),
                    step.q_nodes[:s, :, r],
                    bool(contact[j]),
                )
            except ElasticPinError as exc:
                self.fail(i, exc, t)

    def _contact(self, step: Any, idx: np.ndarray) -> np.ndarray:
        """Which members' nodes touch an environment; the members that cannot (their joints
        moved less than their clearance allows, :class:`ClearanceScreen`) are not checked."""
        assert self.free is not None
        n = self.robots[0].n
        out = np.zeros(idx.size, dtype=bool)
        for j in self._screen.near(step.q_nodes[:, :, step.row], self._valid, idx).tolist():
            i = idx[j]
            external = self._externals[i]
            if not self.active[i] or external is None:
                continue
            r, s = int(step.row[j]), int(self.free.substeps[j])
            out[j] = external.touches(step.q_nodes[:s, :, r], step.v_nodes[:s, :, r])
            if not out[j]:  # a new reference: the end of the free step (any state would do)
                self._screen.update(i, step.x[j, :n], external)
        return out

    def result(
        self, n_samples: int, X: FloatArray, U: FloatArray, F: FloatArray, finished: str
    ) -> BatchResult:
        """The batch's record over its first ``n_samples`` sample times (the arrays ``X``,
        ``U``, ``F`` hold them); members still running count as finished, with the message
        ``finished``. Each member is built as a single run's result
        (:mod:`~elastic_pin.simulation.record.run_result`)."""
        times = self.times[:n_samples]
        members: list[SimulationResult] = []
        after = np.arange(X.shape[1])[None, :] >= self.samples[:, None]
        X[after] = np.nan
        U[after] = np.nan
        bases = sample_records(self.robots[0], X, F, self.samples)
        for i, (robot, st) in enumerate(zip(self.robots, self.steppers, strict=True)):
            done = int(self.samples[i])
            ok = self.status[i] == "ok"
            if ok:
                self.message[i] = finished
            record = run_result(
                robot,
                times,
                X[i],
                U[i],
                F[i],
                integrator=st.integrator,
                step=st.step,
                dt=self.dt,
                joint_limits=st.joint_limits,
                steps=st.record(X[i], F[i], done, bases[i]),
            )
            members.append(ended_result(record, done, bool(ok), str(self.message[i])))
        return BatchResult(
            robots=tuple(self.robots),
            time=times,
            x=X,
            u=U,
            contact_force=F,
            at_joint_limit=stacked(members, "at_joint_limit", n_samples, 0),
            joint_limit_penetration=stacked(
                members, "joint_limit_penetration", n_samples, math.nan
            ),
            peak_contact_force=stacked(members, "peak_contact_force", n_samples, math.nan),
            status=np.array(self.status, dtype=str),
            message=np.array(self.message, dtype=str),
            samples=self.samples.copy(),
            members=tuple(members),
            dt_control=self.dt,
            threads=self.threads,
        )


class MemberReader:
    """Member ``i``'s view of the batch sensors, as a single run's sensor model.

    Args:
        sense: The batch's sensors.
        i: The member.
    """

    def __init__(self, sense: BatchSensors, i: int | np.integer) -> None:
        self.sense, self.i = sense, i

    def __call__(self, t: float, x: FloatArray) -> Any:
        return self.sense.per_member(int(self.i), t, x)

    def reset(self) -> None:
        """Nothing here: the batch resets the sensor models once."""
