"""The MPXV5050GP as an electrical part: line pressure and supply voltage -> output volts.

Transfer function from the datasheet (docs/references.md §3): Vout = Vs (0.018 P/kPa + 0.04),
ratiometric in the supply. This part of the simulation adds what a real part adds: a
part-to-part offset inside the datasheet's 0.088..0.313 V band, a span error, the 1 ms
response time, output noise, and the supply's own noise and slow drift.

The response time is a first-order lag on the pressure. Its input, the line pressure, is
piecewise a decaying exponential (sim_backends/pneumatics.py), so the lag is applied in
closed form per segment: exact for any block length, and no filter library needed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PressureSensorParameters:
    offset_error_v: float = 0.012
    """This part's offset minus the nominal 0.20 V (datasheet range -0.112..+0.113 V)."""
    span_error_fraction: float = 0.004
    """Sensitivity error (datasheet accuracy ±2.5 %VFSS covers offset and span together)."""
    response_time_s: float = 0.001
    """Datasheet tR (10-90 %) = 1.0 ms; a first-order lag with tau = tR / ln 9."""
    output_noise_v_rms: float = 0.0015
    """Broadband output noise; the datasheet gives none, a few mV p-p is typical."""
    supply_nominal_v: float = 5.0
    supply_drift_v: float = 0.004
    """Amplitude of the slow supply wander (a regulator warming up)."""
    supply_drift_period_s: float = 90.0
    supply_noise_v_rms: float = 0.0003
    """Supply noise, drawn once per block: the 1 µF decoupling filters it far below the
    DAQ rate."""


SENSITIVITY_PER_KPA = 0.018  # fraction of Vs per kPa (datasheet transfer function)
OFFSET_FRACTION = 0.04  # fraction of Vs at 0 kPa


class SimulatedPressureSensor:
    def __init__(self, params: PressureSensorParameters, sample_rate_hz: float) -> None:
        self.params = params
        tau_s = params.response_time_s / np.log(9.0)
        self._decay = float(np.exp(-1.0 / (sample_rate_hz * tau_s)))
        self._powers_cache: dict[int, np.ndarray] = {}
        self.sensed_pressure_pa: float | None = None  # the lagged pressure; None until primed
        self._scratch: dict[int, np.ndarray] = {}

    def _powers(self, n: int) -> np.ndarray:
        powers = self._powers_cache.get(n)
        if powers is None:
            powers = self._decay ** np.arange(1, n + 1)
            self._powers_cache[n] = powers
        return powers

    def supply_v(self, time_s: float) -> float:
        p = self.params
        phase = 2 * np.pi * time_s / p.supply_drift_period_s
        return p.supply_nominal_v + p.supply_drift_v * np.sin(phase)

    def sense(
        self,
        segments: list[tuple[int, int, float, float]],
        line_decay: float,
        line_powers,
        out_pa: np.ndarray,
    ) -> None:
        """The lagged pressure for a block given as line segments p = u + D a**(k+1).

        For s[k] = b s[k-1] + (1 - b) p[k] with s[-1] = s0 the solution is
        s[k] = u + E a**(k+1) + (s0 - u - E) b**(k+1), E = (1 - b) D a / (a - b).
        """
        b = self._decay
        a = line_decay
        if abs(a - b) < 1e-12:  # equal time constants: the closed form degenerates
            raise ValueError("sensor response time must differ from the line time constant")
        for first, length, target, deviation in segments:
            if self.sensed_pressure_pa is None:  # start settled, as after the warm-up
                self.sensed_pressure_pa = target + deviation
            e = (1.0 - b) * deviation * a / (a - b)
            segment = out_pa[first : first + length]
            np.multiply(line_powers(length), e, out=segment)
            f = self.sensed_pressure_pa - target - e
            segment += f * self._powers(length)
            segment += target
            self.sensed_pressure_pa = float(segment[-1])

    def output_v(
        self, sensed_pa: np.ndarray, supply_v: float, noise: np.ndarray, out_v: np.ndarray
    ) -> None:
        """Sensor output for a block of (lagged) pressures at a constant supply.

        `noise` is standard normal, one per sample; it is scaled here.
        """
        p = self.params
        gain = supply_v * SENSITIVITY_PER_KPA * (1.0 + p.span_error_fraction) * 1e-3
        np.multiply(sensed_pa, gain, out=out_v)
        out_v += supply_v * OFFSET_FRACTION + p.offset_error_v
        noise *= p.output_noise_v_rms
        out_v += noise
