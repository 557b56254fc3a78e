"""Ctrl-C during a sweep: acted on at once, except while a finished point is being recorded.

:class:`InterruptGuard` replaces Python's SIGINT handler while a sweep runs (in the main
thread, and only where the handler is Python's default one: a handler of the caller's is left
alone). A Ctrl-C raises :class:`KeyboardInterrupt` where the sweep is, as the default handler
does, except inside :meth:`InterruptGuard.shielded` (a point being written to the store and
counted), where it is held until the block ends, so that a stored point is whole and the
dataset and the store agree. The sweep then stops starting points and raises
:class:`~elastic_pin.errors.SweepInterrupted` (:func:`~elastic_pin.sweeps.sweep`).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

__all__ = ["InterruptGuard"]


class InterruptGuard:
    """A context manager in which Ctrl-C waits for the end of :meth:`shielded` blocks.

    Attributes:
        installed: Whether the guard's handler is in place (the main thread, with Python's
            default SIGINT handler before it).
    """

    def __init__(self) -> None:
        self.installed = False
        self._previous: Any = None
        self._depth = 0
        self._held = False

    def __enter__(self) -> InterruptGuard:
        main = threading.current_thread() is threading.main_thread()
        if main and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            self._previous = signal.signal(signal.SIGINT, self._handle)
            self.installed = True
        return self

    def __exit__(self, *exc: object) -> None:
        if self.installed:
            signal.signal(signal.SIGINT, self._previous)
            self.installed = False

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self._depth:
            self._held = True
            return
        raise KeyboardInterrupt

    @contextmanager
    def shielded(self) -> Iterator[None]:
        """A block that a Ctrl-C does not cut: the interrupt is raised when it ends."""
        self._depth += 1
        try:
            yield
        finally:
            self._depth -= 1
        if self._held and not self._depth:
            self._held = False
            raise KeyboardInterrupt
