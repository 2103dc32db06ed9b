"""Software safety: the last line of protection the rig owns.

These are not interlocks (a relief valve on the line is), but every run passes through
them on every control-loop iteration:

* overpressure trip: any sample above the configured maximum ends the run;
* sensor-fault trip: the MPXV5050GP's fault rules (drivers/mpxv5050gp.py);
* loop-stall watchdog: if the loop stops iterating for longer than the timeout (wall
  time, because a stalled loop is exactly when the sample clock no longer tells us
  anything), the pump is switched off from the watchdog's own thread. On hardware the
  USB-6361's watchdog timer does the same in the device where the driver arms it.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from drivers.errors import SensorFaultError
from drivers.mpxv5050gp import Mpxv5050gp
from rig.errors import RunFailed


class SafetyTrip(RunFailed):
    """A safety limit was crossed; the outputs were put in their safe state."""


class SafetyMonitor:
    def __init__(self, *, max_pressure_kpa: float) -> None:
        self.max_pressure_kpa = max_pressure_kpa

    def check(
        self,
        sensor: Mpxv5050gp,
        *,
        mean_output_v: float,
        mean_supply_v: float,
        peak_pressure_kpa: float,
        time_s: float,
    ) -> None:
        try:
            sensor.check(mean_output_v, mean_supply_v)
        except SensorFaultError as exc:
            raise SafetyTrip(f"sensor fault at t = {time_s:.3f} s: {exc}") from exc
        if peak_pressure_kpa > self.max_pressure_kpa:
            raise SafetyTrip(
                f"overpressure at t = {time_s:.3f} s: {peak_pressure_kpa:.2f} kPa is above "
                f"the {self.max_pressure_kpa:g} kPa limit"
            )


class LoopWatchdog:
    """Calls `on_expiry` once if `kick` is not called for `timeout_s` seconds of wall time.

    `kick` only stores a timestamp (the loop calls it every iteration, so it must cost
    nothing); the watchdog thread looks at it several times per timeout.
    """

    def __init__(self, timeout_s: float, on_expiry: Callable[[], None]) -> None:
        self.timeout_s = timeout_s
        self._on_expiry = on_expiry
        self._last_kick = time.monotonic()
        self._stopped = threading.Event()
        self.expired = False
        self._thread = threading.Thread(target=self._watch, name="rig loop watchdog", daemon=True)

    def __enter__(self) -> LoopWatchdog:
        self._last_kick = time.monotonic()
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def kick(self) -> None:
        self._last_kick = time.monotonic()

    def stop(self) -> None:
        self._stopped.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5)

    def _watch(self) -> None:
        while not self._stopped.wait(self.timeout_s / 5):
            if time.monotonic() - self._last_kick > self.timeout_s:
                self.expired = True
                self._on_expiry()
                return
