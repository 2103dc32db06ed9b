"""Errors raised by device drivers.

Drivers import nothing from rig/, so they carry their own small hierarchy; the rig turns
any `DeviceError` into a failed run (exit 1) after putting every output in its safe state.
"""


class DeviceError(Exception):
    """A device did not do what was asked. The message names the device."""


class DeviceNotFoundError(DeviceError):
    """The device, its vendor library or its port is not there."""


class DeviceTimeoutError(DeviceError):
    """The device did not answer, or data did not arrive, in time."""


class DaqOverflowError(DeviceError):
    """Samples were lost: the acquisition buffer overflowed or was overwritten."""


class SensorFaultError(DeviceError):
    """A sensor's output is outside anything the sensor can produce when working.

    Distinct from a reading that is merely high or low: an open wire, a short, a supply
    out of range. The control loop trips on it instead of regulating on garbage.
    """


class LimitError(DeviceError):
    """A command was outside the device's configured limits and was refused."""
