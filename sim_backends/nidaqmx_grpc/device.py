"""What the simulated USB-6361 reports about itself, and how it resolves channel names.

The numbers come from drivers/usb6361_spec.py, so the driver, the in-process simulation and
this device agree on them. Channel strings are parsed the way DAQmx accepts them
("Dev1/ai0:2", "Dev1/ai0, Dev1/ai3", "/Dev1/ctr0") and checked against the device's lists:
a channel the device does not have is -200170, another device's name is -200220.
"""

from __future__ import annotations

from dataclasses import dataclass

from nidaqmx.constants import ProductCategory
from nidaqmx.error_codes import DAQmxErrors
from nidaqmx.utils import flatten_channel_string, unflatten_channel_string

from drivers import usb6361_spec as spec
from sim_backends.nidaqmx_grpc.errors import DaqmxStatus

# X Series default output terminals of the counters (X Series User Manual, PFI chapter):
# CTR n OUT is routed to PFI 12+n unless co_pulse_term says otherwise.
_COUNTER_DEFAULT_PFI = 12
AO_MAX_UPDATE_RATE_HZ = 2_857_142.86  # labscript capability file (docs/references.md §4)
DRIVER_VERSION = (25, 8, 0)
DIGITAL_PORT_LINES = (8, 8, 8)  # 24 DIO lines (docs/references.md §4); port1/port2 are PFI 0..15
PFI_COUNT = 16
INTERNAL_TERMINALS = (
    "ai/SampleClock",
    "ai/StartTrigger",
    "ai/ReferenceTrigger",
    "ao/SampleClock",
    "ao/StartTrigger",
    "100MHzTimebase",
    "20MHzTimebase",
    "100kHzTimebase",
)  # what the production machine runs; changes client code paths


@dataclass(frozen=True)
class SimulatedUsb6361:
    name: str = "Dev1"
    serial_number: int = 0x01F6E3A1  # made up; stable so tests can compare it
    product_type: str = "USB-6361"
    product_number: int = 0x77A5  # made up, not NI's catalog number
    product_category: ProductCategory = ProductCategory.X_SERIES_DAQ
    watchdog_supported: bool = True
    """False: refuse watchdog tasks (-200662), as a device without one would."""

    def _names(self, prefix: str, count: int) -> list[str]:
        return [f"{self.name}/{prefix}{i}" for i in range(count)]

    @property
    def ai_physical_channels(self) -> list[str]:
        return self._names("ai", spec.AI_PHYSICAL_CHANNELS)

    @property
    def ao_physical_channels(self) -> list[str]:
        return self._names("ao", spec.AO_PHYSICAL_CHANNELS)

    @property
    def co_physical_channels(self) -> list[str]:
        return self._names("ctr", spec.COUNTERS)

    @property
    def digital_lines(self) -> list[str]:
        """port0 has 8 lines (hardware-timed), port1 and port2 8 each (static: PFI 0..15)."""
        return [
            f"{self.name}/port{port}/line{line}"
            for port, count in enumerate(DIGITAL_PORT_LINES)
            for line in range(count)
        ]

    @property
    def digital_ports(self) -> list[str]:
        return [f"{self.name}/port{port}" for port in range(len(DIGITAL_PORT_LINES))]

    @property
    def terminals(self) -> list[str]:
        pfi = [f"/{self.name}/PFI{i}" for i in range(PFI_COUNT)]
        internal = [f"/{self.name}/{t}" for t in INTERNAL_TERMINALS]
        return pfi + internal

    @property
    def ai_voltage_ranges(self) -> list[float]:
        """DAQmx's flat [low, high, low, high, ...] list, smallest range first."""
        flat: list[float] = []
        for half in spec.AI_RANGES_V:
            flat += [-half, half]
        return flat

    @property
    def ao_voltage_ranges(self) -> list[float]:
        return [-spec.AO_RANGE_V, spec.AO_RANGE_V]

    def counter_output_terminal(self, counter: str) -> str:
        index = self.co_physical_channels.index(counter)
        return f"/{self.name}/PFI{_COUNTER_DEFAULT_PFI + index}"

    def resolve_terminal(self, terminal: str) -> str:
        """ "/Dev1/PFI3" style, checked against the device's terminals (-200170 if absent)."""
        name = "/" + terminal.strip().strip("/")
        counters = [f"/{self.name}/Ctr{i}InternalOutput" for i in range(spec.COUNTERS)]
        if name not in self.terminals and name not in counters:
            raise DaqmxStatus(
                DAQmxErrors.PHYSICAL_CHAN_DOES_NOT_EXIST,
                f"Terminal {terminal!r} does not exist on the {self.product_type}.",
            )
        return name

    def resolve(self, channel_string: str, kind: str) -> list[str]:
        """Physical channel names of one kind ("ai", "ao", "ctr"), each checked to exist."""
        known = {
            "ai": self.ai_physical_channels,
            "ao": self.ao_physical_channels,
            "ctr": self.co_physical_channels,
        }[kind]
        names = unflatten_channel_string(channel_string)
        if not names:
            raise DaqmxStatus(
                DAQmxErrors.PHYSICAL_CHAN_DOES_NOT_EXIST, "No physical channel was given."
            )
        resolved = []
        for raw in names:
            name = raw.lstrip("/")
            device, _, terminal = name.partition("/")
            if device != self.name:
                raise DaqmxStatus(
                    DAQmxErrors.INVALID_DEVICE_ID,
                    f"Device {device!r} is not present; the only device is {self.name!r}.",
                )
            if name not in known:
                raise DaqmxStatus(
                    DAQmxErrors.PHYSICAL_CHAN_DOES_NOT_EXIST,
                    f"Physical channel {name!r} does not exist on the {self.product_type}; "
                    f"valid {kind} channels are {flatten_channel_string(known)}.",
                )
            resolved.append(name)
        return resolved
