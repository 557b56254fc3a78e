"""The members of a batch of runs: their robots, steppers, controllers and measurements.

Each member of :func:`~elastic_pin.simulation.batch.runs.simulate_batch` gets the stepper that
``simulate`` would build for it (:class:`~elastic_pin.simulation.stepping.periods.PeriodStepper`,
or the stick-slip stepper of :mod:`~elastic_pin.simulation.friction.friction_stepper` for a robot
with dry friction), so that its refined periods, its records and its errors are those of the single
run. Controllers come in three forms: a batched controller (``batched = True``, one call per
sample with (B, ·) measurements, :class:`~elastic_pin.simulation.protocols.BatchedLaw`),
a sequence of B controllers (one per member), or one ordinary controller, which each member
gets a copy of (so that no filter or warm start is shared between members). The same holds for
sensor models; named ideal sensors are read for the whole batch at once.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np

from ..._validation import FloatArray
from ...environment import Environment
from ...errors import InvalidArgument
from ...models.base import ActuatedRobot, Measurement
from ..friction.stick_slip import has_friction
from ..hybrid.contact import external_torque_function
from ..hybrid.stops import (
    JointStops,
    joint_limit_options,
    pinned_joint_limits,
)
from ..protocols import SensorModel, is_batched
from ..record.step_records import StepRecord, sample_record
from ..sensors import IdealSensors, sensor_model
from ..simulator import FrictionStepper, pinned_step
from ..stepping.exponential import Exponential, link_frequencies
from ..stepping.integrators import RK4, Adaptive, Plant
from ..stepping.periods import PeriodStepper, period_stepper
from ..stepping.stepper import Stepper

__all__ = [
    "BatchSensors",
    "MemberStepper",
    "as_members",
    "batch_robots",
    "input_terms",
    "member_steppers",
]

Advance = Callable[[FloatArray, FloatArray, float], FloatArray]


class MemberStepper:
    """How one member advances, and what it leaves for its result.

    A member whose free-motion passes the batch computes builds its period stepper only when
    it first needs it, for a period in which a stop or a wall acts: from the same start state,
    so it is the stepper its single run builds (``simulate``), and a member that never needs
    one has that stepper's records (those of the samples alone, ``min_step`` the step).

    A :class:`~elastic_pin.simulation.stepping.stepper.Stepper` itself: it advances and records
    through the stepper it holds.

    Args:
        robot: The member's robot.
        make: Builds the member's period stepper, or ``None`` (``own`` is its stepper).
        own: The member's stepper built already (the stick-slip stepper), or ``None``.
        step: Its free-motion step [s] (``nan`` for the adaptive method).
        integrator: The option object with the step pinned (``result.integrator``).
        joint_limits: The stops it used, pinned (``result.joint_limits``).
        in_batch: Whether the batch computes its free-motion passes.
        has_stops: Whether its joint limits act as stops (``joint_limits="stop"``, a limited arm).
        checked: Whether its joint limits raise (``joint_limits="error"``, a limited arm).
    """

    def __init__(
        self,
        robot: ActuatedRobot,
        make: Callable[[], PeriodStepper] | None,
        own: Stepper | None,
        step: float,
        integrator: RK4 | Adaptive | Exponential,
        joint_limits: object,
        in_batch: bool,
        has_stops: bool,
        checked: bool,
    ) -> None:
        self.robot = robot
        self._make = make
        self._periods: PeriodStepper | None = None
        self._own = own
        self.step, self.integrator, self.joint_limits = step, integrator, joint_limits
        self.in_batch, self.has_stops, self.checked = in_batch, has_stops, checked

    def keep(self, periods: PeriodStepper) -> None:
        """Use ``periods``, built already, as the member's period stepper."""
        self._periods = periods

    @property
    def periods(self) -> PeriodStepper | None:
        """Its period stepper (built on first use), or ``None`` for the stick-slip stepper."""
        if self._periods is None and self._make is not None:
            self._periods = self._make()
            if self._periods.step != self.step and not math.isnan(self.step):
                raise AssertionError("a member's period stepper chose another step")
        return self._periods

    def advance(self, x: FloatArray, w: FloatArray, t: float) -> FloatArray:
        """The member's own step over one period."""
        if self._own is not None:
            return self._own.advance(x, w, t)
        periods = self.periods
        assert periods is not None
        return periods.advance(x, w, t)

    def record(
        self, xs: FloatArray, forces: FloatArray, done: int | None = None, base: Any = None
    ) -> StepRecord:
        """The member's records (:class:`~elastic_pin.simulation.record.step_records.StepRecord`);
        ``base`` is ``sample_record(robot, xs, forces, done)`` when computed already."""
        if base is None:
            base = sample_record(self.robot, xs, forces, done)
        if self._own is not None:
            return self._own.record(xs, forces, done, base)
        if self._periods is None:  # never needed: the records of the samples alone
            return base._replace(min_step=self.step)
        return self._periods.record(xs, forces, done, base)


