"""Progress on the console: a bar on a terminal, plain lines anywhere else.

A subscriber like any other (it runs on its own delivery thread, so a terminal that
blocks cannot stall the loop). On a terminal: one tqdm bar with the step, the sample-
clock time, the wall time left and the latest pressure and displacement. When stderr is
a file or a pipe (CI, a log): one line per step or per scan line, as before.
"""

from __future__ import annotations

import math
import sys
import time
from typing import TextIO

from rig.engine.events import (
    Event,
    LineFinished,
    Paused,
    Progress,
    Resumed,
    RunStarted,
    StepFinished,
    Warning,
)


class ConsoleProgress:
    def __init__(self, stream: TextIO | None = None, *, bar: bool | None = None) -> None:
        self.stream = stream or sys.stderr
        self.bar_wanted = _is_terminal(self.stream) if bar is None else bar
        self._bar = None
        self._started_wall = time.monotonic()
        self._step_count = 0

    def __call__(self, event: Event) -> None:
        if isinstance(event, RunStarted):
            self._started_wall = time.monotonic()
            self._step_count = int(event.metadata.get("step_count") or 0)
            if self.bar_wanted and self._step_count:
                self._open_bar()
        elif isinstance(event, StepFinished):
            self._step(event)
        elif isinstance(event, LineFinished | Progress):
            self._line(event.message if isinstance(event, Progress) else _line_text(event))
        elif isinstance(event, Warning):
            self._line(f"rig: warning: {event.text}")
        elif isinstance(event, Paused | Resumed):
            self._line(f"rig: {event.message} (t = {event.time_s:.2f} s, sample clock)")
        elif event.kind == "run-finished" and self._bar is not None:
            self._bar.close()
            self._bar = None

    def _open_bar(self) -> None:
        from tqdm import tqdm

        self._bar = tqdm(
            total=self._step_count,
            unit="step",
            file=self.stream,
            dynamic_ncols=True,
            bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} steps, {remaining} left{postfix}",
        )

    def _step(self, event: StepFinished) -> None:
        r = event.row
        if self._bar is not None:
            self._bar.set_postfix_str(
                f"t = {event.time_s:.1f} s  {r['mean_pressure_kpa']:.3f} kPa  "
                f"{r['mean_displacement_um']:.3f} µm",
                refresh=False,
            )
            self._bar.update(1)
            return
        done = event.step_index + 1
        left = ""
        if 0 < done < event.step_count:
            wall = time.monotonic() - self._started_wall
            left = f"  ~{_duration(wall / done * (event.step_count - done))} left"
        self._print(
            f"step {done:3d}/{event.step_count}  setpoint {r['setpoint_kpa']:7.3f} kPa  "
            f"measured {r['mean_pressure_kpa']:7.3f} kPa  displacement "
            f"{r['mean_displacement_um']:7.3f} µm  t = {event.time_s:7.2f} s (sample clock)" + left
        )

    def _line(self, text: str) -> None:
        if self._bar is not None:
            self._bar.write(text, file=self.stream)
        else:
            self._print(text)

    def _print(self, text: str) -> None:
        print(text, file=self.stream, flush=True)


def _line_text(event: LineFinished) -> str:
    way = " (retrace)" if event.retrace else ""
    return (
        f"pass {event.pass_index + 1} ({event.effective_pressure_pa:g} Pa) line "
        f"{event.line_index + 1}/{event.line_count}{way} done (t = {event.time_s:.3f} s)"
    )


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    if seconds < 90:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.1f} min"


def _is_terminal(stream: TextIO) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False
