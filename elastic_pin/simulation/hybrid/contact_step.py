"""The step that contact and joint stops need, and the contact force between samples.

A stiff environment or an engaged joint stop adds a fast mode that the plant at x₀ does not
have. Its frequency bounds the integration step by the same rule as the free plant's
(h ≤ step_ratio/ω): for the environments, ω_env is the largest eigenvalue modulus of the tool
in contact, ``[[0, I], [−Λ⁻¹K_e, −Λ⁻¹D_e]]`` with Λ⁻¹ = J_p M⁻¹ J_pᵀ the tool's inverse
effective mass (J_p the translational tool Jacobian); for an
:class:`~elastic_pin.environment.ElasticWall` of normal n without damping,
ω_env = sqrt(K_e nᵀ J_p M⁻¹ J_pᵀ n). The contact
step is h ≤ step_ratio/sqrt(ω_max² + ω_stop² + ω_env²), a bound on the highest frequency of
the sum of the stiffnesses. Here are these frequencies, the evaluation of stop torques and
contact forces at an integration node, the peak of the contact force from its values at the
fine steps (a parabola through the largest value and its neighbours, so that a peak between
two nodes is not cut off), and the error when the step a contact needs is out of reach.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from ..._validation import FloatArray
from ...environment import Environment
from ...errors import StepLimitError
from ...models.base import ActuatedRobot
from .stops import StopTorques

__all__ = [
    "NodeLoads",
    "contact_frequency",
    "node_loads",
    "peak_of_samples",
    "refined_substeps",
    "refinement_cause",
]

#: The loads at one node, the joint torques (``None`` when nothing acts), the contact force's
#: magnitude [N] and the signed stop penetration (``None`` when no stop is engaged).
NodeLoads = Callable[[FloatArray], tuple["FloatArray | None", float, "FloatArray | None"]]


def contact_frequency(robot: ActuatedRobot, envs: list[Environment], q: FloatArray) -> float:
    """ω_env in [rad/s]: the fastest mode of the tool on the environments' stiffness at ``q``.

    Environments that give no :meth:`~elastic_pin.environment.Environment.stiffness_matrix`
    count as zero.
    """
    K = np.zeros((3, 3))
    D = np.zeros((3, 3))
    known = False
    for env in envs:
        k = env.stiffness_matrix()
        if k is None:
            continue
        known = True
        K += k
        d = env.damping_matrix()
        if d is not None:
            D += d
    if not known:
        return 0.0
    arm = robot.arm
    J = arm.geometric_jacobian(q)[:3]
    inv_mass = J @ np.linalg.solve(arm.mass_matrix(q), J.T)
    A = np.zeros((6, 6))
    A[:3, 3:] = np.eye(3)
    A[3:, :3] = -inv_mass @ K
    A[3:, 3:] = -inv_mass @ D
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def refined_substeps(
    dt: float,
    omega: float,
    step_ratio: float,
    max_step: float | None,
    max_substeps: int,
    t: float,
    cause: Callable[[], str],
) -> int:
    """Steps per period ``dt`` [s] for the frequency ``omega`` [rad/s], or a
    :class:`~elastic_pin.errors.StepLimitError` when more than ``max_substeps`` are needed."""
    h = step_ratio / omega if omega > 0.0 else dt
    if max_step is not None:
        h = min(h, max_step)
    m = max(1, math.ceil(dt / h - 1e-9))
    if m > max_substeps:
        raise StepLimitError(
            f"at t = {t:.6g} s {cause()} needs an RK4 step h <= {h:.3g} s (ω = {omega:.4g} "
            f"rad/s), {m} steps per control period, more than `max_substeps` {max_substeps}: "
            "lower the stiffness, shorten `dt_control`, or pass "
            f"method=ep.RK4(max_substeps={m}) (slower)",
            time=t,
            step=h,
        )
    return m


def node_loads(
    robot: ActuatedRobot, envs: list[Environment], stops: StopTorques | None
) -> NodeLoads:
    """``loads(x)``: stop torque plus J_pᵀf of the contact force at a node, the force's
    magnitude, and the stop penetration."""
    arm = robot.arm
    model, data, fid = arm.model, arm.data, arm.tool_frame_id
    n = robot.n

    def loads(x: FloatArray) -> tuple[FloatArray | None, float, FloatArray | None]:
        stop = None if stops is None else stops.torque(x)
        tau, pen = (None, None) if stop is None else stop
        magnitude = 0.0
        if envs:
            q = x[:n]
            pin.forwardKinematics(model, data, q)
            p = pin.updateFramePlacement(model, data, fid).translation
            if any(e.in_contact(p) for e in envs):
                J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
                Jp = np.array(J).reshape(6, n)[:3]
                p = np.array(data.oMf[fid].translation)
                v = Jp @ x[n : 2 * n]
                f = sum((e.force(p, v) for e in envs), np.zeros(3))
                magnitude = float(np.linalg.norm(f))
                contact = Jp.T @ f
                tau = contact if tau is None else tau + contact
        return tau, magnitude, pen

    return loads


def peak_of_samples(values: FloatArray, times: FloatArray | None = None) -> float:
    """The peak of a smooth non-negative signal from its samples, shape ``(m,)``.

    The largest sample, raised to the vertex of the parabola through it and its two
    neighbours where all three are positive (in contact) and it is the largest of them: for a
    contact force oscillating at ω sampled every h with ω h ≤ 0.5 the peak is then found to
    about 1e-3 instead of 1 − cos(ω h/2) ≈ 3 %. ``times`` (increasing, shape ``(m,)``) gives
    the sample times; by default they are equally spaced.
    """
    if values.size == 0:
        return 0.0
    best = float(values.max())
    if values.size < 3 or best <= 0.0:
        return best
    t = np.arange(values.size, dtype=float) if times is None else times
    a, b, c = values[:-2], values[1:-1], values[2:]
    ok = (a > 0.0) & (c > 0.0) & (b >= a) & (b >= c)
    for i in np.flatnonzero(ok):
        # The parabola through (t_i, a), (t_i+1, b), (t_i+2, c) in divided differences.
        t0, t1, t2 = t[i], t[i + 1], t[i + 2]
        if not (t0 < t1 < t2):
            continue
        d1 = (b[i] - a[i]) / (t1 - t0)
        d2 = (c[i] - b[i]) / (t2 - t1)
        curvature = (d2 - d1) / (t2 - t0)
        if curvature >= 0.0:
            continue
        slope_at_t1 = d1 + curvature * (t1 - t0)
        vertex = b[i] - slope_at_t1**2 / (4.0 * curvature)
        best = max(best, float(vertex))
    return best


def refinement_cause(
    robot: ActuatedRobot, stops: np.ndarray | None, envs: list[Environment]
) -> str:
    """What refines a period, for the message of a step that would be too small: the
    compliant stops of the joints ``stops`` (a boolean mask, or ``None``) and the contact with
    the environments ``envs``."""
    parts = []
    if stops is not None and stops.any():
        names = [robot.arm.joint_names[i] for i in np.flatnonzero(stops)]
        parts.append(f"the joint stops of {names}")
    if envs:
        stiff = [e.stiffness_matrix() for e in envs]
        k = max((float(np.abs(s).max()) for s in stiff if s is not None), default=0.0)
        parts.append(f"the contact with the environment (stiffness {k:.3g} N/m)")
    return " and ".join(parts) or "the plant"
