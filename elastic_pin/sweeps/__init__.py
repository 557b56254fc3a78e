"""Parameter sweeps: one run function over the outer product of parameter values, in parallel.

:func:`sweep` runs ``run(**point)`` for every point of a grid on local worker processes (no
server) or on a Dask distributed cluster, keeps going when a point fails, can store finished
points as they arrive so that a rerun skips them, and returns the results as an
:class:`xarray.Dataset`. Needs the ``sweep`` extra (``pip install "elastic-pin[sweep]"``:
xarray, zarr, dask distributed), imported only when a sweep runs. The parts:
:mod:`~elastic_pin.sweeps.grid` (the grid and the dataset), :mod:`~elastic_pin.sweeps.local`
and :mod:`~elastic_pin.sweeps.dask_runner` (where the points run),
:mod:`~elastic_pin.sweeps.store` (the zarr store), :mod:`~elastic_pin.sweeps.progress` (the
progress bar), :mod:`~elastic_pin.sweeps.interrupt` (Ctrl-C) and
:mod:`~elastic_pin.sweeps.examples` (a run function to start from).
"""

from __future__ import annotations

import importlib
import os
import sys
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

from ..errors import InvalidArgument, MissingDependency, SweepInterrupted
from .grid import Grid, Layout, Outcome, check_layout, layout_of, to_dataset
from .interrupt import InterruptGuard
from .local import check_picklable, default_workers, run_local, run_name
from .progress import SweepProgress
from .worker import INTERRUPTED, THREADS_VARIABLE

if TYPE_CHECKING:
    from .store import PointStore

__all__ = ["THREADS_VARIABLE", "sweep"]


EXTRA_PYTHON = (3, 11)
"""The oldest Python the ``sweep`` extra installs on (its xarray, zarr and dask releases)."""


def missing_message(module: str, exc: ImportError, python: tuple[int, ...]) -> str:
    """What :func:`sweep` says when ``module`` fails to import on Python ``python``."""
    head = f"ep.sweep needs {module} ({exc}); "
    if python[:2] < EXTRA_PYTHON:
        version = ".".join(map(str, python[:3]))
        return (
            head + 'the extra (pip install "elastic-pin[sweep]") needs Python '
            f"{EXTRA_PYTHON[0]}.{EXTRA_PYTHON[1]} or newer; this is Python {version}"
        )
    return head + 'install the extra: pip install "elastic-pin[sweep]"'


def _require(*modules: str) -> None:
    for module in modules:
        try:
            importlib.import_module(module)
        except ImportError as exc:
            python = (sys.version_info.major, sys.version_info.minor, sys.version_info.micro)
            raise MissingDependency(missing_message(module, exc, python)) from None


