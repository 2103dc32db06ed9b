"""On-demand analog input: run the pump at a duty, wait, and read the sensor once."""

import json
import sys
import time

import nidaqmx
from nidaqmx.constants import AcquisitionType

DUTY = float(sys.argv[1]) if len(sys.argv) > 1 else 0.6

with nidaqmx.Task() as pump, nidaqmx.Task() as sensor:
    pump.co_channels.add_co_pulse_chan_freq("Dev1/ctr0", freq=20_000.0, duty_cycle=DUTY)
    pump.timing.cfg_implicit_timing(sample_mode=AcquisitionType.CONTINUOUS)
    sensor.ai_channels.add_ai_voltage_chan("Dev1/ai0", min_val=0.0, max_val=5.0)
    sensor.ai_channels.add_ai_voltage_chan("Dev1/ai1", min_val=0.0, max_val=5.5)
    pump.start()
    time.sleep(0.5)  # the line settles in a few 60 ms time constants
    output_v, supply_v = sensor.read()  # no timing configured: one sample per channel
    five = sensor.read(number_of_samples_per_channel=5)
print(json.dumps({"duty": DUTY, "output_v": output_v, "supply_v": supply_v, "five": five}))
