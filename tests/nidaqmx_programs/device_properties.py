"""What a wiring-check script asks the system and the device, then self-test and reset."""

import json

import nidaqmx
from nidaqmx.system import Device, System

system = System.local()
version = system.driver_version
device = Device("Dev1")
result = {
    "driver": [version.major_version, version.minor_version, version.update_version],
    "devices": [d.name for d in system.devices],
    "product_type": device.product_type,
    "serial": device.serial_num,
    "is_simulated": device.is_simulated,
    "ai": device.ai_physical_chans.channel_names,
    "ao": device.ao_physical_chans.channel_names,
    "ci": device.ci_physical_chans.channel_names,
    "co": device.co_physical_chans.channel_names,
    "di_lines": device.di_lines.channel_names,
    "do_ports": device.do_ports.channel_names,
    "ai_ranges": device.ai_voltage_rngs,
    "ai_max_single_chan_rate": device.ai_max_single_chan_rate,
    "terminals_have_pfi0": "/Dev1/PFI0" in device.terminals,
}
device.self_test_device()
with nidaqmx.Task() as task:
    channel = task.ai_channels.add_ai_voltage_chan("Dev1/ai2", min_val=-2.0, max_val=2.0)
    result["channel"] = {
        "name": channel.name,
        "physical": channel.physical_channel.name,
        "range": [channel.ai_rng_low, channel.ai_rng_high],
    }
    task.start()
    device.reset_device()  # aborts the running task; it stays valid but stopped
    result["done_after_reset"] = task.is_task_done()
print(json.dumps(result))
