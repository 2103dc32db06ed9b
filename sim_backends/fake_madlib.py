"""A fake Madlib: the same MCL_* functions, argument conventions and error codes, in Python.

It stands where ctypes.CDLL("libmadlib.so") would, so the real driver code runs against it:
functions are attributes with `argtypes` and `restype` that the caller must declare, as with
ctypes. Unlike ctypes, which silently passes wrong types or returns garbage, the fake checks
the declarations against its own transcription of Madlib.h and raises `MadlibBindingError`
on any mismatch (an undeclared double restype is the classic bug of Madlib bindings).

Behind the functions are `SimulatedNanoDrive` controllers (identity, the one process that
holds each, scripted faults), each driving a `SimStage` (sim_backends/sim_stage.py).
What is modelled and what is not: docs/madlib-stage.md.
"""

# The implementations are named after the C functions they stand for (_InitHandle for
# MCL_InitHandle), so that a reader can match them against Madlib.h.
# ruff: noqa: N802

from __future__ import annotations

import ctypes
from collections.abc import Callable
from typing import Any

import numpy as np

from sim_backends.sim_stage import SimStage

AXIS_NUMBERS = {"x": 1, "y": 2, "z": 3, "aux": 4}

# The fake's own reading of Madlib.h, kept apart from the driver's so each checks the other.
MCL_SUCCESS = 0
MCL_GENERAL_ERROR = -1
MCL_DEV_ERROR = -2
MCL_DEV_NOT_ATTACHED = -3
MCL_USAGE_ERROR = -4
MCL_DEV_NOT_READY = -5
MCL_ARGUMENT_ERROR = -6
MCL_INVALID_AXIS = -7
MCL_INVALID_HANDLE = -8

# Waveform limits the fake enforces (docs/references.md §5, from pittqlabsys).
LOAD_MS_MIN, LOAD_MS_MAX = 1.0 / 6.0, 5.0
READ_PERIODS_MS = (0.267, 0.5, 1.0, 2.0, 10.0, 17.0, 20.0)
MAX_POINTS = 6666


class _HeaderProductInformation(ctypes.Structure):
    _pack_ = 1
    _fields_ = [
        ("axis_bitmap", ctypes.c_ubyte),
        ("ADC_resolution", ctypes.c_short),
        ("DAC_resolution", ctypes.c_short),
        ("Product_id", ctypes.c_short),
        ("FirmwareVersion", ctypes.c_short),
        ("FirmwareProfile", ctypes.c_short),
    ]


_c_int, _c_uint, _c_double, _c_short, _c_bool = (
    ctypes.c_int,
    ctypes.c_uint,
    ctypes.c_double,
    ctypes.c_short,
    ctypes.c_bool,
)
_double_p = ctypes.POINTER(ctypes.c_double)

HEADER: dict[str, tuple[tuple[Any, ...], Any]] = {
    "MCL_InitHandle": ((), _c_int),
    "MCL_GrabAllHandles": ((), _c_int),
    "MCL_GetAllHandles": ((ctypes.POINTER(_c_int), _c_int), _c_int),
    "MCL_GetHandleBySerial": ((_c_short,), _c_int),
    "MCL_NumberOfCurrentHandles": ((), _c_int),
    "MCL_ReleaseHandle": ((_c_int,), None),
    "MCL_ReleaseAllHandles": ((), None),
    "MCL_SingleReadN": ((_c_uint, _c_int), _c_double),
    "MCL_SingleWriteN": ((_c_double, _c_uint, _c_int), _c_int),
    "MCL_MonitorN": ((_c_double, _c_uint, _c_int), _c_double),
    "MCL_GetCalibration": ((_c_uint, _c_int), _c_double),
    "MCL_GetSerialNumber": ((_c_int,), _c_int),
    "MCL_GetProductInfo": ((ctypes.POINTER(_HeaderProductInformation), _c_int), _c_int),
    "MCL_DeviceAttached": ((_c_int, _c_int), _c_bool),
    "MCL_Setup_LoadWaveFormN": ((_c_uint, _c_uint, _c_double, _double_p, _c_int), _c_int),
    "MCL_Setup_ReadWaveFormN": ((_c_uint, _c_uint, _c_double, _c_int), _c_int),
    "MCL_TriggerWaveformAcquisition": ((_c_uint, _c_uint, _double_p, _c_int), _c_int),
}


