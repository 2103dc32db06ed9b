"""`rig calibrate aero`: the air-stream map of the installed lever and holder (Fig. 7).

A pressure sweep past the lift-off, then a smooth-hinge fit of displacement against line
pressure: the slope of the linear range, the lift-off pressure (where the rise and fall
lines meet), and the effective-pressure factor, i.e. the force on the lever per kPa of
line pressure divided by 1 kPa acting on the lever's plan area (Table 1 spring constant
and size). The paper calls for this after every change of the sensor's components.

Uncertainties (expanded, k = 3) combine the fit with the pressure sensor's span
uncertainty and the deflection calibration's uncertainty.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from rig.calibrations.fits import combine, fit_lift_off
from rig.calibrations.pressure_zero import COVERAGE_FACTOR
from rig.config import RigConfig
from rig.errors import RunFailed
from rig.protocols import pressure_sweep
from rig.run_session import RunOutcome
from rig.sweep_run import run_sweep

NAME = "calibrate-aero"


def lever_from_table1(cantilever: str) -> tuple[float, float]:
    """(spring constant N/m, plan area m²) of a Table 1 lever."""
    from sim_backends.cantilever.parameters import TABLE_1

    row = TABLE_1[cantilever]
    return row.spring_constant_n_per_m, row.length_m * row.width_m


def aero_values(steps: list[dict], records: dict, cantilever: str) -> dict:
    pressure = np.array([s["mean_pressure_kpa"] for s in steps])
    displacement = np.array([s["mean_displacement_um"] for s in steps])
    try:
        fit = fit_lift_off(pressure, displacement)
    except ValueError as exc:
        raise RunFailed(f"no aero calibration stored: {exc}") from exc
    span_u = records["pressure-sensor"].values.get("span_uncertainty_fraction", 0.025)
    deflection = records["deflection"].values
    deflection_u = deflection["uncertainty_nm_per_v"] / deflection["sensitivity_nm_per_v"]
    rise_u = abs(fit.rise_slope) * combine(
        fit.rise_slope_u / abs(fit.rise_slope), span_u, deflection_u
    )
    lift_u = combine(fit.lift_off_u, span_u * fit.lift_off)
    spring_n_per_m, area_m2 = lever_from_table1(cantilever)
    # force per Pa of line pressure / (1 Pa x plan area); µm/kPa = 1e-9 m/Pa
    factor = spring_n_per_m * fit.rise_slope * 1e-9 / area_m2
    return {
        "rise_slope_um_per_kpa": fit.rise_slope,
        "rise_slope_uncertainty_um_per_kpa": COVERAGE_FACTOR * rise_u,
        "fall_slope_um_per_kpa": fit.fall_slope,
        "fall_slope_uncertainty_um_per_kpa": COVERAGE_FACTOR * fit.fall_slope_u,
        "lift_off_pressure_kpa": fit.lift_off,
        "lift_off_uncertainty_kpa": COVERAGE_FACTOR * lift_u,
        "knee_width_kpa": fit.knee_width,
        "effective_pressure_factor": factor,
        "effective_pressure_factor_uncertainty": factor
        * COVERAGE_FACTOR
        * rise_u
        / abs(fit.rise_slope),
        "spring_constant_n_per_m": spring_n_per_m,
        "lever_area_m2": area_m2,
        "fit_residual_rms_um": fit.residual_rms,
    }, fit


def run_aero(
    config: RigConfig,
    values: dict[str, float],
    out: str | Path,
    *,
    cantilever: str = "stiff",
    seed: int | None = None,
    backend: str | None = None,
    calibration_dir: Path | None = None,
    accept_calibration: bool = False,
    warn: Callable[[str], None] | None = None,
    progress: pressure_sweep.ProgressCallback | None = None,
) -> RunOutcome[list[dict]]:
    return run_sweep(
        config,
        values,
        out,
        seed=seed,
        backend=backend,
        calibration_dir=calibration_dir,
        accept_calibration=accept_calibration,
        progress=progress,
        warn=warn,
        protocol=NAME,
    )
