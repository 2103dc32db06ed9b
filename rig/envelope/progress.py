"""A progress bar on stderr: model runs done of (estimated) total, rate and time left."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class ProgressBar:
    """`update(done, total)`; redraws in place on a terminal, prints every 10 % otherwise."""

    WIDTH = 30

    def __init__(self, label: str, stream: TextIO | None = None) -> None:
        self._label = label
        self._stream = sys.stderr if stream is None else stream
        self._tty = bool(getattr(self._stream, "isatty", lambda: False)())
        self._start = time.perf_counter()
        self._last_decile = -1
        self._first_done: int | None = None

    def update(self, done: int, total: int) -> None:
        total = max(total, done, 1)
        if self._first_done is None:
            self._first_done = done  # runs already in the file (resume) do not set the rate
            self._start = time.perf_counter()
        elapsed = time.perf_counter() - self._start
        fresh = done - self._first_done
        rate = fresh / elapsed if elapsed > 0 and fresh > 0 else 0.0
        eta = (total - done) / rate if rate > 0 else float("nan")
        filled = int(self.WIDTH * done / total)
        bar = "#" * filled + "-" * (self.WIDTH - filled)
        eta_text = "?" if eta != eta else f"{eta:.0f} s"
        text = (
            f"{self._label} [{bar}] {done}/{total} model runs, {rate:.1f}/s, "
            f"{elapsed:.0f} s elapsed, ETA {eta_text}"
        )
        if self._tty:
            print("\r" + text, end="", file=self._stream, flush=True)
            return
        decile = int(10 * done / total)
        if decile != self._last_decile:
            self._last_decile = decile
            print(text, file=self._stream, flush=True)

    def close(self) -> None:
        if self._tty:
            print(file=self._stream, flush=True)
