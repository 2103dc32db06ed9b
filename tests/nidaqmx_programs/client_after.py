"""The next script wants the same counter and the AI engine."""

import json

import nidaqmx
from nidaqmx.constants import AcquisitionType

with nidaqmx.Task() as pump, nidaqmx.Task() as sensor:
    pump.co_channels.add_co_pulse_chan_freq("Dev1/ctr0", freq=20_000.0, duty_cycle=0.3)
    pump.timing.cfg_implicit_timing(sample_mode=AcquisitionType.CONTINUOUS)
    sensor.ai_channels.add_ai_voltage_chan("Dev1/ai0")
    sensor.timing.cfg_samp_clk_timing(10_000.0, sample_mode=AcquisitionType.CONTINUOUS)
    errors = {}
    for task in (pump, sensor):
        try:
            task.start()
        except nidaqmx.DaqError as exc:
            errors[task.name] = exc.error_code
print(json.dumps({"errors": errors}))
