"""Tip height from the optical-pickup voltage through the deflection calibration.

The calibration record gives the sensitivity in nm/V with the convention "positive volts =
tip towards the sample" (drivers/optical_pickup.py); height here is upward positive
(docs/references.md §2: eta and delta positive towards the duct), so by default height falls as the
volts rise.

The sensitivity that makes the height equal the surface under the tip is the one measured
in contact, on the constant-compliance part of a force curve (docs/references.md §7): it includes
the contact compliance. `compliance_sensitivity_nm_per_v` fits it. A pickup-only gain
(volts per metre of free lever motion) makes a scanned step read low by the contact
transmission k0/(k0 + K_tip) (docs/references.md §2, "Checks"; 10/11 for the tuned preset).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rig.analysis._checks import finite_samples


def height_from_deflection_m(
    deflection_v: np.ndarray,
    sensitivity_nm_per_v: float,
    *,
    zero_v: float = 0.0,
    positive_volts_towards_sample: bool = True,
) -> np.ndarray:
    """Tip height (m, upward positive) from pickup volts: (V - zero_v) * sensitivity."""
    if not (math.isfinite(sensitivity_nm_per_v) and sensitivity_nm_per_v > 0):
        raise ValueError(
            f"the deflection sensitivity must be a positive number of nm/V, "
            f"not {sensitivity_nm_per_v!r}"
        )
    sign = -1.0 if positive_volts_towards_sample else 1.0
    volts = np.asarray(deflection_v, dtype=float)
    return sign * (volts - zero_v) * (sensitivity_nm_per_v * 1e-9)


@dataclass(frozen=True)
class ComplianceFit:
    """Straight line volts = intercept + slope * z over the contact part of a force curve."""

    sensitivity_nm_per_v: float  # 1e9 / |slope|
    uncertainty_nm_per_v: float
    slope_v_per_m: float
    intercept_v: float
    residual_rms_v: float


def compliance_sensitivity_nm_per_v(
    surface_z_m: np.ndarray, deflection_v: np.ndarray
) -> ComplianceFit:
    """Deflection sensitivity from the constant-compliance (in contact) part of a force curve.

    `surface_z_m` is the sample (stage Z) height and `deflection_v` the pickup volts, both
    over the contact part only (the caller cuts the approach and the jump). Least squares.
    """
    _, (z, v) = finite_samples(surface_z_m=surface_z_m, deflection_v=deflection_v, min_samples=3)
    if np.ptp(z) <= 0:
        raise ValueError("the force curve does not move the sample: no compliance slope")
    design = np.column_stack([np.ones_like(z), z - z.mean()])
    coef, *_ = np.linalg.lstsq(design, v, rcond=None)
    residual = v - design @ coef
    slope = float(coef[1])
    if slope == 0:
        raise ValueError("the pickup does not respond to the sample height: zero compliance slope")
    dof = max(z.size - 2, 1)
    slope_se = math.sqrt(float(residual @ residual) / dof / float(np.sum((z - z.mean()) ** 2)))
    sensitivity = 1e9 / abs(slope)
    return ComplianceFit(
        sensitivity_nm_per_v=sensitivity,
        uncertainty_nm_per_v=sensitivity * slope_se / abs(slope),
        slope_v_per_m=slope,
        intercept_v=float(coef[0] - slope * z.mean()),
        residual_rms_v=float(np.sqrt(np.mean(residual**2))),
    )
