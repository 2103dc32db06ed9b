"""The simulated world of the rig, stepped only by the DAQ sample clock.

One object holds every piece of physics the rig's sensors see: the compressor and line,
the MPXV5050GP and its supply, the lever under the air stream, and the optical pickup.
Nothing here knows about wall time: `advance` moves the world on by exactly the number of
samples asked for, and the same seed gives the same samples bit for bit.

Backends (the in-process simulated DAQ, the simulated gRPC DAQ device, the simulated PWM
board) plug into this one world: they call `set_compressor_duty` and `advance`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from sim_backends.faults import FaultScript
from sim_backends.lever_quasistatic import QuasiStaticLever, QuasiStaticLeverParameters
from sim_backends.optical_pickup import OpticalPickup, OpticalPickupParameters
from sim_backends.pneumatics import PneumaticLine, PneumaticParameters
from sim_backends.pressure_sensor import PressureSensorParameters, SimulatedPressureSensor

SIGNALS = ("pressure_sensor_output", "sensor_supply", "deflection_signal")
"""What the world can be asked to produce, in volts at the DAQ terminals."""


@dataclass(frozen=True)
class WorldParameters:
    sample_rate_hz: float = 200_000.0
    pneumatics: PneumaticParameters = field(default_factory=PneumaticParameters)
    pressure_sensor: PressureSensorParameters = field(default_factory=PressureSensorParameters)
    lever: QuasiStaticLeverParameters = field(default_factory=QuasiStaticLeverParameters)
    pickup: OpticalPickupParameters = field(default_factory=OpticalPickupParameters)
    faults: FaultScript = field(default_factory=FaultScript)


class SimWorld:
    def __init__(self, params: WorldParameters | None = None, seed: int = 0) -> None:
        self.params = params or WorldParameters()
        self.sample_rate_hz = self.params.sample_rate_hz
        self.rng = np.random.default_rng(seed)
        self.line = PneumaticLine(self.params.pneumatics, self.sample_rate_hz)
        self.pressure_sensor = SimulatedPressureSensor(
            self.params.pressure_sensor, self.sample_rate_hz
        )
        self.lever = QuasiStaticLever(self.params.lever)
        self.pickup = OpticalPickup(self.params.pickup)
        self.faults = self.params.faults
        self.sample_index = 0
        self.commanded_duty_fraction = 0.0
        self._scratch: dict[int, np.ndarray] = {}

    @property
    def time_s(self) -> float:
        """The sample clock's time: samples advanced so far / sample rate."""
        return self.sample_index / self.sample_rate_hz

    @property
    def line_pressure_pa(self) -> float:
        """The true line pressure now (what a perfect sensor would read)."""
        return self.line.line_pressure_pa

    def set_compressor_duty(self, duty_fraction: float) -> None:
        """The PWM duty at the pump driver from now on (0 = off)."""
        self.commanded_duty_fraction = float(duty_fraction)
        self.line.command_duty(self._effective_duty(self.time_s))

    def _effective_duty(self, time_s: float) -> float:
        stuck = self.faults.pump_stuck_on_at_s
        if stuck is not None and time_s >= stuck:
            return 1.0
        return self.commanded_duty_fraction

    def _buffers(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        buffers = self._scratch.get(n)
        if buffers is None:
            if len(self._scratch) >= 8:  # callers use a few block sizes; never grow unbounded
                self._scratch.clear()
            buffers = (np.empty((4, n)), np.empty((3, n), dtype=np.float32))
            self._scratch[n] = buffers
        return buffers

    def overflow_due(self, n: int) -> bool:
        """Whether the scripted DAQ overflow falls inside the next n samples."""
        t = self.faults.daq_overflow_at_s
        return t is not None and self.time_s <= t < (self.sample_index + n) / self.sample_rate_hz

    def advance(self, out_v: np.ndarray, signals: Sequence[str]) -> None:
        """Move the world on by n = out_v.shape[1] samples and write the named signals.

        `out_v` has one row per entry of `signals` (names from SIGNALS), in volts.
        """
        n = out_v.shape[1]
        t0 = self.time_s
        stuck = self.faults.pump_stuck_on_at_s
        if stuck is not None and t0 <= stuck < t0 + n / self.sample_rate_hz:
            # the fault starts inside this block: resolved at block boundaries, i.e. within
            # one loop period, which is as fine as anything downstream can see it
            self.line.command_duty(1.0)
        physics, noise = self._buffers(n)
        line_pa, sensed_pa, displacement_m, pickup_v = physics
        # one draw per block (rows: sensor, supply, pickup); float32 is ample for noise
        self.rng.standard_normal(out=noise, dtype=np.float32)
        segments = self.line.advance(line_pa)
        self.pressure_sensor.sense(
            segments, self.line.decay_per_sample, self.line.powers, sensed_pa
        )
        supply_v = self.pressure_sensor.supply_v(t0)
        sensor_v = sensed_pa  # converted in place: pressure is not needed after this
        self.pressure_sensor.output_v(sensed_pa, supply_v, noise[0], sensor_v)
        self._apply_sensor_faults(sensor_v, supply_v, t0, n)
        self.lever.downward_displacement_m(line_pa, displacement_m)
        self.pickup.output_v(displacement_m, noise[2], pickup_v)
        for row, name in enumerate(signals):
            if name == "pressure_sensor_output":
                out_v[row] = sensor_v
            elif name == "deflection_signal":
                out_v[row] = pickup_v
            elif name == "sensor_supply":
                supply_row = out_v[row]
                np.multiply(
                    noise[1], self.params.pressure_sensor.supply_noise_v_rms, out=supply_row
                )
                supply_row += supply_v
            else:
                raise KeyError(f"the simulated world has no signal {name!r}; it has {SIGNALS}")
        self.sample_index += n

    def _apply_sensor_faults(self, sensor_v: np.ndarray, supply_v: float, t0: float, n: int):
        for fault_time, level in (
            (self.faults.sensor_wire_open_at_s, 0.0),
            (self.faults.sensor_output_shorted_at_s, supply_v),
        ):
            if fault_time is None:
                continue
            first = int(np.ceil((fault_time - t0) * self.sample_rate_hz))
            if first < n:
                sensor_v[max(first, 0) :] = (
                    level + self.rng.standard_normal(n - max(first, 0)) * 1e-3
                )
