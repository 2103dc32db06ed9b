"""Raw reads: int16 ADC codes and the device scaling coefficients that make them volts."""

import json

import nidaqmx
import numpy as np
from nidaqmx.constants import AcquisitionType
from nidaqmx.stream_readers import AnalogUnscaledReader

with nidaqmx.Task() as task:
    task.ai_channels.add_ai_voltage_chan("Dev1/ai1", min_val=0.0, max_val=5.5)  # ±10 V range
    task.timing.cfg_samp_clk_timing(10_000.0, sample_mode=AcquisitionType.CONTINUOUS)
    channel = task.ai_channels[0]
    coefficients = list(channel.ai_dev_scaling_coeff)
    codes = np.zeros((1, 1_000), dtype=np.int16)
    AnalogUnscaledReader(task.in_stream).read_int16(codes, number_of_samples_per_channel=1_000)
    raw_bytes = task.in_stream.read(number_of_samples_per_channel=1_000)
    scaled = np.array(task.read(number_of_samples_per_channel=1_000))
    result = {
        "coefficients": coefficients,
        "resolution_bits": channel.ai_resolution,
        "raw_sample_bits": channel.ai_raw_samp_size,
        "range_v": [channel.ai_rng_low, channel.ai_rng_high],
        "codes_dtype": str(codes.dtype),
        "codes_mean": float(codes.mean()),
        "raw_read_dtype": str(raw_bytes.dtype),
        "raw_read_mean": float(raw_bytes.mean()),
        "volts_from_codes_mean": float(
            np.polynomial.polynomial.polyval(codes, coefficients).mean()
        ),
        "scaled_mean": float(scaled.mean()),
        "scaled_in_code_steps": float(
            np.max(np.abs(scaled / coefficients[1] - np.rint(scaled / coefficients[1])))
        ),
    }
print(json.dumps(result))
