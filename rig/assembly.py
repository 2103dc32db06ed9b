"""Assembling a rig from its config: which backend serves each device.

This is the only place in rig/ that knows about sim_backends: the rest of the rig sees
the device interfaces only. Backends:

* "sim": the fast in-process simulated DAQ and PWM on one simulated world (default);
* "nidaqmx": the real NI-DAQmx driver (local, or remote via [daq] grpc_address);
* "nidaqmx-sim": the real nidaqmx driver against the simulated USB-6361 gRPC server;
* "pwm-board-sim": the simulated DAQ with the compressor on the serial PWM board
  driver, talking to a simulated board on a pseudo-terminal.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass, field

from drivers.compressor import Compressor
from drivers.interfaces import AnalogInputStream, PwmOutput
from rig.config import RigConfig
from rig.errors import UsageError


@dataclass
class AssembledRig:
    backend: str
    daq: AnalogInputStream
    compressor: Compressor
    world: object | None = None
    """The simulated world, when there is one (for tests and provenance)."""
    description: dict = field(default_factory=dict)


def world_parameters(config: RigConfig):
    from sim_backends.faults import FaultScript
    from sim_backends.world import WorldParameters

    faults = FaultScript(**{f"{k}_s": v for k, v in config.sim_faults_s.items()})
    return WorldParameters(sample_rate_hz=config["daq"]["sample_rate"], faults=faults)


def _compressor(config: RigConfig, pwm: PwmOutput) -> Compressor:
    c = config["compressor"]
    return Compressor(pwm, stall_duty_fraction=c["stall_duty"], max_duty_fraction=c["max_duty"])


@contextlib.contextmanager
def assemble(config: RigConfig, backend: str, seed: int) -> Iterator[AssembledRig]:
    """Open every device of the rig; on leaving, every device is closed (pump off first)."""
    with contextlib.ExitStack() as stack:
        if backend == "sim":
            rig = _assemble_sim(config, seed)
        else:
            raise UsageError(
                f"backend {backend!r} is not available in this build; use --backend sim"
            )
        stack.callback(rig.daq.close)
        stack.callback(rig.compressor.close)  # runs first: LIFO
        yield rig


def _assemble_sim(config: RigConfig, seed: int) -> AssembledRig:
    from sim_backends.sim_daq import SimulatedAnalogInput, SimulatedPwm
    from sim_backends.world import SimWorld

    world = SimWorld(world_parameters(config), seed=seed)
    daq = SimulatedAnalogInput(world, config.channels, pace=config.sim_pace)
    pwm = SimulatedPwm(world, frequency_hz=config["compressor"]["pwm_frequency"])
    return AssembledRig(
        backend="sim",
        daq=daq,
        compressor=_compressor(config, pwm),
        world=world,
        description={"daq": "in-process simulated USB-6361", "pwm": "simulated counter PWM"},
    )
