"""Hardware-timed digital I/O on port0: a clocked pattern out, the same lines sampled back."""

import json

import nidaqmx
from nidaqmx.constants import AcquisitionType, LineGrouping

RATE = 10_000.0
PATTERN = [0b0001, 0b0011, 0b0111, 0b1111, 0b1110, 0b1100, 0b1000, 0b0000]
result = {}
with nidaqmx.Task() as out, nidaqmx.Task() as back:
    # named: nidaqmx's own channel-list parser would split "line0:3" into four names
    out.do_channels.add_do_chan(
        "Dev1/port0/line0:3", "pattern", line_grouping=LineGrouping.CHAN_FOR_ALL_LINES
    )
    out.timing.cfg_samp_clk_timing(RATE, sample_mode=AcquisitionType.CONTINUOUS)
    out.write(PATTERN * 25)  # 200 samples, regenerated
    back.di_channels.add_di_chan(
        "Dev1/port0/line0:3", "sampled", line_grouping=LineGrouping.CHAN_FOR_ALL_LINES
    )
    back.timing.cfg_samp_clk_timing(RATE, sample_mode=AcquisitionType.FINITE, samps_per_chan=400)
    out.start()
    back.start()
    samples = back.read(number_of_samples_per_channel=400)
    result["distinct_values"] = sorted(set(samples))
    # consecutive samples step through the pattern: each value follows its predecessor
    steps = {(a, b) for a, b in zip(samples[:-1], samples[1:], strict=True) if a != b}
    expected = {(PATTERN[i], PATTERN[(i + 1) % 8]) for i in range(8)}
    result["steps_follow_pattern"] = steps <= expected
    result["rate_hz"] = back.timing.samp_clk_rate

with nidaqmx.Task() as static:
    static.do_channels.add_do_chan("Dev1/port1/line0")
    try:
        static.timing.cfg_samp_clk_timing(RATE, sample_mode=AcquisitionType.CONTINUOUS)
        result["static_port_error"] = None
    except nidaqmx.DaqError as exc:
        result["static_port_error"] = exc.error_code
print(json.dumps(result))
