"""Finding and loading Madlib, and the C prototypes of the functions the driver calls.

This is the narrow seam between the driver and the vendor library: `load_madlib` returns
a ctypes CDLL, and `declare_prototypes` sets argtypes and restype on whatever library
object it is given (the real CDLL, or sim_backends.fake_madlib.FakeMadlib in tests).
Nothing here runs at import time, so the package imports on machines without Madlib.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys
from pathlib import Path
from typing import Any

from drivers.errors import DeviceNotFoundError

WINDOWS_DEFAULT_PATH = Path(r"C:\Program Files\Mad City Labs\NanoDrive\Madlib.dll")
LINUX_SEARCH_DIRS = (Path("/usr/lib"), Path("/usr/local/lib"))
LINUX_FILE_NAME = "libmadlib.so"


class ProductInformation(ctypes.Structure):
    """`struct ProductInformation` of Madlib.h, packed to 1 byte: 11 bytes, not the 12 that
    natural alignment would give, so every field after axis_bitmap would be misread."""

    _pack_ = 1
    _fields_ = [
        ("axis_bitmap", ctypes.c_ubyte),  # bit (axis - 1) set when that axis exists
        ("ADC_resolution", ctypes.c_short),  # bits
        ("DAC_resolution", ctypes.c_short),  # bits
        ("Product_id", ctypes.c_short),
        ("FirmwareVersion", ctypes.c_short),
        ("FirmwareProfile", ctypes.c_short),
    ]


_double_p = ctypes.POINTER(ctypes.c_double)
_int_p = ctypes.POINTER(ctypes.c_int)

# name: (argtypes, restype), transcribed from Madlib.h. Every function the driver calls is
# here and nowhere else; the driver calls nothing that has not been declared.
PROTOTYPES: dict[str, tuple[tuple[Any, ...], Any]] = {
    "MCL_InitHandle": ((), ctypes.c_int),
    "MCL_GrabAllHandles": ((), ctypes.c_int),
    "MCL_GetAllHandles": ((_int_p, ctypes.c_int), ctypes.c_int),
    "MCL_GetHandleBySerial": ((ctypes.c_short,), ctypes.c_int),
    "MCL_ReleaseHandle": ((ctypes.c_int,), None),
    "MCL_GetSerialNumber": ((ctypes.c_int,), ctypes.c_int),
    "MCL_GetProductInfo": ((ctypes.POINTER(ProductInformation), ctypes.c_int), ctypes.c_int),
    # bool MCL_DeviceAttached(int milliseconds, int handle): waits, then reports attachment
    "MCL_DeviceAttached": ((ctypes.c_int, ctypes.c_int), ctypes.c_bool),
    # the double-returning functions: the default int restype would return garbage
    "MCL_GetCalibration": ((ctypes.c_uint, ctypes.c_int), ctypes.c_double),
    "MCL_SingleReadN": ((ctypes.c_uint, ctypes.c_int), ctypes.c_double),
    "MCL_SingleWriteN": ((ctypes.c_double, ctypes.c_uint, ctypes.c_int), ctypes.c_int),
    "MCL_Setup_LoadWaveFormN": (
        (ctypes.c_uint, ctypes.c_uint, ctypes.c_double, _double_p, ctypes.c_int),
        ctypes.c_int,
    ),
    "MCL_Setup_ReadWaveFormN": (
        (ctypes.c_uint, ctypes.c_uint, ctypes.c_double, ctypes.c_int),
        ctypes.c_int,
    ),
    "MCL_TriggerWaveformAcquisition": (
        (ctypes.c_uint, ctypes.c_uint, _double_p, ctypes.c_int),
        ctypes.c_int,
    ),
}


def declare_prototypes(library: Any) -> None:
    """Set argtypes and restype of every function in PROTOTYPES on `library`."""
    for name, (argtypes, restype) in PROTOTYPES.items():
        try:
            function = getattr(library, name)
        except AttributeError:
            raise DeviceNotFoundError(
                f"Madlib {_library_name(library)} has no function {name}; "
                "install a newer Madlib (NanoDrive software)"
            ) from None
        function.argtypes = list(argtypes)
        function.restype = restype


def find_madlib(path: str | Path | None = None) -> Path | str:
    """Where Madlib is on this machine: `path` if given, else the platform's default."""
    if path is not None:
        path = Path(path)
        if not path.is_file():
            raise DeviceNotFoundError(f"Madlib not found at {path}")
        return path
    if sys.platform == "win32":
        if WINDOWS_DEFAULT_PATH.is_file():
            return WINDOWS_DEFAULT_PATH
        raise DeviceNotFoundError(
            f"Madlib not found at {WINDOWS_DEFAULT_PATH}; install the Mad City Labs NanoDrive "
            "software or give the library path"
        )
    found = ctypes.util.find_library("madlib")
    if found:
        return found  # a name the dynamic loader resolves, e.g. "libmadlib.so"
    for directory in LINUX_SEARCH_DIRS:
        candidate = directory / LINUX_FILE_NAME
        if candidate.is_file():
            return candidate
    searched = ", ".join(str(d) for d in LINUX_SEARCH_DIRS)
    raise DeviceNotFoundError(
        f"{LINUX_FILE_NAME} not found (searched the loader path, {searched}); "
        "install Madlib or give the library path"
    )


def load_madlib(path: str | Path | None = None) -> ctypes.CDLL:
    """Load Madlib with the cdecl convention (CDLL, not WinDLL: Madlib exports are cdecl)."""
    location = find_madlib(path)
    if sys.platform != "win32":
        # libmadlib.so is C++ inside; some installs only load once libstdc++ is global
        try:
            ctypes.CDLL("libstdc++.so.6", mode=ctypes.RTLD_GLOBAL)
        except OSError:
            pass  # not needed, or the real load below reports what is missing
    try:
        return ctypes.CDLL(str(location))
    except OSError as exc:
        raise DeviceNotFoundError(f"Madlib at {location} could not be loaded: {exc}") from None


def _library_name(library: Any) -> str:
    return str(getattr(library, "_name", type(library).__name__))
