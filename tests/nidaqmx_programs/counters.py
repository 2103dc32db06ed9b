"""Pulse trains by frequency, time and ticks, finite and continuous, measured by ctr1.

The wiring jumpers ctr0's output (the pump PWM, /Dev1/PFI12) to ctr1's SOURCE and GATE,
so ctr1 measures what ctr0 makes.
"""

import json
import time

import nidaqmx
from nidaqmx.constants import AcquisitionType, Edge

result = {}


def measure(pump, kind):
    with nidaqmx.Task() as meter:
        if kind == "frequency":
            meter.ci_channels.add_ci_freq_chan("Dev1/ctr1", min_val=100.0, max_val=1e6)
        elif kind == "period":
            meter.ci_channels.add_ci_period_chan("Dev1/ctr1", min_val=1e-6, max_val=0.01)
        elif kind == "high_time":
            meter.ci_channels.add_ci_pulse_width_chan(
                "Dev1/ctr1", min_val=1e-7, max_val=0.01, starting_edge=Edge.RISING
            )
        else:
            meter.ci_channels.add_ci_pulse_chan_freq("Dev1/ctr1", min_val=100.0, max_val=1e6)
            pulse = meter.read()
            return [pulse.freq, pulse.duty_cycle]
        return meter.read()


with nidaqmx.Task() as pump:
    channel = pump.co_channels.add_co_pulse_chan_freq("Dev1/ctr0", freq=30_000.0, duty_cycle=0.4)
    pump.timing.cfg_implicit_timing(sample_mode=AcquisitionType.CONTINUOUS)
    pump.start()
    result["by_frequency"] = {
        kind: measure(pump, kind) for kind in ("frequency", "period", "high_time", "pulse")
    }
    result["high_ticks"] = channel.co_pulse_high_ticks
    result["low_ticks"] = channel.co_pulse_low_ticks

with nidaqmx.Task() as pump:
    pump.co_channels.add_co_pulse_chan_time("Dev1/ctr0", low_time=30e-6, high_time=20e-6)
    pump.timing.cfg_implicit_timing(sample_mode=AcquisitionType.CONTINUOUS)
    pump.start()
    result["by_time_frequency"] = measure(pump, "frequency")

with nidaqmx.Task() as pump:
    pump.co_channels.add_co_pulse_chan_ticks(
        "Dev1/ctr0", "/Dev1/20MHzTimebase", low_ticks=600, high_ticks=400
    )
    pump.timing.cfg_implicit_timing(sample_mode=AcquisitionType.CONTINUOUS)
    pump.start()
    result["by_ticks_frequency"] = measure(pump, "frequency")

# edge counting: a finite train of 2000 pulses at 10 kHz (0.2 s) counted by ctr1
with nidaqmx.Task() as counter, nidaqmx.Task() as pump:
    counter.ci_channels.add_ci_count_edges_chan("Dev1/ctr1", edge=Edge.RISING)
    pump.co_channels.add_co_pulse_chan_freq("Dev1/ctr0", freq=10_000.0, duty_cycle=0.5)
    pump.timing.cfg_implicit_timing(sample_mode=AcquisitionType.FINITE, samps_per_chan=2_000)
    counter.start()
    started = time.monotonic()
    pump.start()
    pump.wait_until_done(timeout=5.0)
    result["finite_wait_s"] = time.monotonic() - started
    result["finite_done"] = pump.is_task_done()
    time.sleep(0.05)
    result["edges_counted"] = counter.read()
    result["edges_term"] = counter.ci_channels[0].ci_count_edges_term

# a single pulse (no implicit timing) is one edge
with nidaqmx.Task() as counter, nidaqmx.Task() as pump:
    counter.ci_channels.add_ci_count_edges_chan("Dev1/ctr1")
    pump.co_channels.add_co_pulse_chan_time("Dev1/ctr0", low_time=1e-3, high_time=1e-3)
    counter.start()
    pump.start()
    pump.wait_until_done(timeout=5.0)
    result["single_pulse_edges"] = counter.read()

# nothing on ctr2's gate: a frequency read times out as on the device
with nidaqmx.Task() as meter:
    meter.ci_channels.add_ci_freq_chan("Dev1/ctr2", min_val=100.0, max_val=1e6)
    try:
        meter.read(timeout=0.2)
        result["no_signal_error"] = None
    except nidaqmx.DaqError as exc:
        result["no_signal_error"] = exc.error_code
print(json.dumps(result))
