"""A script that dies holding the pump counter and the AI engine, without clearing them."""

import os

import nidaqmx
from nidaqmx.constants import AcquisitionType

pump = nidaqmx.Task()
pump.co_channels.add_co_pulse_chan_freq("Dev1/ctr0", freq=20_000.0, duty_cycle=0.5)
pump.timing.cfg_implicit_timing(sample_mode=AcquisitionType.CONTINUOUS)
pump.start()
sensor = nidaqmx.Task()
sensor.ai_channels.add_ai_voltage_chan("Dev1/ai0")
sensor.timing.cfg_samp_clk_timing(10_000.0, sample_mode=AcquisitionType.CONTINUOUS)
sensor.start()
print("holding ctr0 and the AI engine", flush=True)
os._exit(0)  # as a crash would: no clear, no close
