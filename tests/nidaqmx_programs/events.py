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

# an AO stream without regeneration, kept fed by every-N-transferred callbacks
import numpy as np  # noqa: E402
from nidaqmx.constants import RegenerationMode  # noqa: E402

fed = []
with nidaqmx.Task() as out:
    out.ao_channels.add_ao_voltage_chan("Dev1/ao1", min_val=-10.0, max_val=10.0)
    out.timing.cfg_samp_clk_timing(RATE, sample_mode=AcquisitionType.CONTINUOUS)
    out.out_stream.regen_mode = RegenerationMode.DONT_ALLOW_REGENERATION
    out.write(np.zeros(3 * EVERY))  # three blocks ahead
    fed_five = threading.Event()

    def on_transferred(task_handle, event_type, number_of_samples, callback_data):
        fed.append(out.write(np.full(number_of_samples, 0.5)))
        if len(fed) == 5:
            fed_five.set()
        return 0

    out.register_every_n_samples_transferred_from_buffer_event(EVERY, on_transferred)
    out.start()
    kept_fed = fed_five.wait(timeout=10.0)
    out.stop()
    out.register_every_n_samples_transferred_from_buffer_event(EVERY, None)

print(
    json.dumps(
        {
            "got_five": got_five,
            "blocks": blocks[:5],
            "done_in_time": done_in_time,
            "done_status": finite_status,
            "finite_samples": samples,
            "transferred_kept_fed": kept_fed,
            "transferred_writes": fed[:5],
        }
    )
)
