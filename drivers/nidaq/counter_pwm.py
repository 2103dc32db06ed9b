"""The compressor's PWM from a USB-6361 counter output, changed while it runs.

A CO pulse channel at a fixed carrier (20 kHz: inaudible, docs/references.md §6) with continuous
implicit timing. A duty change while generating is one call,
`CounterWriter.write_one_sample_pulse_frequency` (DAQmxWriteCtrFreqScalar), the cheapest
of the ways nidaqmx offers (docs/references.md §4).

DAQmx only generates duties strictly inside (0, 1), so:
- duty 0 stops the task; the channel's idle state is LOW, so the line sits low and the
  pump is off. That is also `safe_off`. The next duty > 0 sets the duty and restarts.
- duty 1 is generated as the largest duty the counter can make: the low phase is two
  timebase ticks (20 ns of a 50 µs period, duty 0.9996); likewise a duty > 0 below two
  ticks is generated as two ticks. These are the counter's resolution, not clipping of
  the command: `duty_fraction` reports what was commanded.
- outside 0..1 (or NaN) is refused with LimitError before anything is sent.

With `watchdog_timeout_s`, the device's watchdog (watchdog.py) is armed at `start` and
kicked by every `watchdog_kick_every`-th `set_duty` (the loop writes once per iteration;
the rig sets N to a quarter of the timeout in iterations); if the loop stops commanding
duty for longer than the timeout, the device forces this counter's output LOW on its own.
"""

from __future__ import annotations

import math

from drivers.errors import DeviceError, LimitError
from drivers.nidaq.errors import daq_errors
from drivers.nidaq.session import NidaqSession
from drivers.nidaq.watchdog import NidaqPwmWatchdog
from drivers.usb6361_spec import TIMEBASE_HZ

_MIN_PHASE_TICKS = 2  # the shortest high or low phase an X Series counter generates


class NidaqCounterPwm:
    """Implements drivers.interfaces.PwmOutput on an NI-DAQmx counter output task."""

    def __init__(
        self,
        session: NidaqSession,
        counter: str = "ctr0",
        frequency_hz: float = 20_000.0,
        *,
        watchdog_timeout_s: float | None = None,
        require_watchdog: bool = False,
        watchdog_kick_every: int = 1,
        write_timeout_s: float = 1.0,
    ) -> None:
        from nidaqmx.constants import AcquisitionType, FrequencyUnits, Level
        from nidaqmx.stream_writers import CounterWriter

        self._frequency_hz = float(frequency_hz)
        self.counter = session.physical(counter)
        self._where = f"DAQ {session.describe()}: PWM on {self.counter}"
        self._timeout_s = write_timeout_s
        tick_fraction = _MIN_PHASE_TICKS * self._frequency_hz / TIMEBASE_HZ
        self._duty_range = (tick_fraction, 1.0 - tick_fraction)
        self._period_ticks = TIMEBASE_HZ / self._frequency_hz
        self._written_ticks: int | None = None
        self._task = session.new_task("compressor PWM")
        try:
            with daq_errors(f"{self._where}: configuring"):
                self._channel = self._task.co_channels.add_co_pulse_chan_freq(
                    self.counter,
                    units=FrequencyUnits.HZ,
                    idle_state=Level.LOW,  # stopped = low = pump off
                    initial_delay=0.0,
                    freq=self._frequency_hz,
                    duty_cycle=0.5,  # a placeholder: nothing is generated before a duty > 0
                )
                self._task.timing.cfg_implicit_timing(sample_mode=AcquisitionType.CONTINUOUS)
                self.output_terminal: str = self._channel.co_pulse_term
            # auto_start off: the task runs only when we start it, never as a side effect
            self._writer = CounterWriter(self._task.out_stream, auto_start=False)
        except BaseException:
            session.discard_task(self._task)
            raise
        if watchdog_kick_every < 1:
            raise ValueError("watchdog_kick_every must be at least 1")
        # every write is a loop iteration: kicking every N-th one keeps the device's timer
        # reset N times less often (one round trip each), with N set so that N loop periods
        # stay well inside the timeout
        self._kick_every = int(watchdog_kick_every)
        self._writes_since_kick = 0
        self.watchdog = (
            NidaqPwmWatchdog(session, self.counter, watchdog_timeout_s, required=require_watchdog)
            if watchdog_timeout_s is not None
            else None
        )
        self._duty = 0.0
        self._started = False
        self._generating = False
        self._closed = False

    @property
    def frequency_hz(self) -> float:
        return self._frequency_hz

    @property
    def duty_fraction(self) -> float:
        return self._duty

    def start(self) -> None:
        """Ready to generate, at duty 0: the task stays stopped and the line LOW."""
        if self._closed:
            raise DeviceError(f"{self._where}: start after close")
        if self.watchdog is not None:
            self.watchdog.arm()
        self._started = True

    def _hardware_duty(self, duty_fraction: float) -> float:
        low, high = self._duty_range
        return min(max(duty_fraction, low), high)

    def set_duty(self, duty_fraction: float) -> None:
        duty = float(duty_fraction)
        if math.isnan(duty) or not 0.0 <= duty <= 1.0:
            raise LimitError(f"{self._where}: duty {duty_fraction!r} is outside 0..1")
        if not self._started:
            raise DeviceError(f"{self._where}: set_duty before start")
        try:
            if duty == 0.0:
                self._stop_generating()
            elif self._generating:
                # The counter makes whole timebase ticks (10 ns, 1/5000 of a 20 kHz period):
                # a change smaller than a tick would leave the output as it is, so the
                # loop's every-iteration writes cost a round trip only when the line changes.
                ticks = round(self._hardware_duty(duty) * self._period_ticks)
                if ticks != self._written_ticks:
                    with daq_errors(f"{self._where}: changing duty"):
                        self._writer.write_one_sample_pulse_frequency(
                            self._frequency_hz, self._hardware_duty(duty), timeout=self._timeout_s
                        )
                    self._written_ticks = ticks
            else:
                with daq_errors(f"{self._where}: starting at duty {duty:g}"):
                    self._channel.co_pulse_duty_cyc = self._hardware_duty(duty)
                    self._task.start()
                self._generating = True
                self._written_ticks = round(self._hardware_duty(duty) * self._period_ticks)
            self._duty = duty
            if self.watchdog is not None:
                self._writes_since_kick += 1
                if self._writes_since_kick >= self._kick_every:
                    self.watchdog.kick()
                    self._writes_since_kick = 0
        except DeviceError:
            self._try_safe_off()
            raise

    def _stop_generating(self) -> None:
        if self._generating:
            with daq_errors(f"{self._where}: stopping"):
                self._task.stop()
            self._generating = False

    def _try_safe_off(self) -> None:
        try:
            self.safe_off()
        except DeviceError:
            pass  # the error that brought us here is the one to report

    def safe_off(self) -> None:
        """Line LOW (task stopped). A no-op when already off; raises only if stopping fails."""
        self._duty = 0.0
        if self._closed:
            return
        self._stop_generating()

    def describe(self) -> dict[str, object]:
        return {
            "where": self._where,
            "frequency_hz": self._frequency_hz,
            "device_watchdog": "armed" if self.watchdog is not None else "none",
        }

    def close(self) -> None:
        if self._closed:
            return
        try:
            self.safe_off()
        finally:
            self._closed = True
            try:
                with daq_errors(f"{self._where}: closing"):
                    self._task.close()
            finally:
                if self.watchdog is not None:
                    self.watchdog.close()
