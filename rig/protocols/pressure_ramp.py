"""The pressure ramp: the setpoint moves at a constant rate from start to stop (and back).

Instead of steps and dwells, the PID follows a moving setpoint and every block's
measured pressure and displacement are binned by measured pressure, so the table is a
displacement-vs-pressure curve at the resolution of the bin width. Binning by the
measured (not the set) pressure keeps the curve right although the loop lags a moving
setpoint. With `up_down` the falling branch is binned separately.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rig.engine.events import BinsFinished, Progress
from rig.engine.protocol import (
    PRESSURE_TRACE,
    Protocol,
    RunOptions,
    RunPlan,
    RunSpec,
)
from rig.parameters import FlagParameter, ParameterError, QuantityParameter
from rig.plots.sweep import ramp_figure
from rig.protocols import pressure_sweep
from rig.protocols.settling import settle
from rig.runfile import Column, PlotSpec

NAME = "pressure-ramp"
PARAMETERS = (
    QuantityParameter(
        "start", "kPa", "0kPa", "ramp start", 0.0, pressure_sweep.SENSOR_RATED_MAX_KPA
    ),
    QuantityParameter("stop", "kPa", "20kPa", "ramp end", 0.0, pressure_sweep.SENSOR_RATED_MAX_KPA),
    QuantityParameter("rate", "kPa/s", "0.5kPa/s", "setpoint rate of change", 0.001, 20.0),
    QuantityParameter("bin", "kPa", "0.5kPa", "width of the pressure bins", 0.01, 10.0),
    FlagParameter("up_down", "ramp back down to start after reaching stop"),
    pressure_sweep.CANTILEVER,
)
BIN_COLUMNS = (
    Column("direction", "", "+1 rising branch, -1 falling branch", "i1"),
    Column("pressure_bin_kpa", "kPa", "centre of the measured-pressure bin"),
    Column("mean_pressure_kpa", "kPa", "mean measured pressure of the samples in the bin"),
    Column("std_pressure_kpa", "kPa", "standard deviation of those pressure samples"),
    Column("mean_displacement_um", "um", "mean lever displacement towards the sample"),
    Column("std_displacement_um", "um", "standard deviation of those displacement samples"),
    Column("samples", "", "samples in the bin", "i8"),
)
DISPLACEMENT_VS_PRESSURE = PlotSpec(
    "deflection_vs_pressure",
    "bins",
    signal="mean_displacement_um",
    axis="mean_pressure_kpa",
    errors="std_displacement_um",
    title="lever displacement vs line pressure, ramp (paper Fig. 7)",
)


@dataclass(frozen=True)
class RampPlan:
    start_kpa: float
    stop_kpa: float
    rate_kpa_per_s: float
    bin_kpa: float
    up_down: bool
    zero_time_s: float
    settle_band_kpa: float
    settle_hold_s: float
    max_settle_s: float

    def ramp_s(self) -> float:
        return (self.stop_kpa - self.start_kpa) / self.rate_kpa_per_s

    def planned_duration_s(self) -> float:
        return self.zero_time_s + self.ramp_s() * (2 if self.up_down else 1)


def plan(values, sweep_config: dict, max_pressure_kpa: float) -> RampPlan:
    start, stop = values["start"], values["stop"]
    if stop <= start:
        raise ParameterError("stop", f"{stop:g} kPa must be above start {start:g} kPa")
    pressure_sweep.plan_setpoints((start, stop), 0.0, sweep_config, max_pressure_kpa)
    duration_s = (stop - start) / values["rate"]
    if duration_s > 24 * 3600:
        raise ParameterError(
            "rate", f"{values['rate']:g} kPa/s takes {duration_s:.0f} s; at most a day"
        )
    return RampPlan(
        start,
        stop,
        values["rate"],
        values["bin"],
        bool(values["up_down"]),
        sweep_config["zero_time"],
        sweep_config["settle_band"],
        sweep_config["settle_hold"],
        sweep_config["max_settle"],
    )


class _Bins:
    """Running sums per (direction, bin): the table is made once, at the end."""

    def __init__(self, start_kpa: float, width_kpa: float) -> None:
        self.start_kpa = start_kpa
        self.width_kpa = width_kpa
        self.sums: dict[tuple[int, int], list[float]] = {}

    def add(self, direction: int, block) -> None:
        key = (direction, round((block.pressure_kpa - self.start_kpa) / self.width_kpa))
        s = self.sums.setdefault(key, [0.0, 0.0, 0.0, 0.0, 0])
        s[0] += block.pressure_sum
        s[1] += block.pressure_sum_sq
        s[2] += block.displacement_sum
        s[3] += block.displacement_sum_sq
        s[4] += block.n

    def rows(self) -> list[tuple]:
        rows = []
        for (direction, index), (p, pp, d, dd, n) in sorted(
            self.sums.items(), key=lambda kv: (-kv[0][0], kv[0][1] * kv[0][0])
        ):
            mean_p, mean_d = p / n, d / n
            rows.append(
                (
                    direction,
                    self.start_kpa + index * self.width_kpa,
                    mean_p,
                    math.sqrt(max(pp / n - mean_p**2, 0.0)),
                    mean_d,
                    math.sqrt(max(dd / n - mean_d**2, 0.0)),
                    n,
                )
            )
        return rows


def run(loop, ramp: RampPlan, publish) -> list[dict]:
    """Ramp on a started loop; publishes the bins at the end (the engine records them)."""
    loop.zero(ramp.zero_time_s)
    if ramp.start_kpa > 0:
        loop.regulate(ramp.start_kpa, 0)
        settle(
            loop,
            ramp.start_kpa,
            band_kpa=ramp.settle_band_kpa,
            hold_s=ramp.settle_hold_s,
            max_s=ramp.max_settle_s,
            what=f"the ramp start ({ramp.start_kpa:g} kPa)",
        )
    bins = _Bins(ramp.start_kpa, ramp.bin_kpa)
    branches = [(1, ramp.start_kpa, ramp.stop_kpa)]
    if ramp.up_down:
        branches.append((-1, ramp.stop_kpa, ramp.start_kpa))
    total_s = ramp.ramp_s() * len(branches)
    done_s = 0.0
    next_report_s = 1.0
    for branch, (direction, from_kpa, to_kpa) in enumerate(branches):
        t0 = loop.protocol_time_s
        duration_s = abs(to_kpa - from_kpa) / ramp.rate_kpa_per_s
        while True:
            elapsed_s = loop.protocol_time_s - t0
            if elapsed_s >= duration_s - 1e-12:
                break
            # the setpoint for the coming block: where the ramp is at its end
            ahead_s = min(elapsed_s + loop.dt_s, duration_s)
            loop.regulate(from_kpa + direction * ramp.rate_kpa_per_s * ahead_s, branch)
            block = loop.step()
            bins.add(direction, block)
            if done_s + elapsed_s >= next_report_s:
                next_report_s += 1.0
                publish(
                    Progress(
                        block.time_s,
                        text=(
                            f"ramp {'up' if direction > 0 else 'down'}: setpoint "
                            f"{loop.setpoint_kpa or 0.0:.3f} kPa, measured "
                            f"{block.pressure_kpa:.3f} kPa, displacement "
                            f"{block.displacement_um:.3f} µm"
                        ),
                        fraction_done=(done_s + elapsed_s) / total_s,
                    )
                )
        done_s += duration_s
    loop.regulate(None, len(branches))
    rows = [{c.name: v for c, v in zip(BIN_COLUMNS, row, strict=True)} for row in bins.rows()]
    publish(BinsFinished(loop.time_s, rows=tuple(rows)))
    return rows


def format_bins(rows: list[dict]) -> str:
    lines = [
        f"{'branch':>6} {'bin':>8} {'pressure':>9} {'± std':>7} {'displ.':>8} {'± std':>7} "
        f"{'samples':>8}\n{'':>6} {'kPa':>8} {'kPa':>9} {'kPa':>7} {'µm':>8} {'µm':>7}"
    ]
    for r in rows:
        lines.append(
            f"{'up' if r['direction'] > 0 else 'down':>6} {r['pressure_bin_kpa']:>8.3f} "
            f"{r['mean_pressure_kpa']:>9.3f} {r['std_pressure_kpa']:>7.3f} "
            f"{r['mean_displacement_um']:>8.3f} {r['std_displacement_um']:>7.3f} "
            f"{r['samples']:>8d}"
        )
    return "\n".join(lines)


def _prepare(config, values, options: RunOptions) -> RunPlan:
    ramp = plan(values, config["sweep"], config["safety"]["max_pressure"])
    spec = RunSpec(
        needed_calibration=pressure_sweep.NEEDED_CALIBRATION,
        tables={"bins": BIN_COLUMNS},
        plots=(DISPLACEMENT_VS_PRESSURE, PRESSURE_TRACE),
        default_plot=DISPLACEMENT_VS_PRESSURE.group,
        world={"cantilever": values["cantilever"]},
    )
    return RunPlan(
        spec,
        lambda context: run(context.loop, ramp, context.publish),
        {"step_count": 0, "planned_duration_s": ramp.planned_duration_s()},
    )


def summary(rows: list[dict] | None) -> str:
    return format_bins(rows or [])


def bins_json(rows: list[dict] | None) -> dict:
    return {"bins": [pressure_sweep.json_safe(r) for r in (rows or [])]}


PROTOCOL = Protocol(
    name=NAME,
    title="pressure ramp: a moving setpoint, displacement binned by measured pressure",
    parameters=PARAMETERS,
    prepare=_prepare,
    summary=summary,
    shape="ramp",
    figure=ramp_figure,
    json_result=bins_json,
)
