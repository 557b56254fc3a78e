"""A sweep's points on local worker processes (no server), or in this process.

:func:`run_local` sends the points to a :class:`concurrent.futures.ProcessPoolExecutor` whose
workers are started with the ``spawn`` method (a fresh interpreter: safe with OpenMP and
threads of the parent, unlike ``fork``) and whose initializer sets ``ELASTIC_PIN_THREADS``;
the outcomes are handed to a callback as they arrive, and a Ctrl-C stops the workers (no point
starts after it) and keeps the finished points. With one worker the points run in this
process instead, one after the other. :func:`check_picklable` refuses, before any process
starts, a run function the workers could not receive.
"""

from __future__ import annotations

import functools
import itertools
import multiprocessing
import os
import pickle
import sys
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from ..errors import InvalidArgument
from .grid import Outcome
from .worker import INTERRUPTED, init_worker, run_point, run_point_here

__all__ = ["check_picklable", "default_workers", "run_local", "run_name"]

_DIED = (
    "(a worker process died: a crash, or a script that starts the sweep without "
    '`if __name__ == "__main__":` around it, which the spawned workers re-import)'
)


def run_name(run: object) -> str:
    """``module:qualified.name`` of a run function (its ``repr`` when it has none); for a
    :func:`functools.partial`, the function's name with the bound arguments' ``repr``, so that
    a store tells ``partial(f, 1)`` from ``partial(f, 2)``."""
    func = getattr(run, "func", run)
    module, qualname = getattr(func, "__module__", None), getattr(func, "__qualname__", None)
    if module is None or qualname is None:
        return repr(run)
    if isinstance(run, functools.partial):
        bound = [repr(a) for a in run.args] + [f"{k}={v!r}" for k, v in run.keywords.items()]
        return f"{module}:{qualname}({', '.join(bound)})"
    return f"{module}:{qualname}"


def default_workers() -> int:
    """The cores this process may use (its CPU affinity where the system tells it)."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def check_picklable(run: object) -> None:
    """Check that worker processes can receive ``run`` (it pickles by reference).

    Raises:
        InvalidArgument: It is a lambda, a function defined inside another function, or one of
            an interactive ``__main__``, or it does not pickle for another reason (the message
            names it and says to define it at the top level of a module).
    """
    name = run_name(run)
    advice = (
        f"`run` {name} cannot be sent to worker processes: define it at the top level of an "
        "importable module (not a lambda, not inside a function), or pass workers=1 to run "
        "the points in this process"
    )
    func = getattr(run, "func", run)
    main = sys.modules.get("__main__")
    if getattr(func, "__module__", None) == "__main__" and not getattr(main, "__file__", None):
        raise InvalidArgument(advice + " (it was defined in an interactive session)")
    try:
        pickle.dumps(run)
    except (pickle.PicklingError, AttributeError, TypeError) as exc:
        raise InvalidArgument(f"{advice}: {exc}") from None


def _outcome(future: Future[Outcome]) -> Outcome:
    try:
        return future.result()
    except BrokenProcessPool as exc:
        return Outcome("error", f"BrokenProcessPool: {exc} {_DIED}")
    except Exception as exc:  # the point or its outcome did not (un)pickle
        return Outcome.failure(exc)


def run_local(
    run: Callable[..., Mapping[str, Any]],
    points: Iterable[tuple[int, dict[str, Any]]],
    workers: int,
    threads: int,
    on_outcome: Callable[[int, Outcome], None],
) -> None:
    """Run the points on ``workers`` local processes (in this process when ``workers`` is 1).

    At most two points per worker are handed to the pool at a time. On Ctrl-C
    (``KeyboardInterrupt`` here, or a point that a Ctrl-C stopped in its worker) no further
    point starts: the workers are told to stop (their running points are abandoned), the
    points that had finished are still handed to ``on_outcome``, and the
    ``KeyboardInterrupt`` is raised without waiting for the workers to exit.

    Args:
        run: The run function (checked with :func:`check_picklable` when processes are used).
        points: (flat index, keyword arguments) of the points to run.
        workers: How many worker processes.
        threads: ``ELASTIC_PIN_THREADS`` of each worker.
        on_outcome: Called in this process with (index, outcome) as each point finishes.

    Raises:
        InvalidArgument: ``run`` cannot be sent to worker processes.
        KeyboardInterrupt: Ctrl-C.
    """
    todo = list(points)
    if not todo:
        return
    if workers == 1:
        for index, point in todo:
            on_outcome(index, run_point_here(run, point, threads))
        return
    check_picklable(run)
    context = multiprocessing.get_context("spawn")
    stop = context.Event()
    pool = ProcessPoolExecutor(
        max_workers=min(workers, len(todo)),
        mp_context=context,
        initializer=init_worker,
        initargs=(threads, stop),
    )
    queue = iter(todo)
    pending: dict[Future[Outcome], int] = {}

    def submit(count: int) -> None:
        for index, point in itertools.islice(queue, count):
            pending[pool.submit(run_point, run, point, threads)] = index

    try:
        submit(2 * workers)
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in sorted(done, key=pending.__getitem__):
                outcome = _outcome(future)
                if outcome.status == INTERRUPTED:
                    raise KeyboardInterrupt
                on_outcome(pending.pop(future), outcome)
                submit(1)
    except KeyboardInterrupt:
        stop.set()
        pool.shutdown(wait=False, cancel_futures=True)
        for future, index in sorted(pending.items(), key=lambda item: item[1]):
            if future.done() and not future.cancelled() and future.exception() is None:
                outcome = future.result()
                if outcome.status != INTERRUPTED:
                    on_outcome(index, outcome)
        raise
    except BaseException:
        stop.set()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
