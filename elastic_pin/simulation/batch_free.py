"""Free-motion passes of many runs at once, with one parallel ABA call per right-hand side.

A batch of runs (:func:`~elastic_pin.simulation.batch.simulate_batch`) advances every member
over one control period with the free-motion step of its own run (the RK4 step its
:class:`~elastic_pin.simulation.periods.PeriodStepper` chose), and only then lets each member
redo the period where a stop or a contact acts. For elastic-joint members (ẋ = L x + w with
q̈ from ABA, Spong's model) each RK4 stage is a fixed linear map of z = [x, w, a_1..a_4]
(:func:`~elastic_pin.simulation.integrators.fused_maps`): members that share a robot and a step
share the maps, so that a stage costs one matrix product per group and one
``pin.abaInParallel`` over every member still stepping (members with more substeps per period
come first, so those still stepping are a prefix). For antagonistic members (Palli eqs. 1-3,
37-42) the right-hand side ẋ = H [x; h(E_in x); 1] + w before ABA
(:mod:`~elastic_pin.models.antagonistic_fused`) is evaluated for a group in two matrix products
and one ufunc call, and the RK4 arithmetic is that of the single run. The link positions of
every node are kept for the joint-stop check, and for contact the node velocities too.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .._validation import FloatArray
from ..models.antagonistic import AntagonisticRobot
from ..models.antagonistic_fused import fused_terms
from ..models.base import ActuatedRobot
from .integrators import fused_maps

__all__ = ["FreePass", "FreeStep", "MapsFunction"]

#: Groups above this count are advanced with stacked per-member maps (one batched product)
#: instead of one matrix product per group.
_STACK_ABOVE = 8
#: A member's step maps, ``maps(robot, h) -> (stage_maps, end)`` of one fused step of size h.
MapsFunction = Callable[[ActuatedRobot, float], tuple[list[FloatArray], FloatArray]]
#: Fewest states per thread of one parallel ABA call.
_ROWS_PER_THREAD = 32


def _rk4_maps(robot: ActuatedRobot, h: float) -> tuple[list[FloatArray], FloatArray]:
    L = robot.linear_part()
    assert L is not None
    return fused_maps(robot, L, h)


class FreeStep(NamedTuple):
    """The free-motion pass of a batch over one control period.

    Attributes:
        x: The states at the end of the period, shape ``(B, nx)`` in member order (a buffer,
            overwritten by the next pass).
        q_nodes: Link positions at every stage node, ``(S, s, B, n)`` (s stages per step,
            4 for RK4) with S the largest
            number of substeps, members in the pass's own order: member i's nodes are
            ``q_nodes[:substeps[i], :, row[i]]`` (views of the pass's buffers).
        v_nodes: Link velocities at the nodes, laid out like ``q_nodes``.
        row: Each member's row in the node arrays, shape ``(B,)``.
    """

    x: FloatArray
    q_nodes: FloatArray
    v_nodes: FloatArray
    row: np.ndarray


class FreePass:
    """The free-motion stepper of a batch of runs on one arm.

    Args:
        robots: The members' robots (one arm: the same Pinocchio model).
        steps: Each member's free-motion RK4 step h [s].
        dt: The control period [s] (a whole number of steps for every member).
        threads: Threads of the parallel ABA calls.
        maps: ``maps(robot, h)``, the linear stage maps of a member's step (elastic joints):
            :func:`~elastic_pin.simulation.integrators.fused_maps` of RK4 by default.

    Attributes:
        substeps: Steps per period of each member, shape ``(B,)``.
    """

    def __init__(
        self,
        robots: Sequence[ActuatedRobot],
        steps: Sequence[float],
        dt: float,
        threads: int,
        maps: MapsFunction | None = None,
    ) -> None:
        first = robots[0]
        self.n, self.nx = n, nx = first.n, first.nx
        self.size = size = len(robots)
        self.threads = threads
        self.pool = pin.ModelPool(first.arm.model, threads)
        self.substeps = np.array([round(dt / h) for h in steps], dtype=int)
        self.antagonistic = isinstance(first, AntagonisticRobot)
        # Members in descending substeps, then by group: those still stepping are a prefix.
        keys: dict[tuple[int, int], int] = {}
        group_of = np.empty(size, dtype=int)
        for i, (robot, s) in enumerate(zip(robots, self.substeps, strict=True)):
            group_of[i] = keys.setdefault((id(robot), int(s)), len(keys))
        order = np.lexsort((group_of, -self.substeps))
        self.order = order
        self.inverse = np.argsort(order)
        self._identity = bool((order == np.arange(size)).all())
        sorted_groups = group_of[order]
        bounds = np.flatnonzero(np.diff(sorted_groups)) + 1
        starts = np.concatenate(([0], bounds))
        ends = np.concatenate((bounds, [size]))
        self.blocks = [(int(a), int(b)) for a, b in zip(starts, ends, strict=True)]
        member = [int(order[a]) for a, _ in self.blocks]
        self.block_substeps = [int(self.substeps[i]) for i in member]
        s_sorted = self.substeps[order]
        self.s_max = int(s_sorted[0])
        # Rows still stepping at each substep.
        self.active = [int((s_sorted > s).sum()) for s in range(self.s_max)]
        self.h = np.array([steps[i] for i in order])[:, None]
        if self.antagonistic:
            self.stages = 4
            self._terms = [fused_terms(robots[i]) for i in member]  # type: ignore[arg-type]
        else:
            make = maps or _rk4_maps
            fused = [make(robots[i], steps[i]) for i in member]
            self.stages = len(fused[0][0])
        # Every stage's ABA arguments [q, v, τ] in a slot of its own: the nodes are views.
        self._args = np.zeros((self.s_max, self.stages, size, 3 * n))
        self.q_nodes = self._args[..., :n]
        self.v_nodes = self._args[..., n : 2 * n]
        self._acc = np.zeros((n, size), order="F")
        self._x_end = np.empty((size, nx))
        self._out = np.empty((size, nx))
        if self.antagonistic:
            return
        self.dz = dz = 2 * nx + self.stages * n
        # Broadcast matrix-vector products (G[None] @ z[..., None]): numpy evaluates each
        # member's product as the single run's G @ z, bit for bit, and as fast as one gemm.
        self._stage_b = [[np.ascontiguousarray(G)[None] for G in st] for st, _ in fused]
        self._end_b = [np.ascontiguousarray(end)[None] for _, end in fused]
        self._stacked = len(self.blocks) > _STACK_ABOVE
        if self._stacked:
            per_row = np.repeat(np.arange(len(self.blocks)), [b - a for a, b in self.blocks])
            self._stage_s = [
                np.ascontiguousarray(np.stack([fused[g][0][i] for g in per_row]))
                for i in range(self.stages)
            ]
            self._end_s = np.ascontiguousarray(np.stack([fused[g][1] for g in per_row]))
        self._z = np.zeros((size, dz))

    def run(self, x: FloatArray, w: FloatArray) -> FreeStep:
        """One control period of free motion of every member from ``x`` under the input
        terms ``w`` (both ``(B, nx)``, in member order)."""
        if not self._identity:
            x, w = x[self.order], w[self.order]
        out = self._rhs_pass(x, w) if self.antagonistic else self._fused_pass(x, w)
        if self._identity:
            np.copyto(self._out, out)
        else:
            np.take(out, self.inverse, axis=0, out=self._out)
        return FreeStep(self._out, self.q_nodes, self.v_nodes, self.inverse)

    def _aba(
        self, rows: int, q: FloatArray, v: FloatArray, tau: FloatArray, out: FloatArray
    ) -> None:
        # Below _ROWS_PER_THREAD states a thread, waking another one costs more than it saves.
        threads = min(self.threads, max(1, rows // _ROWS_PER_THREAD))
        pin.abaInParallel(threads, self.pool, q.T, v.T, tau.T, out.T)

    # -- elastic joints: the fused stages ---------------------------------------------------
    def _fused_pass(self, xs: FloatArray, ws: FloatArray) -> FloatArray:
        n, nx = self.n, self.nx
        z, x_end = self._z, self._x_end
        z[:, :nx] = xs
        z[:, nx : 2 * nx] = ws
        for s in range(self.s_max):
            rows = self.active[s]
            for i in range(self.stages):
                arg = self._args[s, i]
                if self._stacked:
                    np.matmul(self._stage_s[i][:rows], z[:rows, :, None], out=arg[:rows, :, None])
                else:
                    for g, (a, b) in enumerate(self.blocks):
                        if self.block_substeps[g] > s:
                            G = self._stage_b[g][i]
                            np.matmul(G, z[a:b, :, None], out=arg[a:b, :, None])
                col = 2 * nx + i * n
                self._aba(
                    rows,
                    arg[:rows, :n],
                    arg[:rows, n : 2 * n],
                    arg[:rows, 2 * n :],
                    z[:rows, col : col + n],
                )
            if self._stacked:
                np.matmul(self._end_s[:rows], z[:rows, :, None], out=x_end[:rows, :, None])
            else:
                for g, (a, b) in enumerate(self.blocks):
                    if self.block_substeps[g] > s:
                        np.matmul(self._end_b[g], z[a:b, :, None], out=x_end[a:b, :, None])
            z[:rows, :nx] = x_end[:rows]
        return z[:, :nx]

    # -- antagonistic joints: RK4 on the fused right-hand side ------------------------------
    def _rhs(self, rows: int, x: FloatArray, w: FloatArray) -> FloatArray:
        n = self.n
        dx = np.empty((rows, self.nx))
        for g, (a, b) in enumerate(self.blocks):
            if a >= rows:
                break
            b = min(b, rows)
            terms = self._terms[g]
            y = np.zeros((b - a, 8 * n + 1))
            y[:, : 6 * n] = x[a:b]
            y[:, 8 * n] = 1.0
            if terms.func is not None:
                z = np.matmul(terms.E_in[None], x[a:b, :, None])
                terms.func(z.reshape(b - a, 2, n), y[:, 6 * n : 8 * n].reshape(b - a, 2, n))
            np.matmul(terms.H[None], y[:, :, None], out=dx[a:b, :, None])
        dx += w[:rows]
        acc = self._acc[:, :rows].T
        self._aba(rows, x[:, :n], x[:, n : 2 * n], dx[:, n : 2 * n], acc)
        dx[:, n : 2 * n] = acc
        return dx

    def _rhs_pass(self, xs: FloatArray, ws: FloatArray) -> FloatArray:
        n = self.n
        x = xs.copy()
        args = self._args
        for s in range(self.s_max):
            rows = self.active[s]
            xr, wr, h = x[:rows], ws[:rows], self.h[:rows]
            half, sixth = 0.5 * h, h / 6.0
            stages = [xr]
            k1 = self._rhs(rows, xr, wr)
            x2 = xr + half * k1
            k2 = self._rhs(rows, x2, wr)
            x3 = xr + half * k2
            k3 = self._rhs(rows, x3, wr)
            x4 = xr + h * k3
            k4 = self._rhs(rows, x4, wr)
            stages += [x2, x3, x4]
            for i, xi in enumerate(stages):
                args[s, i, :rows, : 2 * n] = xi[:, : 2 * n]
            x[:rows] = xr + sixth * (k1 + 2.0 * (k2 + k3) + k4)
        return x
