"""Every-N-samples callbacks read each block as it arrives; a done event ends a finite run."""

import json
import threading

import nidaqmx
from nidaqmx.constants import AcquisitionType

RATE = 10_000.0
EVERY = 1_000
blocks = []
done = threading.Event()
finite_status = []

with nidaqmx.Task() as task:
    task.ai_channels.add_ai_voltage_chan("Dev1/ai1", min_val=0.0, max_val=5.5)
    task.timing.cfg_samp_clk_timing(RATE, sample_mode=AcquisitionType.CONTINUOUS)

    def on_block(task_handle, event_type, number_of_samples, callback_data):
        data = task.read(number_of_samples_per_channel=number_of_samples)
        blocks.append({"n": number_of_samples, "read": len(data), "mean_v": sum(data) / len(data)})
        if len(blocks) == 5:
            done.set()
        return 0

    task.register_every_n_samples_acquired_into_buffer_event(EVERY, on_block)
    task.start()
    got_five = done.wait(timeout=10.0)
    task.stop()
    task.register_every_n_samples_acquired_into_buffer_event(EVERY, None)

finished = threading.Event()
with nidaqmx.Task() as task:
    task.ai_channels.add_ai_voltage_chan("Dev1/ai0", min_val=0.0, max_val=5.0)
    task.timing.cfg_samp_clk_timing(RATE, sample_mode=AcquisitionType.FINITE, samps_per_chan=2_000)

    def on_done(task_handle, status, callback_data):
        finite_status.append(status)
        finished.set()
        return 0

    task.register_done_event(on_done)
    task.start()
    done_in_time = finished.wait(timeout=10.0)
    samples = len(task.read(number_of_samples_per_channel=2_000))
    task.register_done_event(None)

print(
    json.dumps(
        {
            "got_five": got_five,
            "blocks": blocks[:5],
            "done_in_time": done_in_time,
            "done_status": finite_status,
            "finite_samples": samples,
        }
    )
)
