"""From the model runs of a study to its envelope: v_c(P), speed-up, best pressure, window.

speed-up(P) = v_c(P) / v_c(0). The window is the range of studied pressures, around the best
one, in which the speed-up exceeds `WINDOW_SPEEDUP` (1.5); its ends are resolved only to the
studied pressures. A critical speed at the top of the speed range ("at least") makes the
speed-ups it enters bounds, and is flagged so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rig.envelope.model_run import RunFigures
from rig.envelope.search import AT_LEAST, CriticalSpeed, CriticalSpeedSearch
from rig.envelope.spec import StudySpec

WINDOW_SPEEDUP = 1.5


@dataclass(frozen=True)
class LeverEnvelope:
    """The envelope of one lever under one preset (SI units; maps are pressure x speed)."""

    cantilever: str
    preset: str
    pressures_pa: np.ndarray
    critical: tuple[CriticalSpeed, ...]
    map_speeds_m_per_s: np.ndarray
    map_rms_height_error_m: np.ndarray
    map_bounce_m: np.ndarray
    map_out_of_contact_fraction: np.ndarray
    map_allowed: np.ndarray

    @property
    def lever(self) -> str:
        return f"{self.cantilever}_{self.preset}"

    @property
    def critical_speeds_m_per_s(self) -> np.ndarray:
        return np.array([c.speed_m_per_s for c in self.critical])

    @property
    def speedup(self) -> np.ndarray:
        v = self.critical_speeds_m_per_s
        v0 = v[int(np.argmin(np.abs(self.pressures_pa)))]
        return v / v0 if v0 > 0 else np.full(v.shape, np.nan)

    @property
    def bounded(self) -> bool:
        """True when a critical speed reached the top of the range (speed-ups are bounds)."""
        return any(c.status == AT_LEAST for c in self.critical)

    @property
    def best_pressure_pa(self) -> float:
        s = self.speedup
        if not np.any(np.isfinite(s)):
            return float("nan")
        return float(self.pressures_pa[int(np.nanargmax(s))])

    @property
    def max_speedup(self) -> float:
        s = self.speedup
        return float(np.nanmax(s)) if np.any(np.isfinite(s)) else float("nan")

    @property
    def window_pa(self) -> tuple[float, float] | None:
        """(lowest, highest) studied pressure of the run around the best with speed-up > 1.5."""
        s = self.speedup
        if not np.any(np.isfinite(s)) or not self.max_speedup > WINDOW_SPEEDUP:
            return None
        best = int(np.nanargmax(s))
        lo = hi = best
        while lo > 0 and s[lo - 1] > WINDOW_SPEEDUP:
            lo -= 1
        while hi < s.size - 1 and s[hi + 1] > WINDOW_SPEEDUP:
            hi += 1
        return float(self.pressures_pa[lo]), float(self.pressures_pa[hi])

    def as_cases(self) -> list[dict]:
        return [
            {
                "cantilever": self.cantilever,
                "preset": self.preset,
                "pressure_pa": float(p),
                "critical_speed_m_per_s": _finite(c.speed_m_per_s),
                "speedup": _finite(s),
                "status": c.status,
                "refused_speed_m_per_s": _finite(c.refused_m_per_s),
                "model_runs": c.model_runs,
            }
            for p, c, s in zip(self.pressures_pa, self.critical, self.speedup, strict=True)
        ]

    def summary(self) -> dict:
        return {
            "cantilever": self.cantilever,
            "preset": self.preset,
            "critical_speed_at_0_pa_m_per_s": _finite(
                self.critical_speeds_m_per_s[int(np.argmin(np.abs(self.pressures_pa)))]
            ),
            "best_pressure_pa": _finite(self.best_pressure_pa),
            "max_speedup": _finite(self.max_speedup),
            "window_speedup_above_1_5_pa": list(self.window_pa) if self.window_pa else None,
            "speedups_are_lower_bounds": self.bounded,
        }


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def search_for(spec: StudySpec) -> CriticalSpeedSearch:
    return CriticalSpeedSearch([float(v) for v in spec.ladder_m_per_s()], spec.relative_width)


def envelopes(spec: StudySpec, runs: dict[str, RunFigures]) -> list[LeverEnvelope]:
    """Every lever's envelope from the finished runs (keyed by task key)."""
    ladder = spec.ladder_m_per_s()
    out = []
    for cantilever, preset in spec.levers():
        cases = [c for c in spec.cases() if (c.cantilever, c.preset) == (cantilever, preset)]
        pressures = np.array([c.pressure_pa for c in cases])
        shape = (pressures.size, ladder.size)
        maps = {name: np.full(shape, np.nan) for name in ("rms", "bounce", "out", "ok")}
        critical = []
        for i, case in enumerate(cases):
            for j, v in enumerate(ladder):
                figures = runs[case.task(float(v), spec.settings).key]
                maps["rms"][i, j] = figures.rms_height_error_m
                maps["bounce"][i, j] = figures.bounce_m
                maps["out"][i, j] = figures.time_out_of_contact_fraction
                maps["ok"][i, j] = float(figures.allowed)
            search = search_for(spec)
            while (speed := search.next_speed()) is not None:
                search.record(speed, runs[case.task(speed, spec.settings).key].allowed)
            critical.append(search.result())
        out.append(
            LeverEnvelope(
                cantilever,
                preset,
                pressures,
                tuple(critical),
                ladder,
                maps["rms"],
                maps["bounce"],
                maps["out"],
                maps["ok"].astype(bool),
            )
        )
    return out