def batch_robots(robot: ActuatedRobot | Sequence[ActuatedRobot], size: int) -> list[ActuatedRobot]:
    """``robot`` for every one of ``size`` members: one robot shared, or one per member (all
    of one kind on one arm, the same Pinocchio model)."""
    if isinstance(robot, ActuatedRobot):
        return [robot] * size
    robots = list(robot) if isinstance(robot, Sequence) else []
    if not robots or not all(isinstance(r, ActuatedRobot) for r in robots):
        raise InvalidArgument(
            "`robot` must be an elastic-pin robot or a sequence of them, one per member, got "
            f"{type(robot).__name__}"
        )
    if len(robots) != size:
        raise InvalidArgument(f"`robot` holds {len(robots)} robots for {size} members in `x0`")
    first = robots[0]
    for i, r in enumerate(robots):
        if type(r) is not type(first) or not r.arm.model == first.arm.model:
            raise InvalidArgument(
                f"`robot[{i}]` ({r.name}) is not a {type(first).__name__} on the arm of "
                f"`robot[0]` ({first.name}): a batch shares one Pinocchio model (its link "
                "inertias and geometry); the drive's constants may differ per member"
            )
    return robots


def member_steppers(
    robots: list[ActuatedRobot],
    xs: FloatArray,
    dt: float,
    integrator: RK4 | Adaptive | Exponential,
    envs: list[Environment],
    joint_limits: str | JointStops,
    friction: bool,
    t0: float,
) -> list[MemberStepper]:
    """Each member's stepper, built as ``simulate`` builds it for that member's run."""
    out = []
    externals: dict[int, Any] = {}
    if isinstance(integrator, Exponential):
        for robot in {id(r): r for r in robots}.values():
            integrator.linear_part(robot)  # InvalidArgument for robots with nonlinear springs
    mode, _ = joint_limit_options(joint_limits)
    fixed_step = isinstance(integrator, RK4 | Exponential)
    substeps = (
        _substeps(integrator, robots, xs, dt)
        if isinstance(integrator, RK4 | Exponential)
        else None
    )
    frictional: dict[int, bool] = {}
    pinned: dict[float, Any] = {}
    for i, (robot, x) in enumerate(zip(robots, xs, strict=True)):
        if id(robot) not in externals:
            externals[id(robot)] = external_torque_function(robot, envs)
            frictional[id(robot)] = friction and has_friction(robot)
        external = externals[id(robot)]
        plant = Plant(robot, x, dt, external)
        lo, hi = robot.arm.lower_limits, robot.arm.upper_limits
        limited = bool((np.isfinite(lo) | np.isfinite(hi)).any())
        has_stops, checked = limited and mode == "stop", limited and mode == "error"
        stops = pinned_joint_limits(robot, x, joint_limits)
        if frictional[id(robot)]:
            own = FrictionStepper(integrator, plant, envs, joint_limits, t0)
            ran_with = pinned_step(integrator, own.step)
            member = MemberStepper(
                robot, None, own, own.step, ran_with, stops, False, False, False
            )
        else:

            def make(plant: Plant = plant) -> PeriodStepper:
                return period_stepper(integrator, plant, envs, joint_limits)

            if fixed_step and not checked:
                assert substeps is not None
                step = dt / substeps[i]
                if step not in pinned:
                    pinned[step] = pinned_step(integrator, step)
                member = MemberStepper(
                    robot, make, None, step, pinned[step], stops, True, has_stops, False
                )
            else:  # the adaptive method, or limits that raise: built now, checked each period
                periods = make()
                step = periods.step
                ran_with = pinned_step(integrator, step)
                member = MemberStepper(
                    robot, make, None, step, ran_with, stops, periods.batchable, has_stops, checked
                )
                member.keep(periods)
        out.append(member)
    return out


