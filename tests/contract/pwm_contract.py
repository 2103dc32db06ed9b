"""The contract every PwmOutput backend passes.

A backend's test module subclasses `PwmOutputContract` and provides a `pwm` fixture that
yields a fresh, unstarted PWM output, and `world_duty`: a callable returning the duty the
simulated pump driver sees now (what the device really output).
"""

from __future__ import annotations

import pytest

from drivers.errors import LimitError


class PwmOutputContract:
    def test_starts_off(self, pwm, world_duty):
        pwm.start()
        assert pwm.duty_fraction == 0.0
        assert world_duty() == 0.0

    def test_duty_changes_while_running(self, pwm, world_duty):
        pwm.start()
        for duty in (0.3, 0.55, 0.9):
            pwm.set_duty(duty)
            assert pwm.duty_fraction == pytest.approx(duty)
            assert world_duty() == pytest.approx(duty, abs=1e-3)

    @pytest.mark.parametrize("bad", [-0.1, 1.5, float("nan")])
    def test_out_of_range_duty_is_refused_not_clipped(self, pwm, world_duty, bad):
        pwm.start()
        pwm.set_duty(0.4)
        with pytest.raises(LimitError):
            pwm.set_duty(bad)
        assert world_duty() == pytest.approx(0.4, abs=1e-3)

    def test_safe_off_from_any_state(self, pwm, world_duty):
        pwm.safe_off()  # before start: must not raise
        pwm.start()
        pwm.set_duty(0.7)
        pwm.safe_off()
        assert world_duty() == 0.0
        pwm.safe_off()  # twice: still fine

    def test_close_leaves_it_off(self, pwm, world_duty):
        pwm.start()
        pwm.set_duty(0.6)
        pwm.close()
        assert world_duty() == 0.0
