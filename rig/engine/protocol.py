"""What a protocol module declares, and what the engine asks of it.

A protocol is one module under rig/protocols/ with a module-level `PROTOCOL`. It
declares its parameters (units, bounds, defaults, help), and `prepare`, which checks a
whole set of values against the config and returns the run's layout (`RunSpec`) and its
body; the engine does the rest (records, devices, file, events, control, shutdown).
`summary` turns the body's result into text for people.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rig.parameters import Parameter

if TYPE_CHECKING:
    from rig.config import RigConfig
    from rig.run_session import RunContext, RunSpec


@dataclass(frozen=True)
class RunOptions:
    """What every run takes besides its protocol's parameters."""

    out: str | Path = "runs"
    backend: str | None = None
    seed: int | None = None
    calibration_dir: Path | None = None
    accept_calibration: bool = False
    pace: str | None = None
    """On a simulated rig: "realtime" paces the world to the wall clock, "fast" runs it
    as fast as it goes; None keeps the config's choice."""
    sample_name: str = ""
    operator: str = ""
    note: str = ""


@dataclass
class Prepared:
    spec: RunSpec | None
    body: Callable[[RunContext], Any] | None
    plan: dict[str, Any] = field(default_factory=dict)
    """Planned figures for progress: step_count, planned_duration_s (sample clock)."""
    run: Callable[[], Any] | None = None
    """For a procedure that is more than one run body (a calibration: a run, then the
    record it leaves): called instead of the engine's single run; the runs it makes
    take the engine's control and events (runner.py)."""


@dataclass(frozen=True)
class Protocol:
    name: str
    title: str
    """One line for menus and --help."""
    parameters: Sequence[Parameter]
    prepare: Callable[[RigConfig, dict[str, Any], RunOptions], Prepared]
    summary: Callable[[Any], str] = lambda result: ""
    description: str = ""

    def parameter(self, name: str) -> Parameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(name)

    def describe(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "title": self.title,
            "parameters": [p.describe() for p in self.parameters],
        }


def parameters_record(parameters: Sequence[Parameter], values: dict[str, Any]) -> dict:
    """Resolved values keyed name_unit (unit-less kinds by name), for files and events."""
    out = {}
    for p in parameters:
        unit = getattr(p, "unit", "")
        value = values[p.name]
        out[f"{p.name}_{unit}" if unit else p.name] = (
            list(value) if isinstance(value, tuple) else value
        )
    return out
