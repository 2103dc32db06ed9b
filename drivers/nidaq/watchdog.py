"""The USB-6361's watchdog timer, arranged to force the compressor PWM line LOW on a stall.

A DAQmx watchdog task counts down `timeout_s` on the device; unless the host resets it in
time, the device puts the listed counter output into its expiration state: here LOW, the
pump off. The line is the counter's output terminal (ctr0 -> /Dev1/PFI12 on X Series by
default; `NidaqCounterPwm.output_terminal` reads the actual one). After an expiration
every write to that counter fails (-200678) until `clear_expiration`.

Support is device-dependent: NI documents watchdog expiration states for counter outputs
on X Series, but that the USB-6361 accepts them is NOT confirmed on hardware here. So the
watchdog is optional: if the device refuses it, `arm()` returns False, `status` says why,
and the rig's software loop-stall timer is the only protection (unless `required=True`,
which raises instead). The simulated USB-6361 (sim_backends/nidaqmx_grpc) implements it,
counting the simulated sample clock rather than wall time; docs/nidaqmx-sim.md.
"""

from __future__ import annotations

import logging
from typing import Any

from drivers.nidaq.errors import as_device_error, daq_errors
from drivers.nidaq.session import NidaqSession

_log = logging.getLogger(__name__)

# Refusals that mean "this device (or server) has no such watchdog", not a fault.
_UNSUPPORTED_CODES = frozenset({-200662, -200452, -200197, -200635})


class NidaqPwmWatchdog:
    def __init__(
        self,
        session: NidaqSession,
        counter: str,
        timeout_s: float,
        *,
        required: bool = False,
    ) -> None:
        if not timeout_s > 0:
            raise ValueError(f"watchdog timeout {timeout_s!r} s: must be positive")
        self._session = session
        self.counter = session.physical(counter)
        self.timeout_s = timeout_s
        self.required = required
        self._task: Any = None
        self.status = "not armed"
        self._where = f"DAQ {session.describe()}: watchdog on {self.counter}"

    @property
    def armed(self) -> bool:
        return self._task is not None

    def arm(self) -> bool:
        """Create, configure and start the watchdog task; False if the device has none."""
        if self._task is not None:
            return True
        import nidaqmx.errors
        from nidaqmx.constants import WatchdogCOExpirState
        from nidaqmx.system.watchdog import WatchdogTask
        from nidaqmx.types import COExpirationState

        task = None
        try:
            task = WatchdogTask(
                self._session.device,
                timeout=self.timeout_s,
                grpc_options=self._session.grpc_options(),
            )
            task.cfg_watchdog_co_expir_states(
                [COExpirationState(self.counter, WatchdogCOExpirState.LOW)]
            )
            task.start()
        except (nidaqmx.errors.DaqError, nidaqmx.errors.DaqFunctionNotSupportedError) as exc:
            if task is not None:
                task.close()
            code = getattr(exc, "error_code", None)
            if self.required or (code is not None and code not in _UNSUPPORTED_CODES):
                raise as_device_error(exc, self._where) from exc
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            self.status = f"unavailable ({first})"
            _log.warning("%s: %s; only the software loop-stall timer protects", self._where, first)
            return False
        except Exception as exc:
            if task is not None:
                task.close()
            error = as_device_error(exc, self._where)
            if error is None:
                raise
            raise error from exc
        self._task = task
        self.status = f"armed: {self.counter} goes LOW after {self.timeout_s:g} s without a kick"
        return True

    def kick(self) -> None:
        """Reset the timer; the loop calls this once per iteration (one call to the device)."""
        if self._task is not None:
            with daq_errors(self._where):
                self._task.reset_timer()

    @property
    def expired(self) -> bool:
        if self._task is None:
            return False
        with daq_errors(self._where):
            return bool(self._task.expired)

    def clear_expiration(self) -> None:
        if self._task is not None:
            with daq_errors(self._where):
                self._task.clear_expiration()

    def close(self) -> None:
        task, self._task = self._task, None
        if task is not None:
            self.status = "closed"
            with daq_errors(self._where):
                try:
                    task.stop()
                finally:
                    task.close()
