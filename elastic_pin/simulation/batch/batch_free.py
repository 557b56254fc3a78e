"""Free-motion passes of many runs at once, with one parallel ABA call per right-hand side.

A batch of runs (:func:`~elastic_pin.simulation.batch.runs.simulate_batch`) advances every member
over one control period with the free-motion step of its own run (the RK4 step its
:class:`~elastic_pin.simulation.stepping.periods.PeriodStepper` chose), and only then lets each
member redo the period where a stop or a contact acts. The pass asks the model contract how
(:class:`~elastic_pin.models.kinds.ModelKind`), never the model's type; its ``path`` says which:

- ``"maps"``: models with a ``linear_part()`` (ẋ = L x + w with q̈ from ABA, Spong's model).
  Each stage of RK4 or of the exponential method is a fixed linear map of
  z = [x, w, a_1..a_s] (:func:`~elastic_pin.simulation.stepping.integrators.fused_maps`,
  :func:`~elastic_pin.simulation.stepping.exponential_maps.exponential_maps`): members that share a
  robot and a step share the maps, so that a stage costs one matrix product per group (of the
  map's non-zero columns: w only on the motor velocities, the accelerations before the stage)
  and one ``pin.abaInParallel`` over every member still stepping (members with more substeps
  per period come first, so those still stepping are a prefix). The products sum the single
  run's terms in another order: members agree with their single runs to rounding (1e-12 is
  what is tested).
- ``"link torques"``: models whose ``batch_derivative()`` leaves the link accelerations to the
  caller (the antagonistic joints' fused product, Palli eqs. 1-3, 37-42,
  :mod:`~elastic_pin.models.antagonistic_fused`): RK4 with each group's states evaluated in one
  call and the accelerations of all members in one ``pin.abaInParallel``; the RK4 arithmetic
  is that of the single run.
- ``"members"``: any other model, its ``batch_derivative()`` (by default one
  ``state_derivative`` call per member and stage: the single run's numbers, bit for bit).

The link positions of every node are kept for the joint-stop check, and for contact the node
velocities too.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from functools import partial
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..._validation import FloatArray
from ...errors import InvalidArgument
from ...models.base import ActuatedRobot
from ...models.kinds import BatchDerivative, ModelKind
from ..stepping.integrators import fused_maps
from ..stepping.runge_kutta import rk4_steps

__all__ = ["FreePass", "FreeStep", "MapsFunction"]

#: Groups above this count are advanced with stacked per-member maps (one batched product)
#: instead of one matrix product per group.
_STACK_ABOVE = 8
#: The step maps of robots, ``maps(robots, steps) -> [(stage_maps, end), ...]``: one fused
#: step of size ``steps[i]`` of ``robots[i]``.
MapsFunction = Callable[
    [Sequence[ActuatedRobot], Sequence[float]], list[tuple[list[FloatArray], FloatArray]]
]
#: Fewest states per thread of one parallel ABA call.
_ROWS_PER_THREAD = 32


def _used_columns(maps: list[FloatArray]) -> int:
    """One past the last column that any of ``maps`` reads (a non-zero entry)."""
    used = np.flatnonzero(np.any([np.any(G != 0.0, axis=0) for G in maps], axis=0))
    return int(used[-1]) + 1 if used.size else 1


def _rk4_maps(
    robots: Sequence[ActuatedRobot], steps: Sequence[float]
) -> list[tuple[list[FloatArray], FloatArray]]:
    out = []
    for robot, h in zip(robots, steps, strict=True):
        L = robot.linear_part()
        assert L is not None
        out.append(fused_maps(robot, L, h))
    return out


def _path(robots: Sequence[ActuatedRobot]) -> tuple[str, list[BatchDerivative]]:
    """The free pass's path for the groups' robots (see the module docstring), and for the
    paths other than ``"maps"`` each group's batched right-hand side."""
    if all(r.linear_part() is not None for r in robots):
        return "maps", []
    forms = [r.batch_derivative() for r in robots]
    if all(f.link_torques for f in forms):
        return "link torques", forms
    # Complete derivatives for every group: the general form where a group's leaves ABA out.
    general = [
        ModelKind.batch_derivative(r) if f.link_torques else f
        for r, f in zip(robots, forms, strict=True)
    ]
    return "members", general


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
        q_columns: ``q_nodes`` with the members last, ``(S, s, n, B)``, the layout in memory
            (a joint's positions at a node are contiguous: fast to compare with its limits).
    """

    x: FloatArray
    q_nodes: FloatArray
    v_nodes: FloatArray
    row: np.ndarray
    q_columns: FloatArray


class FreePass:
    """The free-motion stepper of a batch of runs on one arm.

    Args:
        robots: The members' robots (one arm: the same Pinocchio model).
        steps: Each member's free-motion RK4 step h [s].
        dt: The control period [s] (a whole number of steps for every member).
        threads: Threads of the parallel ABA calls.
        maps: ``maps(robots, steps)``, the linear stage maps of the members' steps (elastic
            joints): :func:`~elastic_pin.simulation.stepping.integrators.fused_maps` of RK4 by
            default.

    Attributes:
        substeps: Steps per period of each member, shape ``(B,)``.
        path: How the members' right-hand sides are evaluated: ``"maps"``, ``"link torques"``
            or ``"members"`` (see the module docstring).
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
        self.path, forms = _path([robots[i] for i in member])
        if maps is not None and self.path != "maps":
            raise InvalidArgument(
                "the stage maps of the exponential method need every member's "
                f"`linear_part()`; robot {first.name!r} has none"
            )
        if self.path != "maps":
            self.stages = 4
            self._evaluate = [f.evaluate for f in forms]
        else:
            make = maps or _rk4_maps
            fused = make([robots[i] for i in member], [steps[i] for i in member])
            self.stages = len(fused[0][0])
        # Every stage's ABA arguments [q; v; τ] in a slot of its own, one column per member
        # (the layout abaInParallel reads): the nodes are views.
        self._args = np.zeros((self.s_max, self.stages, 3 * n, size))
        self.q_columns = self._args[:, :, :n]
        self.q_nodes = self.q_columns.transpose(0, 1, 3, 2)
        self.v_nodes = self._args[:, :, n : 2 * n].transpose(0, 1, 3, 2)
        self._acc = np.zeros((n, size), order="F")
        self._x_end = np.empty((size, nx))
        self._out = np.empty((size, nx))
        if self.path != "maps":
            return
        # z = [x, w_m, a_1..a_s]: of the input term w only the motor velocities' entries
        # are ever non-zero (``robot.input_term``), so the other columns of the maps are left
        # out, and stage i reads z only up to the accelerations before it (an explicit scheme:
        # the later columns of its map are zero).
        w_cols = np.asarray(first.layout.motor_velocities)
        self._w_cols = w_cols
        self._nw = nw = w_cols.size
        kept = np.concatenate(
            [np.arange(nx), nx + w_cols, np.arange(2 * nx, 2 * nx + self.stages * n)]
        )
        self.dz = dz = kept.size
        reduced = [([G[:, kept] for G in st], end[:, kept]) for st, end in fused]
        self._width = [
            max(nx + nw, _used_columns([st[i] for st, _ in reduced])) for i in range(self.stages)
        ]
        # One matrix product per group over its members, which share the maps: G zᵀ for
        # the stages (a column per member), z Eᵀ for the end states.
        self._stage_b = [
            [np.ascontiguousarray(G[:, :c]) for G, c in zip(st, self._width, strict=True)]
            for st, _ in reduced
        ]
        self._end_b = [np.ascontiguousarray(end.T) for _, end in reduced]
        self._stacked = len(self.blocks) > _STACK_ABOVE
        #: Rows of every map shared by the members of one step size (the q and q̇ rows, which
        #: the drive's constants do not enter), and those ranges of members with their maps.
        self._split = 0
        self._shared: list[tuple[int, int, list[FloatArray], FloatArray]] = []
        if self._stacked:
            self._stack_maps(reduced)
        self._z = np.zeros((size, dz))

    def _stack_maps(self, reduced: list[tuple[list[FloatArray], FloatArray]]) -> None:
        """The maps of many groups: rows that every member of one step size shares (bit for
        bit) as one matrix per step size, the others stacked member by member (one broadcast
        product G[i] @ z[i] over the members; the stacked maps are what a period streams from
        memory, so the shared rows are kept once)."""
        n, size = self.n, self.size
        ranges: list[tuple[int, int, list[int]]] = []
        for g, ((a, b), s) in enumerate(zip(self.blocks, self.block_substeps, strict=True)):
            if ranges and self.block_substeps[ranges[-1][2][0]] == s:
                ranges[-1] = (ranges[-1][0], b, [*ranges[-1][2], g])
            else:
                ranges.append((a, b, [g]))

        def same(g: int, g0: int) -> bool:
            (st, end), (st0, end0) = reduced[g], reduced[g0]
            rows = [(G[: 2 * n], G0[: 2 * n]) for G, G0 in zip(st, st0, strict=True)]
            rows.append((end[: 2 * n], end0[: 2 * n]))
            return all(np.array_equal(A, A0) for A, A0 in rows)

        shared = all(same(g, groups[0]) for _, _, groups in ranges for g in groups)
        self._split = lo = 2 * n if shared else 0
        if shared:
            self._shared = [
                (
                    a,
                    b,
                    [
                        np.ascontiguousarray(reduced[groups[0]][0][i][:lo, :c])
                        for i, c in enumerate(self._width)
                    ],
                    np.ascontiguousarray(reduced[groups[0]][1][:lo].T),
                )
                for a, b, groups in ranges
            ]
        per_row = np.repeat(np.arange(len(self.blocks)), [b - a for a, b in self.blocks])
        self._stage_s = [
            np.ascontiguousarray(np.stack([reduced[g][0][i][lo:, :c] for g in per_row]))
            for i, c in enumerate(self._width)
        ]
        self._end_s = np.ascontiguousarray(np.stack([reduced[g][1][lo:] for g in per_row]))
        self._member_args = np.empty((size, 3 * n - lo))
        self._member_end = np.empty((size, self.nx - lo))

    def run(self, x: FloatArray, w: FloatArray) -> FreeStep:
        """One control period of free motion of every member from ``x`` under the input
        terms ``w`` (both ``(B, nx)``, in member order)."""
        if not self._identity:
            x, w = x[self.order], w[self.order]
        out = self._fused_pass(x, w) if self.path == "maps" else self._rhs_pass(x, w)
        if not self._identity:
            out = np.take(out, self.inverse, axis=0, out=self._out)
        return FreeStep(out, self.q_nodes, self.v_nodes, self.inverse, self.q_columns)

    def _aba(
        self, rows: int, q: FloatArray, v: FloatArray, tau: FloatArray, out: FloatArray
    ) -> None:
        """ABA of ``rows`` states given as columns: ``q``, ``v``, ``tau`` and ``out`` are
        ``(n, rows)``."""
        # Below _ROWS_PER_THREAD states a thread, waking another one costs more than it saves.
        threads = min(self.threads, max(1, rows // _ROWS_PER_THREAD))
        pin.abaInParallel(threads, self.pool, q, v, tau, out)

    # -- elastic joints: the fused stages ---------------------------------------------------
    def _fused_pass(self, xs: FloatArray, ws: FloatArray) -> FloatArray:
        n, nx, nw = self.n, self.nx, self._nw
        z, x_end, stacked = self._z, self._x_end, self._stacked
        z[:, :nx] = xs
        z[:, nx : nx + nw] = ws[:, self._w_cols]
        for s in range(self.s_max):
            rows = self.active[s]
            for i, width in enumerate(self._width):
                arg = self._args[s, i]
                if stacked:  # the shared rows per step size, then each member's own
                    lo = self._split
                    for a, b, shared, _ in self._shared:
                        if a < rows:  # whole ranges are still stepping
                            np.matmul(shared[i], z[a:b, :width].T, out=arg[:lo, a:b])
                    member = self._member_args[:rows]
                    zs = z[:rows, :width, None]
                    np.matmul(self._stage_s[i][:rows], zs, out=member[:, :, None])
                    arg[lo:, :rows] = member.T
                else:
                    for g, (a, b) in enumerate(self.blocks):
                        if self.block_substeps[g] > s:
                            np.matmul(self._stage_b[g][i], z[a:b, :width].T, out=arg[:, a:b])
                col = nx + nw + i * n
                self._aba(
                    rows,
                    arg[:n, :rows],
                    arg[n : 2 * n, :rows],
                    arg[2 * n :, :rows],
                    z[:rows, col : col + n].T,
                )
            if stacked:
                lo = self._split
                for a, b, _, shared_end in self._shared:
                    if a < rows:
                        np.matmul(z[a:b], shared_end, out=x_end[a:b, :lo])
                rest = self._member_end[:rows]
                np.matmul(self._end_s[:rows], z[:rows, :, None], out=rest[:, :, None])
                x_end[:rows, lo:] = rest
            else:
                for g, (a, b) in enumerate(self.blocks):
                    if self.block_substeps[g] > s:
                        np.matmul(z[a:b], self._end_b[g], out=x_end[a:b])
            if s + 1 < self.s_max:
                z[: self.active[s + 1], :nx] = x_end[: self.active[s + 1]]
        # A member's row keeps the end of its last step.
        return x_end

    # -- the model's batched right-hand side: RK4 ------------------------------------------
    def _rhs(self, rows: int, x: FloatArray, w: FloatArray) -> FloatArray:
        n = self.n
        dx = np.empty((rows, self.nx))
        for g, (a, b) in enumerate(self.blocks):
            if a >= rows:
                break
            b = min(b, rows)
            self._evaluate[g](x[a:b], w[a:b], dx[a:b])
        if self.path == "link torques":
            acc = self._acc[:, :rows]
            self._aba(rows, x[:, :n].T, x[:, n : 2 * n].T, dx[:, n : 2 * n].T, acc)
            dx[:, n : 2 * n] = acc.T
        return dx

    def _rhs_pass(self, xs: FloatArray, ws: FloatArray) -> FloatArray:
        n = self.n
        x = xs.copy()
        args = self._args
        for s in range(self.s_max):
            rows = self.active[s]
            xr, wr = x[:rows], ws[:rows]
            # The stage states' [q, q̇] into the node slots, (1, 4, rows, 2n) views.
            nodes = args[s : s + 1, :, : 2 * n, :rows].transpose(0, 1, 3, 2)
            x[:rows] = rk4_steps(partial(self._rhs, rows), xr, wr, self.h[:rows], 1, nodes)[0]
        return x
