"""A pressure sweep from start to finish: devices, run file, protocol, shutdown.

The shutdown always runs: on completion, on a safety trip, on a device error, on Ctrl-C
or SIGTERM. It switches the pump off first, then stops acquisition, then closes the run
file with its final status and the reason, so no data already written is lost.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from calibration.records import CalibrationError, load_current, require
from drivers.errors import DeviceError
from drivers.mpxv5050gp import Mpxv5050gp
from drivers.optical_pickup import OpticalPickupReadout
from drivers.usb6361_spec import ai_code_width_v, ai_range_for
from rig.assembly import assemble
from rig.config import RigConfig
from rig.control_loop import CONTROL_TABLE, PressureLoop
from rig.errors import Aborted, RunFailed, UsageError
from rig.pid import Pid, PidGains
from rig.protocols import pressure_sweep
from rig.provenance import git_commit, software_version
from rig.runfile import Column, PlotSpec, RawChannel, RunFileWriter, json_attr
from rig.safety import LoopWatchdog, SafetyMonitor

CONTROL_COLUMNS = (
    Column("time_s", "s", "sample-clock time at the end of the block"),
    Column("setpoint_kpa", "kPa", "pressure setpoint (0: pump off)"),
    Column("pressure_kpa", "kPa", "measured pressure, block mean"),
    Column("drive_fraction", "", "controller output 0..1"),
    Column("duty_fraction", "", "PWM duty at the compressor"),
    Column("displacement_um", "um", "lever displacement towards the sample, block mean"),
    Column("step_index", "", "protocol step (-1: zeroing)", "i4"),
)


@dataclass
class SweepOutcome:
    path: Path
    status: str
    error: str
    steps: list[dict]
    simulated_time_s: float


def output_path(out: str | Path, protocol: str) -> Path:
    """A folder gets a timestamped name; a file path is used as given, never overwritten."""
    out = Path(out)
    if out.suffix.lower() in (".h5", ".hdf5", ".nxs"):
        if out.exists():
            raise UsageError(f"--out {out} already exists; run files are never overwritten")
        return out
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out} exists and is not a folder or an .h5 file name")
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S.%fZ")
    return out / f"{protocol}-{stamp}.h5"


@contextlib.contextmanager
def _termination_as_abort() -> Iterator[None]:
    """SIGTERM ends the run like Ctrl-C does: through the shutdown, with status aborted."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise Aborted("stopped by SIGTERM")

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _load_calibration(config: RigConfig, calibration_dir: Path | None):
    directory = calibration_dir or (
        Path(config["rig"]["calibration_dir"]) if config["rig"]["calibration_dir"] else None
    )
    try:
        records = load_current(directory)
        sensor_record = require(records, "pressure-sensor")
        deflection_record = require(records, "deflection")
    except CalibrationError as exc:
        raise UsageError(str(exc)) from None
    sensor = Mpxv5050gp(
        offset_fraction=sensor_record.values["offset_fraction"],
        sensitivity_per_kpa=sensor_record.values["sensitivity_per_kpa"],
    )
    pickup = OpticalPickupReadout(deflection_record.values["sensitivity_nm_per_v"])
    embedded = {
        kind: {"path": r.path, "record": r.record, "values": r.values, "toml": r.text}
        for kind, r in records.items()
    }
    return sensor, pickup, embedded


