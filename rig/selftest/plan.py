"""What a selftest runs (`--only` and what each check needs) and what it returns."""

from __future__ import annotations

from dataclasses import dataclass, field

from rig.errors import UsageError
from rig.selftest.verdict import Verdict, overall_status

CHECK_NAMES = (
    "sensor-wiring",
    "sensor-supply",
    "sensor-zero",
    "noise",
    "pickup-rest",
    "stage",
    "pump-rise",
    "line-decay",
    "overpressure-trip",
    "device-watchdog",
    "loop-watchdog",
)
"""What `--only` names. `noise` is one check per channel, `stage` one per axis."""
ALWAYS = ("sensor-wiring", "sensor-supply", "sensor-zero")
"""Every selection runs these: every other check reads pressure or relies on the loop's
interlocks, which need a working sensor."""
NEEDS_PUMP_RISE = ("line-decay", "overpressure-trip", "device-watchdog", "loop-watchdog")
"""These use the pulse of pump-rise (its plateau sets the lowered limit and the duties)."""


@dataclass
class SelftestReport:
    """What the command prints: the verdicts in order, and what did not run and why."""

    verdicts: list[Verdict] = field(default_factory=list)
    not_run: list[dict[str, str]] = field(default_factory=list)
    sample_rate_hz: float = 0.0
    stopped_after: str = ""

    @property
    def status(self) -> str:
        return overall_status(self.verdicts)

    def as_dict(self, duration_s: float) -> dict:
        return {
            "checks": [v.as_dict() for v in self.verdicts],
            "status": self.status,
            "not_run": self.not_run,
            "stopped_after": self.stopped_after,
            "duration_s": duration_s,
            "sample_rate_hz": self.sample_rate_hz,
        }


def selected_checks(only: list[str] | None) -> tuple[str, ...]:
    """The checks to run for `--only` (None: all), with what they depend on, in order."""
    if not only:
        return CHECK_NAMES
    unknown = [name for name in only if name not in CHECK_NAMES]
    if unknown:
        raise UsageError(f"--only {unknown[0]}: no such check; use {', '.join(CHECK_NAMES)}")
    wanted = set(only) | set(ALWAYS)
    if wanted & set(NEEDS_PUMP_RISE):
        wanted.add("pump-rise")
    return tuple(name for name in CHECK_NAMES if name in wanted)
