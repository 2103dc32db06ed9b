"""Wiring and plumbing faults of a freshly built rig, as changes to the simulated world.

Each is present from the first sample (a rig built wrong, not a part failing mid-run) and
changes the physics or the wiring, never a flag a check could read: `rig selftest` has to
find it from the signals alone (docs/selftest.md). The names are the selftest's causes.

* `sensor-unpowered`: the MPXV5050GP's supply wire is off: Vs reads ~0 V at the DAQ and
  the sensor's output sits near 0 V;
* `sensor-channels-swapped`: the sensor's output and supply wires are swapped at the DAQ
  terminals (ai0 carries Vs, ai1 carries Vout);
* `pump-disconnected`: the pump's drive wire is off: the pump never turns;
* `leak`: a leaking fitting, an orifice in parallel with the duct, as large as the duct;
* `pickup-saturated`: the optical pickup's focus is set so far off that the lever at rest
  is beyond the linear zone: the output sits at its rail;
* `stage-monitor-open`: the X sensor-monitor wire of the Nano-Drive is open: its DAQ input
  reads ~0 V whatever the stage does;
* `mains-hum`: 50 Hz mains pickup (and its odd harmonics) on the high-impedance analog
  lines: the sensor output and the pickup's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

WIRING_FAULTS = (
    "sensor-unpowered",
    "sensor-channels-swapped",
    "pump-disconnected",
    "leak",
    "pickup-saturated",
    "stage-monitor-open",
    "mains-hum",
)

LEAK_CONDUCTANCE_RATIO = 1.0
"""Leak flow / duct flow at the same pressure: the line's time constant and its static
pressure both fall by 1 + ratio (laminar, linear flow through both: assumed)."""
PICKUP_REST_BEYOND_FOCUS_M = 8.0e-6
"""The lever at rest sits this far from focus: 2 µm past the ±6 µm linear zone."""
MAINS_FREQUENCY_HZ = 50.0
MAINS_AMPLITUDE_V = {"pressure_sensor_output": 0.008, "deflection_signal": 0.025}
"""Fundamental amplitude per line; the 3rd and 5th harmonics at 1/3 and 1/5 of it (the
shape a transformer's field and rectifier currents give)."""
OPEN_INPUT_NOISE_V_RMS = 0.5e-3
"""An open DAQ input (no bias path) reads near 0 V with a little noise."""
SENSOR_SIGNALS = ("pressure_sensor_output", "sensor_supply")


@dataclass(frozen=True)
class WiringFaults:
    """Which of WIRING_FAULTS are built into the simulated rig."""

    present: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        unknown = [name for name in self.present if name not in WIRING_FAULTS]
        if unknown:
            raise ValueError(
                f"unknown wiring fault {unknown[0]!r}; known: {', '.join(WIRING_FAULTS)}"
            )

    def __contains__(self, name: str) -> bool:
        return name in self.present

    def pneumatics(self, params):
        """The line's parameters with a leak orifice in parallel with the duct."""
        if "leak" not in self:
            return params
        factor = 1.0 + LEAK_CONDUCTANCE_RATIO
        return replace(
            params,
            line_time_constant_s=params.line_time_constant_s / factor,
            max_line_pressure_pa=params.max_line_pressure_pa / factor,
        )

    def pickup(self, params):
        """The pickup's parameters with its focus far off the lever's rest position."""
        if "pickup-saturated" not in self:
            return params
        return replace(params, rest_offset_m=PICKUP_REST_BEYOND_FOCUS_M)

    def pump_duty(self, duty_fraction: float) -> float:
        """The duty that reaches the pump's driver."""
        return 0.0 if "pump-disconnected" in self else duty_fraction

    def source_of(self, terminal_signal: str) -> str:
        """Which signal of the world arrives at the DAQ terminal meant for `terminal_signal`."""
        if "sensor-channels-swapped" in self:
            swap = {
                "pressure_sensor_output": "sensor_supply",
                "sensor_supply": "pressure_sensor_output",
            }
            return swap.get(terminal_signal, terminal_signal)
        return terminal_signal

    def at_terminals(
        self,
        out_v: np.ndarray,
        signals: Sequence[str],
        first_sample: int,
        sample_rate_hz: float,
        rng: np.random.Generator,
    ) -> None:
        """What the faults add at the DAQ terminals, in place on the block `out_v`."""
        n = out_v.shape[1]
        for row, name in enumerate(signals):
            if "sensor-unpowered" in self and self.source_of(name) in SENSOR_SIGNALS:
                # no supply: the sensor's output and the Vs wire both sit near 0 V
                out_v[row] = rng.standard_normal(n) * OPEN_INPUT_NOISE_V_RMS
            if "stage-monitor-open" in self and name == "stage_x_signal":
                out_v[row] = rng.standard_normal(n) * OPEN_INPUT_NOISE_V_RMS
            if "mains-hum" in self and self.source_of(name) in MAINS_AMPLITUDE_V:
                amplitude_v = MAINS_AMPLITUDE_V[self.source_of(name)]
                # phase-continuous across blocks: the time of each sample since the start
                t_s = (first_sample + np.arange(n)) / sample_rate_hz
                for harmonic in (1, 3, 5):
                    phase = 2 * math.pi * harmonic * MAINS_FREQUENCY_HZ * t_s + 0.3 * harmonic
                    out_v[row] += amplitude_v / harmonic * np.sin(phase)
