"""`rig selftest` as a run: the sequence of checks, what each records, and when to stop.

The checks themselves are pure functions of the recorded signals (checks.py,
pneumatic_checks.py, stage_checks.py). This module only drives the rig: it records the
stretches the checks need, works the pump and stage, and decides what runs next. The run
wiring (RunSpec, run_procedure) is in `run_selftest` alone, so it can move onto the run
engine in one piece.

Order, and why: the sensor first (no pressure reading, no pump test); noise and the
pickup at rest with the pump off; the stage with Z retracted (it needs no pump); then the
pump, whose failure stops the interlock tests; the overpressure trip; the loop watchdog
last, because its trip latches the pump off and stops the loop for the rest of the run.
The pump is off at the end of every check and on every failure, whatever happens.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from drivers.usb6361_spec import AI_MAX_AGGREGATE_RATE_HZ
from rig.config import CHANNEL_NAMES, OPTIONAL_CHANNEL_NAMES, RigConfig
from rig.errors import UsageError
from rig.run_session import PRESSURE_TRACE, RunContext, RunOutcome, RunSpec, run_procedure
from rig.runfile import Column, json_attr
from rig.safety import SafetyMonitor
from rig.selftest import checks, pneumatic_checks, stage_checks
from rig.selftest.acquire import ConstantDrive, Record, SilencedPwm, record
from rig.selftest.verdict import Verdict, overall_status

NAME = "selftest"
CHECK_NAMES = (
    "sensor-wiring",
    "sensor-supply",
    "sensor-zero",
    "noise",
    "pickup-rest",
    "stage",
    "pump-rise",
    "line-decay",
    "overpressure-trip",
    "device-watchdog",
    "loop-watchdog",
)
"""What `--only` names. `noise` is one check per channel, `stage` one per axis."""
ALWAYS = ("sensor-wiring", "sensor-supply", "sensor-zero")
"""Every selection runs these: every other check reads pressure or relies on the loop's
interlocks, which need a working sensor."""
NEEDS_PUMP_RISE = ("line-decay", "overpressure-trip", "device-watchdog", "loop-watchdog")
"""These use the pulse of pump-rise (its plateau sets the lowered limit and the duties)."""

WARM_UP_S = 0.02  # MPXV5050GP warm-up (datasheet): not analysed
REST_S = 1.0  # pump off: 1 Hz spectral resolution; 50 whole mains periods of 50 and 60 Hz
PRE_PULSE_S = 0.1
STAGE_SETTLE_S = 0.05  # 100 x the simulated stage's 0.5 ms; a real Nano-Drive takes ~10 ms
STAGE_XY_HALF_SPAN_UM = 5.0
STAGE_Z_LIFT_UM = 1.0
"""Z rises at most 1 µm from its park position: far less than any approach gap, so the
sample cannot reach the tip (the simulated rig's gap is 8 µm)."""
OVERPRESSURE_LIMIT_FRACTION = 0.5
"""The lowered limit: half the plateau the pump just reached at the test drive, so the
test never takes the line above what pump-rise already did."""
WATCHDOG_DRIVE_FRACTION = 0.5
"""Of the test drive: a low duty for the watchdog test."""
AFTER_TRIP_S = pneumatic_checks.PUMP_OFF_WITHIN_S + 0.1
ACQUISITION_BUFFER_S = 4.0
"""The NI-DAQmx input buffer the rig's driver sizes (drivers/nidaq/analog_input.py): the
loop-watchdog stall, in which nothing reads, must end well before it fills."""
STALL_MARGIN_S = 0.1
STAGE_MONITOR_FULL_SCALE_V = 10.0
"""The Nano-Drive's sensor monitor outputs: 0..10 V over each axis's range."""
SELFTEST_RATE_STEPS = (1, 2, 4, 5, 10, 20)
"""The selftest samples at the config's rate divided by the first of these that keeps
every channel (the stage monitors too) inside the USB-6361's aggregate rate."""

RESULT_COLUMNS = (
    Column("index", "", "check number, in the order run", "i4"),
    Column("name", "", "check name", "S40"),
    Column("status", "", "pass | warn | fail", "S8"),
    Column("cause", "", "cause name (docs/selftest.md) or empty", "S32"),
    Column("start_time_s", "s", "sample-clock time the check's record starts"),
    Column("end_time_s", "s", "sample-clock time the check's record ends"),
)


@dataclass
class SelftestReport:
    """What the command prints: the verdicts in order, and what did not run and why."""

    verdicts: list[Verdict] = field(default_factory=list)
    not_run: list[dict[str, str]] = field(default_factory=list)
    sample_rate_hz: float = 0.0
    stopped_after: str = ""

    @property
    def status(self) -> str:
        return overall_status(self.verdicts)

    def as_dict(self, duration_s: float) -> dict:
        return {
            "checks": [v.as_dict() for v in self.verdicts],
            "status": self.status,
            "not_run": self.not_run,
            "stopped_after": self.stopped_after,
            "duration_s": duration_s,
            "sample_rate_hz": self.sample_rate_hz,
        }


def selected_checks(only: list[str] | None) -> tuple[str, ...]:
    """The checks to run for `--only` (None: all), with what they depend on, in order."""
    if not only:
        return CHECK_NAMES
    unknown = [name for name in only if name not in CHECK_NAMES]
    if unknown:
        raise UsageError(f"--only {unknown[0]}: no such check; use {', '.join(CHECK_NAMES)}")
    wanted = set(only) | set(ALWAYS)
    if wanted & set(NEEDS_PUMP_RISE):
        wanted.add("pump-rise")
    return tuple(name for name in CHECK_NAMES if name in wanted)


def _stage_channels(config: RigConfig) -> tuple[str, ...]:
    wired = {c.name for c in config.channels}
    return tuple(name for name in OPTIONAL_CHANNEL_NAMES if name in wired)


def selftest_config(config: RigConfig, n_channels: int) -> RigConfig:
    """The config at a sample rate that lets every channel be acquired at once."""
    rate = config["daq"]["sample_rate"]
    for divisor in SELFTEST_RATE_STEPS:
        if rate / divisor * n_channels <= AI_MAX_AGGREGATE_RATE_HZ:
            break
    if divisor == 1:
        return config
    values = {section: dict(keys) for section, keys in config.values.items()}
    values["daq"]["sample_rate"] = rate / divisor
    return dataclasses.replace(config, values=values)


class _Sequence:
    """Runs the checks in order on one rig; stops at the first failure that makes the
    rest unsafe. Every pump action is inside `_pump`, which always ends with it off."""

    def __init__(self, context: RunContext, selected: tuple[str, ...], report: SelftestReport):
        self.context = context
        self.loop = context.loop
        self.config = context.config
        self.selected = selected
        self.report = report
        self.rate_hz = self.loop.daq.sample_rate_hz
        s = self.config["selftest"]
        self.bands = pneumatic_checks.LineBands(
            s["line_time_constant_min"],
            s["line_time_constant_max"],
            s["pump_rise_min"],
            s["pump_rise_time_max"],
        )
        self.test_drive = s["pump_test_drive"]
        self.plateau_kpa = float("nan")

    # -- bookkeeping ------------------------------------------------------------------
    def add(self, verdict: Verdict, rec: Record | None, *, stop_on_fail: bool = False) -> None:
        start, end = (float(rec.t_s[0]), float(rec.t_s[-1])) if rec is not None else (0.0, 0.0)
        index = len(self.report.verdicts)
        self.report.verdicts.append(verdict)
        self.context.run_file.append_row(
            NAME,
            (index, verdict.name, verdict.status, verdict.cause, start, end),
        )
        # kept up to date, so a run that fails later still closes with what was found
        self.context.final_attrs["selftest_json"] = json_attr(self.report.as_dict(self.loop.time_s))
        if verdict.failed and stop_on_fail:
            self.report.stopped_after = verdict.name

    def skip_rest(self, after: str) -> None:
        index = self.selected.index(after) + 1 if after in self.selected else len(self.selected)
        for name in self.selected[index:]:
            self.report.not_run.append(
                {"name": name, "reason": f"not safe or not meaningful after {after} failed"}
            )

    def pressure_kpa(self, rec: Record) -> np.ndarray:
        """Per-sample pressure through the loop's (re-zeroed) sensor: ratiometric."""
        return np.asarray(
            self.loop.sensor.pressure_kpa(rec["pressure_sensor_output"], rec["sensor_supply"])
        )

    @contextlib.contextmanager
    def _pump(self, drive_fraction: float, step_index: int) -> Iterator[None]:
        """Open-loop drive for the block; the pump is off when it ends, however it ends."""
        pid = self.loop.pid
        self.loop.pid = ConstantDrive(drive_fraction)
        try:
            # NaN setpoint: the control log's mark for an open-loop drive
            self.loop.regulate(math.nan, step_index)
            # on at once, not after the next block's read: the pulse starts when it says
            self.loop.compressor.set_drive(drive_fraction)
            yield
        finally:
            self.loop.pid = pid
            self.loop.regulate(None, step_index)  # compressor off
            self.loop.compressor.off()

    # -- the sequence -----------------------------------------------------------------
    def run(self) -> None:
        loop = self.loop
        loop.regulate(None, 0)
        record(loop, WARM_UP_S, tolerate_trips=True)
        rest = record(loop, REST_S, tolerate_trips=True)
        if not self._sensor_checks(rest):
            return
        if "noise" in self.selected:
            for channel in loop.channel_names:
                self.add(checks.channel_noise(channel, rest[channel], self.rate_hz), rest)
        if "pickup-rest" in self.selected:
            nm_per_v = loop.pickup.sensitivity_nm_per_v
            self.add(checks.pickup_rest(rest["deflection_signal"], nm_per_v), rest)
        if "stage" in self.selected:
            self._stage_checks()
        if "pump-rise" in self.selected and not self._pump_checks():
            return
        if "overpressure-trip" in self.selected and not self._overpressure_check():
            return
        if "device-watchdog" in self.selected:
            self._device_watchdog_check()
        if "loop-watchdog" in self.selected:
            self._watchdog_check()

    def _sensor_checks(self, rest: Record) -> bool:
        out, vs = rest["pressure_sensor_output"], rest["sensor_supply"]
        for verdict in (
            lambda: checks.sensor_wiring(out, vs),
            lambda: checks.sensor_supply(rest.block_means("sensor_supply")),
            lambda: checks.sensor_zero(out, vs),
        ):
            v = verdict()
            self.add(v, rest, stop_on_fail=True)
            if v.failed:
                self.skip_rest(v.name)
                return False
        # from here on the loop reads pressure against the zero just measured
        self.loop.sensor = self.loop.sensor.zeroed(float(out.mean()), float(vs.mean()))
        self.loop.pickup = self.loop.pickup.zeroed(float(rest["deflection_signal"].mean()))
        return True

    def _stage_checks(self) -> None:
        stage = self.context.rig.stage
        monitors = _stage_channels(self.config)
        if stage is None or not monitors:
            self.report.not_run.append(
                {"name": "stage", "reason": "no stage or no stage monitor channel configured"}
            )
            return
        ranges = stage.axis_ranges_um
        park_z = self.config["stage"]["park_z"]
        records = self.context.calibration.records
        stage_record = records["stage"].values if "stage" in records else {}
        # Z first, to its park position: the XY moves below happen with the sample retracted
        self._move_and_settle(stage, z=park_z)
        self._move_and_settle(stage, x=ranges["x"] / 2, y=ranges["y"] / 2)
        for axis in ("x", "y", "z"):
            channel = f"stage_{axis}_signal"
            if channel not in monitors:
                continue
            if axis == "z":
                targets = [park_z + STAGE_Z_LIFT_UM, park_z]
            else:
                middle = ranges[axis] / 2
                targets = [middle - STAGE_XY_HALF_SPAN_UM, middle + STAGE_XY_HALF_SPAN_UM, middle]
            controller, monitor, first = [], [], None
            for target in targets:
                rec = self._move_and_settle(stage, **{axis: target})
                first = first or rec
                controller.append(stage.position_um()[axis])
                # the last block of the settle: the stage has been still for > 10 ms
                monitor.append(float(rec[channel][-self.loop.block_samples :].mean()))
            verdict = stage_checks.stage_axis(
                axis,
                np.array(targets),
                np.array(controller),
                np.array(monitor),
                ranges[axis],
                STAGE_MONITOR_FULL_SCALE_V,
                retract_to_um=park_z if axis == "z" else None,
                record_scale=stage_record.get(f"{axis}_scale"),
            )
            window = Record(np.array([first.t_s[0], rec.t_s[-1]]), {}, [], self.loop.block_samples)
            self.add(verdict, window)

    def _move_and_settle(self, stage, **target_um: float) -> Record:
        # commanded without waiting: on the simulated rig only the DAQ moves the clock, and
        # on hardware the acquisition keeps running (and the loop keeps its watchdog fed)
        stage.move_to(wait=False, **target_um)
        return record(self.loop, STAGE_SETTLE_S)

    def _pump_checks(self) -> bool:
        index = len(self.report.verdicts)
        pulse_s = 5 * self.bands.time_constant_max_s
        before = record(self.loop, PRE_PULSE_S)
        with self._pump(self.test_drive, index):
            on_s = self.loop.time_s
            during = record(self.loop, pulse_s)
            off_s = self.loop.time_s
        after = record(self.loop, 5 * self.bands.time_constant_max_s + 0.05)
        rec = _joined(before, during, after)
        p = self.pressure_kpa(rec)
        rise = pneumatic_checks.pump_rise(rec.t_s, p, on_s, off_s, self.bands)
        self.add(rise, rec, stop_on_fail=True)
        if rise.failed:
            self.skip_rest("pump-rise")
            return False
        self.plateau_kpa = rise.figures["plateau_kpa"]
        if "line-decay" in self.selected:
            self.add(pneumatic_checks.line_decay(rec.t_s, p, off_s, self.bands), rec)
        return True

    def _overpressure_check(self) -> bool:
        loop = self.loop
        limit_kpa = OVERPRESSURE_LIMIT_FRACTION * self.plateau_kpa
        safety = loop.safety
        tripped_at = None
        parts = [record(loop, PRE_PULSE_S)]
        with self._pump(self.test_drive, len(self.report.verdicts)):
            loop.safety = SafetyMonitor(max_pressure_kpa=limit_kpa)
            try:
                # long enough to pass half the plateau on a line at the top of its band
                rec = record(
                    loop, 5 * self.bands.time_constant_max_s, tolerate_trips=True, stop_at_trip=True
                )
            finally:
                loop.safety = safety
            tripped_at = rec.first_trip_s
        # leaving `_pump` switched the pump off, at once after the block that tripped
        parts.append(rec)
        parts.append(record(loop, AFTER_TRIP_S))
        joined = _joined(*parts)
        verdict = pneumatic_checks.overpressure_trip(
            joined.t_s,
            self.pressure_kpa(joined),
            limit_kpa,
            tripped_at,
            rec.trips[0][1] if rec.trips else "",
        )
        self.add(verdict, joined, stop_on_fail=True)
        if verdict.failed:
            self.skip_rest("overpressure-trip")
            return False
        return True

    def _device_watchdog_check(self) -> None:
        loop = self.loop
        compressor = loop.compressor
        found = device_watchdog_of(compressor.pwm)
        if found is None:
            self.report.not_run.append(
                {"name": "device-watchdog", "reason": "this PWM output has no watchdog of its own"}
            )
            return
        device, timeout_s, clear = found
        late_s = pneumatic_checks.OVERPRESSURE_PEAK_MAX_FACTOR * timeout_s + 0.5
        pwm = compressor.pwm
        with self._pump(WATCHDOG_DRIVE_FRACTION * self.test_drive, len(self.report.verdicts)):
            before = record(loop, 5 * self.bands.time_constant_max_s)
            silent_at_s = loop.time_s
            compressor.pwm = SilencedPwm(pwm)
            try:
                # the loop goes on reading, checking and feeding its own watchdog; only the
                # device hears nothing. Real time: the board's timer counts wall time
                during = record(loop, late_s + AFTER_TRIP_S, real_time=True)
            finally:
                compressor.pwm = pwm
        # the device tripped (or the pump was switched off on leaving `_pump`): clear its
        # latched state so the rest of the run can command it again
        clear()
        joined = _joined(before, during)
        self.add(
            pneumatic_checks.device_watchdog(
                joined.t_s, self.pressure_kpa(joined), silent_at_s, timeout_s, device
            ),
            joined,
        )

    def _watchdog_check(self) -> None:
        loop = self.loop
        watchdog = loop.watchdog
        if watchdog is None:
            self.report.not_run.append({"name": "loop-watchdog", "reason": "no watchdog"})
            return
        timeout_s = watchdog.timeout_s
        late_s = pneumatic_checks.OVERPRESSURE_PEAK_MAX_FACTOR * timeout_s + 0.5
        if late_s + STALL_MARGIN_S > ACQUISITION_BUFFER_S:
            reason = (
                f"[safety] watchdog_timeout {timeout_s:g} s: a stall that long would overflow "
                f"the DAQ's {ACQUISITION_BUFFER_S:g} s buffer"
            )
            self.report.not_run.append({"name": "loop-watchdog", "reason": reason})
            return
        with self._pump(WATCHDOG_DRIVE_FRACTION * self.test_drive, len(self.report.verdicts)):
            before = record(loop, 5 * self.bands.time_constant_max_s)
            stall_at_s = loop.time_s
            # the stall itself: the loop stops reading, as a hung host would. The watchdog
            # is a wall-clock mechanism, so this is the one place a wall-time wait belongs
            started = time.monotonic()
            while not watchdog.expired and time.monotonic() - started < late_s + STALL_MARGIN_S:
                time.sleep(0.02)
            stall_wall_s = time.monotonic() - started
            # once expired, every block's check trips on it; the blocks are still read
            after = record(loop, AFTER_TRIP_S, tolerate_trips=True)
        joined = _joined(before, after)
        self.add(
            pneumatic_checks.loop_watchdog(
                joined.t_s,
                self.pressure_kpa(joined),
                stall_at_s,
                watchdog.expired,
                stall_wall_s,
                timeout_s,
            ),
            joined,
        )


def device_watchdog_of(pwm) -> tuple[str, float, Callable[[], None]] | None:
    """(what, timeout s, how to clear a trip) of a PWM output's own armed watchdog."""
    if hasattr(pwm, "watchdog_ms"):  # the serial PWM board: STOP clears a trip
        return "PWM board", pwm.watchdog_ms / 1e3, pwm.safe_off
    watchdog = getattr(pwm, "watchdog", None)
    if watchdog is not None and getattr(watchdog, "armed", False):  # the DAQ's timer

        def clear() -> None:
            watchdog.clear_expiration()
            pwm.safe_off()

        return "DAQ watchdog timer", watchdog.timeout_s, clear
    return None


def _joined(*records: Record) -> Record:
    return Record(
        np.concatenate([r.t_s for r in records]),
        {k: np.concatenate([r.volts[k] for r in records]) for k in records[0].volts},
        [trip for r in records for trip in r.trips],
        records[0].block_samples,
    )


def run_selftest(
    config: RigConfig,
    out: str | Path,
    *,
    only: list[str] | None = None,
    inject: list[str] | None = None,
    seed: int | None = None,
    backend: str | None = None,
    calibration_dir: Path | None = None,
    accept_calibration: bool = False,
    warn: Callable[[str], None] | None = None,
) -> tuple[RunOutcome, SelftestReport]:
    """The selftest as a run: one run file with every trace, a table of the checks."""
    selected = selected_checks(only)
    backend = backend or config["rig"]["backend"]
    if inject:
        if backend not in ("sim", "nidaqmx-sim", "pwm-board-sim"):
            raise UsageError("--inject builds a fault into the simulated rig; use a sim backend")
        faults = tuple(dict.fromkeys((*config.sim_wiring_faults, *inject)))
        config = dataclasses.replace(config, sim_wiring_faults=faults)
    stage_channels = _stage_channels(config) if "stage" in selected else ()
    channels = CHANNEL_NAMES + stage_channels
    config = selftest_config(config, len(channels))
    report = SelftestReport(sample_rate_hz=config["daq"]["sample_rate"])
    spec = RunSpec(
        NAME,
        needed_calibration=("pressure-sensor",),
        optional_calibration=("deflection", "stage"),
        tables={NAME: RESULT_COLUMNS},
        plots=(PRESSURE_TRACE,),
        default_plot=PRESSURE_TRACE.group,
        attrs={
            "selftest_checks": json_attr(list(selected)),
            "selftest_injected": json_attr(list(config.sim_wiring_faults)),
            "selftest_sample_rate_hz": config["daq"]["sample_rate"],
        },
        channels=channels,
        with_stage=bool(stage_channels),
    )

    def body(context: RunContext) -> SelftestReport:
        _Sequence(context, selected, report).run()
        context.final_attrs["selftest_json"] = json_attr(report.as_dict(context.loop.time_s))
        context.final_attrs["selftest_status"] = report.status
        context.final_attrs["selftest_sensitivity_per_kpa"] = (
            context.loop.sensor.sensitivity_per_kpa
        )
        return report

    outcome = run_procedure(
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
    return outcome, report