class MadlibBindingError(AssertionError):
    """The caller's ctypes declarations do not match Madlib.h: on the real library this
    would be a crash or silent garbage, so the fake stops the test instead."""


class _Code(Exception):
    """Raised inside an implementation to return a Madlib error code."""

    def __init__(self, code: float) -> None:
        self.code = code


def _same_ctype(declared: Any, header: Any) -> bool:
    if declared is header:
        return True
    if isinstance(declared, type) and isinstance(header, type):
        if issubclass(declared, ctypes._Pointer) and issubclass(header, ctypes._Pointer):
            return _same_ctype(declared._type_, header._type_)
        if issubclass(declared, ctypes.Structure) and issubclass(header, ctypes.Structure):
            d_fields, h_fields = declared._fields_, header._fields_
            return (
                getattr(declared, "_pack_", 0) == getattr(header, "_pack_", 0)
                and len(d_fields) == len(h_fields)
                and all(
                    dn == hn and _same_ctype(dt, ht)
                    for (dn, dt), (hn, ht) in zip(d_fields, h_fields, strict=True)
                )
            )
    return False


def _type_name(t: Any) -> str:
    return "None" if t is None else getattr(t, "__name__", repr(t))


class _FakeFunction:
    """One exported function, as a ctypes function pointer looks to its caller."""

    def __init__(self, name: str, impl: Callable[..., Any]) -> None:
        self.__name__ = name
        self.argtypes: list[Any] | None = None
        self.restype: Any = ctypes.c_int  # the ctypes default
        self._impl = impl
        self.calls: list[tuple[Any, ...]] = []

    def _check_declarations(self) -> None:
        header_args, header_res = HEADER[self.__name__]
        name = self.__name__
        if header_res is None:
            if self.restype not in (None, ctypes.c_int):
                raise MadlibBindingError(f"{name} returns void; restype is {self.restype}")
        elif not _same_ctype(self.restype, header_res):
            raise MadlibBindingError(
                f"{name} returns {_type_name(header_res)} but restype is "
                f"{_type_name(self.restype)}: the real library would return garbage"
            )
        if header_args and self.argtypes is None:
            raise MadlibBindingError(f"{name} called without argtypes declared")
        declared = list(self.argtypes or [])
        if len(declared) != len(header_args) or not all(
            _same_ctype(d, h) for d, h in zip(declared, header_args, strict=True)
        ):
            raise MadlibBindingError(
                f"{name} argtypes {[_type_name(t) for t in declared]} do not match Madlib.h "
                f"{[_type_name(t) for t in header_args]}"
            )

    def _convert(self, args: tuple[Any, ...]) -> list[Any]:
        if len(args) != len(self.argtypes or []):
            raise TypeError(f"{self.__name__} takes {len(self.argtypes or [])} arguments")
        values = []
        for position, (arg, ctype) in enumerate(zip(args, self.argtypes or [], strict=True)):
            try:
                ctype.from_param(arg)  # what ctypes itself does, with its errors
            except TypeError as exc:
                raise ctypes.ArgumentError(f"argument {position + 1}: TypeError: {exc}") from None
            if issubclass(ctype, ctypes._Pointer):
                values.append(ctypes.cast(arg, ctype))
            elif isinstance(arg, ctype):
                values.append(arg.value)
            else:
                values.append(ctype(arg).value)  # wraps like the C conversion does
        return values

    def __call__(self, *args: Any) -> Any:
        self._check_declarations()
        values = self._convert(args)
        self.calls.append(tuple(values))
        try:
            result = self._impl(*values)
        except _Code as failure:
            result = failure.code
        restype = self.restype
        if restype is None:
            return None
        if restype is ctypes.c_double:
            return float(result)
        if restype is ctypes.c_bool:
            return result if isinstance(result, bool) else False  # an error code: false
        return int(result)


