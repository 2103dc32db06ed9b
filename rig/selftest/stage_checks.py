"""Checks of the stage: each axis moves, its sensor monitor follows, Z retracts.

Pure functions of what was commanded, what the controller's own sensor answered (through
Madlib) and what the monitor output read on the DAQ at each settled position. The
monitor's scale is full scale / range (the Nano-Drive maps each axis's range onto
0..10 V), so its slope against the controller's range is the coefficient checked.
"""

from __future__ import annotations

import numpy as np

from rig.selftest.verdict import Verdict, advice_for

POSITION_TOLERANCE_UM = 0.05
"""The controller's sensor against the target once settled: 50 nm (its resolution is
0.1 nm XY, 0.4 nm Z; 50 nm leaves room for a real loop's settling)."""
SLOPE_TOLERANCE = 0.02
"""Monitor volts per µm against full scale / range: ±2 % (a wrong range or a divider)."""
OFFSET_TOLERANCE_V = 0.1
"""Monitor reading minus slope x position: ±0.1 V (0.5 µm on X, 0.2 µm on Z)."""
OPEN_MONITOR_BELOW_V = 0.05
OPEN_SLOPE_FRACTION = 0.1


def stage_axis(
    axis: str,
    commanded_um: np.ndarray,
    controller_um: np.ndarray,
    monitor_v: np.ndarray,
    range_um: float,
    full_scale_v: float,
    *,
    retract_to_um: float | None = None,
    record_scale: float | None = None,
) -> Verdict:
    """One axis moved through `commanded_um` (settled at each); for Z the last target is
    the retract position `retract_to_um`, which both sensors must then read."""
    name = f"stage-{axis}"
    commanded = np.asarray(commanded_um, dtype=float)
    controller = np.asarray(controller_um, dtype=float)
    monitor = np.asarray(monitor_v, dtype=float)
    expected_slope = full_scale_v / range_um
    slope, offset = np.polyfit(commanded, monitor, 1)
    position_error = float(np.max(np.abs(controller - commanded)))
    figures = {
        "monitor_slope_v_per_um": float(slope),
        "expected_slope_v_per_um": expected_slope,
        "monitor_offset_v": float(offset),
        "controller_error_um": position_error,
        "range_um": range_um,
    }
    if record_scale is not None:
        figures["record_scale"] = record_scale
    span = float(np.ptp(commanded))
    value = (
        f"monitor {slope:.4f} V/µm over {span:g} µm (offset {offset:+.3f} V); controller "
        f"within {position_error * 1e3:.1f} nm of each target"
    )
    expected = (
        f"{expected_slope:.4f} V/µm ±{SLOPE_TOLERANCE:.0%} (10 V over {range_um:g} µm), "
        f"offset ±{OFFSET_TOLERANCE_V:g} V, controller within {POSITION_TOLERANCE_UM * 1e3:g} nm"
    )
    if record_scale is not None:
        expected += f"; record coefficient {record_scale:g} (re-measure: rig calibrate stage)"
    if position_error > POSITION_TOLERANCE_UM:
        advice = (
            f"the {axis} axis did not reach its targets by its own sensor: check the "
            "Nano-Drive (power, USB, the axis cable) and that nothing blocks the stage"
        )
        return Verdict(name, "fail", value, expected, "", advice, figures)
    if abs(slope) < OPEN_SLOPE_FRACTION * expected_slope and np.max(np.abs(monitor)) < (
        OPEN_MONITOR_BELOW_V
    ):
        advice = f"{axis} monitor: " + advice_for("stage-monitor-open")
        return Verdict(name, "fail", value, expected, "stage-monitor-open", advice, figures)
    if abs(slope / expected_slope - 1) > SLOPE_TOLERANCE or abs(offset) > OFFSET_TOLERANCE_V:
        advice = (
            f"the {axis} monitor follows with the wrong scale or offset: is it wired to "
            f"the {axis} monitor output (not another axis), and is the range right?"
        )
        return Verdict(name, "fail", value, expected, "", advice, figures)
    if retract_to_um is not None:
        retracted_um = float(monitor[-1] / expected_slope)
        figures["retracted_um"] = retracted_um
        value += f"; retracted to {retracted_um:.3f} µm"
        expected += f"; retract to {retract_to_um:g} µm"
        if abs(retracted_um - retract_to_um) > POSITION_TOLERANCE_UM + OFFSET_TOLERANCE_V / (
            expected_slope
        ):
            advice = "Z did not come back to its park position: check the Z axis"
            return Verdict(name, "fail", value, expected, "", advice, figures)
    return Verdict(name, "pass", value, expected, figures=figures)
