"""The critical-speed search: bracketing on a speed ladder, then bisection to a relative width.

Pure logic, no model and no scheduler: a search is told the verdict (allowed or not) of the
speeds it asked for and proposes the next one, so the same object is driven serially (tests,
`find_critical_speed`) or by the study's scheduler loop, where the ladder is the coarse map's
speed grid and its verdicts arrive from those map tasks.

Definition (docs/envelope.md): going up the ladder, the critical speed v_c lies between the
last allowed speed before the first refused one and that refused speed; bisection (geometric,
the speeds span six decades) narrows that bracket until refused / allowed <= 1 + width, and
v_c is its allowed end: the fastest speed *verified* to pass. Allowed islands above a refused
speed are not part of the envelope (a scan cannot pass through the refused speed to reach them
safely; the map shows them).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

DEFAULT_RELATIVE_WIDTH = 0.02  # the issue: to 2 % in speed

BELOW_RANGE = "below range"  # the slowest speed of the ladder is already refused
AT_LEAST = "at least"  # every ladder speed is allowed: v_c >= the fastest
FOUND = "found"


@dataclass(frozen=True)
class CriticalSpeed:
    """The outcome of one search, m/s. `speed_m_per_s` is NaN when below range."""

    speed_m_per_s: float
    refused_m_per_s: float  # the bracket's upper end (inf when AT_LEAST)
    status: str
    model_runs: int


@dataclass
class CriticalSpeedSearch:
    """Bracket on `ladder_m_per_s` (ascending), then bisect to `relative_width`."""

    ladder_m_per_s: Sequence[float]
    relative_width: float = DEFAULT_RELATIVE_WIDTH
    verdicts: dict[float, bool] = field(default_factory=dict)

    def __post_init__(self) -> None:
        ladder = [float(v) for v in self.ladder_m_per_s]
        if not ladder or any(b <= a for a, b in zip(ladder, ladder[1:], strict=False)):
            raise ValueError("the speed ladder must be a non-empty ascending sequence")
        if ladder[0] <= 0:
            raise ValueError("speeds must be positive")
        if not self.relative_width > 0:
            raise ValueError("the relative width must be positive")
        self.ladder_m_per_s = ladder

    def record(self, speed_m_per_s: float, allowed: bool) -> None:
        self.verdicts[float(speed_m_per_s)] = bool(allowed)

    def _bracket(self) -> tuple[float | None, float | None, float | None]:
        """(allowed end, refused end, next ladder speed to ask) from the verdicts so far."""
        allowed_end = None
        for v in self.ladder_m_per_s:
            if v not in self.verdicts:
                return allowed_end, None, v
            if not self.verdicts[v]:
                break
            allowed_end = v
        else:
            return allowed_end, None, None  # the whole ladder allowed
        refused_end = v
        # bisection points between the ladder's bracket ends, asked before
        for speed, ok in sorted(self.verdicts.items()):
            if allowed_end is not None and allowed_end < speed < refused_end:
                if ok:
                    allowed_end = speed
                else:
                    refused_end = speed
        return allowed_end, refused_end, None

    def next_speed(self) -> float | None:
        """The speed whose verdict the search needs next, or None when it is done."""
        allowed_end, refused_end, ladder_next = self._bracket()
        if ladder_next is not None:
            return ladder_next
        if allowed_end is None or refused_end is None:
            return None
        if refused_end / allowed_end <= 1.0 + self.relative_width:
            return None
        return math.sqrt(allowed_end * refused_end)

    def result(self) -> CriticalSpeed:
        allowed_end, refused_end, ladder_next = self._bracket()
        if ladder_next is not None or self.next_speed() is not None:
            raise RuntimeError("the search is not finished")
        runs = len(self.verdicts)
        if allowed_end is None:
            return CriticalSpeed(float("nan"), self.ladder_m_per_s[0], BELOW_RANGE, runs)
        if refused_end is None:
            return CriticalSpeed(allowed_end, float("inf"), AT_LEAST, runs)
        return CriticalSpeed(allowed_end, refused_end, FOUND, runs)


def bisection_steps(ladder_ratio: float, relative_width: float = DEFAULT_RELATIVE_WIDTH) -> int:
    """Model runs of the bisection inside one ladder step (for progress estimates)."""
    if ladder_ratio <= 1.0 + relative_width:
        return 0
    return math.ceil(math.log2(math.log(ladder_ratio) / math.log1p(relative_width)))


def find_critical_speed(
    is_allowed: Callable[[float], bool],
    ladder_m_per_s: Sequence[float],
    relative_width: float = DEFAULT_RELATIVE_WIDTH,
) -> CriticalSpeed:
    """Run a search serially with a verdict function (a model run, or a synthetic test)."""
    search = CriticalSpeedSearch(ladder_m_per_s, relative_width)
    while (speed := search.next_speed()) is not None:
        search.record(speed, is_allowed(speed))
    return search.result()