class SimulatedNanoDrive:
    """One Nano-Drive controller on the (simulated) USB bus, with its stage.

    `owner` is the library instance (the process) holding it: Madlib lets one process
    control a stage at a time. Share one controller between two FakeMadlib objects to
    play two processes.
    """

    def __init__(
        self,
        stage: SimStage | None = None,
        *,
        serial_number: int = 2701,
        product_id: int = 0x2253,  # one of micro-manager's 20-bit IDs; the M350's is unknown
        firmware_version: int = 3,
        firmware_profile: int = 0,
    ) -> None:
        self.stage = stage or SimStage()
        self.serial_number = serial_number
        self.product_id = product_id
        self.firmware_version = firmware_version
        self.firmware_profile = firmware_profile
        self.attached = True  # fault: False = unplugged / not responding (-3)
        self.owner: FakeMadlib | None = None
        self.load_setup: dict[int, tuple[np.ndarray, float]] = {}
        self.read_setup: dict[int, tuple[int, float]] = {}

    @property
    def axis_bitmap(self) -> int:
        return sum(1 << (AXIS_NUMBERS[name] - 1) for name in self.stage.axes)

    def axis_name(self, number: int) -> str:
        for name in self.stage.axes:
            if AXIS_NUMBERS[name] == number:
                return name
        raise _Code(MCL_INVALID_AXIS)


