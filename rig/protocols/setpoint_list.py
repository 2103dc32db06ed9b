"""An explicit list of setpoints, visited in the order given ("0, 5, 12, 5, 0 kPa").

The stepped body of the pressure sweep; the order is the operator's, so a list can
revisit a pressure, go down first, or probe a few points of interest without a sweep.
"""

from __future__ import annotations

from rig.engine.protocol import Protocol, RunOptions, RunPlan
from rig.parameters import QuantityListParameter, QuantityParameter
from rig.protocols import pressure_sweep

NAME = "pressure-setpoints"
PARAMETERS = (
    QuantityListParameter(
        "setpoints",
        "kPa",
        "0, 5, 12, 5, 0 kPa",
        "setpoints in the order to visit them",
        0.0,
        pressure_sweep.SENSOR_RATED_MAX_KPA,
    ),
    QuantityParameter("dwell", "s", "2s", "time held and averaged after settling", 0.0, 3600.0),
    pressure_sweep.CANTILEVER,
)


def _prepare(config, values, options: RunOptions) -> RunPlan:
    sweep = pressure_sweep.plan_setpoints(
        values["setpoints"],
        values["dwell"],
        config["sweep"],
        config["safety"]["max_pressure"],
        parameter="setpoints",
    )
    return pressure_sweep.sweep_plan(sweep, values["cantilever"])


PROTOCOL = Protocol(
    name=NAME,
    title="setpoint list: the given pressures in the given order",
    parameters=PARAMETERS,
    prepare=_prepare,
    summary=pressure_sweep.summary,
    shape="sweep",
    figure=pressure_sweep.sweep_figure,
    json_result=pressure_sweep.steps_json,
)
