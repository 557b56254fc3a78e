"""Run functions of the sweep tests, in a module the spawned worker processes can import (the
tests' folder is on ``sys.path`` under pytest, and spawned workers inherit ``sys.path``)."""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np


def arithmetic(x: float, name: str) -> dict[str, object]:
    """A scalar, a (2, 3) array, an integer, a string; fails for ``x == 2``."""
    if x == 2.0:
        raise ValueError(f"no point at x = {x}")
    return {
        "total": x + len(name),
        "table": np.arange(6.0).reshape(2, 3) * x,
        "count": len(name),
        "label": f"{name}-{x:g}",
    }


def logged(x: float, name: str, log: str) -> dict[str, object]:
    """:func:`arithmetic`, appending ``x name`` to the file ``log`` at every call."""
    with Path(log).open("a") as file:
        file.write(f"{x} {name}\n")
    return arithmetic(x, name)


def threads(x: float) -> dict[str, object]:
    """The thread budget the worker was given, and the worker's process id."""
    return {"threads": int(os.environ["ELASTIC_PIN_THREADS"]), "pid": os.getpid(), "value": x}


def ragged(x: float) -> dict[str, object]:
    """Outputs whose shape depends on the point (refused at all but the first)."""
    return {"v": np.zeros(int(x))}


def marked(x: float, log: str, seconds: float) -> dict[str, object]:
    """``2 x`` after ``seconds`` of sleep, appending ``start x time`` and ``end x time`` (wall
    clock [s]) to the file ``log`` around it."""
    with Path(log).open("a") as file:
        file.write(f"start {x!r} {time.time()!r}\n")
    time.sleep(seconds)
    with Path(log).open("a") as file:
        file.write(f"end {x!r} {time.time()!r}\n")
    return {"y": 2.0 * x}


def interrupting(x: float, log: str, at: float) -> dict[str, object]:
    """``2 x``, appending ``x`` to the file ``log``; at ``x == at`` a Ctrl-C
    (``KeyboardInterrupt``) the first time only (the log records it as ``interrupt``)."""
    path = Path(log)
    earlier = path.read_text().split() if path.exists() else []
    with path.open("a") as file:
        file.write(f"{x!r}\n")
        if x == at and "interrupt" not in earlier:
            file.write("interrupt\n")
            raise KeyboardInterrupt
    return {"y": 2.0 * x}
