"""Run control: pause, resume and stop, from any thread.

The handle only records requests; the control loop acts on them at its next block (the
loop is the one place that may change an output). A stop request is never lost: the
first reason given is kept, every later one is counted, and nothing can clear it. A
signal handler calls `stop()` and returns; it never raises into the loop.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass


@dataclass(frozen=True)
class PausedInterval:
    start_s: float
    """Sample-clock time the pause began (s)."""
    end_s: float
    """Sample-clock time the protocol's timeline went on (s)."""


class RunControl:
    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._stop_reason: str | None = None
        self._pause_wanted = False
        self._changed = threading.Event()
        self.stop_requests = 0
        self.paused_intervals: list[PausedInterval] = []

    # -- requests (any thread) -------------------------------------------------------
    def stop(self, reason: str = "stopped by the operator") -> None:
        with self._lock:
            self.stop_requests += 1
            if self._stop_reason is None:
                self._stop_reason = reason
        self._changed.set()

    def pause(self) -> None:
        with self._lock:
            self._pause_wanted = True
        self._changed.set()

    def resume(self) -> None:
        with self._lock:
            self._pause_wanted = False
        self._changed.set()

    # -- what the loop reads ---------------------------------------------------------
    @property
    def stop_reason(self) -> str | None:
        return self._stop_reason

    @property
    def pause_wanted(self) -> bool:
        return self._pause_wanted and self._stop_reason is None

    @property
    def paused_s(self) -> float:
        return sum(i.end_s - i.start_s for i in self.paused_intervals)
