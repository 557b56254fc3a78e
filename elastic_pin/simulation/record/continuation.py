"""Continuing a simulation from its last sample as if it had never stopped.

:func:`continue_simulation` runs ``simulate`` from a result's last sample: same robot, state,
time, sampling period and integrator step (the option object the first run recorded, with its
step pinned), the controller and sensors keeping their state (``reset=False``). The earlier run
already sampled the controller at that instant (its last command ``u[-1]``), so the
continuation holds that command over the first period instead of calling the controller and
the sensors a second time at the same instant: an integrating controller, a filter or a noise
generator advances exactly as in one long run. The result is the whole run, the earlier record
joined with the continuation (:func:`~elastic_pin.simulation.record.records.concatenate`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..._validation import FloatArray
from ...environment import Environment
from ...errors import ElasticPinError, InvalidArgument, SimulationInterrupted
from ...models.base import Measurement
from ..protocols import reset_if_stateful
from ..sensors import sensor_model
from ..simulator import ControlLaw, simulate
from .records import concatenate
from .result import SimulationResult

__all__ = ["continue_simulation"]

_FIXED = ("x0", "t0", "reset", "dt_control")


class _HeldFirst:
    """The controller (or sensor model) of a continuation: the first call, at the instant the
    earlier run ended, returns what that run computed there instead of calling again."""

    def __init__(self, inner: Any, first: Any) -> None:
        self.inner = inner
        self.first: Any = first

    def __call__(self, t: float, arg: Any) -> Any:
        if self.first is not None:
            value, self.first = self.first, None
            return value
        return self.inner(t, arg)

    def reset(self) -> None:
        self.first = None
        reset_if_stateful(self.inner)


def continue_simulation(
    result: SimulationResult,
    controller: ControlLaw | None,
    t_final: float,
    environment: Environment | Iterable[Environment] | None = None,
    **options: Any,
) -> SimulationResult:
    """Continue ``result`` to the end time ``t_final`` [s]; returns the whole run.

    With fixed steps the whole run equals one long run from the start to ``t_final``, to
    rounding (measured ≤ 1e-15 rad): the samples are at the same instants, the integrator takes
    the same step (``result.integrator``), and the controller and sensors are not reset and not
    sampled twice at the joint. A failed run (``exc.result`` of a simulation error) continues
    from its last completed sample.

    Args:
        result: The run to continue (its robot, last state, time, period and integrator).
        controller: The controller of the earlier run, in the state that run left it (or
            another one: it is then first called one period after the joint).
        t_final: End time of the continued run in [s], after ``result.time[-1]``.
        environment: As for :func:`~elastic_pin.simulation.simulator.simulate` (it is not
            recorded in the result: give the earlier run's again).
        **options: Further keywords of ``simulate`` (``sensors``, ``torque_limit``, ...; give the
            earlier run's again); ``method`` defaults to ``result.integrator`` and
            ``joint_limits`` to ``result.joint_limits`` (the stops with their stiffness pinned).

    Raises:
        InvalidArgument: ``result`` has no sample or no recorded period, or an option fixed by
            the continuation (``x0``, ``t0``, ``reset``, ``dt_control``) is given.

    Errors of the continued run carry ``.result`` as ``simulate``'s do, holding the whole run up
    to the failure.
    """
    if not isinstance(result, SimulationResult):
        raise InvalidArgument(f"`result` must be a SimulationResult, got {type(result).__name__}")
    fixed = sorted(set(options) & set(_FIXED))
    if fixed:
        raise InvalidArgument(f"{fixed} are fixed by the continued result; do not give them")
    if len(result.time) == 0 or not math.isfinite(result.dt_control):
        raise InvalidArgument(
            "`result` has no sample or no recorded `dt_control`; continue it with simulate(..., "
            "t0=..., reset=False)"
        )
    robot = result.robot
    if "method" not in options and result.integrator is not None:
        options["method"] = result.integrator
    if "joint_limits" not in options and result.joint_limits is not None:
        options["joint_limits"] = result.joint_limits
    held: _HeldFirst | None = None
    if controller is not None:
        u_last: FloatArray = np.array(result.u[-1])
        held = _HeldFirst(controller, u_last)
        sensors = sensor_model(robot, options.pop("sensors", ("theta", "dtheta")))
        # The held command needs no measurement: the sensors are first read one period on.
        options["sensors"] = _HeldFirst(sensors, Measurement(theta=np.array(result.theta[-1])))
    x0: ArrayLike = result.x[-1]
    try:
        more = simulate(
            robot,
            held,
            x0,
            t_final,
            result.dt_control,
            environment,
            reset=False,
            t0=float(result.time[-1]),
            **options,
        )
    except (ElasticPinError, SimulationInterrupted) as exc:
        partial = exc.result
        if isinstance(partial, SimulationResult):
            exc.result = (
                concatenate([result, partial])
                if len(partial.time)
                else replace(result, success=False, message=partial.message)
            )
        raise
    whole = concatenate([result, more])
    return replace(whole, message=f"{more.message}, continued from t = {more.time[0]:.6g} s")
