"""What the steppers leave for a result per sample: stops touched, penetration, contact peaks.

:class:`StepRecord` holds the per-sample records; :func:`sample_record` builds them from the
samples alone (a single run's), :func:`sample_records` for every member of a batch at once;
the period stepper adds what its refined and locked periods saw between the samples
(:meth:`~elastic_pin.simulation.stepping.periods.PeriodStepper.record`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..._validation import FloatArray
from ...models.base import ActuatedRobot
from ..hybrid.contact_step import peak_of_samples
from ..hybrid.stops import joint_range

__all__ = [
    "PeriodRecords",
    "StepRecord",
    "sample_penetration",
    "sample_record",
    "sample_records",
]


class StepRecord(NamedTuple):
    """What the steppers leave for the result, per sample (the period ending there).

    Attributes:
        at_joint_limit: +1 / −1 where a joint was beyond its upper / lower limit (with exact
            stops: at it) at the sample or at a node of the period ending there, else 0, shape
            ``(N, n)`` (int8).
        joint_limit_penetration: The signed largest penetration there [rad], ``(N, n)``.
        peak_contact_force: Largest magnitude of the contact force over the period ending at each
            sample (and at the sample itself) [N], shape ``(N,)``.
        min_step: Smallest step used [s] (``nan`` for the adaptive method).
    """

    at_joint_limit: np.ndarray
    joint_limit_penetration: FloatArray
    peak_contact_force: FloatArray
    min_step: float


def sample_record(
    robot: ActuatedRobot, xs: FloatArray, forces: FloatArray, done: int | None = None
) -> StepRecord:
    """The records of the first ``done`` samples (all by default) from the samples alone:
    penetration of the sampled q, and the larger force magnitude of each period's two ends."""
    last = len(xs) if done is None else done
    pen = np.zeros((len(xs), robot.n))
    pen[:last] = sample_penetration(robot, xs[:last, : robot.n])
    magnitude = np.zeros(len(xs))
    magnitude[:last] = np.linalg.norm(forces[:last], axis=1)
    peak = magnitude.copy()
    peak[1:] = np.maximum(magnitude[1:], magnitude[:-1])
    return StepRecord(np.sign(pen).astype(np.int8), pen, peak, float("nan"))


def sample_records(
    robot: ActuatedRobot, X: FloatArray, F: FloatArray, done: np.ndarray
) -> list[StepRecord]:
    """:func:`sample_record` of every member of a batch at once: ``X`` ``(B, N, nx)``, ``F``
    ``(B, N, 3)``, ``done`` ``(B,)`` samples each; the same numbers, member by member, as
    views of three ``(B, N, ·)`` arrays (the members share ``robot``'s arm and its limits)."""
    after = np.arange(X.shape[1])[None, :] >= np.asarray(done)[:, None]
    pen = sample_penetration(robot, X[:, :, : robot.n])
    pen[after] = 0.0
    magnitude = np.linalg.norm(F, axis=2)
    magnitude[after] = 0.0
    peak = magnitude.copy()
    peak[:, 1:] = np.maximum(magnitude[:, 1:], magnitude[:, :-1])
    at = np.sign(pen).astype(np.int8)
    nan = float("nan")
    return [StepRecord(at[i], pen[i], peak[i], nan) for i in range(len(X))]


def sample_penetration(robot: ActuatedRobot, q: FloatArray) -> FloatArray:
    """Signed penetration of the sampled link positions ``q`` (…, n) beyond the arm's limits:
    q − hi above, q − lo below, 0 between (q minus q clipped to the limits; exact)."""
    limits = joint_range(robot.arm)
    q = np.ascontiguousarray(q)
    clipped = np.clip(q, limits.lower, limits.upper)
    return np.subtract(q, clipped, out=clipped)


class PeriodRecords:
    """What a period stepper's refined, locked and adaptive periods saw between the samples,
    by period number (1 for the first: the period ending at sample 1).

    Args:
        robot: The plant.
        dt: The control period [s].

    Attributes:
        pen: Per period, the signed largest stop penetration per joint, ``(n,)``.
        peak: Per period, the contact force's peak [N].
        at: Per period, the side (+1 / −1) of the exact stop each joint rested on or hit, else
            0, ``(n,)`` (int8).
        min_step: The smallest step of a refined period so far [s].
    """

    def __init__(self, robot: ActuatedRobot, dt: float) -> None:
        self.robot, self.dt = robot, dt
        self.pen: dict[int, FloatArray] = {}
        self.peak: dict[int, float] = {}
        self.at: dict[int, np.ndarray] = {}
        self.min_step = math.inf
        # Time and force magnitude of the sample before the end of the last refined period.
        self._tail = (0.0, 0.0)

    def refined(
        self,
        k: int,
        h: float,
        pen: FloatArray | None,
        times: FloatArray,
        forces: FloatArray,
        last: bool,
        sides: np.ndarray | None,
    ) -> None:
        """Keep what refined period ``k`` saw: its step h [s], penetration, force samples at
        ``times`` from its start, whether a contact acts at its end, and the exact stops'
        sides."""
        self.min_step = min(self.min_step, h)
        if pen is not None:
            self.pen[k] = pen
        if sides is not None and sides.any():
            self.at[k] = sides.copy()
        tail_t, tail_f = self._tail
        peak = peak_of_samples(
            np.concatenate(([tail_f], forces)), np.concatenate(([tail_t - self.dt], times))
        )
        if peak > 0.0:
            self.peak[k] = peak
        self._tail = (float(times[-2]), float(forces[-2])) if forces.size > 1 else (0.0, 0.0)
        if not last:
            self._tail = (0.0, 0.0)

    def record(self, done: int | None, base: StepRecord, step: float) -> StepRecord:
        """``base`` (the records of the samples, :func:`sample_record`; its arrays are updated)
        with what the periods saw, for the first ``done`` samples (all when ``None``); ``step``
        is the free-motion step [s]."""
        pen, peak = base.joint_limit_penetration, base.peak_contact_force
        last = len(pen) if done is None else done
        for k, p in self.pen.items():
            if k < last:
                pen[k] = np.where(np.abs(p) > np.abs(pen[k]), p, pen[k])
        for k, v in self.peak.items():
            if k < last:
                peak[k] = max(peak[k], v)
        at = np.sign(pen).astype(np.int8)
        for k, sides in self.at.items():
            if k < last:
                at[k] = np.where(sides != 0, sides, at[k])
        return StepRecord(at, pen, peak, min(self.min_step, step))
