"""Continuous, hardware-timed analog input on the USB-6361 through nidaqmx.

One task, one sample clock for all channels, a buffer of a few seconds, and reads by
`AnalogMultiChannelReader.read_many_sample` straight into the caller's preallocated array:
in the loop that is exactly one ReadAnalogF64 per block (one DAQmxReadAnalogF64 locally),
no allocation and no attribute queries. nidaqmx checks the array's shape against the task
on the first read (one extra call); after that `verify_array_shape` is off and the shape
check is ours, done locally.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from drivers.errors import DeviceError, DeviceTimeoutError
from drivers.interfaces import AnalogChannel
from drivers.nidaq.errors import as_device_error, daq_errors
from drivers.nidaq.session import NidaqSession


class NidaqAnalogInput:
    """Implements drivers.interfaces.AnalogInputStream on an NI-DAQmx AI task."""

    def __init__(
        self,
        session: NidaqSession,
        channels: Sequence[AnalogChannel],
        sample_rate_hz: float = 200_000.0,
        *,
        buffer_s: float = 4.0,
        read_timeout_s: float = 2.0,
    ) -> None:
        from nidaqmx.constants import AcquisitionType, TerminalConfiguration, VoltageUnits
        from nidaqmx.stream_readers import AnalogMultiChannelReader

        if not channels:
            raise ValueError("NidaqAnalogInput needs at least one channel")
        self._channels = tuple(channels)
        self._rate_hz = float(sample_rate_hz)
        self._timeout_s = read_timeout_s
        self._where = f"DAQ {session.describe()}"
        self._task = session.new_task("analog input")
        try:
            with daq_errors(f"{self._where}: configuring analog inputs"):
                for channel in self._channels:
                    try:
                        terminal = TerminalConfiguration[channel.terminal]
                    except KeyError:
                        raise ValueError(
                            f"{channel.name}: terminal {channel.terminal!r}; use RSE, NRSE or DIFF"
                        ) from None
                    self._task.ai_channels.add_ai_voltage_chan(
                        session.physical(channel.physical_channel),
                        name_to_assign_to_channel=channel.name,
                        terminal_config=terminal,
                        min_val=channel.min_v,
                        max_val=channel.max_v,
                        units=VoltageUnits.VOLTS,
                    )
                self._task.timing.cfg_samp_clk_timing(
                    self._rate_hz,
                    sample_mode=AcquisitionType.CONTINUOUS,
                    samps_per_chan=int(self._rate_hz * buffer_s),  # sizes the host buffer
                )
            self._reader = AnalogMultiChannelReader(self._task.in_stream)
        except BaseException:
            session.discard_task(self._task)
            raise
        self._running = False
        self._closed = False
        self._samples_acquired = 0
        self._checked_shape: tuple[int, ...] | None = None

    @property
    def channels(self) -> tuple[AnalogChannel, ...]:
        return self._channels

    @property
    def sample_rate_hz(self) -> float:
        return self._rate_hz

    @property
    def samples_acquired(self) -> int:
        return self._samples_acquired

    @property
    def running(self) -> bool:
        """Acquiring: started and not stopped (nor stopped by an error)."""
        return self._running

    def start(self) -> None:
        with daq_errors(f"{self._where}: starting analog input"):
            self._task.start()
        self._running = True

    def _check_shape(self, out_v: np.ndarray) -> None:
        if (
            out_v.ndim != 2
            or out_v.shape[0] != len(self._channels)
            or out_v.dtype != np.float64
            or not out_v.flags.c_contiguous
        ):
            raise ValueError(
                f"read_into needs a C-contiguous float64 array of shape "
                f"({len(self._channels)}, n); got {out_v.dtype} {out_v.shape}"
            )
        self._checked_shape = out_v.shape

    def read_into(self, out_v: np.ndarray) -> int:
        if not self._running:
            raise DeviceError(f"{self._where}: analog input read before start")
        if out_v.shape != self._checked_shape:
            self._check_shape(out_v)
        n = out_v.shape[1]
        try:
            got = self._reader.read_many_sample(out_v, n, timeout=self._timeout_s)
        except Exception as exc:
            error = as_device_error(exc, f"{self._where}: reading analog inputs")
            self._stop_after_error()
            if error is None:
                raise
            raise error from exc
        self._reader.verify_array_shape = False  # checked once by nidaqmx, now ours
        if got != n:
            self._stop_after_error()
            raise DeviceTimeoutError(f"{self._where}: {got} of {n} samples arrived in time")
        self._samples_acquired += n
        return n

    def _stop_after_error(self) -> None:
        # The task cannot go on after lost samples: stop it so a new start() is clean.
        self._running = False
        try:
            self._task.stop()
        except Exception:  # the original error is the one worth reporting
            pass

    def stop(self) -> None:
        if self._closed:
            return
        self._running = False
        with daq_errors(f"{self._where}: stopping analog input"):
            self._task.stop()

    def describe(self) -> dict[str, object]:
        """Where the device is and which client drives it (the rig adds its channels)."""
        from importlib.metadata import version

        return {"where": self._where, "nidaqmx_version": version("nidaqmx")}

    def close(self) -> None:
        if self._closed:
            return
        self._running = False
        self._closed = True
        with daq_errors(f"{self._where}: closing analog input"):
            self._task.close()
