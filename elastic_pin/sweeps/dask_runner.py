"""A sweep's points on a Dask distributed cluster.

:func:`run_dask` submits one task per point (``client.submit`` of
:func:`~elastic_pin.sweeps.worker.run_point`, which sets ``ELASTIC_PIN_THREADS`` in the worker
before the run) and hands the outcomes to a callback in completion order
(``distributed.as_completed``). ``client`` is a ``distributed.Client`` or a scheduler address
such as ``"tcp://host:8786"``, to which a client is connected for the sweep and closed after.
The workers need elastic-pin and the run function's module importable.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from ..errors import InvalidArgument
from .grid import Outcome
from .worker import run_point

__all__ = ["connect", "run_dask"]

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
    """
    from distributed import as_completed

    todo = list(points)
    if not todo:
        return
    dask_client, owned = connect(client)
    token = uuid.uuid4().hex[:12]
    futures: dict[Any, int] = {}
    try:
        for index, point in todo:
            key = f"elastic-pin-sweep-{token}-{index}"
            futures[dask_client.submit(run_point, run, point, threads, key=key)] = index
        for future in as_completed(futures):
            index = futures[future]
            try:
                outcome = future.result()
            except Exception as exc:
                outcome = Outcome.failure(exc)
            future.release()
            on_outcome(index, outcome)
    except BaseException:
        for future in futures:
            future.cancel()
        raise
    finally:
        if owned:
            dask_client.close()