def _substeps(
    integrator: RK4 | Exponential, robots: list[ActuatedRobot], xs: FloatArray, dt: float
) -> list[int]:
    """``integrator.substeps(robot, x, dt)`` of every member; for the exponential method the
    link frequencies of all members on one robot in one stacked call (the same numbers)."""
    if not isinstance(integrator, Exponential) or integrator.step is not None:
        return [integrator.substeps(r, x, dt) for r, x in zip(robots, xs, strict=True)]
    omega = np.empty(len(robots))
    groups: dict[int, list[int]] = {}
    for i, r in enumerate(robots):
        groups.setdefault(id(r), []).append(i)
    for rows in groups.values():
        omega[rows] = link_frequencies(robots[rows[0]], xs[rows])
    return [integrator.substeps_for(float(w), dt) for w in omega]


def input_terms(robots: list[ActuatedRobot]) -> Callable[[FloatArray], FloatArray]:
    """``W = terms(U)``: every member's ``robot.input_term(u)`` at once, ``(B, nu) -> (B, nx)``,
    as the members' kind batches it (:meth:`~elastic_pin.models.kinds.ModelKind.batch_input_terms`,
    the arithmetic of the single call)."""
    return type(robots[0]).batch_input_terms(robots)


def as_members(obj: Any, size: int, what: str) -> list[Any] | None:
    """``obj`` as one object per member: a batched object → ``None`` (called once for all),
    a sequence of ``size`` → itself, one object → ``size`` copies (``copy.deepcopy``)."""
    if is_batched(obj):
        return None
    if isinstance(obj, Sequence) and not isinstance(obj, str):
        items = list(obj)
        if len(items) != size:
            raise InvalidArgument(f"`{what}` holds {len(items)} entries for {size} members")
        return items
    if not callable(obj):
        raise InvalidArgument(f"`{what}` must be callable, got {type(obj).__name__}")
    try:
        first = copy.deepcopy(obj)
        return [first] + [copy.deepcopy(obj) for _ in range(size - 1)]
    except Exception as exc:
        raise InvalidArgument(
            f"`{what}` {obj!r} cannot be copied for every member ({type(exc).__name__}: "
            f"{exc}); give a sequence of {size}, one per member, or a batched {what}"
        ) from exc


class BatchSensors:
    """The measurements of a batch: named ideal sensors read from the (B, nx) states at once,
    or one sensor model per member.

    Args:
        robots: The members' robots.
        sensors: Names (see :class:`~elastic_pin.simulation.sensors.IdealSensors`), one
            sensor model (each member gets a copy), or one per member.
    """

    def __init__(
        self, robots: list[ActuatedRobot], sensors: Iterable[str] | SensorModel | Sequence[Any]
    ) -> None:
        first = robots[0]
        size = len(robots)
        self.models: list[SensorModel] | None = None
        if callable(sensors) or (
            isinstance(sensors, Sequence) and sensors and callable(next(iter(sensors)))
        ):
            members = as_members(sensors, size, "sensors")
            if members is None:
                raise InvalidArgument("`sensors` of a batch cannot be a batched model")
            self.models = [sensor_model(r, s) for r, s in zip(robots, members, strict=True)]
            return
        ideal = IdealSensors(first, sensors)
        index = np.arange(first.nx, dtype=float)
        theta, dtheta = first.motor_state(index)
        self._theta = theta.astype(int)
        self._dtheta = dtheta.astype(int) if "dtheta" in ideal.names else None
        n = first.n
        self._q = np.arange(n) if "q" in ideal.names else None
        self._dq = np.arange(n, 2 * n) if "dq" in ideal.names else None

    def per_member(self, i: int, t: float, x: FloatArray) -> Measurement:
        """Member ``i``'s measurement of its state ``x``."""
        if self.models is not None:
            return self.models[i](t, x)
        return self._read(x)

    def batch(self, t: float, xs: FloatArray) -> Measurement:
        """The measurements of all members' states ``xs`` ``(B, nx)``, arrays ``(B, ·)``."""
        if self.models is None:
            return self._read(xs)
        readings = [s(t, x) for s, x in zip(self.models, xs, strict=True)]
        fields = [[getattr(m, f) for m in readings] for f in ("theta", "dtheta", "q", "dq")]
        theta, dtheta, q, dq = (None if v[0] is None else np.array(v) for v in fields)
        assert theta is not None
        return Measurement(theta, dtheta, q, dq)

    def _read(self, x: FloatArray) -> Measurement:
        return Measurement(
            theta=x[..., self._theta],
            dtheta=None if self._dtheta is None else x[..., self._dtheta],
            q=None if self._q is None else x[..., self._q],
            dq=None if self._dq is None else x[..., self._dq],
        )

    def reset(self) -> None:
        """Reset every member's sensor model."""
        from ..protocols import reset_if_stateful

        for s in self.models or ():
            reset_if_stateful(s)
