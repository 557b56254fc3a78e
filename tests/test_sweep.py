"""``ep.sweep``: grid order and coordinates, array outputs, failing points, the zarr store and its
reruns, worker processes, threads and a Dask cluster giving the local run's bits."""

from __future__ import annotations

import functools
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("xarray", reason="the sweep extra (Python 3.11+)")
import sweep_points

import elastic_pin as ep
from elastic_pin.sweeps import examples, missing_message
from elastic_pin.sweeps.progress import SweepProgress

GRID = {"x": [1.0, 2.0, 3.0], "name": ["a", "bcd"]}


def same_bits(a, b) -> None:
    """Two datasets with the same variables, coordinates, dtypes and bits."""
    assert set(a.variables) == set(b.variables)
    for key in a.variables:
        assert a[key].dims == b[key].dims, key
        assert a[key].dtype == b[key].dtype, key
        assert np.array_equal(a[key].values, b[key].values, equal_nan=a[key].dtype.kind == "f")


def test_outer_product_order_coordinates_arrays_and_a_failing_point(
    capsys: pytest.CaptureFixture[str],
) -> None:
    ds = ep.sweep(sweep_points.arithmetic, GRID, workers=1)
    assert list(ds.sizes.items()) == [("x", 3), ("name", 2), ("table_dim0", 2), ("table_dim1", 3)]
    assert ds["x"].values.tolist() == [1.0, 2.0, 3.0]
    assert ds["name"].values.tolist() == ["a", "bcd"]
    assert ds["status"].values.tolist() == [["ok", "ok"], ["error", "error"], ["ok", "ok"]]
    assert ds["error"].values[1, 0] == "ValueError: no point at x = 2.0"
    assert ds["error"].values[0, 0] == ""
    # x = 2 failed: NaN there, the other points kept with their exact values; the integer
    # output becomes float64 to hold the NaN, the string output is "".
    assert ds["total"].values.tolist()[0] == [2.0, 4.0] and ds["total"].values[2, 1] == 6.0
    assert np.isnan(ds["total"].values[1]).all() and np.isnan(ds["table"].values[1]).all()
    assert np.array_equal(ds["table"].values[2, 1], np.arange(6.0).reshape(2, 3) * 3.0)
    assert ds["count"].dtype == np.float64 and ds["count"].values[0].tolist() == [1.0, 3.0]
    assert ds["label"].values.tolist() == [["a-1", "bcd-1"], ["", ""], ["a-3", "bcd-3"]]
    assert ds.attrs["run"] == "sweep_points:arithmetic"
    frame = ds[["total", "count", "status"]].to_dataframe()
    assert frame.index.names == ["x", "name"] and len(frame) == 6
    assert frame.loc[(3.0, "bcd"), "total"] == 6.0
    err = capsys.readouterr().err
    assert "6/6 points, 2 failed, done in" in err


def test_dtypes_are_kept_when_no_point_fails() -> None:
    ds = ep.sweep(sweep_points.arithmetic, {"x": [1.0, 3.0], "name": ["ab"]}, workers=1)
    assert ds["count"].dtype.kind == "i" and ds["count"].values.tolist() == [[2], [2]]
    assert (ds["status"] == "ok").all()


def test_processes_give_the_in_process_bits_and_the_thread_budget(
    capsys: pytest.CaptureFixture[str],
) -> None:
    one = ep.sweep(sweep_points.arithmetic, GRID, workers=1, progress=False)
    two = ep.sweep(sweep_points.arithmetic, GRID, workers=2, progress=False)
    same_bits(one, two)
    ds = ep.sweep(sweep_points.threads, {"x": [0.0, 1.0, 2.0, 3.0]}, workers=2, threads_per_run=3)
    assert ds["threads"].values.tolist() == [3, 3, 3, 3]
    assert 1 <= len(set(ds["pid"].values.tolist())) <= 2
    assert sys.modules["os"].getpid() not in ds["pid"].values.tolist()
    err = capsys.readouterr().err
    assert err.count("sweep [") >= 2 and "4/4 points, 0 failed" in err


def test_outputs_unlike_the_first_points_are_error_points() -> None:
    ds = ep.sweep(sweep_points.ragged, {"x": [2.0, 3.0]}, workers=1, progress=False)
    assert ds["status"].values.tolist() == ["ok", "error"]
    assert "InvalidArgument: the run returned outputs {v: (3,) float64}" in ds["error"].values[1]
    assert ds["v"].shape == (2, 2) and np.isnan(ds["v"].values[1]).all()
    clash = ep.sweep(lambda x: {"x": x}, {"x": [1.0]}, workers=1, progress=False)
    assert clash["error"].values[0] == (
        "InvalidArgument: outputs ['x'] have the names of grid parameters"
    )


