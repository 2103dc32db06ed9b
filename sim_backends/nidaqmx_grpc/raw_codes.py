"""Raw AI data of the simulated USB-6361: the 16-bit ADC codes behind the volts.

The simulated ADC (sim_backends/adc.py) rounds each voltage to a code of its range, so a
read's volts are exactly code x code width; the raw reads return those codes. DAQmx's
device scaling coefficients (AI.DevScalingCoeff) are the polynomial from code to volts,
lowest order first: here [0, code width], where a real device's calibration adds an offset
and higher-order terms of its own.
"""

from __future__ import annotations

import numpy as np

from drivers.usb6361_spec import AI_RESOLUTION_BITS, ai_code_width_v

RAW_SAMPLE_BITS = 16


def codes_from_volts(volts: np.ndarray, half_ranges_v: list[float]) -> np.ndarray:
    """(n_channels, n) volts, already quantised -> int16 codes of each channel's range."""
    widths = np.array([ai_code_width_v(r) for r in half_ranges_v])[:, None]
    return np.rint(volts / widths).astype(np.int16)


def scaling_coefficients(half_range_v: float) -> list[float]:
    return [0.0, ai_code_width_v(half_range_v), 0.0, 0.0]


def resolution_bits() -> int:
    return AI_RESOLUTION_BITS
