"""The up-down (hysteresis) sweep: start to stop by step, then back down to start.

The same stepped body as the pressure sweep; the step table's `direction` column tells
the rising branch (+1) from the falling one (-1), and the Fig. 7 plot draws both, so a
difference between them (friction in the line, a lever that does not relax) shows.
"""

from __future__ import annotations

from rig.engine.protocol import Protocol, RunOptions, RunPlan
from rig.protocols import pressure_sweep

NAME = "pressure-sweep-up-down"
PARAMETERS = pressure_sweep.PARAMETERS


def up_down(setpoints_kpa: tuple[float, ...]) -> tuple[float, ...]:
    """start -> stop -> start, the turning point visited once."""
    return setpoints_kpa + tuple(reversed(setpoints_kpa[:-1]))


def _prepare(config, values, options: RunOptions) -> RunPlan:
    sweep = pressure_sweep.plan_setpoints(
        up_down(pressure_sweep.linear_setpoints(values)),
        values["dwell"],
        config["sweep"],
        config["safety"]["max_pressure"],
    )
    return pressure_sweep.sweep_plan(sweep, values["cantilever"])


PROTOCOL = Protocol(
    name=NAME,
    title="up-down sweep: start to stop and back, both branches of Fig. 7",
    parameters=PARAMETERS,
    prepare=_prepare,
    summary=pressure_sweep.summary,
    shape="sweep",
    figure=pressure_sweep.sweep_figure,
    json_result=pressure_sweep.steps_json,
)
