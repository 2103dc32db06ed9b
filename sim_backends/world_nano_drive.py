"""The world's Nano-M350 behind the fake Madlib: the real Madlib driver drives the stage
that the simulated tip and sample see, on the DAQ's sample clock.

`SimulatedNanoDrive` (fake_madlib.py) drives any object with SimStage's face; this one is
the world's stage. Time is the DAQ's: while the acquisition runs, every command is applied
at the start of the world's next block (in the thread that advances the world), a waiting
call waits for the world to get there, and a line starts exactly at the sample at which
its waveform was loaded: the world holds its next block until the driver's worker thread
has triggered it, so a scan is the same sample for sample whatever the threads do. With no
acquisition running (before a run, or parking in its shutdown) nothing advances the
clock, so the stage settles at once on what it is told.

The real controller's waveform limits hold here too (the driver enforces them: about
6 mm/s for a 20 µm line); the faster cases of the paper run on the in-process stage
device (world_stage_device.py), which has none.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import numpy as np

from drivers.errors import DeviceError, DeviceTimeoutError
from sim_backends.world import SimWorld

TRIGGER_WAIT_S = 5.0


class _Resolution:
    """What the controller reports of its converters (SimStage's parameters: the same)."""

    adc_bits = 20
    dac_bits = 20


"""How long the world waits for a loaded waveform's trigger before calling it a fault."""


class WorldClockedNanoStage:
    def __init__(
        self,
        world: SimWorld,
        clock_running: Callable[[], bool],
        *,
        wait_timeout_s: float = 30.0,
    ) -> None:
        self.world = world
        self.clock_running = clock_running
        self.wait_timeout_s = wait_timeout_s
        self.params = _Resolution()
        self._changed = threading.Condition()
        self._pending: list[Callable[[float], None]] = []
        self._armed: dict[str, float] = {}
        """Axis -> the world time its waveform was loaded at, until it is triggered."""
        self._recording: dict[str, list[tuple[float, np.ndarray]]] = {}
        world.stage_clients.append(self)

    # -- SimStage's face -------------------------------------------------------------
    @property
    def time_s(self) -> float:
        return self.world.time_s

    @property
    def axes(self) -> tuple[str, ...]:
        return tuple(self.world.params.stage.ranges_um)

    def range_um(self, axis: str) -> float:
        return float(self.world.params.stage.ranges_um[axis])

    def command_um(self, axis: str, target_um: float) -> None:
        if not 0.0 <= target_um <= self.range_um(axis):
            raise ValueError(
                f"stage: {axis} target {target_um} µm outside 0..{self.range_um(axis)}"
            )
        if not self.clock_running():
            stage_axis = self.world.stage.axes[axis]
            stage_axis.hold(target_um, self.world.time_s)
            stage_axis.position_um = target_um  # nobody acquires: it has settled
            return
        with self._changed:
            self._pending.append(lambda t0: self.world.stage.hold(axis, target_um, t0))

    def sensor_um(self, axis: str, times_s: np.ndarray | None = None):
        if times_s is None:
            return float(self.world.stage.axes[axis].position_um)
        with self._changed:
            blocks = self._recording.pop(axis, [])
        if not blocks:
            raise DeviceError(f"simulated Nano-Drive: no record of the {axis} line to read")
        dt = 1.0 / self.world.sample_rate_hz
        t = np.concatenate([t0 + dt * np.arange(1, len(p) + 1) for t0, p in blocks])
        positions = np.concatenate([p for _, p in blocks])
        return np.interp(np.asarray(times_s), t, positions)

    def arm_waveform(self, axis: str) -> None:
        """The waveform was loaded now: its line starts at this sample (see the module)."""
        if self.clock_running():
            with self._changed:
                self._armed[axis] = self.world.time_s

    def play_waveform(self, axis: str, setpoints_um: np.ndarray, period_s: float) -> float:
        values = np.asarray(setpoints_um, dtype=np.float64)
        if values.size < 2:
            raise ValueError("stage: a line waveform needs two points or more")
        # point i, played at i x period, is where the line is one period later
        # (drivers/madlib/waveform.py): the line runs from one step before the first point
        # to the last, over n periods
        step_um = (float(values[-1]) - float(values[0])) / (values.size - 1)
        start_um, stop_um = float(values[0]) - step_um, float(values[-1])
        duration_s = period_s * values.size
        line = start_um + step_um * np.arange(1, values.size + 1)
        if not np.allclose(values, line, atol=1e-6):
            raise DeviceError("simulated Nano-Drive: the world's stage plays straight lines only")
        speed_um_s = abs(stop_um - start_um) / duration_s
        with self._changed:
            t0 = self._armed.pop(axis, None)
            if t0 is None:
                raise DeviceError(
                    "simulated Nano-Drive: a line needs the DAQ acquiring (the stage runs on "
                    "its clock); start the acquisition, then the line"
                )
            self._recording[axis] = []
            self._pending.append(
                lambda _: self.world.stage.ramp(axis, start_um, stop_um, speed_um_s, t0)
            )
            self._changed.notify_all()
        self.advance_to(t0 + duration_s)
        return t0 + duration_s - period_s  # when the last point was played

    def advance_to(self, time_s: float) -> None:
        """Wait (in wall time) for the acquisition to bring the world to `time_s`."""
        if not self.clock_running():
            return
        deadline = time.monotonic() + self.wait_timeout_s
        with self._changed:
            while self.world.time_s < time_s - 1e-12:
                left = deadline - time.monotonic()
                if left <= 0 or not self.clock_running():
                    raise DeviceTimeoutError(
                        f"simulated Nano-Drive: the sample clock did not reach {time_s:.4f} s "
                        f"(at {self.world.time_s:.4f} s): is the DAQ still acquiring?"
                    )
                self._changed.wait(min(left, 0.05))

    def advance(self, dt_s: float) -> None:
        self.advance_to(self.world.time_s + dt_s)

    def jam(self, axis: str, jammed: bool = True) -> None:
        raise DeviceError("simulated Nano-Drive: the world's stage has no jam fault")

    # -- the world's hooks (the thread that advances the world) ----------------------
    def before_block(self, t0: float) -> None:
        with self._changed:
            deadline = time.monotonic() + TRIGGER_WAIT_S
            while self._armed and any(t <= t0 for t in self._armed.values()):
                left = deadline - time.monotonic()
                if left <= 0:
                    self._armed.clear()
                    raise DeviceError(
                        "simulated Nano-Drive: a waveform was loaded but never triggered"
                    )
                self._changed.wait(left)
            for apply in self._pending:
                apply(t0)
            self._pending.clear()

    def after_block(self, t0: float, stage_um: np.ndarray) -> None:
        with self._changed:
            for axis, blocks in self._recording.items():
                blocks.append((t0, stage_um["xyz".index(axis)].copy()))
            self._changed.notify_all()
