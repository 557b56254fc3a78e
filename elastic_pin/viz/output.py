"""Where an exported viewer page goes: the path checked before any work, then written.

:func:`output_file` checks the path given to an export before the replay is built (a folder, a
device or a path under a file is refused with a message naming it), and :func:`write_file`
writes the page, creating missing folders, with a write failure reported as
:class:`~elastic_pin.errors.InvalidArgument`.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import InvalidArgument
from ..regular_files import make_parent, output_path

__all__ = ["output_file", "write_file"]


def output_file(path: object) -> Path:
    """``path`` as a page to write, checked before any work is done
    (:func:`~elastic_pin.regular_files.output_path`: a folder, a device or a path under a file
    is refused; missing folders are made when it is written).

    Raises:
        InvalidArgument: ``path`` cannot become a regular file; the message names it.
    """
    return output_path(path, example="replay.html")


def write_file(out: Path, text: str) -> None:
    """Write ``text`` to ``out`` (UTF-8), making its missing folders.

    Args:
        out: The file, as :func:`output_file` checked it.
        text: What to write.

    Raises:
        InvalidArgument: The file or a folder cannot be written (the message says why).
    """
    make_parent(out)
    try:
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise InvalidArgument(f"`path` {str(out)!r} cannot be written: {exc}") from exc
