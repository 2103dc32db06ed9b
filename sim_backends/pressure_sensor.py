"""The MPXV5050GP as an electrical part: line pressure and supply voltage -> output volts.

Transfer function from the datasheet (hardware.md §1): Vout = Vs (0.018 P/kPa + 0.04),
ratiometric in the supply. This part of the simulation adds what a real part adds: a
part-to-part offset inside the datasheet's 0.088..0.313 V band, the 1 ms response time,
output noise, and the supply's own noise and slow drift. Scripted faults (open wire,
shorted output) replace the output.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter, lfilter_zi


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


SENSITIVITY_PER_KPA = 0.018  # fraction of Vs per kPa (datasheet transfer function)
OFFSET_FRACTION = 0.04  # fraction of Vs at 0 kPa


class SimulatedPressureSensor:
    def __init__(self, params: PressureSensorParameters, sample_rate_hz: float) -> None:
        self.params = params
        self.sample_rate_hz = sample_rate_hz
        tau_s = params.response_time_s / np.log(9.0)
        a = float(np.exp(-1.0 / (sample_rate_hz * tau_s)))
        self._b = np.array([1.0 - a])
        self._a = np.array([1.0, -a])
        self._zi = lfilter_zi(self._b, self._a) * 0.0
        self._primed = False

    def supply_v(self, time_s: float) -> float:
        p = self.params
        return p.supply_nominal_v + p.supply_drift_v * np.sin(
            2 * np.pi * time_s / p.supply_drift_period_s
        )

    def output_v(
        self,
        line_pressure_pa: np.ndarray,
        supply_v: float,
        rng: np.random.Generator,
        out_v: np.ndarray,
    ) -> None:
        """Sensor output for a block of line pressures at (nearly) constant supply."""
        p = self.params
        if not self._primed:  # start settled at the first pressure, as after warm-up
            self._zi = lfilter_zi(self._b, self._a) * line_pressure_pa[0]
            self._primed = True
        sensed_pa, self._zi = lfilter(self._b, self._a, line_pressure_pa, zi=self._zi)
        gain = supply_v * SENSITIVITY_PER_KPA * (1.0 + p.span_error_fraction) * 1e-3
        np.multiply(sensed_pa, gain, out=out_v)
        out_v += supply_v * OFFSET_FRACTION + p.offset_error_v
        out_v += rng.standard_normal(out_v.shape[0]) * p.output_noise_v_rms
