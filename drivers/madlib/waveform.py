"""Constant-speed line scans as Nano-Drive waveforms: the planning, apart from any I/O.

A line scan is a "load waveform": N set-points the controller plays one every T ms on its
own clock, so the speed is hardware-timed. The limits below are the controller's, as read
in pitt-diamond-qtech/pittqlabsys (docs/references.md §5; not from a vendor manual):
load period 1/6..5 ms per point, at most 6666 points, read periods from a fixed list.
"""

from __future__ import annotations

import math

import numpy as np

from drivers.errors import LimitError
from drivers.interfaces import LineScanPlan

LOAD_PERIOD_MIN_MS = 1.0 / 6.0
LOAD_PERIOD_MAX_MS = 5.0
MAX_WAVEFORM_POINTS = 6666
READ_PERIODS_MS = (0.267, 0.5, 1.0, 2.0, 10.0, 17.0, 20.0)
MIN_LINE_POINTS = 20
"""Fewer set-points than this and each step is over 5 % of the line: a staircase, not a
constant-speed line (our choice, not a controller limit)."""

_EPS = 1e-9  # float slack so that exactly-at-the-limit scans are accepted


def plan_line_scan(
    axis: str, start_um: float, stop_um: float, speed_um_s: float, range_um: float
) -> LineScanPlan:
    """The waveform that scans `axis` from start to stop at `speed_um_s`, or `LimitError`.

    Uses as many points as the limits allow (the fastest point rate), so the staircase is
    as fine as the controller can make it; the point period is then length / speed / N,
    which makes the speed exact rather than rounded to the period.
    """
    where = f"line scan on {axis}"
    for name, value in (("start", start_um), ("stop", stop_um)):
        if not (math.isfinite(value) and 0.0 <= value <= range_um):
            raise LimitError(
                f"{where}: {name} {value:g} µm is outside the {axis} range 0..{range_um:g} µm"
            )
    if not (math.isfinite(speed_um_s) and speed_um_s > 0.0):
        raise LimitError(f"{where}: speed {speed_um_s:g} µm/s must be positive")
    length_um = abs(stop_um - start_um)
    if length_um == 0.0:
        raise LimitError(f"{where}: start and stop are both {start_um:g} µm")
    duration_ms = length_um / speed_um_s * 1e3
    points = min(math.floor(duration_ms / LOAD_PERIOD_MIN_MS + _EPS), MAX_WAVEFORM_POINTS)
    if points < MIN_LINE_POINTS:
        fastest = length_um / (MIN_LINE_POINTS * LOAD_PERIOD_MIN_MS * 1e-3)
        raise LimitError(
            f"{where}: {speed_um_s:g} µm/s over {length_um:g} µm is too fast for the "
            f"Nano-Drive waveform: {duration_ms:.3g} ms gives {points} points at the fastest "
            f"rate (1/6 ms per point), at least {MIN_LINE_POINTS} are needed, "
            f"i.e. at most {fastest:.4g} µm/s"
        )
    period_ms = duration_ms / points
    if period_ms > LOAD_PERIOD_MAX_MS + _EPS:
        slowest = length_um / (MAX_WAVEFORM_POINTS * LOAD_PERIOD_MAX_MS * 1e-3)
        raise LimitError(
            f"{where}: {speed_um_s:g} µm/s over {length_um:g} µm is too slow for the "
            f"Nano-Drive waveform: {duration_ms / 1e3:.3g} s exceeds {MAX_WAVEFORM_POINTS} "
            f"points x {LOAD_PERIOD_MAX_MS:g} ms, i.e. at least {slowest:.4g} µm/s"
        )
    return LineScanPlan(
        axis=axis,
        start_um=float(start_um),
        stop_um=float(stop_um),
        speed_um_s=float(speed_um_s),
        points=points,
        point_period_s=period_ms * 1e-3,
    )


def waveform_um(plan: LineScanPlan) -> np.ndarray:
    """The set-points: point i (played at i x period) is where the line is at (i+1) x period,
    so the last point is exactly `stop_um` and the average speed is exactly the plan's."""
    fraction = np.arange(1, plan.points + 1, dtype=np.float64) / plan.points
    return plan.start_um + (plan.stop_um - plan.start_um) * fraction


def read_timing(duration_s: float) -> tuple[int, float]:
    """Sensor read-back during a line: (points, period in ms), the finest allowed period
    whose points fit in MAX_WAVEFORM_POINTS and cover the line's duration."""
    duration_ms = duration_s * 1e3
    for period_ms in READ_PERIODS_MS:
        points = math.floor(duration_ms / period_ms + _EPS)
        if 1 <= points <= MAX_WAVEFORM_POINTS:
            return points, period_ms
    raise LimitError(f"no Nano-Drive read rate covers a {duration_ms:g} ms line")
