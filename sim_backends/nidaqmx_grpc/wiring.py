"""Which terminal of the simulated USB-6361 is wired to what in the simulated world.

The rig's wiring (docs/nidaqmx-sim.md), as rig/config/shipped/sim.toml names it: the MPXV5050GP
output on ai0, its supply on ai1, the optical pickup on ai2, the Nano-Drive's X, Y and Z
sensor monitor outputs on ai3, ai4 and ai5, and the pump driver's gate on ctr0's output,
which is also jumpered back to ctr1's inputs so a script can measure the PWM it sets; ao0
is wired back to ai7 so a script can check its own output. A terminal that nothing here
drives answers as NI's simulated devices do (simulated_signals.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from sim_backends.world import SIGNALS


def _default_inputs() -> dict[str, str]:
    return {
        "Dev1/ai0": "pressure_sensor_output",
        "Dev1/ai1": "sensor_supply",
        "Dev1/ai2": "deflection_signal",
        "Dev1/ai3": "stage_x_signal",
        "Dev1/ai4": "stage_y_signal",
        "Dev1/ai5": "stage_z_signal",
    }


def _default_jumpers() -> dict[str, str]:
    return {
        "/Dev1/PFI3": "/Dev1/PFI12",  # ctr1 SOURCE <- ctr0 out (the pump PWM), edge counting
        "/Dev1/PFI4": "/Dev1/PFI12",  # ctr1 GATE <- ctr0 out, frequency and pulse width
        "/Dev1/PFI0": "/Dev1/port0/line0",  # a trigger line a script can drive
    }


@dataclass(frozen=True)
class Wiring:
    analog_inputs: dict[str, str] = field(default_factory=_default_inputs)
    """Physical AI channel -> world signal (names from sim_backends.world.SIGNALS)."""
    compressor_counter: str = "Dev1/ctr0"
    """The counter whose output drives the pump (world.set_compressor_duty)."""
    ao_loopbacks: dict[str, str] = field(default_factory=lambda: {"Dev1/ai7": "Dev1/ao0"})
    """AI channel -> the AO channel wired to it (a script can check its own waveform)."""
    jumpers: dict[str, str] = field(default_factory=_default_jumpers)
    """Wires between terminals: input terminal -> the terminal that drives it."""

    def __post_init__(self) -> None:
        for channel, signal in self.analog_inputs.items():
            if signal not in SIGNALS:
                raise ValueError(f"wiring: {channel} -> {signal!r}, the world has {SIGNALS}")

    def describe(self) -> str:
        inputs = ", ".join(f"{ch} = {sig}" for ch, sig in self.analog_inputs.items())
        loops = [f"{a} <- {b}" for a, b in self.ao_loopbacks.items()]
        jumpers = ", ".join(loops + [f"{a} <- {b}" for a, b in self.jumpers.items()])
        return f"{inputs}; {self.compressor_counter} = compressor PWM; jumpers {jumpers}"


DEFAULT_WIRING = Wiring()
