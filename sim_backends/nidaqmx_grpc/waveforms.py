"""Waveform reads (ReadAnalogWaveforms): samples with their timing and channel names.

A hardware-timed read's t0 is the time of its first sample: the task's start (UTC, taken
at StartTask) plus the samples read before it over the coerced sample rate, and dt is one
sample clock period. An on-demand read has no sample clock, so it carries its own time
and no interval, as DAQmx gives it. Built with nitypes and ni.protobuf.types, which the
nidaqmx client decodes them with.
"""

from __future__ import annotations

import datetime

import numpy as np
from ni.protobuf.types.waveform_conversion import float64_analog_waveform_to_protobuf
from nidaqmx.constants import WaveformAttributeMode
from nitypes.bintime import DateTime, TimeDelta
from nitypes.waveform import AnalogWaveform, Timing


def analog_waveforms(
    data: np.ndarray,
    channel_names: list[str],
    mode: int,
    *,
    started_at_utc: datetime.datetime | None,
    first_sample: int,
    rate_hz: float | None,
) -> list:
    """One DoubleAnalogWaveform message per channel (rows of `data`)."""
    flags = WaveformAttributeMode(mode)
    # nitypes' own time types: the standard library's timedelta stops at microseconds,
    # which would turn a 33.33 µs sample period into 33 µs
    if rate_hz is not None and started_at_utc is not None:
        t0 = DateTime(started_at_utc) + TimeDelta(first_sample / rate_hz)
        timing = Timing.create_with_regular_interval(TimeDelta(1 / rate_hz), t0)
    else:
        timing = Timing.create_with_no_interval(DateTime(datetime.datetime.now(datetime.UTC)))
    messages = []
    for row, name in zip(data, channel_names, strict=True):
        properties = (
            {"NI_ChannelName": name, "NI_UnitDescription": "Volts"}
            if WaveformAttributeMode.EXTENDED_PROPERTIES in flags
            else {}
        )
        waveform = AnalogWaveform.from_array_1d(
            row,
            dtype=np.float64,
            extended_properties=properties,
            timing=timing if WaveformAttributeMode.TIMING in flags else None,
        )
        messages.append(float64_analog_waveform_to_protobuf(waveform))
    return messages
