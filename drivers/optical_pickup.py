"""The DVD optical pickup as a deflection sensor: volts -> tip displacement.

The pickup itself has no protocol: it is an analog input. What is device knowledge here
is its calibration (nm per volt, measured on a hard sample) and its zero (the reading with
the lever at rest), both of which the rig supplies.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class OpticalPickupReadout:
    sensitivity_nm_per_v: float
    """From the deflection calibration; positive volts mean the tip moved towards the sample."""
    zero_v: float = 0.0

    def displacement_m(self, signal_v: np.ndarray | float):
        """Tip displacement towards the sample (down), from the rest position."""
        return (np.subtract(signal_v, self.zero_v)) * (self.sensitivity_nm_per_v * 1e-9)

    def zeroed(self, rest_signal_v: float) -> OpticalPickupReadout:
        return OpticalPickupReadout(self.sensitivity_nm_per_v, zero_v=rest_signal_v)
