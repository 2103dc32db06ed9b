"""nidaqmx's exceptions turned into the project's, with one line that says what happened.

The codes are DAQmx's (docs/references.md §4). Over gRPC the same codes arrive through
the `ni-error` trailer, so one table serves the local driver and the remote server.
"""

from __future__ import annotations

from drivers.errors import (
    DaqOverflowError,
    DeviceError,
    DeviceNotFoundError,
    DeviceTimeoutError,
    LimitError,
)

NO_DRIVER_MESSAGE = (
    "NI-DAQmx is not installed on this machine; run with the simulated rig "
    "(the default, or --backend sim / nidaqmx-sim)"
)

# Samples were lost: the host fell behind, or the device's FIFO or ADC did.
OVERFLOW_CODES = frozenset({-200279, -200361, -200010, -200019})
# Data or an answer did not come in time; -200678/-200644: the watchdog expired, i.e. the
# loop stalled for longer than its timeout and the device forced the PWM line low.
TIMEOUT_CODES = frozenset({-200284, -200474, -200678, -200644})
# The device is not there: wrong name, unplugged, or not known to the server.
NOT_FOUND_CODES = frozenset({-200220, -201003})
# A value outside what the device accepts: duty, rate, range, AO value.
LIMIT_CODES = frozenset({-200077, -200332, -200684, -200685, -200561})


def _first_line(text: str) -> str:
    return next((line.strip() for line in str(text).splitlines() if line.strip()), "")


def as_device_error(exc: BaseException, where: str) -> DeviceError | None:
    """The project error for a nidaqmx exception (None if `exc` is not one of nidaqmx's).

    `where` names the operation, e.g. "reading Dev1 analog inputs".
    """
    import nidaqmx.errors as nierr  # lazily: drivers import no vendor library at import time

    if isinstance(exc, nierr.DaqNotFoundError):
        return DeviceNotFoundError(NO_DRIVER_MESSAGE)
    if isinstance(exc, nierr.RpcError):
        import grpc

        if exc.rpc_code == grpc.StatusCode.DEADLINE_EXCEEDED:
            return DeviceTimeoutError(
                f"{where}: the NI gRPC Device Server did not answer in time (frozen, or its "
                "host is gone)"
            )
        if exc.rpc_code == grpc.StatusCode.UNAVAILABLE:
            return DeviceNotFoundError(
                f"{where}: no NI gRPC Device Server answers (start one with `rig sim-daq`, "
                "or fix grpc_address in the rig config)"
            )
        return DeviceError(f"{where}: gRPC {exc.rpc_code.name}: {_first_line(exc.description)}")
    if isinstance(exc, nierr.DaqError):
        code = exc.error_code
        text = f"{where}: {_first_line(str(exc))} (DAQmx error {code} {exc.error_type.name})"
        if code in OVERFLOW_CODES:
            return DaqOverflowError(text)
        if code in TIMEOUT_CODES:
            return DeviceTimeoutError(text)
        if code in NOT_FOUND_CODES:
            return DeviceNotFoundError(text)
        if code in LIMIT_CODES:
            return LimitError(text)
        return DeviceError(text)
    if isinstance(exc, nierr.Error):  # DaqFunctionNotSupportedError and the like
        return DeviceError(f"{where}: {_first_line(str(exc))}")
    return None


class daq_errors:  # noqa: N801 - used like a function: `with daq_errors("starting"):`
    """Context manager: nidaqmx exceptions leave it as project errors, others unchanged."""

    __slots__ = ("where",)

    def __init__(self, where: str) -> None:
        self.where = where

    def __enter__(self) -> None:
        return None

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc is None:
            return
        translated = as_device_error(exc, self.where)
        if translated is not None:
            raise translated from exc
