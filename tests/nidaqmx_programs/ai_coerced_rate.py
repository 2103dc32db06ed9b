"""Sample rates the 100 MHz timebase cannot make exactly, read back as the device runs them."""

import json

import nidaqmx
from nidaqmx.constants import AcquisitionType

rates = {}
for requested in (200_000.0, 30_000.0, 7_000.0, 1_234.5):
    with nidaqmx.Task() as task:
        task.ai_channels.add_ai_voltage_chan("Dev1/ai0", min_val=0.0, max_val=5.0)
        task.timing.cfg_samp_clk_timing(
            requested, sample_mode=AcquisitionType.FINITE, samps_per_chan=300
        )
        actual = task.timing.samp_clk_rate
        divisor = task.timing.samp_clk_timebase_div
        samples = task.read(number_of_samples_per_channel=300)
        rates[str(requested)] = {"actual": actual, "divisor": divisor, "samples": len(samples)}
print(json.dumps(rates))
