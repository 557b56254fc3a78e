"""The progress bar of a sweep on stderr: points done of the total, failures, time left.

On a terminal one line is rewritten in place (at most every 0.2 s); when the stream is not a
terminal (a log file, a pipe) a plain line is written at every tenth of the sweep and at the
end. The time left assumes the remaining points cost what the finished ones did on average.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

__all__ = ["SweepProgress"]

_WIDTH = 24


def _clock(seconds: float) -> str:
    seconds = max(0.0, seconds)
    if seconds < 60.0:
        return f"{seconds:.0f} s"
    minutes, rest = divmod(round(seconds), 60)
    if minutes < 60:
        return f"{minutes} min {rest:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min"


class SweepProgress:
    """Report a sweep's progress.

    Args:
        total: Points in the grid.
        skipped: Points already in the store (counted as done, not timed).
        stream: Where to write (default ``sys.stderr``); ``None`` and ``enabled=False``
            write nothing.
        enabled: Whether to write at all.
        clock: Wall clock in [s] (for tests).
    """

    def __init__(
        self,
        total: int,
        skipped: int = 0,
        stream: TextIO | None = None,
        enabled: bool = True,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.total = total
        self.skipped = skipped
        self.done = skipped
        self.failed = 0
        self.enabled = enabled
        self._stream = stream
        self._clock = clock
        self._start = clock()
        self._shown = -1.0
        self._next_tenth = 0

    @property
    def stream(self) -> TextIO:
        """The stream the reports go to."""
        return self._stream if self._stream is not None else sys.stderr

    def line(self) -> str:
        """The current report, e.g. ``sweep [#####-----] 12/40 points, 1 failed, 32 s left``."""
        filled = round(_WIDTH * self.done / self.total) if self.total else _WIDTH
        bar = "#" * filled + "-" * (_WIDTH - filled)
        text = f"sweep [{bar}] {self.done}/{self.total} points"
        if self.skipped:
            text += f" ({self.skipped} from the store)"
        text += f", {self.failed} failed"
        ran = self.done - self.skipped
        elapsed = self._clock() - self._start
        if self.done >= self.total:
            text += f", done in {_clock(elapsed)}"
        elif ran > 0:
            text += f", {_clock(elapsed / ran * (self.total - self.done))} left"
        return text

    def start(self) -> None:
        """Write the first report."""
        self._write(final=self.done >= self.total)

    def advance(self, ok: bool) -> None:
        """Count one finished point (``ok`` False for a failed one) and report."""
        self.done += 1
        self.failed += not ok
        self._write(final=self.done >= self.total)

    def interrupted(self) -> None:
        """Write the last report of a sweep stopped by Ctrl-C (ending the terminal's line)."""
        if not self.enabled:
            return
        text = f"{self.line()}, interrupted"
        if self.stream.isatty():
            text = "\r" + text + "\x1b[K"
        print(text, file=self.stream, flush=True)

    def _write(self, final: bool) -> None:
        if not self.enabled:
            return
        stream = self.stream
        now = self._clock()
        if stream.isatty():
            if not final and now - self._shown < 0.2 and self._shown >= 0.0:
                return
            self._shown = now
            end = "\n" if final else ""
            print("\r" + self.line() + "\x1b[K", end=end, file=stream, flush=True)
            return
        tenth = 10 * self.done // max(1, self.total)
        if final or tenth >= self._next_tenth:
            self._next_tenth = tenth + 1
            print(self.line(), file=stream, flush=True)
