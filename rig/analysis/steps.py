"""Step height and pitch of a line profile, from the data alone (no grating shape assumed).

Inputs are the stage position `stage_x_m` (the x axis) and the height `height_m` of one
line, both in metres, sample by sample in time order; non-finite samples are ignored.

* Step height: a two-level fit. Samples are classified as trench or plateau with hysteresis
  about the mid level, the edges and the outer 20 % of every flat segment are trimmed away,
  and trench level + tilt + step are fitted by least squares with iterative 4-sigma
  clipping (so noise, spikes and contact-loss excursions after edges carry little weight).
  The classification is redone with the new levels until it no longer changes.
* Pitch: the positions of the rising edges (surface going up towards +x) at half height,
  each from a straight-line fit of the edge samples (sub-sample), then a least-squares line
  through edge position vs integer period index (missing edges only leave a gap).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rig.analysis._checks import finite_samples, oriented, robust_sigma, runs_of_true

TRIM_FRACTION = 0.2  # of each flat segment, at each end
MIN_SEGMENT_SAMPLES = 3  # shorter runs of one level are spikes, not segments
CLIP_SIGMA = 4.0


@dataclass(frozen=True)
class TwoLevelFit:
    """Trench level z = offset + tilt*x; plateau = trench + step; per-sample classes."""

    offset_m: float
    tilt: float
    step_m: float
    noise_rms_m: float
    level: np.ndarray  # int8 per sample: 0 trench, 1 plateau, -1 edge/unclassified
    used: np.ndarray  # bool per sample: went into the final fit

    def trench_at(self, x_m: np.ndarray) -> np.ndarray:
        return self.offset_m + self.tilt * np.asarray(x_m, dtype=float)


@dataclass(frozen=True)
class StepHeight:
    """Step height (m) with its uncertainty and the figures it comes from.

    `uncertainty_m` is the larger of the least-squares standard error and the standard error
    of the per-period heights (plateau median minus the neighbouring trench medians), so it
    covers period-to-period scatter and not only white noise.
    """

    height_m: float
    uncertainty_m: float
    per_period_m: np.ndarray
    trench_offset_m: float
    tilt: float
    noise_rms_m: float
    n_trench_samples: int
    n_plateau_samples: int


@dataclass(frozen=True)
class Pitch:
    """Pitch (m) from rising-edge positions; uncertainty is the slope's standard error."""

    pitch_m: float
    uncertainty_m: float
    edge_positions_m: np.ndarray
    period_index: np.ndarray
    residual_rms_m: float

    @property
    def n_edges(self) -> int:
        return int(self.edge_positions_m.size)


def _classify(u: np.ndarray) -> np.ndarray:
    """0/1/-1 from the normalised height u (0 trench, 1 plateau) with a 25-75 % dead band."""
    level = np.full(u.size, -1, dtype=np.int8)
    level[u < 0.25] = 0
    level[u > 0.75] = 1
    return level


def _trimmed(level: np.ndarray) -> np.ndarray:
    """Samples inside flat segments, with each segment's ends trimmed off."""
    keep = np.zeros(level.size, dtype=bool)
    for value in (0, 1):
        for start, stop in runs_of_true(level == value):
            n = stop - start
            if n < MIN_SEGMENT_SAMPLES:
                continue
            cut = math.ceil(TRIM_FRACTION * n) if n >= 5 else 0
            keep[start + cut : stop - cut] = True
    return keep


