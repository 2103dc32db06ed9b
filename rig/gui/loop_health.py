"""Loop health from the block summaries: is the control loop keeping its period?

Each block summary carries the sample-clock time of its block and the wall time the
loop made it. On a rig paced by the wall clock (hardware, or the simulated world at
`--pace realtime`) a healthy loop ends each block when its samples are due:

* period: wall time between consecutive blocks (the largest one is what the watchdog
  compares with its timeout: the watchdog margin is timeout minus largest period);
* lateness: how far a block ended after its samples were due, taking the earliest
  block of the run as the schedule's origin. A block is late when it is later than
  LATE_SLACK_S.

On a fast simulated run the world outruns the wall clock, so lateness means nothing
there and is not counted (`paced=False`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime

LATE_SLACK_S = 0.1
"""Ten loop periods at 100 Hz. A DAQ buffers seconds of samples, so a late read loses
nothing; what lateness costs is a late duty update, and 0.1 s is short against the
line's settling after a step (0.2 to 0.4 s in the step table's settling_time_s) and
20 times inside the simulated rig's 2 s watchdog (5 times inside the hardware
template's 0.5 s). It is also above what a busy 2-core machine's scheduler alone costs
a paced loop (up to ~90 ms measured with other test suites running)."""


def watchdog_timeout_s(config: str | None) -> float:
    """The config's loop-stall watchdog timeout (s); NaN if the config cannot be read
    (the run itself then says why; the status bar only lacks the margin)."""
    from rig.config import load_config

    try:
        return float(load_config(config)["safety"]["watchdog_timeout"])
    except Exception:
        return math.nan


def wall_seconds(iso: str) -> float:
    """POSIX seconds of an event's ISO 8601 UTC wall time."""
    return datetime.fromisoformat(iso.replace("Z", "+00:00")).timestamp()


@dataclass
class LoopHealth:
    paced: bool = True
    watchdog_timeout_s: float = math.nan
    blocks: int = 0
    late_blocks: int = 0
    largest_period_s: float = 0.0
    largest_lateness_s: float = 0.0
    _offset_s: float = math.inf
    """min over blocks of (wall - sample-clock time): the schedule's origin so far."""
    _last_wall_s: float = math.nan

    def add(self, time_s: float, wall_s: float) -> None:
        """One block: its sample-clock time and the wall time (POSIX s) the loop made it."""
        if math.isfinite(self._last_wall_s):
            self.largest_period_s = max(self.largest_period_s, wall_s - self._last_wall_s)
        self._last_wall_s = wall_s
        self.blocks += 1
        if not self.paced or not math.isfinite(time_s):
            return
        offset = wall_s - time_s
        if offset < self._offset_s:
            self._offset_s = offset
        lateness = offset - self._offset_s
        self.largest_lateness_s = max(self.largest_lateness_s, lateness)
        if lateness > LATE_SLACK_S:
            self.late_blocks += 1

    @property
    def watchdog_margin_s(self) -> float:
        return self.watchdog_timeout_s - self.largest_period_s

    def text(self) -> str:
        """One line for the status bar."""
        late = f"late {self.late_blocks}" if self.paced else "late n/a (fast)"
        margin = (
            f", watchdog margin {self.watchdog_margin_s:.2f} s"
            if math.isfinite(self.watchdog_timeout_s)
            else ""
        )
        return f"loop: {late}, largest period {self.largest_period_s * 1e3:.0f} ms{margin}"
