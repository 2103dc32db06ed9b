"""A wiring check: drive port0 lines, read them back, and read PFI0, wired to port0/line0."""

import json

import nidaqmx
from nidaqmx.constants import LineGrouping

result = {}
with nidaqmx.Task() as out, nidaqmx.Task() as back:
    out.do_channels.add_do_chan("Dev1/port0/line0:3", line_grouping=LineGrouping.CHAN_PER_LINE)
    back.di_channels.add_di_chan("Dev1/port0/line0:3", line_grouping=LineGrouping.CHAN_PER_LINE)
    out.write([True, False, True, True])
    result["lines_back"] = back.read()
    result["do_booleans_per_chan"] = out.out_stream.do_num_booleans_per_chan

with nidaqmx.Task() as port, nidaqmx.Task() as back:
    port.do_channels.add_do_chan("Dev1/port0", line_grouping=LineGrouping.CHAN_FOR_ALL_LINES)
    back.di_channels.add_di_chan("Dev1/port0", line_grouping=LineGrouping.CHAN_FOR_ALL_LINES)
    port.write(0xA5)
    result["port_back"] = back.read()

with nidaqmx.Task() as trigger_line, nidaqmx.Task() as pfi0:
    trigger_line.do_channels.add_do_chan("Dev1/port0/line0")
    pfi0.di_channels.add_di_chan("Dev1/port1/line0")  # PFI0, jumpered to port0/line0
    trigger_line.write(False)
    low = pfi0.read()
    trigger_line.write(True)
    result["pfi0_low_high"] = [low, pfi0.read()]

with nidaqmx.Task() as missing:
    try:
        missing.do_channels.add_do_chan("Dev1/port3/line0")
        result["port3_error"] = None
    except nidaqmx.DaqError as exc:
        result["port3_error"] = exc.error_code
print(json.dumps(result))
