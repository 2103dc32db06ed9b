"""Madlib's negative return codes as named exceptions.

Every Madlib function reports failure with a negative code (Madlib.h: -1..-10); functions
that return a double return the same codes as negative doubles. The codes map one-to-one
onto the classes below so that callers can catch, say, a detached stage specifically.
"""

from __future__ import annotations

from drivers.errors import DeviceError, DeviceNotFoundError


class MadlibError(DeviceError):
    """A Madlib call returned a negative code. `code` is that code."""

    code: int = -1
    meaning: str = "error"

    def __init__(self, message: str, code: int | None = None) -> None:
        super().__init__(message)
        if code is not None:
            self.code = code


class MadlibGeneralError(MadlibError):
    code, meaning = -1, "general error"


class MadlibDeviceError(MadlibError):
    code, meaning = -2, "device error (power-cycle the Nano-Drive controller)"


class StageNotAttachedError(MadlibError, DeviceNotFoundError):
    code, meaning = -3, "device not attached (USB cable, controller power)"


class MadlibUsageError(MadlibError):
    code, meaning = -4, "usage error (the function is not supported by this device)"


class StageNotReadyError(MadlibError):
    code, meaning = -5, "device not ready"


class MadlibArgumentError(MadlibError):
    code, meaning = -6, "argument error (out of range or a NULL pointer)"


class InvalidAxisError(MadlibError):
    code, meaning = -7, "invalid axis"


class InvalidHandleError(MadlibError):
    code, meaning = -8, "invalid handle (released, or owned by another process)"


class InvalidDriverError(MadlibError):
    code, meaning = -9, "invalid driver (reinstall the Madlib/USB driver)"


class InvalidSequenceError(MadlibError):
    code, meaning = -10, "invalid sequence"


ERROR_CLASSES: dict[int, type[MadlibError]] = {
    cls.code: cls
    for cls in (
        MadlibGeneralError,
        MadlibDeviceError,
        StageNotAttachedError,
        MadlibUsageError,
        StageNotReadyError,
        MadlibArgumentError,
        InvalidAxisError,
        InvalidHandleError,
        InvalidDriverError,
        InvalidSequenceError,
    )
}


def error_for_code(code: int, context: str) -> MadlibError:
    """The exception for Madlib return `code`; `context` says which device and call."""
    cls = ERROR_CLASSES.get(code)
    if cls is None:
        return MadlibError(f"{context} failed: {code} (a code Madlib.h does not define)", code)
    return cls(f"{context} failed: {code} {cls.meaning}")
