"""The parameters of an envelope study, as one value: what the file records and resumes."""

from __future__ import annotations

import itertools
import json
from dataclasses import asdict, dataclass

import numpy as np

from rig.envelope.model_run import ModelTask, RunSettings
from rig.envelope.search import DEFAULT_RELATIVE_WIDTH, bisection_steps


@dataclass(frozen=True)
class Case:
    """One critical speed to find: a lever, a preset and a pressure."""

    cantilever: str
    preset: str
    pressure_pa: float

    @property
    def lever(self) -> str:
        return f"{self.cantilever}_{self.preset}"

    def task(self, speed_m_per_s: float, settings: RunSettings) -> ModelTask:
        return ModelTask(self.cantilever, self.preset, self.pressure_pa, speed_m_per_s, settings)


@dataclass(frozen=True)
class StudySpec:
    """Levers x presets x pressures, a speed range with its coarse ladder, the criteria."""

    cantilevers: tuple[str, ...]
    presets: tuple[str, ...]
    pressures_pa: tuple[float, ...]
    speed_min_m_per_s: float
    speed_max_m_per_s: float
    map_speeds: int
    settings: RunSettings
    relative_width: float = DEFAULT_RELATIVE_WIDTH

    def __post_init__(self) -> None:
        if 0.0 not in self.pressures_pa:
            raise ValueError("the pressures must include 0 Pa: the speed-up is against no air")
        if not 0 < self.speed_min_m_per_s < self.speed_max_m_per_s:
            raise ValueError("the speed range must be positive and increasing")
        if self.map_speeds < 2:
            raise ValueError("the coarse map needs at least two speeds")

    def ladder_m_per_s(self) -> np.ndarray:
        """The coarse map's speeds (log-spaced): also the bracketing ladder of every search."""
        return np.geomspace(self.speed_min_m_per_s, self.speed_max_m_per_s, self.map_speeds)

    def levers(self) -> list[tuple[str, str]]:
        return list(itertools.product(self.cantilevers, self.presets))

    def cases(self) -> list[Case]:
        return [Case(c, p, pr) for c, p in self.levers() for pr in sorted(self.pressures_pa)]

    def map_tasks(self) -> list[ModelTask]:
        return [
            c.task(float(v), self.settings) for c in self.cases() for v in self.ladder_m_per_s()
        ]

    def estimated_tasks(self) -> int:
        """Map runs plus the bisection runs expected inside one ladder step per case."""
        ratio = self.speed_max_m_per_s / self.speed_min_m_per_s
        step = ratio ** (1.0 / (self.map_speeds - 1))
        return len(self.map_tasks()) + len(self.cases()) * bisection_steps(
            step, self.relative_width
        )

    def as_dict(self) -> dict:
        return {
            "cantilevers": list(self.cantilevers),
            "presets": list(self.presets),
            "pressures_pa": [float(p) for p in sorted(self.pressures_pa)],
            "speed_min_m_per_s": self.speed_min_m_per_s,
            "speed_max_m_per_s": self.speed_max_m_per_s,
            "map_speeds": self.map_speeds,
            "relative_width": self.relative_width,
            "settings": asdict(self.settings),
        }

    def as_json(self) -> str:
        return json.dumps(self.as_dict(), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> StudySpec:
        data = json.loads(text)
        return cls(
            cantilevers=tuple(data["cantilevers"]),
            presets=tuple(data["presets"]),
            pressures_pa=tuple(float(p) for p in data["pressures_pa"]),
            speed_min_m_per_s=float(data["speed_min_m_per_s"]),
            speed_max_m_per_s=float(data["speed_max_m_per_s"]),
            map_speeds=int(data["map_speeds"]),
            relative_width=float(data["relative_width"]),
            settings=RunSettings(**data["settings"]),
        )


def is_ladder_speed(ladder_m_per_s: np.ndarray, speed_m_per_s: float) -> bool:
    """Whether a run's speed is one of the coarse map's (else it is a bisection step)."""
    return bool(np.any(np.isclose(ladder_m_per_s, speed_m_per_s, rtol=1e-12, atol=0.0)))
