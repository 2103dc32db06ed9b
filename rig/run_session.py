"""One run from start to finish: calibration, devices, run file, body, shutdown.

Every procedure (the pressure sweep, the calibrations, scans) runs through here, so each
gets the same guarantees: everything is validated before any output moves; the shutdown
always runs, on completion, a safety trip, a device error, Ctrl-C or SIGTERM, and puts
the pump off first, then stops acquisition, then closes the run file with its final
status and the reason. No data already written is lost.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Generic, TypeVar

from drivers.errors import DeviceError
from drivers.mpxv5050gp import Mpxv5050gp
from drivers.optical_pickup import OpticalPickupReadout
from drivers.usb6361_spec import ai_code_width_v, ai_range_for
from rig.assembly import AssembledRig, assemble
from rig.calibration_check import CalibrationUse, select_records
from rig.config import CHANNEL_NAMES, RigConfig
from rig.control_loop import CONTROL_TABLE, PressureLoop
from rig.errors import Aborted, RunFailed, UsageError
from rig.pid import Pid, PidGains
from rig.provenance import git_commit, software_version
from rig.runfile import Column, PlotSpec, RawChannel, RunFileWriter, json_attr
from rig.safety import LoopWatchdog, SafetyMonitor

T = TypeVar("T")

CONTROL_COLUMNS = (
    Column("time_s", "s", "sample-clock time at the end of the block"),
    Column("setpoint_kpa", "kPa", "pressure setpoint (0: pump off)"),
    Column("pressure_kpa", "kPa", "measured pressure, block mean"),
    Column("drive_fraction", "", "controller output 0..1"),
    Column("duty_fraction", "", "PWM duty at the compressor"),
    Column("displacement_um", "um", "lever displacement towards the sample, block mean"),
    Column("step_index", "", "protocol step (-1: zeroing)", "i4"),
)
PRESSURE_TRACE = PlotSpec(
    "pressure_trace",
    CONTROL_TABLE,
    signal="pressure_kpa",
    axis="time_s",
    title="measured line pressure",
)


@dataclass(frozen=True)
class RunSpec:
    """What a procedure adds to the common run: its name, tables, plots and needs."""

    protocol: str
    needed_calibration: tuple[str, ...]
    optional_calibration: tuple[str, ...] = ()
    """Kinds used when present (e.g. the old deflection record, to engage while making a
    new one)."""
    tables: dict[str, Sequence[Column]] = field(default_factory=dict)
    plots: Sequence[PlotSpec] = (PRESSURE_TRACE,)
    default_plot: str = "pressure_trace"
    attrs: dict[str, Any] = field(default_factory=dict)
    channels: tuple[str, ...] = CHANNEL_NAMES
    """Analog inputs to acquire and store, by config name."""
    with_stage: bool = False
    world_overrides: dict[str, Any] = field(default_factory=dict)
    """On a simulated rig: which cantilever and sample the world holds."""
    layout_hook: Callable[[Any], None] | None = None
    """Creates the procedure's own groups in the run file before SWMR starts."""


@dataclass
class RunContext:
    """What a procedure's body works with."""

    config: RigConfig
    rig: AssembledRig
    loop: PressureLoop
    run_file: RunFileWriter
    calibration: CalibrationUse
    final_attrs: dict[str, Any] = field(default_factory=dict)
    """Figures the body wants stored as root attributes when the file is closed."""


@dataclass
class RunOutcome(Generic[T]):
    path: Path
    status: str
    error: str
    result: T | None
    simulated_time_s: float
    warnings: list[str]
    run_uid: str


def output_path(out: str | Path, protocol: str) -> Path:
    """A folder gets a timestamped name; a file path is used as given, never overwritten.

    The folder is made (and must be writable) here, before any device is opened.
    """
    out = Path(out)
    if out.suffix.lower() in (".h5", ".hdf5", ".nxs"):
        if out.exists():
            raise UsageError(f"--out {out} already exists; run files are never overwritten")
        path = out
    else:
        if out.exists() and not out.is_dir():
            raise UsageError(f"--out {out} exists and is not a folder or an .h5 file name")
        stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S.%fZ")
        path = out / f"{protocol}-{stamp}.h5"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out {out}: cannot make the folder {path.parent} ({exc})") from None
    if not os.access(path.parent, os.W_OK):
        raise UsageError(f"--out {out}: the folder {path.parent} is not writable")
    return path


