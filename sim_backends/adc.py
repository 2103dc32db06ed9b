"""The DAQ's analog-to-digital conversion: what a 16-bit ADC does to a voltage.

Shared by every simulated DAQ so they all quantise alike: the input is clipped to the
channel's range (as a real front end saturates) and rounded to the range's code width.
"""

from __future__ import annotations

import numpy as np

from drivers.usb6361_spec import AI_RESOLUTION_BITS, ai_code_width_v


class Adc:
    def __init__(self, half_ranges_v: list[float]) -> None:
        self.code_width_v = np.array([ai_code_width_v(r) for r in half_ranges_v])[:, None]
        self._codes_per_v = 1.0 / self.code_width_v  # within an ulp of dividing
        self.code_min = -(2 ** (AI_RESOLUTION_BITS - 1))
        self.code_max = 2 ** (AI_RESOLUTION_BITS - 1) - 1

    def quantise(self, volts: np.ndarray) -> None:
        """In place: volts -> the nearest code's voltage, clipped to the range."""
        np.multiply(volts, self._codes_per_v, out=volts)
        np.rint(volts, out=volts)
        np.minimum(volts, self.code_max, out=volts)
        np.maximum(volts, self.code_min, out=volts)
        np.multiply(volts, self.code_width_v, out=volts)
