"""The clocked half of the Stage contract: a line that runs on the DAQ's sample clock.

`start_line_scan` returns at once; the caller acquires; `wait_line_scan` then gives the
line. On a backend whose stage shares the DAQ's clock (the simulated rigs) the line must
start at the sample it was started at and run at the commanded speed, as the stage's
sensor monitor, acquired by the DAQ, shows. A backend's test provides a `clocked` fixture:
(stage, daq) opened together, the DAQ started, the stage at rest at the line's start.
"""

import numpy as np
import pytest

SPEED_UM_S = 112.0  # the paper's scan speed
START_UM, STOP_UM = 5.0, 15.0
MONITOR_V_PER_UM = 10.0 / 50.0  # Nano-Drive monitor: 0..10 V over the 50 µm X range


def _acquire(daq, seconds: float, x_row: int) -> np.ndarray:
    block = np.empty((len(daq.channels), 2000))
    rows = []
    for _ in range(int(np.ceil(seconds * daq.sample_rate_hz / block.shape[1]))):
        daq.read_into(block)
        rows.append(block[x_row].copy())
    return np.concatenate(rows)


class ClockedLineContract:
    def test_a_line_starts_at_its_sample_and_runs_at_its_speed(self, clocked):
        stage, daq = clocked
        x_row = [c.name for c in daq.channels].index("stage_x_signal")
        plan = stage.start_line_scan("x", START_UM, STOP_UM, SPEED_UM_S)
        monitor_um = _acquire(daq, plan.duration_s + 0.02, x_row) / MONITOR_V_PER_UM
        result = stage.wait_line_scan()
        t = np.arange(monitor_um.size) / daq.sample_rate_hz
        # the monitor (0.1 nm sensor noise) from the first sample: at the start, ramping
        assert monitor_um[:20].mean() == pytest.approx(START_UM, abs=0.02)
        middle = (t > 0.01) & (t < plan.duration_s - 0.01)
        speed = np.polyfit(t[middle], monitor_um[middle], 1)[0]
        assert speed == pytest.approx(SPEED_UM_S, rel=0.002)
        # the line was where the command put it, sample for sample: no lag, no late start
        expected = START_UM + SPEED_UM_S * t[middle]
        assert np.max(np.abs(monitor_um[middle] - expected)) < 0.02
        assert monitor_um[-20:].mean() == pytest.approx(STOP_UM, abs=0.02)
        assert result.plan.stop_um == STOP_UM

    def test_two_lines_back_and_forth(self, clocked):
        stage, daq = clocked
        x_row = [c.name for c in daq.channels].index("stage_x_signal")
        for start, stop in ((START_UM, STOP_UM), (STOP_UM, START_UM)):
            plan = stage.start_line_scan("x", start, stop, SPEED_UM_S)
            monitor_um = _acquire(daq, plan.duration_s + 0.02, x_row) / MONITOR_V_PER_UM
            stage.wait_line_scan()
            assert monitor_um[-20:].mean() == pytest.approx(stop, abs=0.02)
