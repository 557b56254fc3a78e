"""Running the fused stage maps of a fixed-step method: one matrix-vector product and one ABA
call per stage.

RK4 (:func:`~elastic_pin.simulation.stepping.integrators.fused_maps`) and the exponential method
(:func:`~elastic_pin.simulation.stepping.exponential_maps.exponential_maps`) write one step of
ẋ = L x + w (q̈ from ABA) as fixed linear maps of z = [x, w, a_1..a_s]: stage i's ABA
arguments are ``stage_maps[i] @ z``, the step's end state ``end @ z``. :func:`fused_steps`
runs ``substeps`` such steps over one control period, each stage writing its arguments to a
slot of its own, so that the period's nodes can be inspected afterwards (the joint stops check
them), optionally with the torques of contacts or stops added at each stage, or on another
model than the robot's arm with a check after each step's first stage (the locked periods of
exact stops: the arm with its locked joints fixed, and the check of their constraint torques):
it is the one runner of fused maps of a single run (the free passes of RK4 and the
exponential method, the locked passes, the uniform steps of the hybrid pass); a batch's free
pass has its own, over many runs at once
(:mod:`~elastic_pin.simulation.batch.batch_free`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from ..._validation import FloatArray
from ...errors import InvalidArgument
from ...models.base import ActuatedRobot

__all__ = ["fused_steps"]


def fused_steps(
    robot: ActuatedRobot,
    stage_maps: list[FloatArray],
    end: FloatArray,
    substeps: int,
    stage_torque: Callable[[FloatArray], FloatArray | None] | None = None,
    *,
    arm: tuple[Any, Any, int] | None = None,
    after_first: Callable[[FloatArray, FloatArray], None] | None = None,
) -> tuple[Callable[[FloatArray, FloatArray], FloatArray], FloatArray]:
    """``substeps`` steps of the maps as one call ``x_next = advance(x, w)``, and the nodes.

    Args:
        robot: The plant (its arm's model and data are used).
        stage_maps: Each stage's map to its ABA arguments, whose first 2m rows are [q; q̇]
            and whose τ are the last m rows (m = n, the arm's joints): rows ``[q; q̇; τ]``
            (3m), or ``[x; τ]`` (nx + n) for a ``stage_torque`` that needs the stage's whole
            state; with ``arm``, rows ``[q; q̇; τ; extra]``, τ at rows 2m to 3m.
        end: The map to the step's end state, ``(nx, dz)``.
        substeps: Steps per call.
        stage_torque: Joint torques from a stage's mapped rows (the stage's ``stage_maps``
            row vector; ``None`` when nothing acts), added to its τ before ABA: the contact
            and stop torques of a stage.
        arm: ``(model, data, m)``: another Pinocchio model of m velocities whose ABA the
            stages call (the arm with locked joints fixed); z's acceleration slots are then
            m wide.
        after_first: Called with the first stage's mapped rows and its accelerations after
            each step's first stage (a check of the step's start state).

    Returns:
        ``advance`` and the stages' ABA arguments, shape ``(substeps, s, rows)`` (overwritten
        by every call; the first m columns are the link positions).
    """
    nx = robot.nx
    s, (rows, dz) = len(stage_maps), stage_maps[0].shape
    if arm is None:
        model, data, n = robot.arm.model, robot.arm.data, robot.n
        tau_at = slice(rows - n, rows)
    else:
        model, data, n = arm
        tau_at = slice(2 * n, 3 * n)
    aba, world = pin.aba, pin.Convention.WORLD
    # Only the columns that can be non-zero products are kept: of the input term w the entries
    # ``robot.input_term`` can make non-zero (the motor velocities' for elastic joints; it is
    # linear in u, so two generic inputs show them), and stage i reads z only up to the
    # accelerations before it (an explicit scheme: the later columns of its map are zero), so
    # each stage's product is over a prefix of z: the same sums without their zero terms.
    probe = [robot.input_term(u) for u in (np.ones(robot.nu), np.arange(1.0, robot.nu + 1))]
    w_used = np.flatnonzero(np.any(np.array(probe) != 0.0, axis=0))
    kept = np.concatenate([np.arange(nx), nx + w_used, np.arange(2 * nx, dz)])
    nw = w_used.size
    z = np.zeros(kept.size)
    z_x, z_w = z[:nx], z[nx : nx + nw]
    w_slice = (
        slice(int(w_used[0]), int(w_used[-1]) + 1)
        if nw and np.array_equal(w_used, np.arange(w_used[0], w_used[-1] + 1))
        else None
    )
    nodes = np.zeros((substeps, s, rows))
    compact = []
    for i, G in enumerate(stage_maps):
        width = nx + nw + i * n  # [x, w_used, a_1..a_i]: a_{i+1} onwards are not read
        if np.any(G[:, kept[width:]] != 0.0):  # a stage that reads later ones: the whole z
            width = kept.size
        compact.append((np.ascontiguousarray(G[:, kept[:width]]), z[:width]))
    plan = [
        [
            (G, zi, z[nx + nw + i * n : nx + nw + (i + 1) * n], g, g[:n], g[n : 2 * n], g[tau_at])
            for i, ((G, zi), g) in enumerate(zip(compact, nodes[k], strict=True))
        ]
        for k in range(substeps)
    ]
    end_c = np.ascontiguousarray(end[:, kept])
    x_end = np.empty(nx)
    dot, copyto = np.dot, np.copyto

    def load(x: FloatArray, w: FloatArray) -> None:
        copyto(z_x, x)
        if w_slice is not None:
            copyto(z_w, w[w_slice])
        elif nw:
            np.take(w, w_used, out=z_w)

    def advance(x: FloatArray, w: FloatArray) -> FloatArray:
        load(x, w)
        for stages in plan:
            for G, zi, a, g, g_q, g_v, g_tau in stages:
                dot(G, zi, out=g)
                copyto(a, aba(model, data, g_q, g_v, g_tau, world))
            dot(end_c, z, out=x_end)
            copyto(z_x, x_end)
        return x_end.copy()

    split = [(stages[0], stages[1:]) for stages in plan]  # each step's first stage apart

    def advance_checked(x: FloatArray, w: FloatArray) -> FloatArray:
        assert after_first is not None
        load(x, w)
        for (G, zi, a, g, g_q, g_v, g_tau), rest in split:
            dot(G, zi, out=g)
            copyto(a, aba(model, data, g_q, g_v, g_tau, world))
            after_first(g, a)
            for G, zi, a, g, g_q, g_v, g_tau in rest:
                dot(G, zi, out=g)
                copyto(a, aba(model, data, g_q, g_v, g_tau, world))
            dot(end_c, z, out=x_end)
            copyto(z_x, x_end)
        return x_end.copy()

    def advance_loaded(x: FloatArray, w: FloatArray) -> FloatArray:
        assert stage_torque is not None
        load(x, w)
        for stages in plan:
            for G, zi, a, g, g_q, g_v, g_tau in stages:
                dot(G, zi, out=g)
                tau_ext = stage_torque(g)
                tau = g_tau if tau_ext is None else g_tau + tau_ext
                copyto(a, aba(model, data, g_q, g_v, tau, world))
            dot(end_c, z, out=x_end)
            copyto(z_x, x_end)
        return x_end.copy()

    if stage_torque is not None:
        if after_first is not None:
            raise InvalidArgument("`after_first` cannot be combined with `stage_torque`")
        return advance_loaded, nodes
    return (advance if after_first is None else advance_checked), nodes