class FakeMadlib:
    """A stand-in for the loaded Madlib library. Each instance is one process's DLL.

    call_time_s: simulated time each call to a controller costs (a USB round trip; the
        real figure is not known, 0.2 ms is a guess). MCL_DeviceAttached(ms) costs ms.
    """

    _name = "fake Madlib (sim_backends.fake_madlib)"

    def __init__(self, *drives: SimulatedNanoDrive, call_time_s: float = 0.2e-3) -> None:
        self.drives = list(drives) if drives else [SimulatedNanoDrive()]
        self.call_time_s = call_time_s
        self._handles: dict[int, SimulatedNanoDrive] = {}
        self._next_handle = 1
        self._scripted: dict[str, list[float]] = {}
        for name in HEADER:
            impl = getattr(self, "_" + name.removeprefix("MCL_"))
            setattr(self, name, _FakeFunction(name, self._scripting(name, impl)))

    # -- for tests -----------------------------------------------------------------------

    @property
    def held_handles(self) -> dict[int, SimulatedNanoDrive]:
        return dict(self._handles)

    def fail_next(self, function: str, code: float, times: int = 1) -> None:
        """Script a fault: the next `times` calls of `function` return `code` (for a
        double-returning function any value, e.g. a 20-bit sensor's -0.0003)."""
        if function not in HEADER:
            raise KeyError(function)
        self._scripted.setdefault(function, []).extend([code] * times)

    def _scripting(self, name: str, impl: Callable[..., Any]) -> Callable[..., Any]:
        def call(*values: Any) -> Any:
            queue = self._scripted.get(name)
            if queue:
                raise _Code(queue.pop(0))
            return impl(*values)

        return call

    # -- handle bookkeeping ----------------------------------------------------------------

    def _drive(self, handle: int) -> SimulatedNanoDrive:
        drive = self._handles.get(handle)
        if drive is None:
            raise _Code(MCL_INVALID_HANDLE)
        if not drive.attached:
            raise _Code(MCL_DEV_NOT_ATTACHED)
        drive.stage.advance(self.call_time_s)
        return drive

    def _take(self, drive: SimulatedNanoDrive) -> int:
        handle = self._next_handle
        self._next_handle += 1
        drive.owner = self
        self._handles[handle] = drive
        return handle

    def _free_drives(self) -> list[SimulatedNanoDrive]:
        return [d for d in self.drives if d.owner is None and d.attached]

    def _InitHandle(self) -> int:
        free = self._free_drives()
        return self._take(free[0]) if free else 0

    def _GrabAllHandles(self) -> int:
        for drive in self._free_drives():
            self._take(drive)
        return len(self._handles)

    def _GetAllHandles(self, handles: Any, size: int) -> int:
        mine = list(self._handles)[:size]
        for i, handle in enumerate(mine):
            handles[i] = handle
        return len(mine)

    def _NumberOfCurrentHandles(self) -> int:
        return len(self._handles)

    def _GetHandleBySerial(self, serial: int) -> int:
        for handle, drive in self._handles.items():
            if ctypes.c_short(drive.serial_number).value == serial:
                return handle
        return 0

    def _ReleaseHandle(self, handle: int) -> None:
        drive = self._handles.pop(handle, None)
        if drive is not None:
            drive.owner = None
            drive.load_setup.clear()
            drive.read_setup.clear()

    def _ReleaseAllHandles(self) -> None:
        for handle in list(self._handles):
            self._ReleaseHandle(handle)

    # -- identity ------------------------------------------------------------------------

    def _GetSerialNumber(self, handle: int) -> int:
        return self._drive(handle).serial_number

    def _GetProductInfo(self, info: Any, handle: int) -> int:
        drive = self._drive(handle)
        if not info:
            raise _Code(MCL_ARGUMENT_ERROR)
        fields = info.contents
        fields.axis_bitmap = drive.axis_bitmap
        fields.ADC_resolution = drive.stage.params.adc_bits
        fields.DAC_resolution = drive.stage.params.dac_bits
        fields.Product_id = ctypes.c_short(drive.product_id).value
        fields.FirmwareVersion = drive.firmware_version
        fields.FirmwareProfile = drive.firmware_profile
        return MCL_SUCCESS

    def _DeviceAttached(self, milliseconds: int, handle: int) -> bool:
        drive = self._handles.get(handle)
        if drive is None:
            return False
        drive.stage.advance(max(milliseconds, 0) * 1e-3)  # the call waits, then answers
        return drive.attached

    def _GetCalibration(self, axis: int, handle: int) -> float:
        drive = self._drive(handle)
        return drive.stage.range_um(drive.axis_name(axis))

    # -- single moves --------------------------------------------------------------------

    def _SingleReadN(self, axis: int, handle: int) -> float:
        drive = self._drive(handle)
        return float(drive.stage.sensor_um(drive.axis_name(axis)))

    def _SingleWriteN(self, position: float, axis: int, handle: int) -> int:
        drive = self._drive(handle)
        name = drive.axis_name(axis)
        if not 0.0 <= position <= drive.stage.range_um(name):
            return MCL_ARGUMENT_ERROR
        drive.stage.command_um(name, position)
        return MCL_SUCCESS

    def _MonitorN(self, position: float, axis: int, handle: int) -> float:
        code = self._SingleWriteN(position, axis, handle)
        return float(code) if code < 0 else self._SingleReadN(axis, handle)

    # -- waveforms -----------------------------------------------------------------------

    def _Setup_LoadWaveFormN(
        self, axis: int, points: int, milliseconds: float, waveform: Any, handle: int
    ) -> int:
        drive = self._drive(handle)
        name = drive.axis_name(axis)
        if not (1 <= points <= MAX_POINTS and waveform):
            return MCL_ARGUMENT_ERROR
        if not LOAD_MS_MIN - 1e-9 <= milliseconds <= LOAD_MS_MAX + 1e-9:
            return MCL_ARGUMENT_ERROR
        values = np.ctypeslib.as_array(waveform, shape=(points,)).copy()
        if values.min() < 0.0 or values.max() > drive.stage.range_um(name):
            return MCL_ARGUMENT_ERROR
        drive.load_setup[axis] = (values, milliseconds)
        arm = getattr(drive.stage, "arm_waveform", None)
        if arm is not None:  # a stage on the DAQ's clock starts the line at this sample
            arm(name)
        return MCL_SUCCESS

    def _Setup_ReadWaveFormN(self, axis: int, points: int, milliseconds: float, handle: int):
        drive = self._drive(handle)
        drive.axis_name(axis)
        if not 1 <= points <= MAX_POINTS:
            return MCL_ARGUMENT_ERROR
        if not any(abs(milliseconds - allowed) < 1e-6 for allowed in READ_PERIODS_MS):
            return MCL_ARGUMENT_ERROR
        drive.read_setup[axis] = (points, milliseconds)
        return MCL_SUCCESS

    def _TriggerWaveformAcquisition(
        self, axis: int, points: int, waveform: Any, handle: int
    ) -> int:
        drive = self._drive(handle)
        name = drive.axis_name(axis)
        if axis not in drive.load_setup or axis not in drive.read_setup:
            return MCL_USAGE_ERROR  # trigger without both set up
        read_points, read_ms = drive.read_setup[axis]
        if points != read_points or not waveform:
            return MCL_ARGUMENT_ERROR
        setpoints, load_ms = drive.load_setup.pop(axis)
        del drive.read_setup[axis]
        stage = drive.stage
        start_s = stage.time_s
        last_setpoint_s = stage.play_waveform(name, setpoints, load_ms * 1e-3)
        read_times = start_s + read_ms * 1e-3 * np.arange(read_points)
        out = np.ctypeslib.as_array(waveform, shape=(read_points,))
        out[:] = stage.sensor_um(name, read_times)
        # the call returns when both waveforms have finished
        stage.advance_to(max(last_setpoint_s + load_ms * 1e-3, start_s + read_ms * 1e-3 * points))
        return MCL_SUCCESS
