"""A sweep's points on a Dask distributed cluster.

:func:`run_dask` submits one task per point (``client.submit`` of
:func:`run_point_unless_stopped`, which sets ``ELASTIC_PIN_THREADS`` in the worker before the
run) and hands the outcomes to a callback in completion order
(``distributed.as_completed``); on Ctrl-C it sets the sweep's stop event (a
``distributed.Event``: a task that starts after it does not run its point) and cancels the
tasks that have not finished.
``client`` is a ``distributed.Client`` or a scheduler address such as ``"tcp://host:8786"``,
to which a client is connected for the sweep and closed after. The workers need elastic-pin
and the run function's module importable.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from ..errors import InvalidArgument
from .grid import Outcome
from .worker import INTERRUPTED, run_point

__all__ = ["connect", "run_dask", "run_point_unless_stopped"]

#: Seconds to wait for a scheduler given by its address.
CONNECT_TIMEOUT = 30.0


def connect(client: object) -> tuple[Any, bool]:
    """The ``distributed.Client`` to use, and whether this sweep opened it (and closes it).

    Raises:
        InvalidArgument: ``client`` is neither a client nor an address string, or no scheduler
            answers at the address.
    """
    from distributed import Client

    if isinstance(client, Client):
        return client, False
    if not isinstance(client, str):
        raise InvalidArgument(
            "`client` must be a distributed.Client or a scheduler address such as "
            f"'tcp://host:8786', got {type(client).__name__}"
        )
    try:
        return Client(client, timeout=CONNECT_TIMEOUT), True
    except (OSError, TimeoutError, ValueError) as exc:
        raise InvalidArgument(
            f"`client` {client!r}: no Dask scheduler answered there ({type(exc).__name__}: {exc})"
        ) from None


def run_point_unless_stopped(
    stop: str, run: Callable[..., Mapping[str, Any]], point: dict[str, Any], threads: int
) -> Outcome:
    """:func:`~elastic_pin.sweeps.worker.run_point` in a Dask task, unless the sweep's
    ``distributed.Event`` named ``stop`` is set (the sweep was interrupted): then the point
    does not start and its outcome has the status
    :data:`~elastic_pin.sweeps.worker.INTERRUPTED`."""
    from distributed import Event

    if Event(stop).is_set():
        return Outcome(INTERRUPTED, "the sweep was interrupted before this point started")
    return run_point(run, point, threads)


def run_dask(
    client: object,
    run: Callable[..., Mapping[str, Any]],
    points: Iterable[tuple[int, dict[str, Any]]],
    threads: int,
    on_outcome: Callable[[int, Outcome], None],
) -> None:
    """Run the points as Dask tasks.

    Args:
        client: A ``distributed.Client`` or a scheduler address.
        run: The run function (Dask pickles it, with cloudpickle).
        points: (flat index, keyword arguments) of the points to run.
        threads: ``ELASTIC_PIN_THREADS`` of each task.
        on_outcome: Called in this process with (index, outcome) as each point finishes; a
            task that fails outside the run (a worker lost, a module the worker cannot
            import) gives an ``"error"`` outcome too.

    Raises:
        InvalidArgument: ``client`` is not usable (see :func:`connect`).
        KeyboardInterrupt: Ctrl-C: the tasks not yet finished are cancelled (none of them
            starts; those already running on a worker run to their end, unread), the
            finished ones are still handed to ``on_outcome``.
    """
    from distributed import Event, as_completed

    todo = list(points)
    if not todo:
        return
    dask_client, owned = connect(client)
    token = uuid.uuid4().hex[:12]
    stop = f"elastic-pin-sweep-stop-{token}"
    futures: dict[Any, int] = {}
    try:
        for index, point in todo:
            key = f"elastic-pin-sweep-{token}-{index}"
            task = dask_client.submit(run_point_unless_stopped, stop, run, point, threads, key=key)
            futures[task] = index
        for future in as_completed(futures):
            index = futures.pop(future)
            try:
                outcome = future.result()
            except Exception as exc:
                outcome = Outcome.failure(exc)
            future.release()
            if outcome.status == INTERRUPTED:  # another client stopped this sweep's tasks
                raise KeyboardInterrupt
            on_outcome(index, outcome)
    except KeyboardInterrupt:
        # The stop event first (a task a worker starts from now on does not run its point),
        # then cancel what has not finished, then keep the points that finished meanwhile.
        Event(stop, client=dask_client).set()
        dask_client.cancel([f for f in futures if not f.done()])
        for future, index in sorted(futures.items(), key=lambda item: item[1]):
            if future.status == "finished":
                outcome = future.result()
                if outcome.status != INTERRUPTED:
                    on_outcome(index, outcome)
        raise
    except BaseException:
        dask_client.cancel(list(futures))
        raise
    finally:
        if owned:
            dask_client.close()
