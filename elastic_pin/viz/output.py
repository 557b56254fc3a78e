"""Where an exported viewer page goes: the path checked before any work, then written.

:func:`output_file` checks the path given to an export before the replay is built (a folder, a
device or a path under a file is refused with a message naming it), and :func:`write_file`
writes the page, creating missing folders, with a write failure reported as
:class:`~elastic_pin.errors.InvalidArgument`.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import InvalidArgument

__all__ = ["output_file", "write_file"]


def output_file(path: object) -> Path:
    """``path`` as a file to write, checked before any work is done.

    Refused: a folder, anything else that is not a regular file, and a path under a file. Its
    missing folders are created when it is written (as ``result.save`` and the plots do).

    Args:
        path: The file to write.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Raises:
        InvalidArgument: ``path`` is not a str or path, is a folder or another non-regular
            file, or lies under something that is not a folder.
    """
    if not isinstance(path, str | os.PathLike):
        raise InvalidArgument(f"`path` must be a str or os.PathLike, got {type(path).__name__}")
    out = Path(path)
    if out.is_dir():
        example = str(out / "replay.html")
        raise InvalidArgument(
            f"`path` must be a file to write, got the folder {str(out)!r}; name a file in it, "
            f"e.g. {example!r}"
        )
    if out.exists() and not out.is_file():
        raise InvalidArgument(f"`path` {str(out)!r} exists and is not a regular file")
    for folder in out.parents:
        if folder.is_dir():
            break
        if folder.exists() or folder.is_symlink():
            raise InvalidArgument(
                f"`path` {str(out)!r} lies under {str(folder)!r}, which is not a folder"
            )
    return out


def write_file(out: Path, text: str) -> None:
    """Write ``text`` to ``out`` (UTF-8), creating its missing folders.

    Args:
        out: The file, as :func:`output_file` checked it.
        text: What to write.

    Raises:
        InvalidArgument: The file or a folder cannot be written (the message says why).
    """
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise InvalidArgument(f"`path` {str(out)!r} cannot be written: {exc}") from exc