def _local_function(x: float) -> dict[str, float]:
    return {"x": x}


def test_a_run_the_workers_cannot_receive_is_refused() -> None:
    def inner(x: float) -> dict[str, float]:
        return {"x": x}

    with pytest.raises(ep.InvalidArgument, match=r"<lambda>.*define it at the top level"):
        ep.sweep(lambda x: {"x": x}, {"x": [1.0]}, workers=2)
    with pytest.raises(ep.InvalidArgument, match=r"inner cannot be sent.*top level of an"):
        ep.sweep(inner, {"x": [1.0]}, workers=2)
    # In this process any callable runs.
    ds = ep.sweep(lambda x: {"y": 2 * x}, {"x": [1.0, 2.0]}, workers=1, progress=False)
    assert ds["y"].values.tolist() == [2.0, 4.0]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"grid": {}}, "`grid` must be a non-empty mapping"),
        ({"grid": {"x": [[1.0, 2.0]]}}, r"`grid\['x'\]` must be a non-empty 1-D"),
        ({"grid": {"x": [1.0, 1.0]}}, r"repeats a value"),
        ({"grid": {"x": [float("nan")]}}, r"holds NaN"),
        ({"grid": {"status": [1.0]}}, r"name 'status' must be a Python identifier other"),
        ({"grid": {"x": [1.0]}, "workers": 0}, r"`workers` must be a positive integer, got 0"),
        ({"grid": {"x": [1.0]}, "threads_per_run": 1.5}, r"`threads_per_run` must be a pos"),
        ({"grid": {"x": [1.0]}, "client": 3}, r"`client` must be a distributed.Client"),
    ],
)
def test_invalid_arguments(kwargs: dict, match: str) -> None:
    with pytest.raises(ep.InvalidArgument, match=match):
        ep.sweep(sweep_points.threads, **kwargs)


def test_without_the_extra_the_error_says_what_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "xarray", None)
    with pytest.raises(ep.MissingDependency, match=r'pip install "elastic-pin\[sweep\]"'):
        ep.sweep(sweep_points.threads, {"x": [1.0]}, workers=1)


def test_on_python_3_10_the_error_says_the_extra_needs_3_11() -> None:
    exc = ImportError("No module named 'xarray'")
    old = missing_message("xarray", exc, (3, 10, 13))
    assert old.endswith(
        '(pip install "elastic-pin[sweep]") needs Python 3.11 or newer; this is Python 3.10.13'
    )
    assert missing_message("xarray", exc, (3, 11, 7)).endswith(
        'install the extra: pip install "elastic-pin[sweep]"'
    )


def calls(log: Path) -> list[str]:
    return log.read_text().splitlines() if log.exists() else []


def test_store_writes_points_and_a_rerun_skips_them(tmp_path: Path) -> None:
    store, log = tmp_path / "sweep.zarr", tmp_path / "calls.txt"
    run = functools.partial(sweep_points.logged, log=str(log))
    first = ep.sweep(run, GRID, store=store, workers=2, progress=False)
    assert len(calls(log)) == 6
    stored = sorted(int(p.name) for p in (store / "points").iterdir() if p.is_dir())
    assert stored == [0, 1, 4, 5]  # C order: x = 2 (flat 2, 3) failed and is not stored
    # An interrupted write leaves a partial group, which is ignored and removed.
    (store / "points" / ".partial-2-deadbeef").mkdir()
    second = ep.sweep(run, GRID, store=store, workers=1, progress=False)
    assert calls(log)[6:] == ["2.0 a", "2.0 bcd"]  # only the failed points ran again
    same_bits(first, second)
    assert not list((store / "points").glob(".partial-*"))
    # Everything stored: nothing runs, the stored bits come back.
    ds = ep.sweep(run, {"x": [1.0, 3.0], "name": ["a", "bcd"]}, store=tmp_path / "b")
    again = ep.sweep(run, {"x": [1.0, 3.0], "name": ["a", "bcd"]}, store=tmp_path / "b")
    assert len(calls(log)) == 12
    same_bits(ds, again)
    assert again["count"].dtype.kind == "i" and again["label"].values[1, 1] == "bcd-3"


