"""The typed interfaces the rig programs against, one per kind of device.

Every backend of a device (real hardware through its vendor library, the simulated device
served over the vendor's protocol, the fast in-process simulation) implements the same
interface and passes the same contract tests (tests/contract/). Values cross these
interfaces in physical units named in the argument: volts, duty fraction 0..1, µm.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class AnalogChannel:
    """One analog input as wired: a rig-level name, the physical terminal and its range."""

    name: str  # what the signal is, e.g. "pressure_sensor_output"
    physical_channel: str  # e.g. "Dev1/ai0"
    min_v: float
    max_v: float
    terminal: str = "RSE"  # RSE, NRSE or DIFF


@runtime_checkable
class AnalogInputStream(Protocol):
    """Continuous, hardware-timed acquisition of several channels on one sample clock.

    The sample clock is the rig's clock: `read_into` blocks until the next block of samples
    exists (on hardware it waits for the hardware; in simulation it advances the simulated
    world by exactly that many samples). Samples are never skipped: a caller that falls
    behind gets `DaqOverflowError`, not a gap.
    """

    @property
    def channels(self) -> tuple[AnalogChannel, ...]: ...

    @property
    def sample_rate_hz(self) -> float: ...

    @property
    def samples_acquired(self) -> int:
        """Samples per channel handed out since start: the sample clock's time is this / rate."""
        ...

    def start(self) -> None: ...

    def read_into(self, out_v: np.ndarray) -> int:
        """Fill `out_v` (C-contiguous float64, shape (n_channels, n)) with the next n samples
        of every channel, in volts; return n. Allocates nothing."""
        ...

    def stop(self) -> None: ...

    def close(self) -> None: ...


@runtime_checkable
class PwmOutput(Protocol):
    """A pulse-width-modulated output driving a load (here the micro-compressor).

    Duty is a fraction 0..1 of the period at a fixed carrier frequency. Duty 0 means the
    line is held at its idle (off) level, which is the safe state. `safe_off` must work
    from any state, including after an error, and must not raise for a device already off.
    """

    @property
    def frequency_hz(self) -> float: ...

    @property
    def duty_fraction(self) -> float:
        """The duty last commanded (0 when off)."""
        ...

    def start(self) -> None:
        """Begin generating, at duty 0 (off)."""
        ...

    def set_duty(self, duty_fraction: float) -> None:
        """Change the duty while running, without stopping the output. Outside 0..1 raises
        `LimitError`; nothing is clipped silently."""
        ...

    def safe_off(self) -> None: ...

    def close(self) -> None:
        """`safe_off`, then release the device."""
        ...


@dataclass(frozen=True)
class LineScanPlan:
    """How a constant-speed line scan will be produced, worked out before anything moves.

    The stage plays `points` set-points, one every `point_period_s`, ramping from `start_um`
    to `stop_um`; the controller's clock times them, so the speed does not depend on the host.
    """

    axis: str
    start_um: float
    stop_um: float
    speed_um_s: float
    points: int
    point_period_s: float

    @property
    def duration_s(self) -> float:
        return self.points * self.point_period_s


@dataclass(frozen=True)
class LineScanResult:
    """One executed line: what was commanded and what the stage's own sensor measured."""

    plan: LineScanPlan
    commanded_um: np.ndarray  # plan.points set-points, one per plan.point_period_s
    measured_um: np.ndarray  # sensor readings, one per measured_period_s, from the trigger
    measured_period_s: float


@runtime_checkable
class Stage(Protocol):
    """A closed-loop XYZ positioning stage (the Nano-M350), positions in µm.

    Axis names are "x", "y", "z". Every target outside an axis's range is refused with
    `LimitError` (never clipped), and every method raises a `DeviceError` subclass naming
    the device when the controller reports an error.
    """

    @property
    def axis_ranges_um(self) -> dict[str, float]:
        """Travel per axis name ("x", "y", "z"), read from the device."""
        ...

    def position_um(self) -> dict[str, float]:
        """The stage's sensor reading of every axis now."""
        ...

    def move_to(self, *, wait: bool = True, **position_um: float) -> None:
        """Absolute move of the named axes; refuses targets outside the range with
        `LimitError` (and then moves nothing); with `wait`, returns once settled."""
        ...

    def plan_line_scan(
        self, axis: str, start_um: float, stop_um: float, speed_um_s: float
    ) -> LineScanPlan:
        """Check a line scan against the range and the controller's waveform limits without
        moving; `LimitError` (naming the limit) when it cannot be produced."""
        ...

    def line_scan(
        self, axis: str, start_um: float, stop_um: float, speed_um_s: float
    ) -> LineScanResult:
        """Move to `start_um`, settle, then scan to `stop_um` at constant speed, timed by the
        controller (not by a loop of small moves on the host). Blocks until the line is done."""
        ...

    def start_line_scan(
        self, axis: str, start_um: float, stop_um: float, speed_um_s: float
    ) -> LineScanPlan:
        """Begin a constant-speed line from `start_um` (where the stage must already be) and
        return at once: the line runs on the controller's clock while the caller acquires.
        `wait_line_scan` then returns its result."""
        ...

    def wait_line_scan(self) -> LineScanResult:
        """Block until the line begun by `start_line_scan` is done; its result."""
        ...

    def park(self) -> None:
        """Move to the safe parking position (the middle of X and Y, Z retracted)."""
        ...

    def describe(self) -> dict[str, object]:
        """What was found: product, serial number, firmware, axis ranges (for `rig devices`)."""
        ...

    def close(self) -> None:
        """Release the device (the handle), whatever state it is in. Does not move."""
        ...