def two_level_fit(stage_x_m: np.ndarray, height_m: np.ndarray) -> TwoLevelFit:
    """Trench level, tilt and step of a two-level (trench/plateau) profile; see module doc."""
    kept, (x, z) = finite_samples(stage_x_m=stage_x_m, height_m=height_m, min_samples=16)
    xc = x - x.mean()
    # start: a straight line through everything, then the 5th/95th percentiles as levels
    slope, intercept = np.polyfit(xc, z, 1)
    flat = z - (intercept + slope * xc)
    low, high = np.percentile(flat, [5.0, 95.0])
    offset, step = intercept + low, high - low
    level = np.full(x.size, -2, dtype=np.int8)
    used = np.zeros(x.size, dtype=bool)
    sigma = float("nan")
    for _ in range(8):
        if not step > 0:
            break
        new_level = _classify((z - offset - slope * xc) / step)
        if np.array_equal(new_level, level):
            break
        level = new_level
        used = _trimmed(level)
        for _clip in range(4):
            if (
                np.count_nonzero(used & (level == 0)) < 2
                or np.count_nonzero(used & (level == 1)) < 2
            ):
                break
            design = np.column_stack([np.ones(used.sum()), xc[used], level[used].astype(float)])
            coef, *_ = np.linalg.lstsq(design, z[used], rcond=None)
            residual = z[used] - design @ coef
            sigma = robust_sigma(residual)
            offset, slope, step = (float(c) for c in coef)
            outliers = np.abs(residual) > CLIP_SIGMA * max(sigma, 1e-15)
            if not outliers.any():
                break
            idx = np.flatnonzero(used)
            used[idx[outliers]] = False
    n_trench = int(np.count_nonzero(used & (level == 0)))
    n_plateau = int(np.count_nonzero(used & (level == 1)))
    if n_trench < 2 or n_plateau < 2 or not step > 0:
        raise ValueError(
            "the profile shows no step: it needs flat stretches of both a lower (trench) and "
            "an upper (plateau) level"
        )
    if not step > 5.0 * sigma:
        raise ValueError(
            f"no step stands out of the noise (step {step * 1e9:.3g} nm against "
            f"{sigma * 1e9:.3g} nm rms)"
        )
    full_level = np.full(np.asarray(height_m).size, -1, dtype=np.int8)
    full_level[kept] = level
    full_used = np.zeros(np.asarray(height_m).size, dtype=bool)
    full_used[kept] = used
    return TwoLevelFit(
        offset_m=float(offset - slope * x.mean()),
        tilt=float(slope),
        step_m=float(step),
        noise_rms_m=float(sigma),
        level=full_level,
        used=full_used,
    )


def _per_period_heights(z_flat: np.ndarray, level: np.ndarray, used: np.ndarray) -> np.ndarray:
    """Each plateau's median minus the mean of the medians of the trenches either side."""
    segments = []  # (start, value, median of its used samples), in order
    for value in (0, 1):
        for start, stop in runs_of_true(level == value):
            inside = used[start:stop]
            if stop - start >= MIN_SEGMENT_SAMPLES and inside.sum() >= 2:
                segments.append((start, value, float(np.median(z_flat[start:stop][inside]))))
    segments.sort()
    heights = []
    for i, (_, value, median) in enumerate(segments):
        if value != 1:
            continue
        sides = [segments[j] for j in (i - 1, i + 1) if 0 <= j < len(segments)]
        trenches = [m for _, v, m in sides if v == 0]
        if trenches:
            heights.append(median - float(np.mean(trenches)))
    return np.array(heights)


def measure_step_height(stage_x_m: np.ndarray, height_m: np.ndarray) -> StepHeight:
    """Step height of a line (x = stage position, z = height; metres). See module doc."""
    fit = two_level_fit(stage_x_m, height_m)
    x = np.asarray(stage_x_m, dtype=float)
    z = np.asarray(height_m, dtype=float)
    z_flat = z - fit.trench_at(x)
    used_t = fit.used & (fit.level == 0)
    used_p = fit.used & (fit.level == 1)
    n_t, n_p = int(used_t.sum()), int(used_p.sum())
    se_fit = fit.noise_rms_m * math.sqrt(1.0 / n_t + 1.0 / n_p)
    per_period = _per_period_heights(z_flat, fit.level, fit.used)
    se_periods = (
        float(np.std(per_period, ddof=1) / math.sqrt(per_period.size))
        if per_period.size >= 3
        else 0.0
    )
    return StepHeight(
        height_m=fit.step_m,
        uncertainty_m=max(se_fit, se_periods),
        per_period_m=per_period,
        trench_offset_m=fit.offset_m,
        tilt=fit.tilt,
        noise_rms_m=fit.noise_rms_m,
        n_trench_samples=n_t,
        n_plateau_samples=n_p,
    )


