"""Closed-loop inverse kinematics with the Jacobian pseudo-inverse (Zollo §5).

Newton iterations ``q ← q + J⁺(q) e(q) + (I − J⁺J) k₀ (q_rest − q)`` on the task error
e = x_d − x(q) (angles wrapped), where J is the analytic Jacobian restricted to the task
components; for a redundant arm (m < n) the null-space term pulls the solution towards a rest
configuration, which makes the solution unique and repeatable. :func:`track_path` follows a
time-varying pose from the current configuration, warm-starting each sample from the previous
one, as the paper computes q_d(t) off-line from x_d(t).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from elastic_pin._validation import (
    FloatArray,
    as_vector,
    count,
    float_array,
    nonnegative_scalar,
    positive_scalar,
)
from elastic_pin.arm import Arm
from elastic_pin.errors import ElasticPinError, InvalidArgument

from ._common import wrap_angle

__all__ = ["IKResult", "default_task", "solve_ik", "task_error", "track_path"]


@dataclass(frozen=True)
class IKResult:
    """Outcome of :func:`solve_ik`.

    Attributes:
        q: Joint configuration in [rad], shape ``(n,)``.
        error: Max-norm of the task error at ``q`` ([m] or [rad]).
        iterations: Newton iterations used.
        smallest_singular_value: Of the task Jacobian at ``q`` (distance from a singularity).
    """

    q: FloatArray
    error: float
    iterations: int
    smallest_singular_value: float


def default_task(arm: Arm) -> tuple[int, ...]:
    """All six pose components for n ≥ 6; otherwise the position components the arm moves.

    For the planar ``two_link`` this gives ``(0, 2)``: x and z.
    """
    if arm.nv >= 6:
        return (0, 1, 2, 3, 4, 5)
    q = arm.random_configuration(np.random.default_rng(0))
    J = arm.geometric_jacobian(q)[:3]
    moved = tuple(i for i in range(3) if np.abs(J[i]).max() > 1e-9)
    return moved[: arm.nv]


def check_task(task: Sequence[int] | None, arm: Arm) -> tuple[int, ...]:
    idx = default_task(arm) if task is None else tuple(int(i) for i in task)
    if not idx or len(set(idx)) != len(idx) or any(i < 0 or i > 5 for i in idx):
        raise InvalidArgument(f"`task` must list distinct pose indices in 0..5, got {task!r}")
    if len(idx) > arm.nv:
        raise InvalidArgument(
            f"`task` has {len(idx)} components but the arm has only {arm.nv} joints"
        )
    return idx


def task_error(x_d: FloatArray, x: FloatArray, task: tuple[int, ...]) -> FloatArray:
    """x_d − x on the task components, with roll-pitch-yaw differences wrapped to [−π, π)."""
    e = x_d - x[list(task)]
    for k, i in enumerate(task):
        if i >= 3:
            e[k] = wrap_angle(e[k])
    return e


def solve_ik(
    arm: Arm,
    x_d: ArrayLike,
    q_start: ArrayLike,
    *,
    task: Sequence[int] | None = None,
    q_rest: ArrayLike | None = None,
    null_space_gain: float = 0.5,
    tol: float = 1e-10,
    max_iter: int = 500,
    max_step: float = 0.1,
) -> IKResult:
    """Pose → configuration by pseudo-inverse Newton iterations from ``q_start``.

    Args:
        arm: The arm.
        x_d: Desired task components of the pose, shape ``(m,)``.
        q_start: Initial configuration in [rad], shape ``(n,)``.
        task: Pose components controlled (indices into ``[x, y, z, roll, pitch, yaw]``).
        q_rest: Configuration the null-space term pulls towards (default ``q_start``).
        null_space_gain: k₀ of the null-space term (redundant arms only).
        tol: Stop when the task error's max-norm is below ``tol``.
        max_iter: Iteration limit.
        max_step: Largest joint change per iteration in [rad]; longer Newton steps are
            shortened, so the solution stays on the branch connected to ``q_start``.

    Raises:
        ElasticPinError: No convergence (unreachable pose or singular configuration).
    """
    idx = check_task(task, arm)
    xd = as_vector("x_d", x_d, len(idx))
    q = as_vector("q_start", q_start, arm.nv)
    rest = q.copy() if q_rest is None else as_vector("q_rest", q_rest, arm.nv)
    null_space_gain = nonnegative_scalar("null_space_gain", null_space_gain)
    tol = positive_scalar("tol", tol)
    max_iter = count("max_iter", max_iter)
    max_step = positive_scalar("max_step", max_step)
    eye = np.eye(arm.nv)
    err = np.inf
    for it in range(max_iter + 1):
        kin = arm.tool_kinematics(q)
        J = kin.analytic_jacobian[list(idx)]
        e = task_error(xd, kin.pose, idx)
        J_pinv = np.linalg.pinv(J)
        null = eye - J_pinv @ J
        step_null = null_space_gain * (null @ (rest - q))
        err = float(np.max(np.abs(e)))
        if err < tol and float(np.max(np.abs(step_null))) < tol:
            sv = np.linalg.svd(J, compute_uv=False)
            return IKResult(q=q, error=err, iterations=it, smallest_singular_value=float(sv[-1]))
        step = J_pinv @ e + step_null
        longest = float(np.max(np.abs(step)))
        if longest > max_step:
            step *= max_step / longest
        q = q + step
    raise ElasticPinError(
        f"inverse kinematics did not converge to `x_d` {xd} from `q_start` "
        f"{np.asarray(q_start)}: task error {err:.3g} after {max_iter} iterations"
    )


def track_path(
    arm: Arm,
    path: Callable[[float], ArrayLike],
    times: ArrayLike,
    q_start: ArrayLike,
    *,
    task: Sequence[int] | None = None,
    null_space_gain: float = 0.5,
    tol: float = 1e-10,
) -> FloatArray:
    """q_d(t_k) for a pose path x_d(t), each sample warm-started from the previous one.

    Returns:
        Configurations, shape ``(len(times), n)``.
    """
    ts = float_array("times", times, "an array of times")
    q = as_vector("q_start", q_start, arm.nv)
    out = np.empty((ts.size, arm.nv))
    for k, t in enumerate(ts):
        q = solve_ik(
            arm,
            path(float(t)),
            q,
            task=task,
            q_rest=q,
            null_space_gain=null_space_gain,
            tol=tol,
        ).q
        out[k] = q
    return out
