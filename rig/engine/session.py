"""One run from start to finish: records, lock, name, devices, file, loop, body, shutdown.

Every protocol's run (sweeps, ramps, scans, a calibration's measuring run, the selftest)
is a `RunSession`, so each gets the same guarantees: everything is validated before any
output moves; the shutdown always runs, on completion, a safety trip, a device error, a
stop from the run handle, Ctrl-C or SIGTERM, and puts the pump off first, then stops
acquisition, parks the stage, then closes the run file with its final status and the
reason. No data already written is lost. The run publishes events (rig/engine/events.py)
to its bus; the run file's event log, tables and scan lines are recorders of them
(rig/engine/recorders.py).

The steps are the session's methods, in the order `execute` calls them.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from drivers.errors import DeviceError
from drivers.mpxv5050gp import Mpxv5050gp
from drivers.optical_pickup import OpticalPickupReadout
from drivers.usb6361_spec import ai_code_width_v, ai_range_for
from rig.config import RigConfig
from rig.control.pid import Pid, PidGains
from rig.control.safety import LoopWatchdog, SafetyMonitor
from rig.devices.assembly import AssembledRig, assemble, rig_lock
from rig.engine import recorders
from rig.engine.calibration import CalibrationUse, select_records
from rig.engine.control import RunControl
from rig.engine.delivery import EventBus
from rig.engine.events import RunFinished, RunStarted
from rig.engine.events import Warning as WarningEvent
from rig.engine.loop import CONTROL_TABLE, PressureLoop
from rig.engine.protocol import PreparedRun, RunContext, RunOutcome
from rig.engine.signals import stop_on_signals
from rig.errors import Aborted, RunFailed, UsageError
from rig.runfile import Column, RawChannel, RunFileWriter, json_attr
from rig.runfile.claim import check_room, output_path, release_claim
from rig.runfile.provenance import git_commit, look_up_git_commit_ahead, software_version

CONTROL_COLUMNS = (
    Column("time_s", "s", "sample-clock time at the end of the block"),
    Column("setpoint_kpa", "kPa", "pressure setpoint (0: pump off)"),
    Column("pressure_kpa", "kPa", "measured pressure, block mean"),
    Column("drive_fraction", "", "controller output 0..1"),
    Column("duty_fraction", "", "PWM duty at the compressor"),
    Column("displacement_um", "um", "lever displacement towards the sample, block mean"),
    Column("step_index", "", "protocol step (-1: zeroing)", "i4"),
)
SHUTDOWN_BUDGET_S = 5.0
"""The longest the whole shutdown may wait on devices (pump off, stop, park, close)."""
ROUGH_NM_PER_V = 1000.0
"""Pickup sensitivity assumed when no deflection record exists: good enough to engage by
(a threshold of nanometres), never used for a measured height (those runs require one)."""


class RunSession:
    """One prepared run on an assembled rig; `execute()` runs it and returns its outcome.

    Raises UsageError (nothing started, no file) for bad input found before the start;
    anything that goes wrong once the run has started ends in the outcome's status and
    error instead."""

    def __init__(self, run: PreparedRun, control: RunControl, bus: EventBus) -> None:
        if run.plan.spec is None or run.plan.body is None:
            raise ValueError(f"{run.protocol.name}: a run needs a spec and a body")
        self.run = run
        self.protocol = run.protocol.name
        self.spec = run.plan.spec
        self.config: RigConfig = run.config
        self.control = control
        self.bus = bus
        options = run.options
        self.backend = options.backend or self.config["rig"]["backend"]
        self.seed = self.config.sim_seed if options.seed is None else options.seed
        self.metadata: dict[str, Any] = {
            "sample_name": options.sample_name,
            "operator": options.operator,
            "note": options.note,
            **run.plan.planned,
        }
        self.status, self.error, self.result, self.sim_time_s = "failed", "", None, 0.0
        self.final_attrs: dict[str, Any] = {}
        self.shutdown_problems: list[str] = []
        self._failure: BaseException | None = None
        self.path: Path | None = None
        self.run_file: RunFileWriter | None = None
        self.calibration: CalibrationUse | None = None

    # -- the steps -----------------------------------------------------------------------
    def execute(self) -> RunOutcome:
        look_up_git_commit_ahead()  # on a helper thread, while the devices open
        self.calibration = self.select_calibration()
        with self.lock():
            self.path = self.claim()
            self.run_file = self.open_file()
            with stop_on_signals(self.control):
                try:
                    with self.assemble() as rig:
                        self.create_file(rig)
                        self.announce()
                        loop = self.make_loop(rig)
                        try:
                            self.run_body(rig, loop)
                        except BaseException as exc:
                            # the first error, kept before a closing step can replace it
                            self.record_failure(exc)
                            raise
                        finally:
                            self.shut_down(rig, loop)
                except BaseException as exc:
                    self.record_failure(exc)
                    if not isinstance(exc, Exception | KeyboardInterrupt):
                        raise
                finally:
                    self.close_file()
        self.bus.publish(
            RunFinished(self.sim_time_s, status=self.status, error=self.error, path=str(self.path))
        )
        return RunOutcome(
            self.path,
            self.status,
            self.error,
            self.result,
            self.sim_time_s,
            self.calibration.warnings,
            self.run_file.run_uid,
        )

    def select_calibration(self) -> CalibrationUse:
        """The records the run may use; refused (UsageError) before anything is claimed."""
        spec = self.spec
        if "pressure-sensor" not in spec.needed_calibration:
            raise ValueError("every run reads the pressure sensor: it needs its calibration")
        options = self.run.options
        use = select_records(
            self.config,
            spec.needed_calibration,
            optional=spec.optional_calibration,
            backend=self.backend,
            calibration_dir=options.calibration_dir,
            accept_calibration=options.accept_calibration,
            world_overrides=spec.world,
        )
        messages = [f"override: {o}" for o in use.overrides]
        if not self.bus.wants("warning"):  # else they reach the subscribers as events (the
            messages = use.warnings + messages  # console prints them): printed once either way
        for message in messages:
            print(f"rig: warning: calibration: {message}", file=sys.stderr)
        return use

    def lock(self):
        """The rig is ours before anything is claimed or opened: a second process is
        refused here, naming the first, with nothing written."""
        return rig_lock(self.config, self.backend, self.spec.with_stage)

    def claim(self) -> Path:
        """The run file's name, claimed; refused when the disk cannot hold the run."""
        path = output_path(self.run.options.out, self.protocol)
        try:
            check_room(
                path, self.metadata.get("planned_duration_s"), self.config, len(self.spec.channels)
            )
        except UsageError:
            release_claim(path)
            raise
        return path

    def open_file(self) -> RunFileWriter:
        """The writer, with the whole layout declared (created once the devices are open)."""
        config, spec, use = self.config, self.spec, self.calibration
        options = self.run.options
        raw_channels = []
        for c in config.channels_named(spec.channels):
            half = ai_range_for(c.min_v, c.max_v)
            raw_channels.append(RawChannel(c.name, c.physical_channel, half, ai_code_width_v(half)))
        run_file = RunFileWriter(
            self.path,
            root_attrs={
                "protocol": self.protocol,
                "protocol_shape": self.run.protocol.shape,
                "backend": self.backend,
                "software_version": software_version(),
                "seed": self.seed,
                "config_source": config.source,
                "config_toml": config.text,
                "config_json": json_attr(config.resolved()),
                "calibration_dir": use.directory,
                "calibration_json": json_attr(use.embedded()),
                "calibration_warnings": json_attr(use.warnings),
                "calibration_overrides": json_attr(use.overrides),
                "loop_rate_hz": config["control"]["loop_rate"],
                "block_samples": config.block_samples,
                "sample_name": str(self.metadata.get("sample_name", "")),
                "operator": str(self.metadata.get("operator", "")),
                "note": str(self.metadata.get("note", "")),
                **_planned_attrs(self.run.plan.planned),
                "meta_json": json_attr(dict(options.meta)),
                **_queue_attrs(options.queue),
                # every run's resolved parameters, as its form and `rig.run` take them; a
                # protocol may write its own record of them in their place (the scan
                # resolves `--speed max` and the air to blow)
                "protocol_parameters_json": json_attr(self.run.parameters_record()),
                **spec.attrs,
            },
            raw_channels=raw_channels,
            sample_rate_hz=config["daq"]["sample_rate"],
            tables={
                CONTROL_TABLE: CONTROL_COLUMNS,
                recorders.EVENT_TABLE: recorders.EVENT_COLUMNS,
                **spec.tables,
            },
            plots=spec.plots,
            default_plot=spec.default_plot,
            layout_hook=_chained(spec.layout_hook, _sample_and_operator(self.metadata)),
            compression=self.run.options.compression or config["runfile"]["compression"],
        )
        self.bus.record_with(recorders.event_log(run_file))
        self.bus.record_with(recorders.tables(run_file, spec.tables))
        if spec.with_stage:
            self.bus.record_with(recorders.scan_lines(run_file))
        return run_file

    @contextlib.contextmanager
    def assemble(self) -> Iterator[AssembledRig]:
        with assemble(
            self.config,
            self.backend,
            self.seed,
            channels=self.spec.channels,
            with_stage=self.spec.with_stage,
            world_overrides=self.spec.world,
        ) as rig:
            yield rig

    def create_file(self, rig: AssembledRig) -> None:
        sensor, pickup = sensor_and_pickup(self.calibration)
        self._sensor, self._pickup = sensor, pickup
        config = self.config
        # asked here, not in open_file: the look-up (execute) has had the devices' time
        self.run_file.root_attrs["git_commit"] = git_commit()
        self.run_file.create(
            extra_layout=lambda entry: _write_instrument(entry, rig, sensor, pickup, config)
        )

    def announce(self) -> None:
        self.bus.publish(
            RunStarted(
                float("nan"),
                protocol=self.protocol,
                run_uid=self.run_file.run_uid,
                path=str(self.path),
                backend=self.backend,
                parameters=self.run.parameters_record(),
                metadata=self.metadata,
                shape=self.run.protocol.shape,
            )
        )
        for message in self.calibration.warnings:
            self.bus.publish(WarningEvent(float("nan"), text=f"calibration: {message}"))

    def make_loop(self, rig: AssembledRig) -> PressureLoop:
        config = self.config
        timeout_s = config["safety"]["watchdog_timeout"]

        def stalled() -> None:  # the shutdown's budget starts now, with this pump-off
            rig.shutdown_within(SHUTDOWN_BUDGET_S)
            rig.compressor.trip(f"the control loop stalled for more than {timeout_s:g} s")

        self._watchdog = LoopWatchdog(timeout_s, stalled)
        return PressureLoop(
            daq=rig.daq,
            compressor=rig.compressor,
            sensor=self._sensor,
            pickup=self._pickup,
            pid=pid_from_config(config),
            safety=SafetyMonitor(max_pressure_kpa=config["safety"]["max_pressure"]),
            run_file=self.run_file,
            block_samples=config.block_samples,
            watchdog=self._watchdog,
            control=self.control,
            publish=self.bus.publish,
            publish_blocks=self.bus.wants_blocks,
            max_pause_s=config["safety"]["max_pause"],
        )

    def run_body(self, rig: AssembledRig, loop: PressureLoop) -> None:
        context = RunContext(self.config, rig, loop, self.calibration, self.final_attrs, self.bus)
        with self._watchdog:
            loop.start()
            self.result = self.run.plan.body(context)
        self.status = "complete"

    def shut_down(self, rig: AssembledRig, loop: PressureLoop) -> None:
        """Pump off, acquisition stopped, stage parked: every problem is kept. The whole
        shutdown, the devices' closing included, has one budget (a frozen device server
        costs it once), and the pump-off comes first."""
        if not self._watchdog.expired:  # else the budget began when it tripped
            rig.shutdown_within(SHUTDOWN_BUDGET_S)
        self.sim_time_s = loop.time_s
        self.final_attrs.setdefault("pressure_zero_fraction", loop.sensor.offset_fraction)
        self.final_attrs.setdefault("deflection_zero_v", loop.pickup.zero_v)
        self.shutdown_problems.extend(loop.shutdown())
        # the audit trail of the safe state: what the pump was left at, only when the
        # device confirmed it (a failed pump-off is an error instead)
        self.final_attrs["pump_off_confirmed"] = int(loop.pump_off_confirmed)
        if loop.pump_off_confirmed:
            self.final_attrs["pump_duty_at_close"] = float(rig.compressor.pwm.duty_fraction)
        if rig.stage is not None:  # retract and centre while the loop is stopped
            try:
                rig.stage.park()
            except Exception as exc:  # recorded, never hidden
                self.shutdown_problems.append(f"parking the stage failed: {exc}")
        if self.shutdown_problems and self.status == "complete":
            self.status = "failed"

    def record_failure(self, exc: BaseException) -> None:
        """The first error is the run's (the read that failed); a later one (a device that
        failed to close after it) is one more problem of the shutdown."""
        if exc is self._failure:
            return
        if isinstance(exc, KeyboardInterrupt | Aborted):
            status, error = "aborted", str(exc) or "stopped by Ctrl-C"
        elif isinstance(exc, RunFailed | DeviceError | UsageError):
            # a UsageError found by a body after the start: the run still failed
            status, error = "failed", str(exc)
        else:
            status, error = "failed", f"{type(exc).__name__}: {exc}"
        if self._failure is not None:
            self.shutdown_problems.append(error)
            return
        self._failure = exc
        self.status, self.error = status, error

    def close_file(self) -> None:
        """The final status and figures; the body's error first, then every problem the
        shutdown met: both are kept."""
        self.error = "; ".join(e for e in (self.error, *self.shutdown_problems) if e)
        if self.status == "complete" and self.error:
            self.status = "failed"
        final, control = self.final_attrs, self.control
        if control.stop_reason is not None and self.status == "complete":
            # asked to stop after the body's last block: the run still did it all
            final["stop_requested_after_completion"] = control.stop_reason
        final["paused_intervals_json"] = json_attr(
            [[i.start_s, i.end_s] for i in control.paused_intervals]
        )
        final["paused_s"] = control.paused_s
        self.bus.drain()  # what a subscriber has not taken by now it never gets: counted
        final["events_dropped"] = self.bus.dropped
        final["subscribers_json"] = json_attr(self.bus.report())
        run_file = self.run_file
        if run_file.created:
            run_file.close(self.status, self.error, {"simulated_time_s": self.sim_time_s, **final})
            if run_file.close_error:
                self.error = "; ".join(e for e in (self.error, run_file.close_error) if e)
                self.status = "failed" if self.status == "complete" else self.status
        else:
            release_claim(self.path)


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