def rising_edge_positions(
    stage_x_m: np.ndarray, height_m: np.ndarray, fit: TwoLevelFit | None = None
) -> np.ndarray:
    """x (m) where the surface crosses half height going up towards +x, sub-sample.

    Each edge is the stretch from the last trench sample (below 25 % of the step) to the
    first plateau sample (above 75 %); a straight line fitted to the samples of that
    stretch gives the half-height position. Edges cut by the ends of the record are left out.
    """
    fit = two_level_fit(stage_x_m, height_m) if fit is None else fit
    _, (x, z) = finite_samples(stage_x_m=stage_x_m, height_m=height_m, min_samples=16)
    if oriented(x) < 0:
        x, z = x[::-1], z[::-1]
    u = (z - fit.trench_at(x)) / fit.step_m
    level = _classify(u)
    labelled = np.flatnonzero(level >= 0)
    values = level[labelled]
    # runs of one level among the labelled samples; an edge joins a trench run to a plateau
    # run, both at least MIN_SEGMENT_SAMPLES long (shorter ones are spikes)
    starts = np.flatnonzero(np.concatenate([[True], values[1:] != values[:-1]]))
    lengths = np.diff(np.concatenate([starts, [values.size]]))
    ups = []
    for r in range(starts.size - 1):
        if values[starts[r]] == 0 and values[starts[r + 1]] == 1:
            if min(lengths[r], lengths[r + 1]) >= MIN_SEGMENT_SAMPLES:
                ups.append(starts[r + 1] - 1)
    edges = []
    for k in ups:
        i_lo, i_hi = labelled[k], labelled[k + 1]
        xs, us = x[i_lo : i_hi + 1], u[i_lo : i_hi + 1]
        if xs.size == 2 or np.ptp(xs) == 0:
            if us[1] == us[0]:
                continue
            edges.append(xs[0] + (0.5 - us[0]) * (xs[1] - xs[0]) / (us[1] - us[0]))
            continue
        slope, intercept = np.polyfit(xs - xs[0], us, 1)
        if slope <= 0:
            continue
        edges.append(xs[0] + (0.5 - intercept) / slope)
    return np.array(edges, dtype=float)


def measure_pitch(stage_x_m: np.ndarray, height_m: np.ndarray) -> Pitch:
    """Pitch of a line from its rising edges (x = stage position, z = height; metres).

    Robust to missing edges (each edge gets its integer period index from a first pitch
    estimate, the median edge spacing) and to stray ones (edges more than a quarter pitch
    off the fitted line are dropped and the line refitted). Needs two rising edges.
    """
    edges = rising_edge_positions(stage_x_m, height_m)
    if edges.size < 2:
        raise ValueError(
            f"the profile holds {edges.size} complete rising edge(s); measuring a pitch needs "
            "at least two, so scan a line of at least two grating periods"
        )
    guess = float(np.median(np.diff(edges)))
    keep = np.ones(edges.size, dtype=bool)
    for _ in range(3):
        index = np.round((edges - edges[keep][0]) / guess)
        if np.unique(index[keep]).size < 2:
            break
        slope, intercept = np.polyfit(index[keep], edges[keep], 1)
        residual = edges - (intercept + slope * index)
        new_keep = np.abs(residual) < 0.25 * guess
        guess = float(slope)
        if np.array_equal(new_keep, keep):
            break
        keep = new_keep
    index = np.round((edges[keep] - edges[keep][0]) / guess)
    if np.unique(index).size < 2:
        raise ValueError("the rising edges found do not span a whole period; no pitch")
    slope, intercept = np.polyfit(index, edges[keep], 1)
    residual = edges[keep] - (intercept + slope * index)
    n = index.size
    if n >= 3:
        s2 = float(np.sum(residual**2) / (n - 2))
        uncertainty = math.sqrt(s2 / float(np.sum((index - index.mean()) ** 2)))
    else:
        uncertainty = float("nan")  # two edges fix a pitch but not its scatter
    return Pitch(
        pitch_m=float(slope),
        uncertainty_m=uncertainty,
        edge_positions_m=edges[keep],
        period_index=index.astype(int),
        residual_rms_m=float(np.sqrt(np.mean(residual**2))),
    )
