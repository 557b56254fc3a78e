"""What runs in a sweep's worker: one point of the grid, its exception caught and recorded.

:func:`run_point` calls the user's run function with one point's keyword arguments under the
thread budget ``ELASTIC_PIN_THREADS`` (:data:`THREADS_VARIABLE`) and returns an
:class:`~elastic_pin.sweeps.grid.Outcome`; an exception becomes an ``"error"`` outcome with its
type and message (the exception itself is not sent back: it may not pickle). The same function
runs in the local process pool, in a Dask task and in-process, so the three give the same bits.
A local worker process (:func:`init_worker`) also takes the pool's stop event: once the sweep
is interrupted it starts no point, and the point it runs is interrupted (Ctrl-C at a terminal,
which reaches every process of the group, does the same to the running point and leaves an
idle worker alone); such a point's outcome has the status :data:`INTERRUPTED`.
"""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Callable, Mapping
from types import FrameType
from typing import Any

from .grid import Outcome, normalize_outputs

__all__ = ["INTERRUPTED", "THREADS_VARIABLE", "init_worker", "run_point", "run_point_here"]

#: The environment variable that tells a worker's simulations how many threads to use.
THREADS_VARIABLE = "ELASTIC_PIN_THREADS"
#: The status of a point that the interrupt of its sweep stopped or kept from starting.
INTERRUPTED = "interrupted"

# The local pool's stop event in a worker process (None elsewhere: in-process and Dask).
_stop: Any = None
# Whether a point runs in this worker process (a Ctrl-C then interrupts it).
_running = False
# Whether this worker process received a Ctrl-C (it then starts no point).
_interrupted = False


def init_worker(threads: int, stop: Any = None) -> None:
    """Initializer of a local worker process: set ``ELASTIC_PIN_THREADS`` to ``threads``.

    Args:
        threads: The thread budget of one run.
        stop: The pool's stop event (a ``multiprocessing`` event), set when the sweep is
            interrupted; ``None`` for none.
    """
    global _stop
    os.environ[THREADS_VARIABLE] = str(threads)
    if stop is None:
        return
    _stop = stop
    signal.signal(signal.SIGINT, _on_interrupt)
    threading.Thread(target=_watch, args=(stop,), name="sweep-stop", daemon=True).start()


def _on_interrupt(signum: int, frame: FrameType | None) -> None:
    # Only a flag here: the stop event's lock may be held by the code this handler cut.
    global _interrupted
    _interrupted = True
    if _running:
        raise KeyboardInterrupt


def _watch(stop: Any) -> None:
    # The signal goes to the main thread, so that a sleep or a blocking call returns at once.
    stop.wait()
    main = threading.main_thread().ident
    if main is not None:
        signal.pthread_kill(main, signal.SIGINT)


def _call(run: Callable[..., Mapping[str, Any]], point: dict[str, Any]) -> Outcome:
    try:
        return Outcome("ok", "", normalize_outputs(run(**point)))
    except Exception as exc:
        return Outcome.failure(exc)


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
        message (an exception of ``run``, or outputs that are not a mapping of numbers); in a
        local worker whose sweep was interrupted, :data:`INTERRUPTED` (the point did not
        start, or was stopped).
    """
    global _running
    os.environ[THREADS_VARIABLE] = str(threads)
    if _stop is None:
        return _call(run, point)
    try:
        if _interrupted or _stop.is_set():
            _stop.set()  # a Ctrl-C seen here first stops the other workers too
            return Outcome(INTERRUPTED, "the sweep was interrupted before this point started")
        _running = True
        try:
            return _call(run, point)
        finally:
            _running = False
    except KeyboardInterrupt:
        _stop.set()
        return Outcome(INTERRUPTED, "the sweep was interrupted while this point ran")


def run_point_here(
    run: Callable[..., Mapping[str, Any]], point: dict[str, Any], threads: int
) -> Outcome:
    """:func:`run_point` in this process, restoring ``ELASTIC_PIN_THREADS`` afterwards (a
    Ctrl-C raises here, as in any call)."""
    before = os.environ.get(THREADS_VARIABLE)
    try:
        return run_point(run, point, threads)
    finally:
        if before is None:
            os.environ.pop(THREADS_VARIABLE, None)
        else:
            os.environ[THREADS_VARIABLE] = before
