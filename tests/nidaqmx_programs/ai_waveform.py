"""Waveform reads: samples with t0, dt and channel names, two reads in a row."""

import datetime
import json

import nidaqmx
from nidaqmx.constants import AcquisitionType

with nidaqmx.Task() as task:
    task.ai_channels.add_ai_voltage_chan("Dev1/ai0", name_to_assign_to_channel="pressure")
    task.ai_channels.add_ai_voltage_chan("Dev1/ai1", name_to_assign_to_channel="supply")
    task.timing.cfg_samp_clk_timing(30_000.0, sample_mode=AcquisitionType.CONTINUOUS)
    before_start = datetime.datetime.now(datetime.UTC)
    first = task.read_waveform(number_of_samples_per_channel=600)
    second = task.read_waveform(number_of_samples_per_channel=600)
    rate = task.timing.samp_clk_rate


def seconds_after_start(t0):
    """t0 (nitypes' own DateTime) as seconds after the wall clock read before the start."""
    as_datetime = datetime.datetime(
        t0.year, t0.month, t0.day, t0.hour, t0.minute, t0.second, t0.microsecond, t0.tzinfo
    )
    return (as_datetime - before_start).total_seconds()


def describe(waveform):
    timing = waveform.timing
    return {
        "name": waveform.channel_name,
        "units": waveform.units,
        "samples": waveform.sample_count,
        "t0_after_start_s": seconds_after_start(timing.start_time),
        "dt": timing.sample_interval.total_seconds(),
        "mean_v": float(waveform.scaled_data.mean()),
    }


result = {"rate_hz": rate, "first": [describe(w) for w in first]}
result["second"] = [describe(w) for w in second]
print(json.dumps(result))
