"""Running the fused stage maps of a fixed-step method: one matrix-vector product and one ABA
call per stage.

RK4 (:func:`~elastic_pin.simulation.integrators.fused_maps`) and the exponential method
(:func:`~elastic_pin.simulation.exponential_maps.exponential_maps`) write one step of
ẋ = L x + w (q̈ from ABA) as fixed linear maps of z = [x, w, a_1..a_s]: stage i's ABA
arguments are ``stage_maps[i] @ z``, the step's end state ``end @ z``. :func:`fused_steps`
runs ``substeps`` such steps over one control period, each stage writing its arguments to a
slot of its own, so that the period's nodes can be inspected afterwards (the joint stops check
them).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from .._validation import FloatArray
from ..models.base import ActuatedRobot

__all__ = ["fused_steps"]


def fused_steps(
    robot: ActuatedRobot,
    stage_maps: list[FloatArray],
    end: FloatArray,
    substeps: int,
    external: Callable[[FloatArray], FloatArray | None] | None = None,
) -> tuple[Callable[[FloatArray, FloatArray], FloatArray], FloatArray]:
    """``substeps`` steps of the maps as one call ``x_next = advance(x, w)``, and the nodes.

    Args:
        robot: The plant (its arm's model and data are used).
        stage_maps: Each stage's map to its ABA arguments: rows ``[q; q̇; τ]`` (3n), or
            ``[x; τ]`` (nx + n) when ``external`` is given.
        end: The map to the step's end state, ``(nx, dz)``.
        substeps: Steps per call.
        external: Joint torques of a stage's whole state (``None`` out of contact), added to
            its τ before ABA; needs the ``[x; τ]`` maps.

    Returns:
        ``advance`` and the stages' ABA arguments, shape ``(substeps, s, rows)`` (overwritten
        by every call; the first n columns are the link positions).
    """
    n, nx = robot.n, robot.nx
    s, (rows, dz) = len(stage_maps), stage_maps[0].shape
    model, data = robot.arm.model, robot.arm.data
    aba, world = pin.aba, pin.Convention.WORLD
    z = np.zeros(dz)
    z_x, z_w = z[:nx], z[nx : 2 * nx]
    nodes = np.zeros((substeps, s, rows))
    tau_at = slice(rows - n, rows)
    plan = [
        [
            (G, z[2 * nx + i * n : 2 * nx + (i + 1) * n], g, g[:n], g[n : 2 * n], g[tau_at])
            for i, (G, g) in enumerate(zip(stage_maps, nodes[k], strict=True))
        ]
        for k in range(substeps)
    ]
    x_end = np.empty(nx)
    matmul, copyto = np.matmul, np.copyto

    def advance(x: FloatArray, w: FloatArray) -> FloatArray:
        copyto(z_x, x)
        copyto(z_w, w)
        for stages in plan:
            for G, a, g, g_q, g_v, g_tau in stages:
                matmul(G, z, out=g)
                copyto(a, aba(model, data, g_q, g_v, g_tau, world))
            matmul(end, z, out=x_end)
            copyto(z_x, x_end)
        return x_end.copy()

    def advance_external(x: FloatArray, w: FloatArray) -> FloatArray:
        assert external is not None
        copyto(z_x, x)
        copyto(z_w, w)
        for stages in plan:
            for G, a, g, g_q, g_v, g_tau in stages:
                matmul(G, z, out=g)
                tau_ext = external(g[:nx])
                tau = g_tau if tau_ext is None else g_tau + tau_ext
                copyto(a, aba(model, data, g_q, g_v, tau, world))
            matmul(end, z, out=x_end)
            copyto(z_x, x_end)
        return x_end.copy()

    return (advance if external is None else advance_external), nodes
