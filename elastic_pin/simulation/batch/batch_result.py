"""The record of a batch of runs: (B, N, ·) arrays, a status per member, and per-member results.

:func:`~elastic_pin.simulation.batch.runs.simulate_batch` fills one :class:`BatchResult`: the
sample times shared by all members, states, inputs and contact forces stacked along a leading
member axis, the joint-limit and peak-force records of each member, and how each member ended. A
member stopped by an error or by divergence keeps its samples up to the last completed one;
its rows after that are NaN (and 0 in the integer joint-limit record). ``result[i]`` is member
i as the :class:`~elastic_pin.simulation.record.result.SimulationResult` that ``simulate`` returns
for the same input (cut after the last completed sample when the member stopped early).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..._validation import FloatArray
from ...errors import InvalidArgument
from ...models.base import ActuatedRobot
from ..record.result import SimulationResult

__all__ = ["STATUSES", "BatchResult"]

#: The ways a member of a batch ends. ``"ok"`` when it reached ``t_final``, ``"diverged"``
#: when its state ran away, ``"error"`` when an error of the library stopped it (a joint limit
#: with ``joint_limits="error"``, the working range, the controller, the step limit), and
#: ``"interrupted"`` when the batch was interrupted with Ctrl-C while it was running.
STATUSES = ("ok", "diverged", "error", "interrupted")


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Samples of B runs advanced together at the control instants t_k = t0 + k·dt_control.

    Attributes:
        robots: Each member's robot (B entries; the same object where members share one).
        time: Sample times in [s], shape ``(N,)``, shared by every member.
        x: States, shape ``(B, N, nx)``; NaN after a member's last completed sample.
        u: Motor torques applied from each sample on in [N·m], ``(B, N, nu)``.
        contact_force: Force of the environment on the tool in [N], ``(B, N, 3)``.
        at_joint_limit: As :attr:`SimulationResult.at_joint_limit`, ``(B, N, n)`` (int8).
        joint_limit_penetration: As in :class:`SimulationResult`, ``(B, N, n)``.
        peak_contact_force: As in :class:`SimulationResult`, ``(B, N)``.
        status: How each member ended, one of :data:`STATUSES`, shape ``(B,)``.
        message: What happened to each member, and when, shape ``(B,)``.
        samples: Completed samples of each member, shape ``(B,)`` (N when it finished).
        members: The per-member :class:`SimulationResult` objects (use ``result[i]``).
        dt_control: The control period [s].
        threads: Threads of the parallel Pinocchio calls.
    """

    robots: tuple[ActuatedRobot, ...]
    time: FloatArray
    x: FloatArray
    u: FloatArray
    contact_force: FloatArray
    at_joint_limit: np.ndarray
    joint_limit_penetration: FloatArray
    peak_contact_force: FloatArray
    status: np.ndarray
    message: np.ndarray
    samples: np.ndarray
    members: tuple[SimulationResult, ...] = field(repr=False)
    dt_control: float
    threads: int

    @property
    def success(self) -> np.ndarray:
        """Whether each member reached ``t_final``, shape ``(B,)`` (bool)."""
        return np.asarray(self.status == "ok")

    @property
    def q(self) -> FloatArray:
        """Link positions in [rad], shape ``(B, N, n)`` (a view of ``x``)."""
        return self.x[..., : self.robots[0].n]

    @property
    def dq(self) -> FloatArray:
        """Link velocities in [rad/s], shape ``(B, N, n)`` (a view of ``x``)."""
        n = self.robots[0].n
        return self.x[..., n : 2 * n]

    @property
    def size(self) -> int:
        """The number of members B."""
        return len(self.members)

    def __len__(self) -> int:
        return len(self.members)

    def __getitem__(self, i: int) -> SimulationResult:
        """Member ``i`` as a :class:`SimulationResult` (negative indices count from the end)."""
        if not isinstance(i, int | np.integer) or isinstance(i, bool):
            raise InvalidArgument(f"a batch result is indexed by a member number, got {i!r}")
        if not -len(self) <= int(i) < len(self):
            raise InvalidArgument(f"member {i} is out of range for a batch of {len(self)}")
        return self.members[int(i)]

    def __iter__(self) -> Iterator[SimulationResult]:
        return iter(self.members)

    def __repr__(self) -> str:
        counts = {s: int((self.status == s).sum()) for s in STATUSES}
        ended = ", ".join(f"{v} {k}" for k, v in counts.items() if v)
        return (
            f"BatchResult({len(self)} members, {len(self.time)} samples to "
            f"t = {float(self.time[-1]):g} s: {ended})"
        )


def stacked(members: list[SimulationResult], name: str, n_samples: int, fill: Any) -> np.ndarray:
    """Field ``name`` of every member stacked on a leading axis, padded to ``n_samples`` rows
    with ``fill`` after a member's last sample."""
    first = np.asarray(getattr(members[0], name))
    out = np.full((len(members), n_samples, *first.shape[1:]), fill, dtype=first.dtype)
    for i, m in enumerate(members):
        values = np.asarray(getattr(m, name))
        out[i, : len(values)] = values
    return out
