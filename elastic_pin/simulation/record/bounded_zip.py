"""Reading a zip file from anywhere within bounds: regular files only, sizes capped, no pickle.

The file is opened with :func:`~elastic_pin.regular_files.open_regular` (regular files only,
checked before and after opening, its size bounded). :class:`BoundedArchive` reads a member
only when the size its central directory declares is within a bound, and stops decompressing
at that size (a zip bomb, or a header that understates its member, is refused naming the
member); the bytes read from all members together are bounded too, and so are the member count
and the central directory's size, before the directory is parsed. :func:`read_npy` parses a
``.npy`` member without pickle, checking its header's shape against the bytes before anything
of that shape is allocated.
"""

from __future__ import annotations

import io
import math
import os
import struct
import zipfile
import zlib
from pathlib import Path
from typing import BinaryIO

import numpy as np

from ...errors import InvalidArgument
from ...regular_files import describe_path, open_regular

__all__ = [
    "MAX_DIRECTORY_SIZE",
    "MAX_MEMBERS",
    "BoundedArchive",
    "directory_extent",
    "positive_size",
    "read_npy",
]

# Decompressed bytes read from a member at a time.
_CHUNK = 1 << 20
#: Most members a :class:`BoundedArchive` accepts, and the largest central directory [bytes]:
#: checked from the end-of-directory record before the directory is parsed (each member
#: costs Python objects, so a file of tiny entries would otherwise fill the memory).
MAX_MEMBERS = 1024
MAX_DIRECTORY_SIZE = 16 << 20
_EOCD = struct.Struct("<4s4H2LH")  # end of central directory record
_ZIP64_LOCATOR = struct.Struct("<4sLQL")
_ZIP64_EOCD = struct.Struct("<4sQ2H2L4Q")


def positive_size(name: str, value: object) -> int:
    """``value`` as a positive number of bytes (argument ``name``).

    Raises:
        InvalidArgument: Not a positive integer.
    """
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value <= 0:
        raise InvalidArgument(f"`{name}` must be a positive number of bytes, got {value!r}")
    return int(value)


def directory_extent(fh: BinaryIO) -> tuple[int, int] | None:
    """The member count and the size [bytes] of the central directory that the end record of
    the zip file ``fh`` declares (its zip64 record when it has one), read from the file's last
    64 kB; ``None`` when there is no end record (not a zip file)."""
    fh.seek(0, os.SEEK_END)
    size = fh.tell()
    tail_start = max(0, size - (_EOCD.size + 0xFFFF))
    fh.seek(tail_start)
    tail = fh.read()
    at = tail.rfind(b"PK\x05\x06")
    if at < 0 or len(tail) - at < _EOCD.size:
        return None
    fields = _EOCD.unpack_from(tail, at)
    count, directory = fields[4], fields[5]
    locator = at - _ZIP64_LOCATOR.size
    if locator >= 0 and tail[locator : locator + 4] == b"PK\x06\x07":
        offset = _ZIP64_LOCATOR.unpack_from(tail, locator)[2]
        fh.seek(offset)
        record = fh.read(_ZIP64_EOCD.size)
        if len(record) == _ZIP64_EOCD.size and record[:4] == b"PK\x06\x06":
            zip64 = _ZIP64_EOCD.unpack(record)
            count, directory = zip64[7], zip64[8]
    fh.seek(0)
    return count, directory


