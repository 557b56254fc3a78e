"""A sweep's finished points on disk, as one zarr store, so that a rerun skips them.

Layout of the store (a directory): a zarr group whose attribute ``elastic_pin_sweep`` records
the format version, the run function's name and the grid (name → values), and a subgroup
``points`` with one group per finished point, named by its flat index (C order of the grid),
holding one zarr array per numeric output (flattened; its shape and dtype in the group's
attributes; compressed with a checksum, so that a corrupted chunk cannot be read as other
numbers) and the string outputs as attributes. A point is written under a temporary name
and renamed into place when complete, so an interrupted sweep leaves each point either whole
or absent (leftover temporary groups are removed when the store is opened again). Only
successful points are stored: a failed point is run again by the next sweep. A stored point
that cannot be read back as the point it should hold (a file deleted or corrupted, a dtype or
shape changed on disk) is moved aside as ``points/.unreadable-<index>-<tag>``, kept for
inspection, and so is run again by the next sweep.
"""

from __future__ import annotations

import json
import math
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
_UNREADABLE = ".unreadable-"
# The attribute of a stored point whose every chunk was written (a missing one is a loss).
_ALL_CHUNKS = "all_chunks"


def _zarr() -> Any:
    import zarr

    return zarr


def _create_array(zarr: Any, path: Path, flat: np.ndarray) -> Any:
    """A new zarr array for ``flat``, in one chunk, compressed with a checksum (a corrupted
    chunk is then an error when read, not other numbers); zarr 3 or 2."""
    shape, chunks = flat.shape, (max(1, flat.size),)
    if hasattr(zarr, "create_array"):  # zarr 3
        codec = zarr.codecs.ZstdCodec(level=0, checksum=True)
        return zarr.create_array(
            str(path),
            shape=shape,
            chunks=chunks,
            dtype=flat.dtype,
            compressors=codec,
            config={"write_empty_chunks": True},  # zeros too: a missing chunk is then a loss
        )
    from numcodecs import Zstd

    return zarr.open_array(
        str(path),
        mode="w",
        shape=shape,
        chunks=chunks,
        dtype=flat.dtype,
        compressor=Zstd(level=0, checksum=True),
        write_empty_chunks=True,
    )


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
        """Flat indices of the points stored, ascending (folders of the grid's points only)."""
        return sorted(
            int(p.name)
            for p in self._points.iterdir()
            if p.is_dir() and p.name.isdigit() and int(p.name) < self.grid.size
        )

    def read(self, index: int) -> Outcome:
        """The stored outcome of point ``index`` (status ``"ok"``).

        Raises:
            InvalidArgument: The point's folder cannot be read as the point this store holds
                (a file missing or corrupt, attributes, a dtype or a shape changed on disk);
                the message names the point and the problem.
        """
        try:
            return Outcome("ok", "", self._read(index))
        except Exception as exc:
            raise self.unreadable(index, f"{type(exc).__name__}: {exc}") from exc

    def unreadable(self, index: int, problem: str) -> InvalidArgument:
        """The error saying that stored point ``index`` cannot be used, and why."""
        where = ", ".join(f"{k}={v!r}" for k, v in self.grid.point(index).items())
        return InvalidArgument(
            f"`store` {str(self.path)!r}: stored point {index} ({where}) cannot be read: {problem}"
        )

    def _read(self, index: int) -> dict[str, np.ndarray]:
        zarr = _zarr()
        group_path = self._points / str(index)
        attrs = dict(zarr.open_group(str(group_path), mode="r").attrs)
        if json.loads(json.dumps(attrs.get("point"))) != self.grid.point(index):
            raise ValueError(f"it records the point {attrs.get('point')!r}")
        outputs, strings = attrs["outputs"], attrs["strings"]
        values: dict[str, np.ndarray] = {}
        for key, (shape, dtype) in outputs.items():
            shape = tuple(int(s) for s in shape)
            if dtype == "str":
                if not isinstance(strings[key], str):
                    raise ValueError(f"string output {key!r} holds {strings[key]!r}")
                values[key] = np.array(strings[key])
                continue
            array = zarr.open_array(str(group_path / key), mode="r")
            if array.dtype != np.dtype(dtype) or array.shape != (math.prod(shape),):
                raise ValueError(
                    f"output {key!r} is stored with dtype {array.dtype} and shape "
                    f"{array.shape}, its attributes say {np.dtype(dtype)} and {shape}"
                )
            # zarr reads a missing chunk as zeros; points stored before every chunk was
            # written (zeros were left out) say nothing of theirs.
            if attrs.get(_ALL_CHUNKS) and array.nchunks_initialized != array.nchunks:
                raise ValueError(f"output {key!r} has lost its data (a chunk file is missing)")
            values[key] = np.asarray(array[...]).reshape(shape)
        return values

    def set_aside(self, index: int) -> Path:
        """Move the folder of stored point ``index`` out of the way (it no longer counts as
        stored, so the next sweep runs the point again); returns where it went."""
        target = self._points / f"{_UNREADABLE}{index}-{uuid.uuid4().hex[:8]}"
        os.replace(self._points / str(index), target)
        return target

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
            array = _create_array(zarr, partial / key, flat)
            array[...] = flat
        group.attrs.update(
            {
                "point": self.grid.point(index),
                "outputs": {k: [list(s), d] for k, (s, d) in layout.items()},
                "strings": strings,
                _ALL_CHUNKS: True,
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
