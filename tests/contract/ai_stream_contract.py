"""The contract every AnalogInputStream backend passes.

A backend's test module subclasses `AnalogInputContract` and provides an `ai_stream`
fixture that yields a fresh, unstarted stream wired to the simulated world with the three
rig channels (pressure_sensor_output on ±5 V, sensor_supply on ±10 V, deflection_signal on
±10 V) at 200 kS/s, and a `pwm` fixture on the same world (to make the pressure move).
"""

from __future__ import annotations

import numpy as np
import pytest

from drivers.usb6361_spec import ai_code_width_v


class AnalogInputContract:
    def test_reads_exactly_the_requested_block_of_every_channel(self, ai_stream):
        ai_stream.start()
        buffer = np.full((len(ai_stream.channels), 2000), np.nan)
        assert ai_stream.read_into(buffer) == 2000
        assert np.isfinite(buffer).all()
        assert ai_stream.samples_acquired == 2000

    def test_sample_count_is_the_clock(self, ai_stream):
        ai_stream.start()
        buffer = np.empty((len(ai_stream.channels), 1000))
        for _ in range(5):
            ai_stream.read_into(buffer)
        assert ai_stream.samples_acquired == 5000
        assert ai_stream.sample_rate_hz == pytest.approx(200_000.0)

    def test_values_are_volts_on_the_adc_grid(self, ai_stream):
        ai_stream.start()
        buffer = np.empty((len(ai_stream.channels), 1000))
        ai_stream.read_into(buffer)
        names = [c.name for c in ai_stream.channels]
        pressure = buffer[names.index("pressure_sensor_output")]
        supply = buffer[names.index("sensor_supply")]
        # MPXV5050GP at 0 kPa: 0.088..0.313 V (datasheet offset band); supply 4.75..5.25 V
        assert 0.088 < pressure.mean() < 0.313
        assert 4.75 < supply.mean() < 5.25
        codes = pressure / ai_code_width_v(5.0)
        assert np.allclose(codes, np.rint(codes), atol=1e-6)

    def test_pressure_rises_with_pwm_duty(self, ai_stream, pwm):
        ai_stream.start()
        pwm.start()
        names = [c.name for c in ai_stream.channels]
        buffer = np.empty((len(ai_stream.channels), 20_000))
        ai_stream.read_into(buffer)
        off_v = buffer[names.index("pressure_sensor_output")].mean()
        pwm.set_duty(0.8)
        for _ in range(5):  # 0.5 s: several line time constants
            ai_stream.read_into(buffer)
        on_v = buffer[names.index("pressure_sensor_output")].mean()
        pwm.safe_off()
        # 0.8 duty holds well above 10 kPa, i.e. > 0.9 V more than at rest (90 mV/kPa)
        assert on_v - off_v > 0.9

    def test_read_before_start_is_an_error(self, ai_stream):
        from drivers.errors import DeviceError

        with pytest.raises(DeviceError):
            ai_stream.read_into(np.empty((len(ai_stream.channels), 10)))
