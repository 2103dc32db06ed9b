"""On-demand analog output on the USB-6361 (ao0, ao1; ±10 V), one write call per update.

Software-timed: each `write_v` sets the outputs now (DAQmxWriteAnalogF64 of one sample per
channel). Values outside the configured range are refused with LimitError before anything
is sent; `safe_off` drives every channel to 0 V (or the range end nearest 0).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from drivers.errors import DeviceError, LimitError
from drivers.nidaq.errors import daq_errors
from drivers.nidaq.session import NidaqSession
from drivers.usb6361_spec import AO_RANGE_V


class NidaqAnalogOutput:
    def __init__(
        self,
        session: NidaqSession,
        physical_channels: Sequence[str] = ("ao0",),
        min_v: float = -AO_RANGE_V,
        max_v: float = AO_RANGE_V,
        *,
        write_timeout_s: float = 1.0,
    ) -> None:
        from nidaqmx.constants import VoltageUnits
        from nidaqmx.stream_writers import AnalogMultiChannelWriter

        if not -AO_RANGE_V <= min_v < max_v <= AO_RANGE_V:
            raise LimitError(f"AO range {min_v}..{max_v} V is outside ±{AO_RANGE_V:g} V")
        self.physical_channels = tuple(session.physical(c) for c in physical_channels)
        self.min_v, self.max_v = float(min_v), float(max_v)
        self._timeout_s = write_timeout_s
        self._where = f"DAQ {session.describe()}: AO {', '.join(self.physical_channels)}"
        self._task = session.new_task("analog output")
        try:
            with daq_errors(f"{self._where}: configuring"):
                for channel in self.physical_channels:
                    self._task.ao_channels.add_ao_voltage_chan(
                        channel, min_val=self.min_v, max_val=self.max_v, units=VoltageUnits.VOLTS
                    )
            # auto_start: an on-demand AO task starts on its first write, as DAQmx intends
            self._writer = AnalogMultiChannelWriter(self._task.out_stream, auto_start=True)
        except BaseException:
            session.discard_task(self._task)
            raise
        self._values = np.zeros(len(self.physical_channels))
        self._closed = False

    @property
    def voltages_v(self) -> tuple[float, ...]:
        """What was last written, per channel."""
        return tuple(float(v) for v in self._values)

    def write_v(self, *volts: float) -> None:
        """One value per channel, in volts."""
        if self._closed:
            raise DeviceError(f"{self._where}: write after close")
        if len(volts) != len(self.physical_channels):
            raise ValueError(f"{self._where}: {len(volts)} values for {self._values.size} channels")
        values = np.asarray(volts, dtype=np.float64)
        if not np.all((values >= self.min_v) & (values <= self.max_v)):  # NaN fails too
            raise LimitError(f"{self._where}: {volts} V outside {self.min_v}..{self.max_v} V")
        with daq_errors(f"{self._where}: writing"):
            self._writer.write_one_sample(values, timeout=self._timeout_s)
        self._writer.verify_array_shape = False  # nidaqmx checked it once; ours is local
        self._values = values

    def safe_off(self) -> None:
        if self._closed:
            return
        rest = min(max(0.0, self.min_v), self.max_v)
        self.write_v(*([rest] * len(self.physical_channels)))

    def close(self) -> None:
        if self._closed:
            return
        try:
            self.safe_off()
        finally:
            self._closed = True
            with daq_errors(f"{self._where}: closing"):
                self._task.close()
