"""The NXP MPXV5050GP gauge pressure sensor (0-50 kPa), read through two analog inputs.

Datasheet transfer function (docs/references.md §3): Vout = Vs (0.018 P/kPa + 0.04). The output
is ratiometric, so the supply Vs is measured on its own channel and the pressure is taken
from Vout / Vs: supply drift cancels. The fault thresholds are the engineering rules of
docs/references.md §3, scaled with the measured supply where they are ratiometric.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drivers.errors import SensorFaultError

NOMINAL_SENSITIVITY_PER_KPA = 0.018  # fraction of Vs per kPa
NOMINAL_OFFSET_FRACTION = 0.04  # fraction of Vs at 0 kPa (0.20 V at 5 V)
RATED_SUPPLY_V = 5.0

OPEN_OR_GROUNDED_BELOW_V = 0.05
"""Below any possible offset (min 0.088 V): an open output wire, a short to GND, no supply."""
SATURATED_ABOVE_V = 4.9
"""Above the rated full-scale output (max 4.813 V at 5 V): saturated or shorted to Vs."""
SUPPLY_RANGE_V = (4.75, 5.25)
OFFSET_RANGE_V = (0.088, 0.313)
"""Datasheet offset band at 0 kPa, Vs = 5 V: an auto-zero outside it is a fault."""


@dataclass(frozen=True)
class Mpxv5050gp:
    """Converts block of (Vout, Vs) samples to gauge pressure in kPa and checks for faults."""

    offset_fraction: float = NOMINAL_OFFSET_FRACTION
    sensitivity_per_kpa: float = NOMINAL_SENSITIVITY_PER_KPA

    def pressure_kpa(self, output_v: np.ndarray | float, supply_v: np.ndarray | float):
        """Gauge pressure from output and measured supply, sample by sample.

        Readings slightly below 0 kPa are returned as they are (down to about -1.25 kPa is
        inside the datasheet's error band); clamping would bias an average taken at rest.
        """
        return (np.divide(output_v, supply_v) - self.offset_fraction) / self.sensitivity_per_kpa

    def output_v(self, pressure_kpa: float, supply_v: float = RATED_SUPPLY_V) -> float:
        """The datasheet transfer function: the output this calibration expects."""
        return supply_v * (self.sensitivity_per_kpa * pressure_kpa + self.offset_fraction)

    def check(self, mean_output_v: float, mean_supply_v: float) -> None:
        """Raise `SensorFaultError` when the sensor cannot be working.

        Block means are checked, so a single noisy sample cannot trip it but a wire that
        comes off trips within one block.
        """
        low, high = SUPPLY_RANGE_V
        if not low <= mean_supply_v <= high:
            raise SensorFaultError(
                f"MPXV5050GP supply {mean_supply_v:.3f} V is outside {low}..{high} V "
                "(sensor supply fault or supply channel disconnected)"
            )
        scale = mean_supply_v / RATED_SUPPLY_V
        if mean_output_v < OPEN_OR_GROUNDED_BELOW_V * scale:
            raise SensorFaultError(
                f"MPXV5050GP output {mean_output_v:.3f} V is below any valid offset "
                "(open output wire, output shorted to ground, or no sensor supply)"
            )
        if mean_output_v > SATURATED_ABOVE_V * scale:
            raise SensorFaultError(
                f"MPXV5050GP output {mean_output_v:.3f} V is saturated "
                "(above the 50 kPa rated range, or output shorted to its supply)"
            )

    def zeroed(self, mean_output_v: float, mean_supply_v: float) -> Mpxv5050gp:
        """A copy whose offset makes the given reading (taken at 0 kPa gauge) read 0 kPa.

        Refused when the reading is outside the datasheet offset band: that is a fault or
        a line still under pressure, not something to calibrate away.
        """
        self.check(mean_output_v, mean_supply_v)
        scale = mean_supply_v / RATED_SUPPLY_V
        low, high = (v * scale for v in OFFSET_RANGE_V)
        if not low <= mean_output_v <= high:
            raise SensorFaultError(
                f"MPXV5050GP zero reading {mean_output_v:.3f} V is outside the datasheet "
                f"offset band {low:.3f}..{high:.3f} V: the line is not vented or the sensor "
                "is faulty"
            )
        return Mpxv5050gp(
            offset_fraction=mean_output_v / mean_supply_v,
            sensitivity_per_kpa=self.sensitivity_per_kpa,
        )
