"""The simulated Nano-M350: three closed-loop piezo axes, in simulated time.

Physics only; the Madlib function layer is sim_backends/fake_madlib.py. Each axis follows
its DAC set-point with a first-order closed-loop response (time constant `time_constant_s`,
so a full-range step settles to 1 nm in about 11 time constants, a few ms), reads back
through a noisy, quantised position sensor, and can play a waveform of set-points on the
controller's clock. Time is this object's own: it moves only when told (`advance_to`), so
the fake library, and later the world's DAQ clock, decide how fast it runs.

Numbers are from the paper (ranges), micro-manager (20-bit DAC) and guesses marked as such
(time constant, sensor noise); see docs/madlib-stage.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np


def _default_ranges() -> dict[str, float]:
    return {"x": 50.0, "y": 50.0, "z": 20.0}  # µm, the paper's Nano-M350


@dataclass(frozen=True)
class SimStageParameters:
    ranges_um: Mapping[str, float] = field(default_factory=_default_ranges)
    dac_bits: int = 20
    adc_bits: int = 20
    time_constant_s: float = 0.5e-3  # [unconfirmed] no vendor bandwidth figure was found
    sensor_noise_um_rms: float = 1e-4  # 0.1 nm, the paper's XY resolution


class _Axis:
    """One axis: where it is, what it is told, and the set-points still to come."""

    def __init__(self, range_um: float, dac_bits: int, adc_bits: int) -> None:
        self.range_um = range_um
        self.dac_step_um = range_um / (2**dac_bits - 1)
        self.adc_step_um = range_um / (2**adc_bits - 1)
        self.position_um = 0.0
        self.setpoint_um = 0.0
        self.jammed = False
        self.event_times_s = np.empty(0)  # future set-point changes, increasing
        self.event_setpoints_um = np.empty(0)

    def quantise(self, target_um: float) -> float:
        return round(target_um / self.dac_step_um) * self.dac_step_um


class SimStage:
    def __init__(self, params: SimStageParameters | None = None, seed: int = 0) -> None:
        self.params = params or SimStageParameters()
        self.rng = np.random.default_rng(seed)
        self._time_s = 0.0
        self._axes = {
            name: _Axis(float(r), self.params.dac_bits, self.params.adc_bits)
            for name, r in self.params.ranges_um.items()
        }

    @property
    def time_s(self) -> float:
        return self._time_s

    @property
    def axes(self) -> tuple[str, ...]:
        return tuple(self._axes)

    def range_um(self, axis: str) -> float:
        return self._axes[axis].range_um

    # -- commands ------------------------------------------------------------------------

    def command_um(self, axis: str, target_um: float) -> None:
        """A new set-point from now on (quantised to the DAC); cancels a running waveform."""
        a = self._axes[axis]
        if not 0.0 <= target_um <= a.range_um:
            raise ValueError(f"sim stage: {axis} target {target_um} µm outside 0..{a.range_um}")
        a.event_times_s = np.empty(0)
        a.event_setpoints_um = np.empty(0)
        a.setpoint_um = a.quantise(target_um)

    def play_waveform(self, axis: str, setpoints_um: np.ndarray, period_s: float) -> float:
        """Set-point i takes effect at now + i x period; returns when the last one does."""
        a = self._axes[axis]
        values = np.asarray(setpoints_um, dtype=np.float64)
        if values.size == 0 or values.min() < 0.0 or values.max() > a.range_um:
            raise ValueError(f"sim stage: {axis} waveform empty or outside 0..{a.range_um}")
        a.event_times_s = self._time_s + period_s * np.arange(values.size)
        a.event_setpoints_um = np.round(values / a.dac_step_um) * a.dac_step_um
        last_s = float(a.event_times_s[-1])
        self._apply_due_events(a, self._time_s)
        return last_s

    def jam(self, axis: str, jammed: bool = True) -> None:
        """Fault: the axis stops following its set-point (a mechanical obstruction)."""
        self._axes[axis].jammed = jammed

    # -- time ----------------------------------------------------------------------------

    def advance_to(self, time_s: float) -> None:
        if time_s < self._time_s:
            raise ValueError(f"sim stage: time runs forward only ({time_s} < {self._time_s})")
        for a in self._axes.values():
            a.position_um = float(self._trajectory(a, np.array([time_s]))[0])
            self._apply_due_events(a, time_s)
        self._time_s = time_s

    def advance(self, dt_s: float) -> None:
        self.advance_to(self._time_s + dt_s)

    def _apply_due_events(self, a: _Axis, time_s: float) -> None:
        due = int(np.searchsorted(a.event_times_s, time_s, side="right"))
        if due:
            a.setpoint_um = float(a.event_setpoints_um[due - 1])
            a.event_times_s = a.event_times_s[due:]
            a.event_setpoints_um = a.event_setpoints_um[due:]

    # -- what the stage is doing ---------------------------------------------------------

    def true_position_um(self, axis: str) -> float:
        return self._axes[axis].position_um

    def setpoint_um(self, axis: str) -> float:
        return self._axes[axis].setpoint_um

    def trajectory_um(self, axis: str, times_s: np.ndarray) -> np.ndarray:
        """True positions at increasing times >= now, given the commands known now.
        Does not move the clock: this is how the world can ask where the sample is."""
        times = np.asarray(times_s, dtype=np.float64)
        if times.size and times[0] < self._time_s:
            raise ValueError("sim stage: trajectory asked for a time in the past")
        return self._trajectory(self._axes[axis], times)

    def sensor_um(self, axis: str, times_s: np.ndarray | None = None) -> np.ndarray | float:
        """What the position sensor reads (noise, ADC steps) now, or at future `times_s`."""
        a = self._axes[axis]
        if times_s is None:
            true = np.array([a.position_um])
        else:
            true = self.trajectory_um(axis, times_s)
        noisy = true + self.rng.standard_normal(true.size) * self.params.sensor_noise_um_rms
        read = np.round(noisy / a.adc_step_um) * a.adc_step_um
        return float(read[0]) if times_s is None else read

    def _trajectory(self, a: _Axis, times: np.ndarray) -> np.ndarray:
        # First-order response, solved exactly between set-point changes:
        # x(t) = u + (x0 - u) exp(-(t - t0) / tau) while the set-point u is constant.
        out = np.empty(times.size)
        tau = self.params.time_constant_s
        x0, u, t0 = a.position_um, a.setpoint_um, self._time_s
        boundaries = np.searchsorted(times, a.event_times_s, side="left")
        start = 0
        for event_time, event_u, stop in zip(
            a.event_times_s, a.event_setpoints_um, boundaries, strict=True
        ):
            if start >= times.size:
                break
            out[start:stop] = self._relax(x0, u, times[start:stop] - t0, tau, a.jammed)
            x0 = float(self._relax(x0, u, np.array([event_time - t0]), tau, a.jammed)[0])
            u, t0, start = float(event_u), float(event_time), stop
        out[start:] = self._relax(x0, u, times[start:] - t0, tau, a.jammed)
        return out

    @staticmethod
    def _relax(x0: float, u: float, dt_s: np.ndarray, tau: float, jammed: bool) -> np.ndarray:
        if jammed:
            return np.full(dt_s.shape, x0)
        return u + (x0 - u) * np.exp(-dt_s / tau)


def settle_time_s(step_um: float, tolerance_um: float, time_constant_s: float) -> float:
    """How long a first-order axis takes to come within tolerance of a step (for tests)."""
    return time_constant_s * math.log(abs(step_um) / tolerance_um)
