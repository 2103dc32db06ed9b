"""The fast in-process simulated DAQ: analog inputs and a PWM output on the simulated world.

This is the default backend of `rig sweep`. It implements the same interfaces as the
nidaqmx driver (drivers/interfaces.py), and reading is what moves the world's clock.
"""

from __future__ import annotations

import time

import numpy as np

from drivers.errors import DaqOverflowError, DeviceError, LimitError
from drivers.interfaces import AnalogChannel
from drivers.usb6361_spec import AI_MAX_AGGREGATE_RATE_HZ, ai_range_for
from sim_backends.adc import Adc
from sim_backends.world import SIGNALS, SimWorld


class SimulatedAnalogInput:
    def __init__(
        self, world: SimWorld, channels: tuple[AnalogChannel, ...], *, pace: float = 0.0
    ) -> None:
        """`pace` > 0 makes reads wait like hardware does, at `pace` x real time (for
        watching a run live); 0 returns every block at once. Either way the data are the
        same: only the device emulation looks at the wall clock, never the world."""
        for channel in channels:
            if channel.name not in SIGNALS:
                raise DeviceError(
                    f"simulated DAQ: no signal {channel.name!r} is wired; known: {SIGNALS}"
                )
        if world.sample_rate_hz * len(channels) > AI_MAX_AGGREGATE_RATE_HZ:
            raise LimitError(
                f"simulated DAQ: {world.sample_rate_hz:g} S/s on {len(channels)} channels "
                f"exceeds the USB-6361's {AI_MAX_AGGREGATE_RATE_HZ:g} S/s aggregate"
            )
        self.world = world
        self._channels = channels
        self._signals = tuple(c.name for c in channels)
        self.adc = Adc([ai_range_for(c.min_v, c.max_v) for c in channels])
        self._running = False
        self._samples_acquired = 0
        self.pace = pace
        self._started_wall_s = 0.0

    @property
    def channels(self) -> tuple[AnalogChannel, ...]:
        return self._channels

    @property
    def sample_rate_hz(self) -> float:
        return self.world.sample_rate_hz

    @property
    def samples_acquired(self) -> int:
        return self._samples_acquired

    @property
    def running(self) -> bool:
        return self._running

    def describe(self) -> dict[str, object]:
        return {
            "product": "USB-6361 (in-process simulation)",
            "serial": "simulated",
            "simulated": True,
            "driver": "sim_backends.sim_daq (no NI-DAQmx)",
            "pace_x_real_time": self.pace,
        }

    def start(self) -> None:
        self._running = True
        self._started_wall_s = time.monotonic()

    def read_into(self, out_v: np.ndarray) -> int:
        if not self._running:
            raise DeviceError("simulated DAQ: read before start")
        n = out_v.shape[1]
        if self.world.overflow_due(n):
            self._running = False
            raise DaqOverflowError(
                "simulated DAQ: input buffer overflow, samples were lost "
                "(the DAQmx equivalent is error -200279)"
            )
        self.world.advance(out_v, self._signals)
        self.adc.quantise(out_v)
        self._samples_acquired += n
        if self.pace > 0:
            due_s = self._samples_acquired / self.world.sample_rate_hz / self.pace
            wait_s = due_s - (time.monotonic() - self._started_wall_s)
            if wait_s > 0:
                time.sleep(wait_s)
        return n

    def stop(self) -> None:
        self._running = False

    def close(self) -> None:
        self._running = False


class SimulatedPwm:
    """A counter-output PWM line into the world's pump driver."""

    def __init__(self, world: SimWorld, frequency_hz: float = 20_000.0) -> None:
        self.world = world
        self._frequency_hz = frequency_hz
        self._duty = 0.0
        self._running = False

    @property
    def frequency_hz(self) -> float:
        return self._frequency_hz

    @property
    def duty_fraction(self) -> float:
        return self._duty

    def describe(self) -> dict[str, object]:
        return {
            "product": "USB-6361 counter output (in-process simulation)",
            "frequency_hz": self._frequency_hz,
            "simulated": True,
            "device_watchdog": "none",
        }

    def start(self) -> None:
        self._running = True
        self._apply(0.0)

    def set_duty(self, duty_fraction: float) -> None:
        if not 0.0 <= duty_fraction <= 1.0:
            raise LimitError(f"simulated PWM: duty {duty_fraction!r} is outside 0..1")
        if not self._running:
            raise DeviceError("simulated PWM: set_duty before start")
        self._apply(duty_fraction)

    def _apply(self, duty_fraction: float) -> None:
        self._duty = float(duty_fraction)
        self.world.set_compressor_duty(self._duty)

    def safe_off(self) -> None:
        self._apply(0.0)

    def close(self) -> None:
        self.safe_off()
        self._running = False