class BoundedArchive:
    """A zip file opened with :func:`~elastic_pin.regular_files.open_regular`, its members
    read within bounds.

    Use it as a context manager (``with BoundedArchive(path, ...) as archive:``).

    Args:
        source: The file.
        max_file_size: Largest file accepted, and the most bytes decompressed from all its
            members together [bytes].
        what: What the file should be (``"a saved elastic-pin result"``), for the messages.

    Attributes:
        shown: The path as messages show it.
        budget: Bytes that members may still decompress to.
        zip: The open ``zipfile.ZipFile``.
    """

    def __init__(self, source: Path, max_file_size: int, what: str = "a zip file") -> None:
        self.shown = describe_path(source)
        self.budget = max_file_size
        self._file = open_regular(
            source,
            max_file_size,
            label=f"`path` {self.shown}",
            limit=f"`max_file_size` = {max_file_size} bytes (raise it to read a larger file)",
            expected=what,
        )
        try:
            extent = directory_extent(self._file)
            if extent is not None and (extent[0] > MAX_MEMBERS or extent[1] > MAX_DIRECTORY_SIZE):
                raise InvalidArgument(
                    f"`path` {self.shown} declares {extent[0]} members in a directory of "
                    f"{extent[1]} bytes, over {MAX_MEMBERS} members or {MAX_DIRECTORY_SIZE} "
                    "bytes; not read"
                )
            self.zip = zipfile.ZipFile(self._file)
        except InvalidArgument:
            self._file.close()
            raise
        except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError, ValueError) as exc:
            self._file.close()
            raise InvalidArgument(
                f"`path` {self.shown} is not {what} (not a zip file: {exc})"
            ) from exc

    def __enter__(self) -> BoundedArchive:
        return self

    def __exit__(self, *exc: object) -> None:
        self.zip.close()
        self._file.close()

    def names(self) -> list[str]:
        """The members' names, from the central directory."""
        return self.zip.namelist()

    def read(self, member: str, bound: int, bound_name: str) -> bytes:
        """Member ``member``'s bytes, refused (naming it) when it is missing, when it declares
        or decompresses to more than ``bound`` bytes (the argument ``bound_name``) or to more
        than the file's remaining budget, or when its data is damaged."""
        try:
            info = self.zip.getinfo(member)
        except KeyError:
            raise InvalidArgument(f"{self.shown}: member `{member}` is missing") from None
        limit = min(bound, self.budget)
        if info.file_size > limit:
            over = bound_name if bound <= self.budget else "`max_file_size` (all members)"
            raise InvalidArgument(
                f"{self.shown}: member `{member}` declares {info.file_size} bytes, over "
                f"{over} = {limit} bytes; not read"
            )
        chunks: list[bytes] = []
        size = 0
        try:
            with self.zip.open(info) as stream:
                # The declared size is only a claim: read one byte past it at most, in chunks.
                while chunk := stream.read(min(_CHUNK, info.file_size - size + 1)):
                    size += len(chunk)
                    if size > info.file_size:
                        raise InvalidArgument(
                            f"{self.shown}: member `{member}` decompresses to more than the "
                            f"{info.file_size} bytes it declares; not read"
                        )
                    chunks.append(chunk)
        except (
            zipfile.BadZipFile,
            zlib.error,
            EOFError,
            OSError,
            NotImplementedError,
            RuntimeError,  # an encrypted member
        ) as exc:
            raise InvalidArgument(
                f"{self.shown}: member `{member}` cannot be read ({exc})"
            ) from exc
        if size != info.file_size:
            raise InvalidArgument(
                f"{self.shown}: member `{member}` holds {size} bytes, it declares {info.file_size}"
            )
        self.budget -= size
        return b"".join(chunks)


def read_npy(data: bytes, name: str, shown: str) -> np.ndarray:
    """The array in ``data``, the bytes of the ``.npy`` member for field ``name`` of the file
    ``shown``: its header is checked against the bytes before anything of its declared shape is
    allocated, and nothing is unpickled.

    Raises:
        InvalidArgument: Not a ``.npy`` of format 1.0 or 2.0, an object array, or a header whose
            shape and dtype do not match the bytes.
    """
    stream = io.BytesIO(data)
    try:
        version = np.lib.format.read_magic(stream)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(stream)
        elif version == (2, 0):
            shape, _, dtype = np.lib.format.read_array_header_2_0(stream)
        else:
            raise ValueError(f"npy format version {version} is not read")
    except (ValueError, EOFError, SyntaxError) as exc:
        raise InvalidArgument(
            f"{shown}: member `{name}.npy` is not a NumPy array ({exc})"
        ) from exc
    if dtype.hasobject:
        raise InvalidArgument(f"{shown}: `{name}` is an object array, which is not read (pickle)")
    held = len(data) - stream.tell()
    if math.prod(shape) * dtype.itemsize != held:
        raise InvalidArgument(
            f"{shown}: `{name}` declares shape {tuple(shape)} of {dtype.str}, but its member "
            f"holds {held} bytes of data"
        )
    return np.load(io.BytesIO(data), allow_pickle=False)
