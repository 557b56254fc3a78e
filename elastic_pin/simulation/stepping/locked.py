"""The locked periods of exact joint stops: the method's own steps on the arm with its locked
joints fixed.

A control period that starts with joints resting on exact stops
(:mod:`~elastic_pin.simulation.hybrid.exact_stops`) is advanced by the plant's own fixed-step
method (fused RK4 or the exponential maps) on the locked arm: the maps with the locked joints'
accelerations (zero) taken out and only the free joints' ABA arguments kept, each stage one ABA
call on Pinocchio's reduced model, as cheap as the free pass or cheaper. After each step's
first stage the locked stops' torques λ = (M q̈ + h − τ)_S come from the RNEA of the whole arm;
a stop that would pull there (σλ > 0), or a free joint whose node or end position passes a
limit, sends the period to the refined pass, which locates the release or the impact. A release
after the last step's start is seen at the next period's start (within one step).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..._validation import FloatArray
from ...models.base import ActuatedRobot
from ..hybrid.exact_stops import ExactStops
from .exponential_maps import exponential_maps
from .fused import fused_steps
from .integrators import Plant, fused_maps

__all__ = [
    "CLEAR",
    "INSIDE",
    "PAST",
    "LockedMotion",
    "LockedPeriods",
    "locked_motion",
    "method_maps",
]

#: :attr:`LockedMotion.where`: the free joints clear of every limit by the exact stops' margin.
CLEAR = 0
#: :attr:`LockedMotion.where`: the free joints within their limits.
INSIDE = 1
#: :attr:`LockedMotion.where`: a free joint past a limit.
PAST = 2


class LockedPeriods:
    """The locked periods of one run: a :class:`LockedMotion` per locked set, built once.

    Args:
        robot: The plant (fused maps: ``robot.linear_part()`` is not ``None``).
        maps: The method's stage maps and end map at its step (:func:`method_maps`).
        substeps: Steps per control period.
        exact: The run's exact stops.
    """

    def __init__(
        self,
        robot: ActuatedRobot,
        maps: tuple[list[FloatArray], FloatArray],
        substeps: int,
        exact: ExactStops,
    ) -> None:
        self.robot, self.maps, self.substeps, self.exact = robot, maps, substeps, exact
        self._runs: dict[tuple[int, ...], LockedMotion] = {}

    def run(
        self, x: FloatArray, w: FloatArray, locked: tuple[int, ...]
    ) -> tuple[FloatArray, np.ndarray, bool] | None:
        """One period from ``x`` (input term ``w``) with the constraints ``locked`` held: the
        end state (the locked joints exactly on their limits, at rest), the sides per joint
        (:attr:`LockedMotion.sides`) and whether the free joints end clear of every limit (so
        that ``locked`` is the end state's resting set), or ``None`` when a locked stop would
        pull at a step's start or a free joint passed a limit (the period needs the refined
        pass)."""
        motion = self._runs.get(locked)
        if motion is None:
            motion = self._runs[locked] = locked_motion(
                self.robot, self.maps, self.substeps, self.exact, locked
            )
        motion.pulls[0] = 0.0
        x_next = motion.advance(x, w)
        if motion.pulls[0] > 0.0:
            return None
        place = motion.where(x_next)
        if place == PAST:
            return None
        x_next[motion.joints] = motion.limits
        x_next[motion.velocities] = 0.0
        return x_next, motion.sides, place == CLEAR


def method_maps(plant: Plant, h: float, scheme: str | None) -> tuple[list[FloatArray], FloatArray]:
    """The stage maps and the end map of one step of size h [s] of the plant's method: fused
    RK4, or the exponential ``scheme``."""
    robot = plant.robot
    L = robot.linear_part()
    assert L is not None
    if scheme is None:
        return fused_maps(robot, L, h)
    return exponential_maps(robot, L, h, None, scheme)


def locked_motion(
    robot: ActuatedRobot,
    maps: tuple[list[FloatArray], FloatArray],
    substeps: int,
    exact: ExactStops,
    locked: tuple[int, ...],
) -> LockedMotion:
    """The locked pass of the constraints ``locked`` (module docstring).

    The method's maps with the locked joints' accelerations (zero) taken out of z and only the
    free joints' ABA arguments kept (and the locked ones' τ, for their torques): each stage is
    one ABA call on the locked arm, as cheap as on the whole arm or cheaper. After each step's
    first stage the locked stops' torques λ = (M q̈ + h − τ)_S at the step's start come from
    the RNEA of the whole arm, and the largest σλ is kept.
    """
    stage_maps, end = maps
    n, nx = robot.n, robot.nx
    model_l, data_l, free = exact.locked_arm(locked)
    m = free.size
    c = exact.sides
    held = list(locked)
    joints, sides, limits = c.joints[held], c.sides[held], c.limits[held]
    s_stages = len(stage_maps)
    # Columns of z = [x, w, a_1..a_s] without the locked joints' accelerations.
    columns = np.concatenate(
        [np.arange(2 * nx)] + [2 * nx + i * n + free for i in range(s_stages)]
    )
    rows = np.concatenate([free, n + free, 2 * n + free, 2 * n + joints])
    locked_maps = [np.ascontiguousarray(G[np.ix_(rows, columns)]) for G in stage_maps]
    locked_end = np.ascontiguousarray(end[:, columns])
    model, data = robot.arm.model, robot.arm.data
    rnea = pin.rnea
    q_full = np.zeros(n)
    q_full[joints] = limits
    v_full = np.zeros(n)
    a_full = np.zeros(n)
    pulls = np.zeros(1)

    def check(g: FloatArray, a: FloatArray) -> None:
        q_full[free] = g[:m]
        v_full[free] = g[m : 2 * m]
        a_full[free] = a
        lam = rnea(model, data, q_full, v_full, a_full)[joints] - g[3 * m :]
        pull = float((sides * lam).max())
        if pull > pulls[0]:
            pulls[0] = pull

    if joints.size == 1:  # one locked joint (the common case): the same numbers as scalars
        j, side, at_tau = int(joints[0]), float(sides[0]), 3 * m

        def check(g: FloatArray, a: FloatArray) -> None:
            q_full[free] = g[:m]
            v_full[free] = g[m : 2 * m]
            a_full[free] = a
            pull = side * (rnea(model, data, q_full, v_full, a_full)[j] - g[at_tau])
            if pull > pulls[0]:
                pulls[0] = pull

    advance, nodes = fused_steps(
        robot, locked_maps, locked_end, substeps, arm=(model_l, data_l, m), after_first=check
    )
    # The free joints' nodes and end positions against their limits: two reductions of the
    # nodes scaled to [−1, 1] per joint first (as the free pass), exact comparisons after.
    lower, upper = exact.lower[free], exact.upper[free]
    finite = m > 0 and bool(np.isfinite(lower).all() and np.isfinite(upper).all())
    scale = 2.0 / (upper - lower) if finite else np.ones(m)
    lo_max = float((lower * scale).max()) if finite else -np.inf
    hi_min = float((upper * scale).min()) if finite else np.inf
    q_nodes = nodes[:, :, :m]
    # The nodes and the end state's free positions (the locked ones count as 0, inside the
    # quick bounds whenever the free ranges hold 0; else the exact test decides), scaled into
    # one buffer: two reductions for both.
    count = q_nodes.shape[0] * q_nodes.shape[1]
    scaled = np.empty((count * m + n,))
    scaled_nodes = scaled[: count * m].reshape(q_nodes.shape)
    scaled_end = scaled[count * m :]
    all_scale = np.zeros(n)
    all_scale[free] = scale
    multiply, largest, smallest = np.multiply, np.maximum.reduce, np.minimum.reduce

    margin = exact.scaled_margin

    def where(x_end: FloatArray) -> int:
        if m == 0:  # every joint locked
            return CLEAR
        if finite:  # the quick test needs every free joint limited
            multiply(q_nodes, scale, out=scaled_nodes)
            multiply(x_end[:n], all_scale, out=scaled_end)
            top, bottom = largest(scaled), smallest(scaled)
            if top < hi_min - margin and bottom > lo_max + margin:
                return CLEAR
            if top <= hi_min and bottom >= lo_max:
                return INSIDE
        q_end = x_end[free]
        past = (
            (q_nodes > upper).any()
            or (q_nodes < lower).any()
            or (q_end > upper).any()
            or (q_end < lower).any()
        )
        return PAST if past else INSIDE

    at = np.zeros(n, dtype=np.int8)
    at[joints] = sides
    at.setflags(write=False)
    return LockedMotion(advance, pulls, where, joints, limits, n + joints, at)


class LockedMotion(NamedTuple):
    """A locked pass (:func:`locked_motion`).

    Attributes:
        advance: ``x_next = advance(x, w)`` over one control period.
        pulls: One element: the largest σλ seen at a step's start since it was last set to
            zero (positive: a locked stop would pull).
        where: ``where(x_end)``: :data:`PAST` where a free joint's node of the last
            ``advance`` or its end position ``x_end`` passed a limit, :data:`CLEAR` where all
            of them are clear of every limit by the exact stops' margin (no free joint can rest
            on a stop at ``x_end``), else :data:`INSIDE`.
        joints: The locked joints, ``(k,)`` (int).
        limits: Their limits [rad] (or [m]), ``(k,)``.
        velocities: Their velocities' indices in the state, ``(k,)`` (int).
        sides: Per joint, +1 / −1 where it is locked at its upper / lower limit, else 0,
            ``(n,)`` (int8, read-only).
    """

    advance: Callable[[FloatArray, FloatArray], FloatArray]
    pulls: FloatArray
    where: Callable[[FloatArray], int]
    joints: np.ndarray
    limits: FloatArray
    velocities: np.ndarray
    sides: np.ndarray