STOP_SIGNALS = tuple(
    getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGBREAK") if hasattr(signal, name)
)
"""Ctrl-C, SIGTERM and, on Windows, Ctrl-Break: each ends the run through the shutdown."""


@contextlib.contextmanager
def termination_as_abort() -> Iterator[dict | None]:
    """The first stop signal aborts the run (status aborted); any further one, arriving
    while the shutdown puts the outputs in their safe state and closes the file, is only
    noted: interrupting the shutdown itself would leave outputs or the file half done."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    state = {"stopping": False}

    def handler(signum, frame):
        name = signal.Signals(signum).name
        if state["stopping"]:
            print(f"rig: {name} noted; finishing the shutdown first", file=sys.stderr)
            return
        state["stopping"] = True
        raise Aborted(f"stopped by {name}" if name != "SIGINT" else "stopped by Ctrl-C")

    previous = {sig: signal.signal(sig, handler) for sig in STOP_SIGNALS}
    try:
        yield state
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def sensor_and_pickup(use: CalibrationUse) -> tuple[Mpxv5050gp, OpticalPickupReadout]:
    sensor_values = use.records["pressure-sensor"].values
    sensor = Mpxv5050gp(
        offset_fraction=sensor_values["offset_fraction"],
        sensitivity_per_kpa=sensor_values["sensitivity_per_kpa"],
    )
    deflection = use.records.get("deflection")
    pickup = OpticalPickupReadout(
        deflection.values["sensitivity_nm_per_v"] if deflection else ROUGH_NM_PER_V
    )
    return sensor, pickup


ROUGH_NM_PER_V = 1000.0
"""Pickup sensitivity assumed when no deflection record exists: good enough to engage by
(a threshold of nanometres), never used for a measured height (those runs require one)."""


def pid_from_config(config: RigConfig) -> Pid:
    control = config["control"]
    gains = PidGains(
        kc=control["gain"],
        ti_s=control["integral_time"],
        td_s=control["derivative_time"],
        derivative_filter_n=control["derivative_filter"],
        setpoint_weight=control["setpoint_weight"],
    )
    return Pid(gains, output_min=0.0, output_max=1.0, rate_limit_per_s=control["rate_limit"])


def run_procedure(
    config: RigConfig,
    spec: RunSpec,
    out: str | Path,
    body: Callable[[RunContext], T],
    *,
    seed: int | None = None,
    backend: str | None = None,
    calibration_dir: Path | None = None,
    accept_calibration: bool = False,
    warn: Callable[[str], None] | None = None,
) -> RunOutcome[T]:
    """Run `body` on a fully assembled rig; the run file always ends closed.

    Raises UsageError (nothing started, no file) for bad input; anything that goes wrong
    once the run has started ends in the returned outcome's status and error instead.
    """
    backend = backend or config["rig"]["backend"]
    seed = config.sim_seed if seed is None else seed
    if "pressure-sensor" not in spec.needed_calibration:
        raise ValueError("every run reads the pressure sensor: it needs its calibration")
    use = select_records(
        config,
        spec.needed_calibration,
        optional=spec.optional_calibration,
        backend=backend,
        calibration_dir=calibration_dir,
        accept_calibration=accept_calibration,
    )
    for message in use.warnings + [f"override: {o}" for o in use.overrides]:
        (warn or _warn)(f"calibration: {message}")
    sensor, pickup = sensor_and_pickup(use)
    path = output_path(out, spec.protocol)
    raw_channels = []
    for c in config.channels_named(spec.channels):
        half = ai_range_for(c.min_v, c.max_v)
        raw_channels.append(RawChannel(c.name, c.physical_channel, half, ai_code_width_v(half)))
    run_file = RunFileWriter(
        path,
        root_attrs={
            "protocol": spec.protocol,
            "backend": backend,
            "software_version": software_version(),
            "git_commit": git_commit(),
            "seed": seed,
            "config_source": config.source,
            "config_toml": config.text,
            "config_json": json_attr(config.resolved()),
            "calibration_dir": use.directory,
            "calibration_json": json_attr(use.embedded()),
            "calibration_warnings": json_attr(use.warnings),
            "calibration_overrides": json_attr(use.overrides),
            "loop_rate_hz": config["control"]["loop_rate"],
            "block_samples": config.block_samples,
            **spec.attrs,
        },
        raw_channels=raw_channels,
        sample_rate_hz=config["daq"]["sample_rate"],
        tables={CONTROL_TABLE: CONTROL_COLUMNS, **spec.tables},
        plots=spec.plots,
        default_plot=spec.default_plot,
        layout_hook=spec.layout_hook,
    )
    status, error, result, sim_time = "failed", "", None, 0.0
    final_attrs: dict[str, Any] = {}
    with termination_as_abort() as stop_state:
        try:
            with assemble(
                config,
                backend,
                seed,
                channels=spec.channels,
                with_stage=spec.with_stage,
                world_overrides=spec.world_overrides,
            ) as rig:
                run_file.create()
                timeout_s = config["safety"]["watchdog_timeout"]
                watchdog = LoopWatchdog(
                    timeout_s,
                    lambda: rig.compressor.trip(
                        f"the control loop stalled for more than {timeout_s:g} s"
                    ),
                )
                loop = PressureLoop(
                    daq=rig.daq,
                    compressor=rig.compressor,
                    sensor=sensor,
                    pickup=pickup,
                    pid=pid_from_config(config),
                    safety=SafetyMonitor(max_pressure_kpa=config["safety"]["max_pressure"]),
                    run_file=run_file,
                    block_samples=config.block_samples,
                    watchdog=watchdog,
                )
                context = RunContext(config, rig, loop, run_file, use, final_attrs)
                try:
                    with watchdog:
                        loop.start()
                        result = body(context)
                    status = "complete"
                finally:
                    if stop_state is not None:
                        stop_state["stopping"] = True  # from here on: shutdown only
                    sim_time = loop.time_s
                    final_attrs.setdefault("pressure_zero_fraction", loop.sensor.offset_fraction)
                    final_attrs.setdefault("deflection_zero_v", loop.pickup.zero_v)
                    problems = loop.shutdown()
                    # the audit trail of the safe state: what the pump was left at
                    final_attrs["pump_duty_at_close"] = float(rig.compressor.pwm.duty_fraction)
                    if rig.stage is not None:  # retract and centre while the loop is stopped
                        try:
                            rig.stage.park()
                        except Exception as exc:  # recorded, never hidden
                            problems.append(f"parking the stage failed: {exc}")
                    if problems and status == "complete":
                        status, error = "failed", "; ".join(problems)
                    elif problems:
                        error = f"{error}; " + "; ".join(problems)
        except (KeyboardInterrupt, Aborted) as exc:
            status = "aborted"
            error = str(exc) or "stopped by Ctrl-C"
            if stop_state is not None:
                stop_state["stopping"] = True
        except (RunFailed, DeviceError) as exc:
            status, error = "failed", str(exc)
        except UsageError as exc:  # found by a body after the start: the run still failed
            status, error = "failed", str(exc)
        except Exception as exc:
            status, error = "failed", f"{type(exc).__name__}: {exc}"
        finally:
            if stop_state is not None:
                stop_state["stopping"] = True
            if run_file.created:
                run_file.close(status, error, {"simulated_time_s": sim_time, **final_attrs})
    return RunOutcome(path, status, error, result, sim_time, use.warnings, run_file.run_uid)


def _warn(message: str) -> None:
    print(f"rig: warning: {message}", file=sys.stderr)
