"""The pressure sweep from Python with values already parsed: a thin door to the engine.

`rig.run("pressure-sweep", ...)` is the API for users; this keeps the older call shape
(config, parsed values, out) that tests and benchmarks use, through the same engine.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path

from rig.config import RigConfig
from rig.engine.delivery import Subscriber
from rig.engine.events import StepFinished
from rig.engine.protocol import RunOptions
from rig.engine.runner import PreparedRun, execute
from rig.protocols import pressure_sweep
from rig.protocols.pressure_sweep import DEFLECTION_VS_PRESSURE, NEEDED_CALIBRATION  # noqa: F401
from rig.run_session import RunOutcome


def run_sweep(
    config: RigConfig,
    values: dict[str, float],
    out: str | Path,
    *,
    seed: int | None = None,
    backend: str | None = None,
    calibration_dir: Path | None = None,
    accept_calibration: bool = False,
    subscribers: Iterable[Subscriber] = (),
    progress: Callable[..., None] | None = None,
    warn: Callable[[str], None] | None = None,
    protocol: str = pressure_sweep.NAME,
    world_overrides: dict | None = None,
) -> RunOutcome[list[dict]]:
    """Validate everything, then run the sweep; the outcome's result is the step table.

    `progress(index, count, setpoint_kpa, measured_kpa, displacement_um, time_s)` is
    called after each step (a subscriber to step-finished events). `world_overrides`: on
    a simulated rig, which lever the world holds (e.g. {"cantilever": "soft"})."""
    subscribers = list(subscribers)
    if progress is not None:
        subscribers.append(_step_progress(progress))
    options = RunOptions(
        out=out,
        backend=backend,
        seed=seed,
        calibration_dir=calibration_dir,
        accept_calibration=accept_calibration,
    )
    definition = pressure_sweep.PROTOCOL
    prepared = definition.prepare(config, values, options)
    prepared.spec = _renamed(prepared.spec, protocol)
    if world_overrides:
        import dataclasses

        prepared.spec = dataclasses.replace(prepared.spec, world_overrides=dict(world_overrides))
    return execute(
        PreparedRun(definition, values, config, options, prepared), subscribers=subscribers
    )


def _step_progress(progress: Callable[..., None]) -> Subscriber:
    def on_event(event) -> None:
        if isinstance(event, StepFinished):
            r = event.row
            progress(
                event.step_index,
                event.step_count,
                r["setpoint_kpa"],
                r["mean_pressure_kpa"],
                r["mean_displacement_um"],
                event.time_s,
            )

    return on_event


def _renamed(spec, protocol: str):
    import dataclasses

    return spec if spec.protocol == protocol else dataclasses.replace(spec, protocol=protocol)