def test_a_store_of_another_sweep_is_refused(tmp_path: Path) -> None:
    store = tmp_path / "sweep.zarr"
    ep.sweep(sweep_points.threads, {"x": [1.0, 2.0]}, store=store, workers=1, progress=False)
    with pytest.raises(ep.InvalidArgument, match=r"holds another sweep .*grid \{'x': \[1.0, 2.0"):
        ep.sweep(sweep_points.threads, {"x": [1.0, 2.5]}, store=store, workers=1)
    with pytest.raises(ep.InvalidArgument, match=r"run sweep_points:threads.*run sweep_points:r"):
        ep.sweep(sweep_points.ragged, {"x": [1.0, 2.0]}, store=store, workers=1)
    logged = functools.partial(sweep_points.logged, log=str(tmp_path / "a.txt"))
    ep.sweep(logged, {"x": [1.0]}, store=tmp_path / "p", workers=1, progress=False)
    with pytest.raises(ep.InvalidArgument, match=r"run sweep_points:logged\(log='.*a.txt'\)"):
        elsewhere = functools.partial(sweep_points.logged, log=str(tmp_path / "b.txt"))
        ep.sweep(elsewhere, {"x": [1.0]}, store=tmp_path / "p", workers=1)
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(ep.InvalidArgument, match=r"folder with other content"):
        ep.sweep(sweep_points.threads, {"x": [1.0]}, store=other, workers=1)
    assert (other / "notes.txt").read_text() == "mine"


def test_progress_reports_points_failures_and_time_left() -> None:
    class Stream:
        def __init__(self) -> None:
            self.text = ""

        def write(self, s: str) -> None:
            self.text += s

        def flush(self) -> None:
            pass

        def isatty(self) -> bool:
            return False

    now = [0.0]
    stream = Stream()
    bar = SweepProgress(10, skipped=2, stream=stream, clock=lambda: now[0])  # type: ignore[arg-type]
    bar.start()
    now[0] = 4.0
    bar.advance(True)
    bar.advance(False)  # two points in 4 s: 6 left take 12 s
    lines = stream.text.splitlines()
    assert lines[-1].endswith("4/10 points (2 from the store), 1 failed, 12 s left"), lines
    silent = Stream()
    quiet = SweepProgress(3, stream=silent, enabled=False)  # type: ignore[arg-type]
    quiet.start()
    quiet.advance(True)
    assert silent.text == ""


# -- Dask --------------------------------------------------------------------------------------
SIM_GRID = {"K_P": [-50.0, 150.0], "step": [0.05, 0.1, 0.2]}


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    start = time.monotonic()
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as local:
        print(f"LocalCluster started in {time.monotonic() - start:.1f} s", file=sys.stderr)
        yield local


def test_dask_cluster_gives_the_local_bits(cluster) -> None:
    from distributed import Client

    start = time.monotonic()
    local = ep.sweep(examples.two_link_step, SIM_GRID, workers=2, progress=False)
    with Client(cluster) as client:
        on_dask = ep.sweep(examples.two_link_step, SIM_GRID, client=client, progress=False)
        budget = ep.sweep(
            sweep_points.threads, {"x": [0.0, 1.0]}, client=client, threads_per_run=2
        )
    by_address = ep.sweep(
        examples.two_link_step, SIM_GRID, client=cluster.scheduler_address, progress=False
    )
    print(f"three sweeps in {time.monotonic() - start:.1f} s", file=sys.stderr)
    same_bits(local, on_dask)
    same_bits(local, by_address)
    # K_P = -50 is refused by JointPD: error points, the same message everywhere.
    assert local["status"].values.tolist() == [["error"] * 3, ["ok"] * 3]
    assert local["error"].values[0, 0].startswith("InvalidArgument: ")
    assert local["success"].values[1].tolist() == [1.0, 1.0, 1.0]
    # A real simulation: the larger step ends further from its target after 0.2 s.
    error = local["link_error"].values[1]
    assert 0.0 < error[0] < error[1] < error[2]
    assert budget["threads"].values.tolist() == [2, 2]


def test_an_address_without_a_scheduler_is_refused() -> None:
    pytest.importorskip("distributed")
    with pytest.raises(ep.InvalidArgument, match=r"`client` 'tcp://127.0.0.1:9'.*no Dask sched"):
        from elastic_pin.sweeps import dask_runner

        dask_runner.CONNECT_TIMEOUT, saved = 1.0, dask_runner.CONNECT_TIMEOUT
        try:
            ep.sweep(sweep_points.threads, {"x": [1.0]}, client="tcp://127.0.0.1:9")
        finally:
            dask_runner.CONNECT_TIMEOUT = saved
