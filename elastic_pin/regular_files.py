"""Files a caller names: read within bounds (regular files only, sizes capped), written only
where a regular file can be.

A path can name a device (``/dev/zero`` reads without end), a FIFO (opening it blocks), a
directory or a socket. :func:`open_regular` refuses each from ``os.stat`` before the file is
opened (symbolic links followed), so that a FIFO or a device is never opened, and checks the
opened descriptor again with ``os.fstat``, so that a file swapped in between is caught; it also
bounds the file's size. :func:`read_bounded` reads such a file whole, at most the bound, and
refuses one that grew while it was read. Every file the library reads from a caller's path
goes through here: URDFs (:func:`~elastic_pin.urdf_source.read_urdf`), robot parameter files
(:func:`~elastic_pin.robot_schema.read_robot_file`), Collada meshes
(:func:`~elastic_pin.mesh_files.check_mesh`) and saved results
(:func:`~elastic_pin.simulation.record.storage.load_result`). Each caller names the file its own
way and raises its own error class (``URDFError``, ``ParameterFileError``, ``InvalidArgument``).
Every file the library writes to a caller's path (saved results, exported viewer pages, plots)
is checked first by :func:`output_path`, before any work is done (a folder, a device or a FIFO,
or a path under a file is refused, naming the path), and its missing folders are made by
:func:`make_parent`.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

from .errors import InvalidArgument

__all__ = [
    "describe_path",
    "file_kind",
    "make_parent",
    "open_regular",
    "output_path",
    "read_bounded",
]


def file_kind(mode: int) -> str | None:
    """What a file of ``st_mode`` ``mode`` is when it is not a regular file (``None`` when it
    is one): ``"a directory"``, ``"a character device"``, ``"a FIFO (named pipe)"``, ..."""
    if stat.S_ISREG(mode):
        return None
    kinds = (
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISSOCK, "a socket"),
    )
    return next((text for test, text in kinds if test(mode)), "not a regular file")


def describe_path(path: str | os.PathLike[str]) -> str:
    """``path`` quoted for a message, with where it leads when it is a symbolic link."""
    real = os.path.realpath(path)
    if real == os.path.abspath(path):
        return repr(str(path))
    return f"{str(path)!r} (→ {real!r})"


def _check(
    info: os.stat_result,
    label: str,
    max_size: int,
    limit: str,
    error: Callable[[str], Exception],
) -> None:
    kind = file_kind(info.st_mode)
    if kind is not None:
        raise error(f"{label} is {kind}, not a regular file")
    if info.st_size > max_size:
        raise error(f"{label} has {info.st_size} bytes, over {limit}")


def open_regular(
    path: str | os.PathLike[str],
    max_size: int,
    *,
    label: str,
    limit: str,
    error: Callable[[str], Exception] = InvalidArgument,
    expected: str | None = None,
) -> BinaryIO:
    """``path`` opened for reading in binary, refused unless it is a regular file of at most
    ``max_size`` bytes, checked on the path before it is opened and on the descriptor after.

    Args:
        path: The file.
        max_size: Largest size accepted [bytes].
        label: How the messages name the file, e.g. ``"URDF file /a/b.urdf"``.
        limit: How the messages name the bound, e.g. ``"`max_file_size` = 1000 bytes (raise
            it to read a larger file)"``.
        error: Makes the exception to raise from a message.
        expected: What the file should be (``"a saved elastic-pin result"``), for the message
            when it does not exist.

    Raises:
        Exception: ``error(message)``: the file does not exist, cannot be read, is not a
            regular file, or is larger than ``max_size``.
    """
    try:
        _check(os.stat(path), label, max_size, limit, error)
        flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
        fd = os.open(path, flags | getattr(os, "O_BINARY", 0))
    except FileNotFoundError:
        what = f" is not {expected}: it" if expected else ""
        raise error(f"{label}{what} does not exist") from None
    except OSError as exc:
        raise error(f"{label} cannot be read: {exc}") from exc
    try:
        _check(os.fstat(fd), label, max_size, limit, error)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_bounded(
    path: str | os.PathLike[str],
    max_size: int,
    *,
    label: str,
    limit: str,
    error: Callable[[str], Exception] = InvalidArgument,
) -> bytes:
    """The bytes of the regular file ``path`` (:func:`open_regular`), at most ``max_size``.

    A file that grows past ``max_size`` while it is read is refused too.

    Args:
        path: The file.
        max_size: Largest size accepted [bytes].
        label: How the messages name the file.
        limit: How the messages name the bound.
        error: Makes the exception to raise from a message.

    Raises:
        Exception: ``error(message)``, as :func:`open_regular`, or when the file grew past
            the bound while it was read.
    """
    with open_regular(Path(path), max_size, label=label, limit=limit, error=error) as file:
        try:
            data = file.read(max_size + 1)
        except OSError as exc:
            raise error(f"{label} cannot be read: {exc}") from exc
    if len(data) > max_size:
        raise error(f"{label} grew while it was read, over {limit}")
    return data


def output_path(path: object, example: str = "out.dat") -> Path:
    """``path`` as a file to write, checked before any work is done.

    Refused: a name that is not a str or path, or is empty; a folder (or a name ending with a
    separator); an existing file that is not a regular file (a FIFO or a device is never
    replaced); a path under something that is not a folder. Missing folders are allowed: the
    writer makes them (:func:`make_parent`).

    Args:
        path: The file to write.
        example: A file name to suggest in the message when ``path`` is a folder.

    Returns:
        ``path`` as a :class:`~pathlib.Path` (``~`` expanded).

    Raises:
        InvalidArgument: ``path`` cannot become a regular file; the message names it.
    """
    try:
        raw = os.fspath(path)  # type: ignore[call-overload]
    except TypeError:
        raise InvalidArgument(
            f"`path` must be a str or os.PathLike, got {type(path).__name__}"
        ) from None
    if not isinstance(raw, str) or not raw:
        raise InvalidArgument(f"`path` must be a non-empty file name, got {raw!r}")
    out = Path(raw).expanduser()
    if raw.endswith(("/", os.sep)) or out.is_dir():
        raise InvalidArgument(
            f"`path` {raw!r} is a directory: name the file to write in it, e.g. "
            f"{str(out / example)!r}"
        )
    try:
        kind = file_kind(os.stat(out).st_mode)
    except (FileNotFoundError, NotADirectoryError):  # missing, or under a file: see below
        kind = None
    except OSError as exc:
        raise InvalidArgument(f"`path` {str(out)!r} cannot be written: {exc}") from exc
    if kind is not None:
        raise InvalidArgument(f"`path` {str(out)!r} is {kind}, not a regular file; not replaced")
    for folder in out.parents:
        if folder.is_dir():
            break
        if folder.exists() or folder.is_symlink():
            raise InvalidArgument(
                f"`path` {str(out)!r} lies under {str(folder)!r}, which is not a folder"
            )
    return out


def make_parent(out: Path) -> None:
    """Make the missing folders above ``out`` (a path :func:`output_path` accepted).

    Raises:
        InvalidArgument: A folder cannot be made; the message names ``out``.
    """
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InvalidArgument(
            f"`path` {str(out)!r} cannot be written: its folder {str(out.parent)!r} cannot be "
            f"made ({exc})"
        ) from exc
