"""A sweep store with one point tampered with on disk: the rerun completes, that point is an
error point whose message names it and the problem, the other points come back bit for bit,
and the next rerun computes the tampered point again."""

from __future__ import annotations

import functools
import json
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("zarr", reason="the sweep extra (Python 3.11+)")
import sweep_points

import elastic_pin as ep

GRID = {"x": [1.0, 3.0, 4.0], "name": ["a", "bcd"]}
#: The point tampered with: flat index 1 is x = 1.0, name = "bcd" (C order).
POINT = 1
METADATA = ("zarr.json", ".zarray", ".zattrs", ".zgroup")


def chunk(array: Path) -> Path:
    """The one chunk file of a stored output (zarr 3: ``c/0``, zarr 2: ``0``)."""
    (found,) = [p for p in array.rglob("*") if p.is_file() and p.name not in METADATA]
    return found


def edit_metadata(array: Path, edit: Callable[[dict], None]) -> None:
    """Apply ``edit`` to the JSON metadata document of a stored output."""
    path = array / "zarr.json" if (array / "zarr.json").exists() else array / ".zarray"
    meta = json.loads(path.read_text())
    edit(meta)
    path.write_text(json.dumps(meta))


def garbage(point: Path) -> None:
    chunk(point / "table").write_bytes(b"not a compressed chunk")


def flipped_bit(point: Path) -> None:
    path = chunk(point / "table")
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x10
    path.write_bytes(bytes(data))


def missing_chunk(point: Path) -> None:
    chunk(point / "total").unlink()


def missing_array(point: Path) -> None:
    shutil.rmtree(point / "total")


def other_dtype(point: Path) -> None:
    def edit(meta: dict) -> None:
        meta["data_type" if "data_type" in meta else "dtype"] = (
            "float32" if "data_type" in meta else "<f4"
        )

    edit_metadata(point / "table", edit)


def other_shape(point: Path) -> None:
    def edit(meta: dict) -> None:
        meta["shape"] = [5]

    edit_metadata(point / "table", edit)


def other_layout(point: Path) -> None:
    path = point / "zarr.json" if (point / "zarr.json").exists() else point / ".zattrs"
    meta = json.loads(path.read_text())
    attrs = meta.get("attributes", meta)
    attrs["outputs"]["table"][0] = [3, 2]
    path.write_text(json.dumps(meta))


def broken_group(point: Path) -> None:
    for name in ("zarr.json", ".zattrs"):
        if (point / name).exists():
            (point / name).write_text("{")


CASES = [
    (garbage, "cannot be read: "),
    (flipped_bit, "cannot be read: "),
    (missing_chunk, "output 'total' has lost its data (a chunk file is missing)"),
    (missing_array, "cannot be read: "),
    (other_dtype, "output 'table' is stored with dtype float32 and shape (6,), its attributes"),
    (other_shape, "output 'table' is stored with dtype float64 and shape (5,), its attributes"),
    (other_layout, "its outputs have the shapes and dtypes"),
    (broken_group, "cannot be read: "),
]


@pytest.mark.parametrize(("tamper", "problem"), CASES, ids=[c[0].__name__ for c in CASES])
def test_a_tampered_point_fails_alone_and_runs_again_next_time(
    tmp_path: Path, tamper: Callable[[Path], None], problem: str
) -> None:
    store, log = tmp_path / "sweep.zarr", tmp_path / "calls.txt"
    run = functools.partial(sweep_points.logged, log=str(log))
    first = ep.sweep(run, GRID, store=store, workers=1, progress=False)
    assert (first["status"].values == "ok").all() and len(log.read_text().splitlines()) == 6
    tamper(store / "points" / str(POINT))

    second = ep.sweep(run, GRID, store=store, workers=1, progress=False)
    assert len(log.read_text().splitlines()) == 6  # nothing ran: the rest came from the store
    status, error = second["status"].values.reshape(-1), second["error"].values.reshape(-1)
    assert status.tolist() == ["ok"] * POINT + ["error"] + ["ok"] * (5 - POINT)
    message = str(error[POINT])
    assert message.startswith(f"InvalidArgument: `store` {str(store)!r}: stored point 1 ")
    assert "(x=1.0, name='bcd') cannot be read" in message and problem in message
    assert message.endswith(", the next sweep with this store runs it")
    assert not any(error[i] for i in range(6) if i != POINT)
    for key in ("total", "table", "count", "label"):
        got = second[key].values.reshape(6, -1)
        want = first[key].values.reshape(6, -1)
        keep = [i for i in range(6) if i != POINT]
        if got.dtype.kind == "f" and want.dtype.kind != "f":
            want = want.astype(got.dtype)  # an integer output holds NaN now
        assert np.array_equal(got[keep], want[keep]), key
    assert np.isnan(second["total"].values.reshape(-1)[POINT])
    # Moved aside, kept for a look; the next sweep runs the point again.
    (aside,) = (store / "points").glob(f".unreadable-{POINT}-*")
    assert aside.name in message
    third = ep.sweep(run, GRID, store=store, workers=1, progress=False)
    assert log.read_text().splitlines()[6:] == ["1.0 bcd"]
    for key in first.variables:
        assert np.array_equal(third[key].values, first[key].values), key


def test_a_folder_of_no_grid_point_is_ignored(tmp_path: Path) -> None:
    store = tmp_path / "sweep.zarr"
    first = ep.sweep(sweep_points.arithmetic, GRID, store=store, workers=1, progress=False)
    shutil.copytree(store / "points" / "0", store / "points" / "99")
    again = ep.sweep(sweep_points.arithmetic, GRID, store=store, workers=1, progress=False)
    assert (again["status"].values == "ok").all()
    assert np.array_equal(again["table"].values, first["table"].values)


def test_outputs_of_zeros_read_back_from_the_store(tmp_path: Path) -> None:
    # zarr leaves out chunks of the fill value unless told otherwise: those are written too,
    # so that a missing chunk means a loss, not zeros.
    store, grid = tmp_path / "sweep.zarr", {"x": [0.0], "name": ["a"]}
    first = ep.sweep(sweep_points.arithmetic, grid, store=store, workers=1, progress=False)
    assert not first["table"].values.any()
    again = ep.sweep(sweep_points.arithmetic, grid, store=store, workers=1, progress=False)
    assert again["status"].values.tolist() == [["ok"]]
    assert np.array_equal(again["table"].values, first["table"].values)
