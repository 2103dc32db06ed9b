"""The NI USB-6361 through nidaqmx, local or over an NI gRPC Device Server.

Nothing here imports nidaqmx at import time: the vendor package is imported when a task
is opened, so the rig imports and tests on machines without it.

    session = NidaqSession(device="Dev1", grpc_address=None)       # or "127.0.0.1:31763"
    ai = NidaqAnalogInput(session, channels, sample_rate_hz=200_000.0)
    pwm = NidaqCounterPwm(session, counter="ctr0", frequency_hz=20_000.0,
                          watchdog_timeout_s=0.25)
    ao = NidaqAnalogOutput(session, ("ao0",))
"""

from drivers.nidaq.analog_input import NidaqAnalogInput
from drivers.nidaq.analog_output import NidaqAnalogOutput
from drivers.nidaq.counter_pwm import NidaqCounterPwm
from drivers.nidaq.errors import NO_DRIVER_MESSAGE, as_device_error
from drivers.nidaq.session import NidaqSession
from drivers.nidaq.watchdog import NidaqPwmWatchdog

__all__ = [
    "NO_DRIVER_MESSAGE",
    "NidaqAnalogInput",
    "NidaqAnalogOutput",
    "NidaqCounterPwm",
    "NidaqPwmWatchdog",
    "NidaqSession",
    "as_device_error",
]
