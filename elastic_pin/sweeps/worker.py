"""What runs in a sweep's worker: one point of the grid, its exception caught and recorded.

:func:`run_point` calls the user's run function with one point's keyword arguments under the
thread budget ``ELASTIC_PIN_THREADS`` (:data:`THREADS_VARIABLE`) and returns an
:class:`~elastic_pin.sweeps.grid.Outcome`; an exception becomes an ``"error"`` outcome with its
type and message (the exception itself is not sent back: it may not pickle). The same function
runs in the local process pool, in a Dask task and in-process, so the three give the same bits.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from typing import Any

from .grid import Outcome, normalize_outputs

__all__ = ["THREADS_VARIABLE", "init_worker", "run_point", "run_point_here"]

#: The environment variable that tells a worker's simulations how many threads to use.
THREADS_VARIABLE = "ELASTIC_PIN_THREADS"


def init_worker(threads: int) -> None:
    """Initializer of a local worker process: set ``ELASTIC_PIN_THREADS`` to ``threads``."""
    os.environ[THREADS_VARIABLE] = str(threads)


def run_point(
    run: Callable[..., Mapping[str, Any]], point: dict[str, Any], threads: int
) -> Outcome:
    """Run one point in a worker process (``ELASTIC_PIN_THREADS`` set to ``threads`` first).

    Args:
        run: The user's run function.
        point: Its keyword arguments.
        threads: The thread budget of one run.

    Returns:
        The outcome: ``"ok"`` with the outputs, or ``"error"`` with the exception's type and
        message (an exception of ``run``, or outputs that are not a mapping of numbers).
    """
    os.environ[THREADS_VARIABLE] = str(threads)
    try:
        return Outcome("ok", "", normalize_outputs(run(**point)))
    except Exception as exc:
        return Outcome.failure(exc)


def run_point_here(
    run: Callable[..., Mapping[str, Any]], point: dict[str, Any], threads: int
) -> Outcome:
    """:func:`run_point` in this process, restoring ``ELASTIC_PIN_THREADS`` afterwards."""
    before = os.environ.get(THREADS_VARIABLE)
    try:
        return run_point(run, point, threads)
    finally:
        if before is None:
            os.environ.pop(THREADS_VARIABLE, None)
        else:
            os.environ[THREADS_VARIABLE] = before
