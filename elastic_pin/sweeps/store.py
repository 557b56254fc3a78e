"""A sweep's finished points on disk, as one zarr store, so that a rerun skips them.

Layout of the store (a directory): a zarr group whose attribute ``elastic_pin_sweep`` records
the format version, the run function's name and the grid (name → values), and a subgroup
``points`` with one group per finished point, named by its flat index (C order of the grid),
holding one zarr array per numeric output (flattened; its shape and dtype in the group's
attributes) and the string outputs as attributes. A point is written under a temporary name
and renamed into place when complete, so an interrupted sweep leaves each point either whole
or absent (leftover temporary groups are removed when the store is opened again). Only
successful points are stored: a failed point is run again by the next sweep.
"""

from __future__ import annotations

import json
import os
import shutil
import uuid
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InvalidArgument
from .grid import Grid, Layout, Outcome, layout_of

__all__ = ["FORMAT_VERSION", "PointStore"]

#: Version of the store layout written in its attributes.
FORMAT_VERSION = 1
_KEY = "elastic_pin_sweep"
_PARTIAL = ".partial-"


def _zarr() -> Any:
    import zarr

    return zarr


class PointStore:
    """The finished points of one sweep in a zarr store (created if absent).

    Args:
        path: The store's directory.
        grid: The sweep's grid.
        run: The run function's name (``module:qualname``).

    Attributes:
        path: The store's directory.
        grid: The grid it belongs to.

    Raises:
        InvalidArgument: ``path`` exists but is not a sweep store (a file, or a folder with
            other content), or it is the store of a different grid or run function (the
            message shows both), or of another format version.
    """

    def __init__(self, path: str | os.PathLike[str], grid: Grid, run: str) -> None:
        zarr = _zarr()
        self.path = Path(path)
        self.grid = grid
        identity = {"version": FORMAT_VERSION, "run": run, "grid": grid.spec()}
        if self.path.exists() and not self.path.is_dir():
            raise InvalidArgument(f"`store` {str(self.path)!r} is a file, not a folder")
        if self.path.is_dir() and any(self.path.iterdir()):
            try:
                root = zarr.open_group(str(self.path), mode="r")
                found = root.attrs.get(_KEY)
            except Exception:
                found = None
            if found is None:
                raise InvalidArgument(
                    f"`store` {str(self.path)!r} is a folder with other content, not a sweep "
                    "store; give an empty or new folder"
                )
            if json.loads(json.dumps(found)) != json.loads(json.dumps(identity)):
                raise InvalidArgument(
                    f"`store` {str(self.path)!r} holds another sweep (run {found.get('run')}, "
                    f"grid {found.get('grid')}, version {found.get('version')}), not this one "
                    f"(run {run}, grid {identity['grid']}); use a new folder for this sweep"
                )
        else:
            root = zarr.open_group(str(self.path), mode="w")
            root.attrs[_KEY] = identity
            zarr.open_group(str(self.path / "points"), mode="w")
        self._points = self.path / "points"
        for leftover in self._points.glob(_PARTIAL + "*"):
            shutil.rmtree(leftover, ignore_errors=True)

    def done(self) -> list[int]:
        """Flat indices of the points stored, ascending."""
        return sorted(
            int(p.name) for p in self._points.iterdir() if p.is_dir() and p.name.isdigit()
        )

    def read(self, index: int) -> Outcome:
        """The stored outcome of point ``index`` (status ``"ok"``)."""
        zarr = _zarr()
        group_path = self._points / str(index)
        attrs = dict(zarr.open_group(str(group_path), mode="r").attrs)
        values: dict[str, np.ndarray] = {}
        for key, (shape, dtype) in attrs["outputs"].items():
            if dtype == "str":
                values[key] = np.array(attrs["strings"][key])
            else:
                flat = zarr.open_array(str(group_path / key), mode="r")[...]
                values[key] = np.asarray(flat, dtype=dtype).reshape(shape)
        return Outcome("ok", "", values)

    def write(self, index: int, outcome: Outcome) -> None:
        """Store a successful point (whole, or not at all: see the module docstring)."""
        zarr = _zarr()
        layout: Layout = layout_of(outcome.values)
        partial = self._points / f"{_PARTIAL}{index}-{uuid.uuid4().hex[:8]}"
        group = zarr.open_group(str(partial), mode="w")
        strings = {}
        for key, value in outcome.values.items():
            if value.dtype.kind == "U":
                strings[key] = str(value)
                continue
            flat = value.reshape(-1)
            array = zarr.open_array(
                str(partial / key),
                mode="w",
                shape=flat.shape,
                chunks=(max(1, flat.size),),
                dtype=flat.dtype,
            )
            array[...] = flat
        group.attrs.update(
            {
                "point": self.grid.point(index),
                "outputs": {k: [list(s), d] for k, (s, d) in layout.items()},
                "strings": strings,
            }
        )
        final = self._points / str(index)
        if final.exists():
            shutil.rmtree(final)
        os.replace(partial, final)

    def layout(self) -> Layout | None:
        """The outputs' shapes and dtypes recorded by the first stored point, if any."""
        done = self.done()
        if not done:
            return None
        return layout_of(self.read(done[0]).values)
