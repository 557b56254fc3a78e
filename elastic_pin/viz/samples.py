"""The states a viewer draws, checked: one state, a replay's samples, and animation frames.

:class:`~elastic_pin.viz.viewer.Viewer` draws either a robot's full state or the link
positions alone. :func:`checked_state` checks one of either, :func:`replay_samples` turns a
simulation result or an array of states into times, states and contact forces (checked before
anything is drawn), and :func:`interpolate_samples` resamples them at the frame times of the
animation.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_vector, positive_scalar
from ..arm import Arm
from ..errors import InvalidArgument
from ..models.base import ActuatedRobot
from ..simulation import SimulationResult

__all__ = ["checked_state", "interpolate_samples", "replay_samples"]


def checked_state(robot: ActuatedRobot | None, arm: Arm, x: ArrayLike, name: str) -> FloatArray:
    """A state of ``robot`` (nx,) or link positions of ``arm`` (n,), checked.

    Args:
        robot: The robot drawn, or ``None`` for a rigid arm alone.
        arm: Its arm.
        x: The state or link positions.
        name: What the messages call ``x``.

    Returns:
        ``x`` as a float array.

    Raises:
        InvalidArgument: ``x`` has neither shape, or is not a valid state.
    """
    arr = np.asarray(x, dtype=float)
    n = arm.nv
    if robot is not None and arr.shape == (robot.nx,):
        return robot.check_state(arr, name)
    if arr.shape == (n,):
        return as_vector(name, arr, n)
    sizes = f"({robot.nx},) or ({n},)" if robot is not None else f"({n},)"
    raise InvalidArgument(f"`{name}` must have shape {sizes}, got shape {arr.shape}")


def replay_samples(
    robot: ActuatedRobot | None, arm: Arm, result: SimulationResult | ArrayLike, dt: float | None
) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    """Times, states and contact forces (``None`` for arrays of states) of a replay.

    Args:
        robot: The robot drawn, or ``None`` for a rigid arm alone.
        arm: Its arm.
        result: A simulation result of the same robot, or states (or link positions) sampled
            every ``dt``, shape ``(N, nx)`` or ``(N, n)``.
        dt: Sampling period in [s] of an array ``result`` (ignored for a result).

    Returns:
        Times [s] ``(N,)``, states ``(N, nx)`` or ``(N, n)``, contact forces [N] ``(N, 3)``.

    Raises:
        InvalidArgument: A result of another robot, an array of the wrong shape or not
            finite, or a missing or non-positive ``dt``.
    """
    if isinstance(result, SimulationResult):
        if robot is not None and result.robot.nx != robot.nx:
            raise InvalidArgument(
                f"`result` is of a robot with {result.robot.nx} states, the viewer's has "
                f"{robot.nx}"
            )
        times = np.asarray(result.time, dtype=np.float64)
        states = np.asarray(result.x, dtype=np.float64)
        return times, states, np.asarray(result.contact_force, dtype=np.float64)
    if dt is None:
        raise InvalidArgument("`dt` is needed when `result` is an array of states")
    step = positive_scalar("dt", dt)
    arr = np.asarray(result, dtype=float)
    if arr.ndim != 2 or arr.shape[0] < 1:
        raise InvalidArgument(f"`result` must be an (N, nx) or (N, n) array, got {arr.shape}")
    checked_state(robot, arm, arr[0], "result[0]")
    if not np.all(np.isfinite(arr)):
        raise InvalidArgument("`result` must be finite")
    times = step * np.arange(arr.shape[0], dtype=np.float64)
    return times, np.asarray(arr, dtype=np.float64), None


def interpolate_samples(at: FloatArray, times: FloatArray, values: FloatArray) -> FloatArray:
    """``values`` sampled at ``times``, linearly interpolated at the times ``at``.

    Args:
        at: Times [s] wanted, shape ``(F,)``.
        times: Increasing sample times [s], shape ``(N,)``.
        values: Samples, shape ``(N, m)``; a single sample is held.

    Returns:
        The interpolated values, shape ``(F, m)``.
    """
    if len(times) == 1:
        return np.repeat(values[:1], len(at), axis=0)
    return np.column_stack([np.interp(at, times, values[:, i]) for i in range(values.shape[1])])
