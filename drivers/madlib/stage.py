"""The Mad City Labs Nano-M350 stage on a Nano-Drive controller, through Madlib (ctypes).

The stage is given a library object (default: the real Madlib, loaded on `open`), declares
every prototype it calls on it, and checks every return code. The handle is released by
`close`, which the context manager always calls, and by `open` itself when opening fails
half-way: Madlib lets one process hold a stage at a time, so a leaked handle locks the
stage out of every other program until the controller is power-cycled.

Waiting is done with MCL_DeviceAttached(ms), which blocks for ms and then reports whether
the controller is still there (micro-manager uses it the same way). That makes the settle
wait a number of controller-timed pauses, with no host sleep, and lets the fake Madlib
turn each pause into simulated time.
"""

from __future__ import annotations

import ctypes
import math
import threading
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from drivers.errors import DeviceError, DeviceNotFoundError, DeviceTimeoutError, LimitError
from drivers.interfaces import LineScanPlan, LineScanResult
from drivers.madlib.errors import error_for_code
from drivers.madlib.library import ProductInformation, declare_prototypes, load_madlib
from drivers.madlib.waveform import plan_line_scan, read_timing, waveform_um

DEFAULT_AXES: Mapping[str, int] = {"x": 1, "y": 2, "z": 3}  # Madlib axis numbers, 1-based


