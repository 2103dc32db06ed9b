"""The micro-compressor: a drive level from the controller -> a PWM duty at the pump.

A diaphragm pump does not turn below a stall duty (docs/references.md §6), so the controller's
drive 0..1 is mapped onto [stall, max] with 0 meaning off. The controller then sees a
plant without a dead band, and the maximum duty is a hard limit the controller cannot pass.
"""

from __future__ import annotations

import threading

from drivers.errors import DeviceError, LimitError
from drivers.interfaces import PwmOutput


class CompressorTripped(DeviceError):
    """A safety trip switched the pump off; it stays off until the run ends."""


class Compressor:
    def __init__(
        self, pwm: PwmOutput, *, stall_duty_fraction: float, max_duty_fraction: float
    ) -> None:
        if not 0.0 <= stall_duty_fraction < max_duty_fraction <= 1.0:
            raise LimitError(
                f"compressor: need 0 <= stall duty ({stall_duty_fraction}) < max duty "
                f"({max_duty_fraction}) <= 1"
            )
        self.pwm = pwm
        self.stall_duty_fraction = stall_duty_fraction
        self.max_duty_fraction = max_duty_fraction
        self.drive_fraction = 0.0
        self.tripped_because = ""
        self._trip_pending = ""
        # the control loop and the watchdog thread both command the pump: one at a time,
        # and a trip latches so a late write from the loop cannot switch it back on
        self._lock = threading.Lock()

    def duty_for(self, drive_fraction: float) -> float:
        if not 0.0 <= drive_fraction <= 1.0:
            raise LimitError(f"compressor: drive {drive_fraction!r} is outside 0..1")
        if drive_fraction == 0.0:
            return 0.0
        span = self.max_duty_fraction - self.stall_duty_fraction
        return self.stall_duty_fraction + drive_fraction * span

    def start(self) -> None:
        with self._lock:
            self.pwm.start()
            self.drive_fraction = 0.0

    def set_drive(self, drive_fraction: float) -> float:
        """Set the drive (0 = off, 1 = max duty); returns the duty now at the pump.

        After a trip every call keeps the pump off and raises `CompressorTripped`.
        """
        duty = self.duty_for(drive_fraction)
        with self._lock:
            if self.tripped_because or self._trip_pending:
                self.pwm.safe_off()
                raise CompressorTripped(f"compressor is off: {self._reason()}")
            self.pwm.set_duty(duty)
            if self._trip_pending:
                # a trip came while this write was on its way (a slow device): the write
                # must not outlive it, so the pump goes off before the loop goes on
                self.pwm.safe_off()
                raise CompressorTripped(f"compressor is off: {self._reason()}")
            self.drive_fraction = drive_fraction
        return duty

    def _reason(self) -> str:
        return self.tripped_because or self._trip_pending

    def trip(self, reason: str) -> None:
        """Pump off, latched: for safety trips, from any thread."""
        self._trip_pending = reason  # seen at once by a write in flight (set_drive)
        with self._lock:
            self.tripped_because = reason
            self.drive_fraction = 0.0
            self.pwm.safe_off()

    def off(self) -> None:
        """Pump off. Safe to call at any time, from any state, more than once."""
        with self._lock:
            self.drive_fraction = 0.0
            self.pwm.safe_off()

    def close(self) -> None:
        with self._lock:
            self.drive_fraction = 0.0
            self.pwm.close()
