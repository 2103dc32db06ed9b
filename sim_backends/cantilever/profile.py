"""Kinematic excitation delta(t): a surface profile swept under the tip at constant speed.

A profile is piecewise linear in time: knots (t_k, delta_k), straight between them. That is
the input the exact integrator is exact for. The calibration grating of docs/references.md §2 is one
such profile; any other (a measured line, a step, a ramp) is built with
`PiecewiseLinearProfile(times, heights)` or `from_positions(x, z, speed)`.

Grating, per 2 um period, starting in the middle of the trench (docs/references.md §2):
flat 0 for half the trench (405 nm), rise over 170 nm of travel to 240 nm, plateau 1000 nm,
fall over 20 nm of travel to 0, flat for the other half of the trench (405 nm).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PiecewiseLinearProfile:
    """delta(t) through knots (times strictly increasing), linear between them."""

    times_s: np.ndarray
    heights_m: np.ndarray

    def __post_init__(self) -> None:
        times = np.asarray(self.times_s, dtype=float)
        heights = np.asarray(self.heights_m, dtype=float)
        if times.ndim != 1 or times.shape != heights.shape or times.size < 2:
            raise ValueError("a profile needs matching 1-D knot arrays of at least two knots")
        if np.any(np.diff(times) <= 0.0):
            raise ValueError("profile knot times must be strictly increasing")
        object.__setattr__(self, "times_s", times)
        object.__setattr__(self, "heights_m", heights)

    @classmethod
    def from_positions(
        cls, positions_m: np.ndarray, heights_m: np.ndarray, speed_m_per_s: float
    ) -> PiecewiseLinearProfile:
        """A height profile z(x) swept at constant speed: delta(t) = z(v t)."""
        if speed_m_per_s <= 0.0:
            raise ValueError("scan speed must be positive")
        positions = np.asarray(positions_m, dtype=float)
        return cls((positions - positions[0]) / speed_m_per_s, np.asarray(heights_m, float))

    @property
    def duration_s(self) -> float:
        return float(self.times_s[-1] - self.times_s[0])

    def height_m(self, t_s: np.ndarray | float) -> np.ndarray:
        return np.interp(t_s, self.times_s, self.heights_m)

    def slope_m_per_s(self, t_s: np.ndarray | float) -> np.ndarray:
        """delta'(t), the slope of the segment that starts at or before t (right limit)."""
        slopes = np.diff(self.heights_m) / np.diff(self.times_s)
        index = np.clip(np.searchsorted(self.times_s, t_s, side="right") - 1, 0, slopes.size - 1)
        return slopes[index]

    def kink_times_s(self) -> np.ndarray:
        """Interior knots where the slope changes (where a restarted integrator must stop)."""
        slopes = np.diff(self.heights_m) / np.diff(self.times_s)
        interior = np.nonzero(slopes[1:] != slopes[:-1])[0] + 1
        return self.times_s[interior]


@dataclass(frozen=True)
class GratingGeometry:
    """The calibration grating as seen through the tip (docs/references.md §2, Fig. 4)."""

    pitch_m: float = 2000e-9
    height_m: float = 240e-9
    rise_travel_m: float = 170e-9  # front slope: the tip's side reaches the plateau late
    plateau_m: float = 1000e-9
    fall_travel_m: float = 20e-9  # rear slope

    @property
    def trench_m(self) -> float:
        return self.pitch_m - self.plateau_m - self.rise_travel_m - self.fall_travel_m

    def period_knots_m(self) -> tuple[np.ndarray, np.ndarray]:
        """Positions and heights of one period's knots, from mid-trench to mid-trench."""
        half = 0.5 * self.trench_m
        x = np.cumsum([0.0, half, self.rise_travel_m, self.plateau_m, self.fall_travel_m, half])
        z = np.array([0.0, 0.0, self.height_m, self.height_m, 0.0, 0.0])
        return x, z


PAPER_GRATING = GratingGeometry()


def grating_profile(
    speed_m_per_s: float,
    periods: int = 3,
    geometry: GratingGeometry = PAPER_GRATING,
    *,
    lead_in_periods: float = 0.0,
) -> PiecewiseLinearProfile:
    """delta(t) = grating(v t) over `periods` whole periods (optionally after a flat lead-in).

    Knots are only where the slope changes, plus the two ends, so an integrator restarted at
    every knot is restarted at every kink and nowhere else.
    """
    if periods < 1:
        raise ValueError("a grating pass needs at least one period")
    x_one, z_one = geometry.period_knots_m()
    xs: list[float] = [0.0]
    zs: list[float] = [0.0]
    offset = lead_in_periods * geometry.pitch_m
    for n in range(periods):
        base = offset + n * geometry.pitch_m
        # interior knots only: the trench-half knots at period boundaries are no kinks
        for x, z in zip(x_one[1:-1], z_one[1:-1], strict=True):
            xs.append(base + x)
            zs.append(z)
    xs.append(offset + periods * geometry.pitch_m)
    zs.append(0.0)
    return PiecewiseLinearProfile.from_positions(np.array(xs), np.array(zs), speed_m_per_s)


def grating_edge_times_s(
    speed_m_per_s: float,
    periods: int,
    geometry: GratingGeometry = PAPER_GRATING,
    *,
    lead_in_periods: float = 0.0,
) -> list[tuple[str, float, float]]:
    """(kind, start, end) of every rise and fall, in seconds; kind is "rise" or "fall"."""
    x_one, _ = geometry.period_knots_m()
    out = []
    for n in range(periods):
        base = (lead_in_periods + n) * geometry.pitch_m
        out.append(("rise", (base + x_one[1]) / speed_m_per_s, (base + x_one[2]) / speed_m_per_s))
        out.append(("fall", (base + x_one[3]) / speed_m_per_s, (base + x_one[4]) / speed_m_per_s))
    return out