class MadlibStage:
    """A Nano-Drive stage. Use as `with MadlibStage() as stage: ...`.

    library: a Madlib library object (ctypes.CDLL or a fake); None loads the real one
        from `library_path` or the platform default when the stage is opened.
    serial_number: which controller, when several are attached; None takes the only one.
    axes: rig axis name -> Madlib axis number (rigs re-map axes in software).
    settle_tolerance_um, settle_timeout_s, poll_interval_ms: a move has settled when two
        sensor readings in a row are within the tolerance of the target on every moved axis.
    park_z_um: the Z position that retracts the sample from the tip (0: piezo contracted).
    """

    def __init__(
        self,
        library: Any | None = None,
        *,
        library_path: str | Path | None = None,
        serial_number: int | None = None,
        axes: Mapping[str, int] = DEFAULT_AXES,
        settle_tolerance_um: float = 0.01,
        settle_timeout_s: float = 0.1,
        poll_interval_ms: int = 1,
        park_z_um: float = 0.0,
    ) -> None:
        if poll_interval_ms < 1:
            raise ValueError("poll_interval_ms must be at least 1 (MCL_DeviceAttached takes ms)")
        self._library = library
        self._line_thread: threading.Thread | None = None
        self._line_outcome: dict[str, object] = {}
        self._library_path = library_path
        self._serial_wanted = serial_number
        self._axes = dict(axes)
        self.settle_tolerance_um = settle_tolerance_um
        self.settle_timeout_s = settle_timeout_s
        self.poll_interval_ms = int(poll_interval_ms)
        self.park_z_um = park_z_um
        self._handle = 0  # Madlib handles are > 0; 0 means none held
        self._ranges: dict[str, float] = {}
        self._info: dict[str, object] = {}

    # -- opening and closing -------------------------------------------------------------

    def __enter__(self) -> MadlibStage:
        self.open()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    @property
    def is_open(self) -> bool:
        return self._handle > 0

    def open(self) -> None:
        """Load Madlib (if not given), take the controller's handle, read what it is."""
        if self.is_open:
            return
        if self._library is None:
            self._library = load_madlib(self._library_path)
        declare_prototypes(self._library)
        self._handle = self._take_handle()
        try:
            self._read_identity()
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        """Release the handle. Safe to call twice and after any error; does not move."""
        self._join_line_thread()
        handle, self._handle = self._handle, 0
        if handle > 0:
            self._library.MCL_ReleaseHandle(handle)

    def _take_handle(self) -> int:
        lib = self._library
        if self._serial_wanted is None:
            handle = lib.MCL_InitHandle()
            if handle <= 0:
                raise DeviceNotFoundError(
                    "Nano-Drive: MCL_InitHandle found no free controller (none attached, "
                    "or another program holds it: close it and retry)"
                )
            return handle
        # micro-manager's way to pick one of several: take all, keep ours, release the rest
        taken = self._check(lib.MCL_GrabAllHandles(), "MCL_GrabAllHandles")
        handles = (ctypes.c_int * max(taken, 1))()
        count = lib.MCL_GetAllHandles(handles, len(handles)) if taken > 0 else 0
        chosen = lib.MCL_GetHandleBySerial(self._serial_wanted) if count > 0 else 0
        for handle in handles[: max(count, 0)]:
            if handle != chosen:
                lib.MCL_ReleaseHandle(handle)
        self._check(count, "MCL_GetAllHandles")
        if chosen <= 0:
            raise DeviceNotFoundError(
                f"Nano-Drive: no free controller with serial {self._serial_wanted} "
                f"({count} free controller(s) found)"
            )
        return chosen

    def _read_identity(self) -> None:
        lib, h = self._library, self._handle
        info = ProductInformation()
        self._check(lib.MCL_GetProductInfo(ctypes.pointer(info), h), "MCL_GetProductInfo")
        serial = self._check(lib.MCL_GetSerialNumber(h), "MCL_GetSerialNumber")
        self._info = {
            "product": "Mad City Labs Nano-Drive",
            "product_id": f"0x{info.Product_id & 0xFFFF:04X}",
            "serial": serial,
            "firmware": f"{info.FirmwareVersion}.{info.FirmwareProfile}",
            "adc_bits": info.ADC_resolution,
            "dac_bits": info.DAC_resolution,
        }
        for name, number in self._axes.items():
            if not info.axis_bitmap & (1 << (number - 1)):
                raise DeviceError(
                    f"{self._name}: axis {name} (Madlib axis {number}) is not fitted "
                    f"(axis bitmap 0b{info.axis_bitmap:04b})"
                )
        self._ranges = {
            name: self._check_double(
                lib.MCL_GetCalibration(number, h), f"MCL_GetCalibration({name})"
            )
            for name, number in self._axes.items()
        }

    # -- return-code checking ------------------------------------------------------------

    @property
    def _name(self) -> str:
        serial = self._info.get("serial")
        return f"Nano-Drive serial {serial}" if serial is not None else "Nano-Drive"

    def _check(self, code: int, call: str) -> int:
        if code < 0:
            raise error_for_code(code, f"{self._name}: {call}")
        return code

    def _check_double(self, value: float, call: str) -> float:
        # As micro-manager does: error codes come back as negative doubles, but a 20-bit
        # sensor can also read a hair below zero, so only values <= -1 are errors.
        if int(value) < 0:
            raise error_for_code(int(value), f"{self._name}: {call}")
        return float(value)

    def _require_open(self) -> None:
        if not self.is_open:
            raise DeviceError("Nano-Drive: the stage is not open")

    def _axis_number(self, axis: str) -> int:
        try:
            return self._axes[axis]
        except KeyError:
            raise LimitError(
                f"{self._name}: no axis {axis!r}; axes are {', '.join(self._axes)}"
            ) from None

    # -- Stage interface -----------------------------------------------------------------

    @property
    def axis_ranges_um(self) -> dict[str, float]:
        self._require_open()
        return dict(self._ranges)

    def describe(self) -> dict[str, object]:
        self._require_open()
        return {
            **self._info,
            "axis_ranges_um": dict(self._ranges),
            "library": str(getattr(self._library, "_name", type(self._library).__name__)),
        }

    def position_um(self) -> dict[str, float]:
        self._require_open()
        return {axis: self._read(axis) for axis in self._axes}

    def _read(self, axis: str) -> float:
        value = self._library.MCL_SingleReadN(self._axes[axis], self._handle)
        return self._check_double(value, f"MCL_SingleReadN({axis})")

    def _check_target(self, axis: str, target_um: float) -> None:
        self._axis_number(axis)
        limit = self._ranges[axis]
        if not (math.isfinite(target_um) and 0.0 <= target_um <= limit):
            raise LimitError(
                f"{self._name}: {axis} target {target_um:g} µm is outside the range "
                f"0..{limit:g} µm; nothing was moved"
            )

    def move_to(self, *, wait: bool = True, **position_um: float) -> None:
        self._require_open()
        for axis, target in position_um.items():  # all checked before anything moves
            self._check_target(axis, target)
        for axis, target in position_um.items():
            code = self._library.MCL_SingleWriteN(float(target), self._axes[axis], self._handle)
            self._check(code, f"MCL_SingleWriteN({axis}={target:g})")
        if wait and position_um:
            self._wait_settled({a: float(t) for a, t in position_um.items()})

    def _pause(self, milliseconds: int) -> None:
        """Wait on the controller's side; also a liveness check."""
        if not self._library.MCL_DeviceAttached(milliseconds, self._handle):
            raise error_for_code(-3, f"{self._name}: MCL_DeviceAttached")

    def _wait_settled(self, targets_um: dict[str, float]) -> None:
        # Time is counted in pauses, not read from a host clock: on hardware each pause is
        # the controller's own wait, in simulation it is simulated time (reads add to it).
        budget_ms = self.settle_timeout_s * 1e3
        waited_ms = 0
        in_tolerance = 0
        while True:
            errors = {a: self._read(a) - t for a, t in targets_um.items()}
            worst = max(errors, key=lambda a: abs(errors[a]))
            if abs(errors[worst]) <= self.settle_tolerance_um:
                in_tolerance += 1
                if in_tolerance >= 2:  # two in a row: not a reading caught mid-overshoot
                    return
            else:
                in_tolerance = 0
            if waited_ms >= budget_ms:
                raise DeviceTimeoutError(
                    f"{self._name}: {worst} did not settle at {targets_um[worst]:g} µm within "
                    f"{budget_ms:g} ms (reads {targets_um[worst] + errors[worst]:.4f} µm, "
                    f"tolerance {self.settle_tolerance_um:g} µm)"
                )
            self._pause(self.poll_interval_ms)
            waited_ms += self.poll_interval_ms

    def park(self) -> None:
        """Retract Z first and wait, then centre X and Y: an engaged tip is never dragged."""
        self._require_open()
        self._join_line_thread()
        if "z" in self._axes:
            self.move_to(wait=True, z=self.park_z_um)
        self.move_to(wait=True, **{a: self._ranges[a] / 2.0 for a in self._axes if a != "z"})

    def _join_line_thread(self) -> None:
        """A line still running owns the handle: let it finish before anything else."""
        thread = self._line_thread
        if thread is not None:
            thread.join()
            self._line_thread = None

    # -- line scans ----------------------------------------------------------------------

    def plan_line_scan(
        self, axis: str, start_um: float, stop_um: float, speed_um_s: float
    ) -> LineScanPlan:
        self._require_open()
        self._axis_number(axis)
        return plan_line_scan(axis, start_um, stop_um, speed_um_s, self._ranges[axis])

    def start_line_scan(
        self, axis: str, start_um: float, stop_um: float, speed_um_s: float
    ) -> LineScanPlan:
        """The waveform call blocks until the line is done, so it runs on a worker thread
        (ctypes releases the GIL) while the caller keeps acquiring on the DAQ clock. The
        waveforms are loaded here, in the caller's thread, so the line is set up at a known
        point of the caller's acquisition; only the trigger waits on the worker."""
        plan = self.plan_line_scan(axis, start_um, stop_um, speed_um_s)
        if self._line_thread is not None:
            raise DeviceError(f"{self._name}: a line scan is already running")
        loaded = self._load_waveform(plan)
        outcome: dict[str, object] = {}

        def run() -> None:
            try:
                outcome["result"] = self._trigger_waveform(loaded)
            except BaseException as exc:  # handed to wait_line_scan, raised there
                outcome["error"] = exc

        self._line_outcome = outcome
        self._line_thread = threading.Thread(target=run, name="Madlib line scan", daemon=True)
        self._line_thread.start()
        return plan

    def wait_line_scan(self) -> LineScanResult:
        if self._line_thread is None:
            raise DeviceError(f"{self._name}: no line scan was started")
        thread, self._line_thread = self._line_thread, None
        thread.join()
        if "error" in self._line_outcome:
            raise self._line_outcome["error"]  # type: ignore[misc]
        return self._line_outcome["result"]  # type: ignore[return-value]

    def line_scan(
        self, axis: str, start_um: float, stop_um: float, speed_um_s: float
    ) -> LineScanResult:
        plan = self.plan_line_scan(axis, start_um, stop_um, speed_um_s)
        self.move_to(wait=True, **{axis: plan.start_um})
        return self._run_waveform(plan)

    def _run_waveform(self, plan: LineScanPlan) -> LineScanResult:
        return self._trigger_waveform(self._load_waveform(plan))

    def _load_waveform(self, plan: LineScanPlan):
        axis = plan.axis
        lib, h, number = self._library, self._handle, self._axes[axis]
        commanded = np.ascontiguousarray(waveform_um(plan))
        read_points, read_period_ms = read_timing(plan.duration_s)
        double_p = ctypes.POINTER(ctypes.c_double)
        period_ms = plan.point_period_s * 1e3
        code = lib.MCL_Setup_LoadWaveFormN(
            number, plan.points, period_ms, commanded.ctypes.data_as(double_p), h
        )
        self._check(code, f"MCL_Setup_LoadWaveFormN({axis}, {plan.points} points)")
        code = lib.MCL_Setup_ReadWaveFormN(number, read_points, read_period_ms, h)
        self._check(code, f"MCL_Setup_ReadWaveFormN({axis}, {read_points} points)")
        return plan, commanded, read_points, read_period_ms

    def _trigger_waveform(self, loaded) -> LineScanResult:
        plan, commanded, read_points, read_period_ms = loaded
        axis = plan.axis
        lib, h, number = self._library, self._handle, self._axes[axis]
        measured = np.zeros(read_points)
        double_p = ctypes.POINTER(ctypes.c_double)
        # Starts the load and read waveforms together and returns when the read is done.
        code = lib.MCL_TriggerWaveformAcquisition(
            number, read_points, measured.ctypes.data_as(double_p), h
        )
        self._check(code, f"MCL_TriggerWaveformAcquisition({axis})")
        if measured.size and int(measured.min()) < 0:
            raise error_for_code(int(measured.min()), f"{self._name}: waveform read of {axis}")
        return LineScanResult(
            plan=plan,
            commanded_um=commanded,
            measured_um=measured,
            measured_period_s=read_period_ms * 1e-3,
        )