def _queue_attrs(queue: dict[str, Any] | None) -> dict[str, Any]:
    """The queue a run belongs to and its place in it (1-based), as root attributes."""
    if not queue:
        return {}
    return {
        "queue_file": str(queue.get("file", "")),
        "queue_uid": str(queue.get("uid", "")),
        "queue_index": int(queue["index"]),
        "queue_length": int(queue["length"]),
        "queue_json": json_attr(queue),
    }


def _planned_attrs(planned: dict[str, Any]) -> dict[str, Any]:
    """What the protocol planned, for a reader following the file (its ETA): the
    sample-clock duration and the number of steps, where the plan says them."""
    attrs = {}
    if planned.get("planned_duration_s") is not None:
        attrs["planned_duration_s"] = float(planned["planned_duration_s"])
    if planned.get("step_count") is not None:
        attrs["planned_step_count"] = int(planned["step_count"])
    return attrs


def _chained(*hooks):
    def hook(entry) -> None:
        for h in hooks:
            if h is not None:
                h(entry)

    return hook


def _sample_and_operator(metadata: dict[str, Any]):
    """entry/sample (NXsample) and entry/user (NXuser): who ran what on which sample."""

    def hook(entry) -> None:
        sample = entry.require_group("sample")
        sample.attrs["NX_class"] = "NXsample"
        sample.create_dataset("name", data=str(metadata.get("sample_name", "")))
        if metadata.get("note"):
            entry.create_dataset("notes", data=str(metadata["note"]))
        if metadata.get("operator"):
            user = entry.create_group("user")
            user.attrs["NX_class"] = "NXuser"
            user.create_dataset("name", data=str(metadata["operator"]))

    return hook


def _write_instrument(entry, rig: AssembledRig, sensor, pickup, config: RigConfig) -> None:
    """entry/instrument (NXinstrument): one group per device, from what each says of
    itself; made with the layout, before SWMR starts."""
    from rig.runfile.instrument import describe_rig, write_instrument

    try:
        description = describe_rig(rig, sensor, pickup, config)
    except Exception as exc:  # a device that cannot describe itself does not stop the run
        description = {"error": {"description": f"{type(exc).__name__}: {exc}"}}
    write_instrument(entry, description)