def run_sweep(
    config: RigConfig,
    values: dict[str, float],
    out: str | Path,
    *,
    seed: int | None = None,
    backend: str | None = None,
    calibration_dir: Path | None = None,
    progress: pressure_sweep.ProgressCallback | None = None,
) -> SweepOutcome:
    """Validate everything, then run the sweep; the run file always ends closed."""
    backend = backend or config["rig"]["backend"]
    seed = config.sim_seed if seed is None else seed
    sweep_plan = pressure_sweep.plan(values, config["sweep"], config["safety"]["max_pressure"])
    sensor, pickup, calibration = _load_calibration(config, calibration_dir)
    path = output_path(out, pressure_sweep.NAME)
    control = config["control"]
    gains = PidGains(
        kc=control["gain"],
        ti_s=control["integral_time"],
        td_s=control["derivative_time"],
        derivative_filter_n=control["derivative_filter"],
        setpoint_weight=control["setpoint_weight"],
    )
    raw_channels = []
    for c in config.channels:
        half = ai_range_for(c.min_v, c.max_v)
        raw_channels.append(RawChannel(c.name, c.physical_channel, half, ai_code_width_v(half)))
    run_file = RunFileWriter(
        path,
        root_attrs={
            "protocol": pressure_sweep.NAME,
            "backend": backend,
            "software_version": software_version(),
            "git_commit": git_commit(),
            "seed": seed,
            "config_source": config.source,
            "config_toml": config.text,
            "config_json": json_attr(config.resolved()),
            "calibration_json": json_attr(calibration),
            "protocol_parameters_json": json_attr(
                {
                    f"{k}_{p.unit}": values[k]
                    for k, p in ((p.name, p) for p in pressure_sweep.PARAMETERS)
                }
            ),
            "setpoints_kpa": list(sweep_plan.setpoints_kpa),
            "loop_rate_hz": control["loop_rate"],
            "block_samples": config.block_samples,
        },
        raw_channels=raw_channels,
        sample_rate_hz=config["daq"]["sample_rate"],
        tables={CONTROL_TABLE: CONTROL_COLUMNS, "steps": pressure_sweep.STEP_COLUMNS},
        plots=(
            PlotSpec(
                "deflection_vs_pressure",
                "steps",
                signal="mean_displacement_um",
                axis="mean_pressure_kpa",
                errors="std_displacement_um",
                title="lever displacement vs line pressure (paper Fig. 7)",
            ),
            PlotSpec(
                "pressure_trace",
                CONTROL_TABLE,
                signal="pressure_kpa",
                axis="time_s",
                title="measured line pressure",
            ),
        ),
        default_plot="deflection_vs_pressure",
    )
    status, error, steps, sim_time = "failed", "", [], 0.0
    zeros: dict[str, float] = {}
    with _termination_as_abort():
        try:
            with assemble(config, backend, seed) as rig:
                pid = Pid(
                    gains, output_min=0.0, output_max=1.0, rate_limit_per_s=control["rate_limit"]
                )
                run_file.create()
                watchdog = LoopWatchdog(config["safety"]["watchdog_timeout"], rig.compressor.off)
                loop = PressureLoop(
                    daq=rig.daq,
                    compressor=rig.compressor,
                    sensor=sensor,
                    pickup=pickup,
                    pid=pid,
                    safety=SafetyMonitor(max_pressure_kpa=config["safety"]["max_pressure"]),
                    run_file=run_file,
                    block_samples=config.block_samples,
                    watchdog=watchdog,
                )
                try:
                    with watchdog:
                        loop.start()
                        results = pressure_sweep.run(loop, sweep_plan, progress)
                    steps = [r.as_dict() for r in results]
                    status = "complete"
                finally:
                    sim_time = loop.time_s
                    zeros = {
                        "pressure_zero_fraction": loop.sensor.offset_fraction,
                        "deflection_zero_v": loop.pickup.zero_v,
                    }
                    problems = loop.shutdown()
                    if problems and status == "complete":
                        status, error = "failed", "; ".join(problems)
        except (KeyboardInterrupt, Aborted) as exc:
            status = "aborted"
            error = str(exc) or "stopped by Ctrl-C"
        except (RunFailed, DeviceError) as exc:
            status, error = "failed", str(exc)
        except UsageError:
            raise
        except Exception as exc:
            status, error = "failed", f"{type(exc).__name__}: {exc}"
        finally:
            if run_file._file is not None or path.exists():
                run_file.close(status, error, {"simulated_time_s": sim_time, **zeros})
    return SweepOutcome(path, status, error, steps, sim_time)
