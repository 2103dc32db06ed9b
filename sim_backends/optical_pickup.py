"""The DVD optical pickup read as a deflection sensor: tip displacement -> volts.

The astigmatic focus-error signal is linear over a few µm around focus (docs/references.md §7,
Hwu et al.: about 6 µm in total) and saturates beyond. Volts rise as the tip moves towards
the sample (down); the sign is a property of how the pickup is mounted, recorded in the
deflection calibration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class OpticalPickupParameters:
    sensitivity_v_per_m: float = 1.5e6
    """1.5 V/µm: an assumed TIA gain; the deflection calibration measures it on a rig."""
    linear_half_range_m: float = 6.0e-6
    """Linear zone ±6 µm around focus, enough for Fig. 7's 4 µm."""
    noise_v_rms: float = 0.0015
    """About 1 nm rms of displacement at 1.5 V/µm over the DAQ bandwidth."""
    offset_v: float = 0.0
    """Focus set so that the lever at rest reads 0 V."""
    rest_offset_m: float = 0.0
    """Where the lever at rest is from focus (0: focused on it; a misadjusted focus puts
    it elsewhere, up to beyond the linear zone)."""


class OpticalPickup:
    def __init__(self, params: OpticalPickupParameters) -> None:
        self.params = params

    def output_v(
        self, downward_displacement_m: np.ndarray, noise: np.ndarray, out_v: np.ndarray
    ) -> None:
        """`noise` is standard normal, one per sample; it is scaled here."""
        p = self.params
        np.add(downward_displacement_m, p.rest_offset_m, out=out_v)
        np.minimum(out_v, p.linear_half_range_m, out=out_v)
        np.maximum(out_v, -p.linear_half_range_m, out=out_v)
        out_v *= p.sensitivity_v_per_m
        out_v += p.offset_v
        noise *= p.noise_v_rms
        out_v += noise
