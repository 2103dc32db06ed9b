"""The pressure sweep as a run: its tables and plots on the common run session."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from rig.config import RigConfig
from rig.protocols import pressure_sweep
from rig.run_session import PRESSURE_TRACE, RunContext, RunOutcome, RunSpec, run_procedure
from rig.runfile import PlotSpec, json_attr

NEEDED_CALIBRATION = ("pressure-sensor", "deflection")

DEFLECTION_VS_PRESSURE = PlotSpec(
    "deflection_vs_pressure",
    "steps",
    signal="mean_displacement_um",
    axis="mean_pressure_kpa",
    errors="std_displacement_um",
    title="lever displacement vs line pressure (paper Fig. 7)",
)


def run_sweep(
    config: RigConfig,
    values: dict[str, float],
    out: str | Path,
    *,
    seed: int | None = None,
    backend: str | None = None,
    calibration_dir: Path | None = None,
    accept_calibration: bool = False,
    progress: pressure_sweep.ProgressCallback | None = None,
    warn: Callable[[str], None] | None = None,
    protocol: str = pressure_sweep.NAME,
) -> RunOutcome[list[dict]]:
    """Validate everything, then run the sweep; the outcome's result is the step table."""
    sweep_plan = pressure_sweep.plan(values, config["sweep"], config["safety"]["max_pressure"])
    spec = RunSpec(
        protocol=protocol,
        needed_calibration=NEEDED_CALIBRATION,
        tables={"steps": pressure_sweep.STEP_COLUMNS},
        plots=(DEFLECTION_VS_PRESSURE, PRESSURE_TRACE),
        default_plot=DEFLECTION_VS_PRESSURE.group,
        attrs={
            "protocol_parameters_json": json_attr(
                {f"{p.name}_{p.unit}": values[p.name] for p in pressure_sweep.PARAMETERS}
            ),
            "setpoints_kpa": list(sweep_plan.setpoints_kpa),
        },
    )

    def body(context: RunContext) -> list[dict]:
        results = pressure_sweep.run(context.loop, sweep_plan, progress)
        return [r.as_dict() for r in results]

    return run_procedure(
        config,
        spec,
        out,
        body,
        seed=seed,
        backend=backend,
        calibration_dir=calibration_dir,
        accept_calibration=accept_calibration,
        warn=warn,
    )
