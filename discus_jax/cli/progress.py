"""A progress line on stderr for long commands: count, rate and time left, after the first seconds.

On a terminal the line is rewritten in place (``\\r``); into a file or pipe a line is written every
few seconds instead, so logs stay readable. Nothing is printed for work that ends within ``after``
seconds.
"""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """``Progress("sweep", "throws")(done, total)`` after each part of the work; ``.close()`` at the end."""

    def __init__(self, label: str, unit: str, *, after: float = 2.0, every: float | None = None, stream=None):
        self.label, self.unit, self.after = label, unit, after
        self.stream = sys.stderr if stream is None else stream
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every = (0.5 if self.tty else 5.0) if every is None else every
        self.t0 = time.perf_counter()
        self.last = -1e9
        self.shown = False

    def __call__(self, done: int, total: int) -> None:
        now = time.perf_counter()
        el = now - self.t0
        if el < self.after or (now - self.last < self.every and done < total):
            return
        if done >= total and not self.shown:
            return  # finished before a first line: the command's own summary follows
        self.last = now
        rate = done / el if el > 0 else float("nan")
        left = (total - done) / rate if rate > 0 else float("nan")
        eta = f"{int(left) // 60:02d}:{int(left) % 60:02d}" if left == left else "--:--"
        line = f"{self.label}: {done:,}/{total:,} {self.unit}  {rate:,.0f} {self.unit}/s  ETA {eta}"
        self.stream.write(("\r" + line) if self.tty else (line + "\n"))
        self.stream.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown and self.tty:
            self.stream.write("\n")
            self.stream.flush()