def _positive(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise InvalidArgument(f"`{name}` must be a positive integer, got {value!r}")
    return value


def sweep(
    run: Callable[..., Mapping[str, Any]],
    grid: Mapping[str, Sequence[Any]],
    *,
    client: object = None,
    store: str | os.PathLike[str] | None = None,
    workers: int | None = None,
    threads_per_run: int = 1,
    progress: bool = True,
) -> Any:
    """Run ``run(**point)`` at every point of the outer product of ``grid``, in parallel.

    The points are the outer product of the grid's values in C order: the first name varies
    slowest, the last fastest (``itertools.product`` of the value lists); each call gets one
    value per name as a Python scalar. ``run`` returns a mapping of output names to scalars or
    fixed-shape arrays (numbers, booleans, or one string), the same names, shapes and dtypes at
    every point. A point whose run raises is recorded, not raised: its outputs are NaN (an
    integer or boolean output becomes float64 to hold the NaN; a string output is ``""``), its
    ``status`` is ``"error"`` and its ``error`` the exception's type and message; the other
    points are kept. A point returning outputs unlike the first finished point's, or an output
    with the name of a grid parameter, is an error point too.

    Where the points run: with ``client=None`` on ``workers`` local processes started with the
    ``spawn`` method (safe with OpenMP and threads), no server; ``run`` must then be picklable
    by reference, a function defined at the top level of an importable module. With
    ``workers=1`` the points run in this process one after the other (any callable, a lambda
    too; the outputs are the same bits). With ``client`` (a ``distributed.Client`` or a
    scheduler address such as ``"tcp://host:8786"``) each point is a Dask task; the workers
    need elastic-pin and ``run``'s module.

    Threads: every worker (local process or Dask task) gets the environment variable
    ``ELASTIC_PIN_THREADS`` set to ``threads_per_run`` before its runs, and the batched
    simulation takes its default thread count from it. One thread per worker by default, so
    that workers × threads stays within the cores; raise ``threads_per_run`` and lower
    ``workers`` together.

    With ``store`` (a directory) each finished point is written to a zarr store as it arrives
    (by this process), whole or not at all; a later sweep with the same store, grid and run
    function reads those points back instead of running them, and refuses a store made for
    another grid or run function. Failed points are not stored: a rerun runs them again. A
    stored point that cannot be read back (a file of it deleted or corrupted, its dtype or
    shape changed on disk) is an error point of this sweep, its ``error`` naming the point and
    the problem, and is moved aside in the store (``points/.unreadable-*``), so that a rerun
    runs it again; the other points are unaffected.

    Ctrl-C stops the sweep: no point starts after it, the running points are abandoned (local
    workers stop them; Dask tasks already running finish unread), the points that finished
    are kept (and stored), and :class:`~elastic_pin.errors.SweepInterrupted` is raised with
    them as its ``dataset``; the same sweep with the same store then runs only the rest.

    Args:
        run: The function of one point, called as ``run(**point)``.
        grid: Parameter name → 1-D sequence of values (numbers, booleans or strings, distinct).
        client: ``None`` for local processes, or a Dask client or scheduler address.
        store: Folder of the zarr store of finished points, or ``None``.
        workers: Local worker processes (default: the cores this process may use); only
            without ``client``.
        threads_per_run: ``ELASTIC_PIN_THREADS`` of each worker.
        progress: Show a progress bar on stderr (points done of the total, failures, time
            left).

    Returns:
        An :class:`xarray.Dataset` with one coordinate and dimension per grid name; one data
        variable per output, over the grid dims and, for an array output ``key``, the extra
        dims ``key_dim0``, ``key_dim1``, ... (rename them with ``Dataset.rename``); and
        ``status`` (``"ok"``/``"error"``) and ``error`` (``""`` or ``"TypeName: message"``)
        over the grid dims. Its ``run`` attribute names the run function. With scalar outputs,
        ``dataset.to_dataframe()`` is a table of one row per point (the grid names as its
        index); select the scalar variables first when some outputs are arrays.

    Raises:
        InvalidArgument: ``grid``, ``workers``, ``threads_per_run`` or ``client`` is invalid;
            ``run`` is not callable or, for local processes, cannot be pickled (a lambda or a
            local function: define it at the top level of a module); ``store`` is not empty and
            not the store of this sweep.
        MissingDependency: xarray, zarr (with ``store``) or distributed (with ``client``) is
            not installed.
        SweepInterrupted: Ctrl-C (a ``KeyboardInterrupt``, not an ``Exception``), with the
            finished points as ``.dataset`` (the others have ``status`` ``"interrupted"``).
    """
    if not callable(run):
        raise InvalidArgument(f"`run` must be callable, got {type(run).__name__}")
    points = Grid(grid)
    threads = _positive("threads_per_run", threads_per_run)
    if client is not None and workers is not None:
        raise InvalidArgument("`workers` is for local processes; with `client` leave it unset")
    n_workers = default_workers() if workers is None else _positive("workers", workers)
    _require("xarray", *(("zarr",) if store is not None else ()))
    if client is not None:
        _require("distributed")
    elif n_workers > 1:
        check_picklable(run)
    name = run_name(run)
    outcomes: dict[int, Outcome] = {}
    layout: Layout | None = None
    point_store = None
    if store is not None:
        from .store import PointStore

        point_store = PointStore(store, points, name)
        layout = _read_store(point_store, outcomes)
    bar = SweepProgress(points.size, skipped=len(outcomes), enabled=progress)
    bar.failed = sum(o.status != "ok" for o in outcomes.values())
    bar.start()
    guard = InterruptGuard()

    def finished(index: int, outcome: Outcome) -> None:
        nonlocal layout
        with guard.shielded():  # a Ctrl-C waits until the point is stored and counted
            if outcome.status == "ok":
                try:
                    clash = sorted(set(outcome.values) & set(points.names))
                    if clash:
                        raise InvalidArgument(f"outputs {clash} have the names of grid parameters")
                    if layout is None:
                        layout = layout_of(outcome.values)
                    check_layout(outcome.values, layout)
                except InvalidArgument as exc:
                    outcome = Outcome.failure(exc)
            if outcome.status == "ok" and point_store is not None:
                point_store.write(index, outcome)
            outcomes[index] = outcome
            bar.advance(outcome.status == "ok")

    todo = [(i, p) for i, p in points.points() if i not in outcomes]
    attrs = {"run": name, "order": "C: the first grid name varies slowest"}
    try:
        with guard:
            if client is None:
                run_local(run, todo, n_workers, threads, finished)
            else:
                from .dask_runner import run_dask

                run_dask(client, run, todo, threads, finished)
    except KeyboardInterrupt as exc:
        bar.interrupted()
        where = None if point_store is None else point_store.path
        partial = {i: outcomes.get(i, Outcome(INTERRUPTED)) for i in range(points.size)}
        failed = sum(o.status == "error" for o in outcomes.values())
        message = (
            f"sweep interrupted with {len(outcomes)} of {points.size} points finished "
            f"({failed} failed)"
        )
        if where is not None:
            message += f"; they are in the store {str(where)!r}: the same sweep goes on from there"
        raise SweepInterrupted(
            message, dataset=to_dataset(points, partial, layout, attrs), store=where
        ) from exc
    return to_dataset(points, outcomes, layout, attrs)


def _read_store(point_store: PointStore, outcomes: dict[int, Outcome]) -> Layout | None:
    """Read the points of ``point_store`` into ``outcomes``; return their layout.

    The layout is the one most stored points share. A point that cannot be read, or whose
    outputs have another layout, becomes an error point (its message names it and the
    problem) and is moved aside, so that the next sweep with this store runs it again.
    """
    stored: dict[int, Outcome] = {}
    for index in point_store.done():
        try:
            stored[index] = point_store.read(index)
        except InvalidArgument as exc:
            outcomes[index] = _set_aside(point_store, index, exc)
    if not stored:
        return None
    layouts = {index: layout_of(o.values) for index, o in stored.items()}
    counts = Counter(repr(sorted(v.items())) for v in layouts.values())
    common = counts.most_common(1)[0][0]
    layout = next(v for v in layouts.values() if repr(sorted(v.items())) == common)
    for index, outcome in stored.items():
        if layouts[index] != layout:
            problem = (
                f"its outputs have the shapes and dtypes {layouts[index]}, the other stored "
                f"points {layout}"
            )
            outcomes[index] = _set_aside(
                point_store, index, point_store.unreadable(index, problem)
            )
            continue
        outcomes[index] = outcome
    return layout


def _set_aside(point_store: PointStore, index: int, exc: InvalidArgument) -> Outcome:
    target = point_store.set_aside(index)
    return Outcome.failure(
        InvalidArgument(f"{exc}; moved to {target.name}, the next sweep with this store runs it")
    )
