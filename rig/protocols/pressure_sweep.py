"""The pressure-sweep protocol (paper Fig. 7): setpoints from start to stop by step.

Each step: regulate to the setpoint, wait until the measured pressure stays inside the
settling band for the hold time (fail the run if that takes longer than the maximum),
then dwell and average pressure and lever displacement. A 0 kPa setpoint means the pump
is off: the line vents to ambient. Everything is validated before any output moves.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rig.control_loop import PressureLoop
from rig.errors import UsageError
from rig.parameters import QuantityParameter
from rig.protocols.settling import settle
from rig.runfile import Column
from rig.step_metrics import NOT_A_STEP, step_response

NAME = "pressure-sweep"
SENSOR_RATED_MAX_KPA = 50.0  # MPXV5050GP pressure range
OVERPRESSURE_HEADROOM = 0.10
"""Setpoints stay this fraction below the trip, so overshoot and noise cannot trip it."""

PARAMETERS = (
    QuantityParameter("start", "kPa", "0kPa", "first setpoint", 0.0, SENSOR_RATED_MAX_KPA),
    QuantityParameter("stop", "kPa", "20kPa", "last setpoint", 0.0, SENSOR_RATED_MAX_KPA),
    QuantityParameter("step", "kPa", "1kPa", "setpoint increment", 0.0, SENSOR_RATED_MAX_KPA),
    QuantityParameter("dwell", "s", "2s", "time held and averaged after settling", 0.0, 3600.0),
)

STEP_COLUMNS = (
    Column("step_index", "", "step number, from 0", "i4"),
    Column("setpoint_kpa", "kPa", "pressure setpoint"),
    Column("mean_pressure_kpa", "kPa", "mean measured pressure over the dwell"),
    Column("std_pressure_kpa", "kPa", "standard deviation of the pressure samples over the dwell"),
    Column("mean_displacement_um", "um", "mean lever displacement towards the sample, dwell"),
    Column("std_displacement_um", "um", "standard deviation of the displacement samples, dwell"),
    Column("mean_duty_fraction", "", "mean compressor PWM duty over the dwell"),
    Column("rise_time_s", "s", "10-90 % rise time of the step"),
    Column("overshoot_percent", "%", "overshoot beyond the setpoint, % of the step"),
    Column("settling_time_s", "s", "time to stay within ±2 % of the step"),
    Column("step_start_s", "s", "sample-clock time the setpoint changed"),
    Column("dwell_start_s", "s", "sample-clock time the dwell began (settled)"),
    Column("dwell_s", "s", "dwell duration"),
)


@dataclass(frozen=True)
class SweepPlan:
    setpoints_kpa: tuple[float, ...]
    dwell_s: float
    settle_band_kpa: float
    settle_hold_s: float
    max_settle_s: float
    zero_time_s: float


def plan(values: dict[str, float], sweep_config: dict, max_pressure_kpa: float) -> SweepPlan:
    """The checked plan of a sweep; UsageError names the first bad parameter."""
    start, stop, step = values["start"], values["stop"], values["step"]
    if step <= 0:
        raise UsageError("--step must be above 0 kPa")
    if stop < start:
        raise UsageError(f"--stop {stop:g} kPa is below --start {start:g} kPa")
    highest_kpa = max_pressure_kpa * (1.0 - OVERPRESSURE_HEADROOM)
    if stop > highest_kpa:
        raise UsageError(
            f"--stop {stop:g} kPa is not below the overpressure limit "
            f"{max_pressure_kpa:g} kPa ([safety] max_pressure) with "
            f"{OVERPRESSURE_HEADROOM:.0%} headroom: at most {highest_kpa:g} kPa"
        )
    count = math.floor((stop - start) / step + 1e-9) + 1
    if count > 10_000:
        raise UsageError(f"{count} steps is more than the 10000 a sweep may have")
    setpoints = tuple(round(start + i * step, 9) for i in range(count))
    return SweepPlan(
        setpoints_kpa=setpoints,
        dwell_s=values["dwell"],
        settle_band_kpa=sweep_config["settle_band"],
        settle_hold_s=sweep_config["settle_hold"],
        max_settle_s=sweep_config["max_settle"],
        zero_time_s=sweep_config["zero_time"],
    )


@dataclass
class StepResult:
    row: tuple

    def as_dict(self) -> dict:
        return {c.name: v for c, v in zip(STEP_COLUMNS, self.row, strict=True)}


ProgressCallback = Callable[[int, int, float, float, float, float], None]
"""(step index, step count, setpoint kPa, measured kPa, displacement µm, time s)."""


def run(loop: PressureLoop, sweep: SweepPlan, progress: ProgressCallback | None = None):
    """Run the sweep on a started loop; yields nothing, appends one row per step."""
    results: list[StepResult] = []
    loop.zero(sweep.zero_time_s)
    count = len(sweep.setpoints_kpa)
    for index, setpoint in enumerate(sweep.setpoints_kpa):
        step_start_s = loop.time_s
        initial_kpa = loop.last.pressure_kpa if loop.last else 0.0
        loop.regulate(setpoint, index)
        times, pressures = settle(
            loop,
            setpoint,
            band_kpa=sweep.settle_band_kpa,
            hold_s=sweep.settle_hold_s,
            max_s=sweep.max_settle_s,
            what=f"step {index} ({setpoint:g} kPa)",
        )
        dwell_start_s = loop.time_s
        n = 0
        p_sum = p_sq = d_sum = d_sq = duty_sum = 0.0
        blocks = 0
        while loop.time_s - dwell_start_s < sweep.dwell_s - 1e-12:
            block = loop.step()
            times.append(block.time_s)
            pressures.append(block.pressure_kpa)
            n += block.n
            p_sum += block.pressure_sum
            p_sq += block.pressure_sum_sq
            d_sum += block.displacement_sum
            d_sq += block.displacement_sum_sq
            duty_sum += block.duty_fraction
            blocks += 1
        if n == 0:  # zero dwell: report the last block of the settling
            block = loop.last
            n, p_sum, p_sq = block.n, block.pressure_sum, block.pressure_sum_sq
            d_sum, d_sq = block.displacement_sum, block.displacement_sum_sq
            duty_sum, blocks = block.duty_fraction, 1
        mean_p, mean_d = p_sum / n, d_sum / n
        std_p = math.sqrt(max(p_sq / n - mean_p**2, 0.0))
        std_d = math.sqrt(max(d_sq / n - mean_d**2, 0.0))
        if abs(setpoint - initial_kpa) < sweep.settle_band_kpa:
            response = NOT_A_STEP  # no change to respond to (e.g. the 0 kPa step at the start)
        else:
            response = step_response(
                np.asarray(times),
                np.asarray(pressures),
                step_time_s=step_start_s,
                initial=initial_kpa,
                final=setpoint,
            )
        row = (
            index,
            setpoint,
            mean_p,
            std_p,
            mean_d,
            std_d,
            duty_sum / blocks,
            response.rise_time_s,
            response.overshoot_percent,
            response.settling_time_s,
            step_start_s,
            dwell_start_s,
            loop.time_s - dwell_start_s,
        )
        loop.run_file.append_row("steps", row)
        results.append(StepResult(row))
        if progress:
            progress(index, count, setpoint, mean_p, mean_d, loop.time_s)
    return results
