"""Cutting and joining simulation records: partial results after a failure, continued runs.

A run that stops early (a controller raising, divergence, Ctrl-C) keeps its samples up to the
last completed one: :func:`truncated` cuts every per-sample array of the record (the fields of
:class:`~elastic_pin.simulation.record.result.SimulationResult`, whatever a later version adds) and
:func:`attach_partial` hangs the cut record on the error as ``.result``. A run continued from
the last sample of another
(:func:`~elastic_pin.simulation.record.continuation.continue_simulation`, or ``simulate(...,
t0=..., reset=False)``) repeats that sample as its first: :func:`concatenate` joins the records and
drops the repeat. :func:`sample_times` gives the sampling instants t0 + k·dt of a run, as one long
run would compute them.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..._validation import FloatArray
from ...errors import ElasticPinError, InvalidArgument, SimulationInterrupted
from ..messages import kept_message, stopped_message
from .result import SimulationResult

__all__ = ["attach_partial", "concatenate", "per_sample_fields", "sample_times", "truncated"]


def sample_times(t0: float, dt: float, n_samples: int) -> FloatArray:
    """The sampling instants of a run from ``t0`` [s], ``n_samples`` periods of ``dt`` [s].

    When ``t0`` is a whole number k0 of periods, as at any sample of a run started at 0, the
    instants are (k0 + k)·dt: bit for bit those of one long run, so that a run continued from
    a sample feeds its controller the same times. Otherwise they are t0 + k·dt.

    Returns:
        Shape ``(n_samples + 1,)``.
    """
    k = np.arange(n_samples + 1, dtype=float)
    k0 = round(t0 / dt)
    if k0 * dt == t0:
        return dt * (k0 + k)
    return t0 + dt * k


def per_sample_fields(result: SimulationResult) -> list[str]:
    """Names of the array fields of ``result`` that hold one entry per sample (first axis),
    i.e. every array field not declared with ``metadata={"per_sample": False}``."""
    return [
        f.name
        for f in dataclasses.fields(result)
        if isinstance(getattr(result, f.name), np.ndarray) and f.metadata.get("per_sample", True)
    ]


def truncated(result: SimulationResult, n_samples: int, message: str) -> SimulationResult:
    """The first ``n_samples`` samples of ``result`` (copies), marked as a failed run.

    Args:
        result: A record whose arrays were allocated for the whole run.
        n_samples: How many samples were completed.
        message: How the run ended, for ``result.message``.
    """
    cut: dict[str, Any] = {
        name: np.array(getattr(result, name)[:n_samples]) for name in per_sample_fields(result)
    }
    return dataclasses.replace(result, success=False, message=message, **cut)


def attach_partial(
    exc: BaseException, record: SimulationResult, done: int, t: float
) -> BaseException:
    """The exception to raise for ``exc``, which stopped a run in the sample at ``t`` [s].

    The first ``done`` samples of ``record`` become the error's ``.result``. A
    ``KeyboardInterrupt`` becomes :class:`~elastic_pin.errors.SimulationInterrupted` (raise it
    ``from exc``); any other exception is returned itself, with ``.result`` set (and, when it
    is not an elastic-pin error, a note saying where the record is); the message is
    :func:`~elastic_pin.simulation.messages.stopped_message`, as a batch member's.
    """
    message = stopped_message(exc, t, done, record.time)
    partial = truncated(record, done, message)
    if isinstance(exc, KeyboardInterrupt):
        return SimulationInterrupted(f"simulation {message}", result=partial)
    try:
        exc.result = partial  # type: ignore[attr-defined]
    except AttributeError:  # pragma: no cover - an exception type without a __dict__
        return exc
    add_note = getattr(exc, "add_note", None)  # Python >= 3.11
    if not isinstance(exc, ElasticPinError) and add_note is not None:
        kept = kept_message(done, record.time)
        add_note(f"elastic-pin: the simulation record up to here is in `.result` ({kept})")
    return exc


def _same_robot(a: SimulationResult, b: SimulationResult) -> bool:
    if a.robot is b.robot:
        return True
    from .robot_record import describe_robot

    return describe_robot(a.robot).parameters == describe_robot(b.robot).parameters


def concatenate(results: Sequence[SimulationResult]) -> SimulationResult:
    """Join records that continue each other (see
    :meth:`~elastic_pin.simulation.record.result.SimulationResult.concatenate`).

    Raises:
        InvalidArgument: Fewer than one record, or one that does not start where the
            previous one ended (time, state), or another robot or sampling period.
    """
    records = list(results)
    if not records or not all(isinstance(r, SimulationResult) for r in records):
        raise InvalidArgument(
            f"`results` must be a non-empty sequence of SimulationResult, got {results!r}"
        )
    first = records[0]
    for i, (prev, nxt) in enumerate(itertools.pairwise(records), start=1):
        if len(prev.time) == 0 or len(nxt.time) == 0:
            raise InvalidArgument(f"`results[{i - 1}]` or `results[{i}]` has no sample")
        t_end, t_start = float(prev.time[-1]), float(nxt.time[0])
        if abs(t_start - t_end) > 1e-9 * max(1.0, abs(t_end)):
            raise InvalidArgument(
                f"`results[{i}]` starts at t = {t_start:.12g} s, not where `results[{i - 1}]` "
                f"ends (t = {t_end:.12g} s)"
            )
        if not np.array_equal(prev.x[-1], nxt.x[0]):
            gap = float(np.max(np.abs(prev.x[-1] - nxt.x[0])))
            raise InvalidArgument(
                f"`results[{i}]` does not start from the last state of `results[{i - 1}]` "
                f"(largest difference {gap:.3g})"
            )
        if not _same_robot(prev, nxt):
            raise InvalidArgument(f"`results[{i}]` simulates another robot than `results[0]`")
        if prev.dt_control != nxt.dt_control and not math.isnan(prev.dt_control):
            raise InvalidArgument(
                f"`results[{i}]` samples every {nxt.dt_control:g} s, `results[{i - 1}]` every "
                f"{prev.dt_control:g} s"
            )
    last = records[-1]
    joined: dict[str, Any] = {}
    for f in dataclasses.fields(first):
        value = getattr(first, f.name)
        if not isinstance(value, np.ndarray):
            continue
        if f.metadata.get("per_sample", True):
            parts = [value] + [getattr(r, f.name)[1:] for r in records[1:]]
        else:
            parts = [getattr(r, f.name) for r in records]
        joined[f.name] = np.concatenate(parts, axis=0)
    steps = [r.min_step for r in records if not math.isnan(r.min_step)]
    return dataclasses.replace(last, **joined, min_step=min(steps) if steps else last.min_step)
