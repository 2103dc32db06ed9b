"""The AI sample clock of the simulated USB-6361: the 100 MHz timebase, divided.

A sample clock on an X Series device ticks every `divisor` periods of its 100 MHz timebase,
so the only rates it can run are 100 MHz / n. DAQmx coerces a requested rate to one of
those and reports the coerced rate back (SampClkRate). We take the largest divisor whose
rate is not below the request (30 kS/s runs at 100 MHz / 3333 = 30 003.0003 S/s): the
rounding direction is our reading of NI's descriptions, not a measurement, so check it on
hardware (docs/nidaqmx-sim.md).

The world runs at its own rate (200 kS/s). Sample k of the clock happens at world sample
floor(k * divisor * world_rate / timebase): an ADC samples the world at that instant, it
does not average. When the clock divides the world's rate exactly, that is every k-th world
sample, as before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

from drivers import usb6361_spec as spec

TIMEBASE_HZ = int(spec.TIMEBASE_HZ)
MAX_DIVISOR = 2**32 - 1  # a 32-bit counter divides the timebase


def divisor_for(rate_hz: float) -> int:
    """Timebase ticks per sample for a requested rate (its coerced rate is not below it)."""
    exact = TIMEBASE_HZ / rate_hz
    nearest = round(exact)
    if nearest >= 1 and math.isclose(exact, nearest, rel_tol=1e-9):
        return int(nearest)
    return max(1, math.floor(exact))


@dataclass(frozen=True)
class SampleClock:
    divisor: int
    world_rate_hz: float

    @classmethod
    def for_rate(cls, rate_hz: float, world_rate_hz: float) -> SampleClock:
        return cls(divisor_for(rate_hz), world_rate_hz)

    @property
    def rate_hz(self) -> float:
        """The coerced rate, as SampClkRate reads it back."""
        return TIMEBASE_HZ / self.divisor

    @property
    def world_samples_per_sample(self) -> Fraction:
        return Fraction(self.divisor) * Fraction(self.world_rate_hz) / TIMEBASE_HZ

    @property
    def decimation(self) -> int | None:
        """k when every k-th world sample is a clock sample, else None."""
        step = self.world_samples_per_sample
        return int(step) if step.denominator == 1 else None
