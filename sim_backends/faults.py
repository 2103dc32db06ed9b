"""Faults that can be scripted into the simulated world, each at a simulated time.

A fault script makes the failure paths testable and repeatable: the same script and seed
give the same failure at the same sample. Times are seconds of the DAQ sample clock;
None means the fault never happens.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields


@dataclass(frozen=True)
class FaultScript:
    sensor_wire_open_at_s: float | None = None
    """The sensor output wire comes off: the input reads ~0 V."""
    sensor_output_shorted_at_s: float | None = None
    """The sensor output shorts to its supply: the input reads Vs."""
    pump_stuck_on_at_s: float | None = None
    """The pump runs at full duty whatever it is told (a failed driver transistor)."""
    daq_overflow_at_s: float | None = None
    """The DAQ's buffer overflows (the host fell behind): the next read fails."""
    wiring: tuple[str, ...] = field(default=())
    """Wiring and plumbing faults present from the start (sim_backends/wiring_faults.py)."""

    @classmethod
    def from_mapping(cls, values: dict[str, float]) -> FaultScript:
        known = {f.name for f in fields(cls)}
        unknown = set(values) - known
        if unknown:
            raise KeyError(", ".join(sorted(unknown)))
        return cls(**{k: float(v) for k, v in values.items()})
