"""The pressure-sweep protocol (paper Fig. 7): setpoints from start to stop by step.

Each step: regulate to the setpoint, wait until the measured pressure stays inside the
settling band for the hold time (fail the run if that takes longer than the maximum),
then dwell and average pressure and lever displacement. A 0 kPa setpoint means the pump
is off: the line vents to ambient. Everything is validated before any output moves.

The stepped body here serves every protocol that visits a list of setpoints: the
up-down (hysteresis) sweep and the explicit setpoint list declare their own parameters
and only make a different list.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rig.control.step_metrics import NOT_A_STEP, step_response
from rig.engine.events import Event, StepFinished, StepSettled, StepStarted
from rig.engine.loop import PressureLoop
from rig.engine.protocol import (
    PRESSURE_TRACE,
    Protocol,
    RunOptions,
    RunPlan,
    RunSpec,
)
from rig.parameters import ChoiceParameter, ParameterError, QuantityParameter
from rig.plots.sweep import sweep_figure
from rig.protocols.settling import settle
from rig.runfile import Column, PlotSpec

NAME = "pressure-sweep"
SENSOR_RATED_MAX_KPA = 50.0  # MPXV5050GP pressure range
OVERPRESSURE_HEADROOM = 0.10
"""Setpoints stay this fraction below the trip, so overshoot and noise cannot trip it."""

CANTILEVER = ChoiceParameter(
    "cantilever", ("stiff", "soft"), "stiff", "Table 1 lever the simulated rig holds"
)
"""On a simulated rig, which lever the world holds; on hardware, which lever's records
(the aero record is per lever) a run selects."""
PARAMETERS = (
    QuantityParameter("start", "kPa", "0kPa", "first setpoint", 0.0, SENSOR_RATED_MAX_KPA),
    QuantityParameter("stop", "kPa", "20kPa", "last setpoint", 0.0, SENSOR_RATED_MAX_KPA),
    QuantityParameter("step", "kPa", "1kPa", "setpoint increment", 0.0, SENSOR_RATED_MAX_KPA),
    QuantityParameter("dwell", "s", "2s", "time held and averaged after settling", 0.0, 3600.0),
    CANTILEVER,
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
    Column("direction", "", "+1 pressure rising to this step, -1 falling, 0 neither", "i1"),
)
NEEDED_CALIBRATION = ("pressure-sensor", "deflection")
DEFLECTION_VS_PRESSURE = PlotSpec(
    "deflection_vs_pressure",
    "steps",
    signal="mean_displacement_um",
    axis="mean_pressure_kpa",
    errors="std_displacement_um",
    title="lever displacement vs line pressure (paper Fig. 7)",
)


@dataclass(frozen=True)
class SweepPlan:
    setpoints_kpa: tuple[float, ...]
    dwell_s: float
    settle_band_kpa: float
    settle_hold_s: float
    max_settle_s: float
    zero_time_s: float

    @property
    def directions(self) -> tuple[int, ...]:
        """+1 where a step raises the setpoint, -1 where it lowers it, 0 otherwise."""
        previous = (0.0, *self.setpoints_kpa[:-1])
        return tuple(
            0 if abs(s - p) < 1e-9 else (1 if s > p else -1)
            for s, p in zip(self.setpoints_kpa, previous, strict=True)
        )

    def planned_duration_s(self) -> float:
        """At least this much sample clock: zeroing, and per step a settling hold and dwell."""
        per_step = self.settle_hold_s + self.dwell_s
        return self.zero_time_s + per_step * len(self.setpoints_kpa)


def linear_setpoints(values: dict[str, float]) -> tuple[float, ...]:
    """start, start + step, ... stop; refused unless the steps land on stop exactly."""
    start, stop, step = values["start"], values["stop"], values["step"]
    if step <= 0:
        raise ParameterError("step", "must be above 0 kPa")
    if stop < start:
        raise ParameterError("stop", f"{stop:g} kPa is below start {start:g} kPa")
    intervals = (stop - start) / step
    count = round(intervals) + 1
    if not math.isfinite(intervals) or count > 10_000:
        raise ParameterError(
            "step", f"{step:g} kPa makes more than the 10000 steps a sweep may have"
        )
    if abs(intervals - round(intervals)) > 1e-6:
        below = start + math.floor(intervals) * step
        raise ParameterError(
            "stop",
            f"{stop:g} kPa is not reached from start {start:g} kPa in steps of {step:g} kPa "
            f"(the last step would be {below:g} kPa); choose a stop of {below:g} or "
            f"{below + step:g} kPa",
        )
    return tuple(round(start + i * step, 9) for i in range(count))


def plan(values: dict[str, float], sweep_config: dict, max_pressure_kpa: float) -> SweepPlan:
    """The checked plan of a start/stop/step sweep; ParameterError names the bad parameter."""
    return plan_setpoints(linear_setpoints(values), values["dwell"], sweep_config, max_pressure_kpa)


def plan_setpoints(
    setpoints_kpa: Sequence[float],
    dwell_s: float,
    sweep_config: dict,
    max_pressure_kpa: float,
    parameter: str = "stop",
) -> SweepPlan:
    """The checked plan of any list of setpoints (each below the trip with headroom)."""
    if not setpoints_kpa:
        raise ParameterError(parameter, "gives no setpoint")
    if len(setpoints_kpa) > 10_000:
        raise ParameterError(parameter, f"gives {len(setpoints_kpa)} steps; at most 10000")
    highest_kpa = max_pressure_kpa * (1.0 - OVERPRESSURE_HEADROOM)
    top = max(setpoints_kpa)
    if top > highest_kpa:
        raise ParameterError(
            parameter,
            f"{top:g} kPa is not below the overpressure limit "
            f"{max_pressure_kpa:g} kPa ([safety] max_pressure) with "
            f"{OVERPRESSURE_HEADROOM:.0%} headroom: at most {highest_kpa:g} kPa",
        )
    return SweepPlan(
        setpoints_kpa=tuple(float(s) for s in setpoints_kpa),
        dwell_s=dwell_s,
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


Publish = Callable[[Event], None]
ProgressCallback = Callable[[int, int, float, float, float, float], None]
"""(step index, step count, setpoint kPa, measured kPa, displacement µm, time s)."""
DIRECTION_WORDS = {1: "up", -1: "down", 0: ""}


def run(loop: PressureLoop, sweep: SweepPlan, publish: Publish):
    """Run the sweep on a started loop; publishes each step's row (the engine records it)
    and returns the rows."""
    results: list[StepResult] = []
    loop.zero(sweep.zero_time_s)
    count = len(sweep.setpoints_kpa)
    for index, (setpoint, direction) in enumerate(
        zip(sweep.setpoints_kpa, sweep.directions, strict=True)
    ):
        step_start_s = loop.time_s
        step_start_protocol_s = loop.protocol_time_s
        initial_kpa = loop.last.pressure_kpa if loop.last else 0.0
        loop.regulate(setpoint, index)
        publish(
            StepStarted(
                step_start_s,
                step_index=index,
                step_count=count,
                setpoint_kpa=setpoint,
                direction=DIRECTION_WORDS[direction],
            )
        )
        times, pressures = settle(
            loop,
            setpoint,
            band_kpa=sweep.settle_band_kpa,
            hold_s=sweep.settle_hold_s,
            max_s=sweep.max_settle_s,
            what=f"step {index} ({setpoint:g} kPa)",
        )
        dwell_start_s = loop.time_s
        dwell_start_protocol_s = loop.protocol_time_s
        publish(
            StepSettled(
                dwell_start_s,
                step_index=index,
                setpoint_kpa=setpoint,
                pressure_kpa=loop.last.pressure_kpa,
            )
        )
        n = 0
        p_sum = p_sq = d_sum = d_sq = duty_sum = 0.0
        blocks = 0
        # the dwell runs on the protocol's clock: a pause neither counts nor is averaged
        while loop.protocol_time_s - dwell_start_protocol_s < sweep.dwell_s - 1e-12:
            block = loop.step()
            times.append(block.protocol_time_s)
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
                step_time_s=step_start_protocol_s,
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
            loop.protocol_time_s - dwell_start_protocol_s,
            direction,
        )
        result = StepResult(row)
        results.append(result)
        publish(StepFinished(loop.time_s, step_index=index, step_count=count, row=result.as_dict()))
    return results


def sweep_spec(sweep: SweepPlan, cantilever: str) -> RunSpec:
    """The run-file layout of every stepped sweep: the step table and the Fig. 7 plot."""
    return RunSpec(
        needed_calibration=NEEDED_CALIBRATION,
        tables={"steps": STEP_COLUMNS},
        plots=(DEFLECTION_VS_PRESSURE, PRESSURE_TRACE),
        default_plot=DEFLECTION_VS_PRESSURE.group,
        attrs={"setpoints_kpa": list(sweep.setpoints_kpa)},
        world={"cantilever": cantilever},
    )


def sweep_plan(sweep: SweepPlan, cantilever: str) -> RunPlan:
    """The run plan of every stepped sweep (start/stop/step, up-down, a setpoint list)."""

    def body(context) -> list[dict]:
        return [r.as_dict() for r in run(context.loop, sweep, context.publish)]

    return RunPlan(
        sweep_spec(sweep, cantilever),
        body,
        {"step_count": len(sweep.setpoints_kpa), "planned_duration_s": sweep.planned_duration_s()},
    )


def _prepare(config, values: dict[str, Any], options: RunOptions) -> RunPlan:
    sweep = plan(values, config["sweep"], config["safety"]["max_pressure"])
    return sweep_plan(sweep, values["cantilever"])


def steps_json(steps: list[dict] | None) -> dict[str, Any]:
    """The step table as plain data (`--json`)."""
    return {"steps": [json_safe(s) for s in (steps or [])]}


def json_safe(value):
    """NaN as None (JSON has no NaN), through dicts and lists."""
    if isinstance(value, float) and math.isnan(value):
        return None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    return value


def format_table(steps: list[dict]) -> str:
    """The step table for people: one row per step, units in the header."""
    with_direction = len({int(s.get("direction", 0)) for s in steps} - {0}) > 1
    header = (
        f"{'step':>4} {'setpoint':>9} {'pressure':>9} {'± std':>7} {'displ.':>8} {'± std':>7} "
        f"{'rise':>7} {'overshoot':>9} {'settling':>8}" + ("  dir" if with_direction else "") + "\n"
        f"{'':>4} {'kPa':>9} {'kPa':>9} {'kPa':>7} {'µm':>8} {'µm':>7} "
        f"{'ms':>7} {'%':>9} {'ms':>8}"
    )
    lines = [header]

    def ms(v):
        return "—" if math.isnan(v) else f"{v * 1e3:.1f}"

    for s in steps:
        overshoot = "—" if math.isnan(s["overshoot_percent"]) else f"{s['overshoot_percent']:.2f}"
        lines.append(
            f"{s['step_index']:>4} {s['setpoint_kpa']:>9.3f} {s['mean_pressure_kpa']:>9.3f} "
            f"{s['std_pressure_kpa']:>7.3f} {s['mean_displacement_um']:>8.3f} "
            f"{s['std_displacement_um']:>7.3f} {ms(s['rise_time_s']):>7} {overshoot:>9} "
            f"{ms(s['settling_time_s']):>8}"
            + (f"  {DIRECTION_WORDS[int(s.get('direction', 0))]:>4}" if with_direction else "")
        )
    return "\n".join(lines)


def summary(steps: list[dict] | None) -> str:
    return format_table(steps or [])


PROTOCOL = Protocol(
    name=NAME,
    title="pressure sweep: start to stop by step, displacement per step (Fig. 7)",
    parameters=PARAMETERS,
    prepare=_prepare,
    summary=summary,
    shape="sweep",
    figure=sweep_figure,
    json_result=steps_json,
)
