"""Micro-compressor and pneumatic line: PWM duty at the pump -> line pressure at the sensor.

The plant the pressure loop regulates. A diaphragm pump stalls below a minimum duty
(docs/references.md §6: an Adafruit pump stalled below ~75 %; ours is set lower), above it the
static line pressure rises with duty, slightly convex, and the line volume behind the
0.2 mm duct makes a first-order lag. The tube between pump and sensor adds a pure
transport delay. Everything is exact per sample for a duty held constant between updates,
so the result does not depend on how the clock is cut into blocks.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PneumaticParameters:
    """Defaults are chosen for a small lab pump, documented in docs/simulated-world.md."""

    stall_duty_fraction: float = 0.25
    """Below this the pump does not turn (the dead band the compressor driver maps around)."""
    max_line_pressure_pa: float = 28_000.0
    """Static line pressure at 100 % duty; 20 kPa is then reached near 80 % duty."""
    pressure_curve_exponent: float = 1.15
    """Static map p = p_max * u**n, u = (duty - stall)/(1 - stall); n > 1: convex pump curve."""
    line_time_constant_s: float = 0.060
    """First-order lag of the line volume against the duct's flow resistance."""
    transport_delay_s: float = 0.002
    """Pump-to-sensor delay of the tubing."""
    ambient_pressure_pa: float = 0.0
    """Gauge reference: the line vents to ambient (0 Pa gauge) with the pump off."""


class PneumaticLine:
    """State: the line pressure and the duty commands still travelling down the tube."""

    def __init__(self, params: PneumaticParameters, sample_rate_hz: float) -> None:
        self.params = params
        self.sample_period_s = 1.0 / sample_rate_hz
        self.delay_samples = int(round(params.transport_delay_s * sample_rate_hz))
        self._decay_per_sample = float(np.exp(-self.sample_period_s / params.line_time_constant_s))
        self.line_pressure_pa = params.ambient_pressure_pa
        self._duty_at_pump = 0.0  # the duty acting on the line now (after the delay)
        self._pending: deque[tuple[int, float]] = deque()  # (sample index it arrives, duty)
        self._sample_index = 0
        self._powers_cache: dict[int, np.ndarray] = {}

    def static_pressure_pa(self, duty_fraction: float) -> float:
        """Line pressure the pump holds at a constant duty, once the lag has died out."""
        p = self.params
        if duty_fraction <= p.stall_duty_fraction:
            return p.ambient_pressure_pa
        u = (duty_fraction - p.stall_duty_fraction) / (1.0 - p.stall_duty_fraction)
        return p.ambient_pressure_pa + p.max_line_pressure_pa * u**p.pressure_curve_exponent

    def command_duty(self, duty_fraction: float) -> None:
        """A new duty at the pump input now; it reaches the line after the transport delay."""
        self._pending.append((self._sample_index + self.delay_samples, float(duty_fraction)))

    def _powers(self, n: int) -> np.ndarray:
        powers = self._powers_cache.get(n)
        if powers is None:
            powers = self._decay_per_sample ** np.arange(1, n + 1)
            self._powers_cache[n] = powers
        return powers

    def advance(self, out_pa: np.ndarray) -> list[tuple[int, int, float, float]]:
        """Fill `out_pa` with the line pressure at each of the next len(out_pa) samples.

        Returns the block's segments of constant duty as (first sample, length, target
        pressure, initial deviation from target): within one, p[k] = target + deviation *
        a**(k + 1), which lets the sensor downstream filter it exactly too.
        """
        segments = []
        n = out_pa.shape[0]
        start = self._sample_index
        end = start + n
        filled = 0
        while filled < n:
            # the next duty change inside this block, if any, ends the current segment
            if self._pending and self._pending[0][0] <= start + filled:
                self._duty_at_pump = self._pending.popleft()[1]
                continue
            segment_end = end
            if self._pending and self._pending[0][0] < end:
                segment_end = self._pending[0][0]
            length = segment_end - (start + filled)
            target = self.static_pressure_pa(self._duty_at_pump)
            segment = out_pa[filled : filled + length]
            deviation = self.line_pressure_pa - target
            np.multiply(self._powers(length), deviation, out=segment)
            segment += target
            segments.append((filled, length, target, deviation))
            self.line_pressure_pa = float(segment[-1])
            filled += length
        self._sample_index = end
        return segments

    @property
    def decay_per_sample(self) -> float:
        return self._decay_per_sample

    def powers(self, n: int) -> np.ndarray:
        """decay**(1..n), cached: shared with the sensor's exact filter."""
        return self._powers(n)
