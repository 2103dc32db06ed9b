"""Images from line scans: lines binned onto a regular pixel grid, and the image's figures.

An image is a 2-D array of heights (m): rows are lines (slow axis Y, in scan order),
columns are pixels along the fast axis X, on the grid `pixel_centres_m`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from rig.analysis._checks import finite_samples
from rig.analysis.levelling import level_lines
from rig.analysis.steps import measure_pitch, measure_step_height


def pixel_centres_m(x_start_m: float, x_stop_m: float, n_pixels: int) -> np.ndarray:
    """Centres of `n_pixels` equal pixels covering [x_start_m, x_stop_m] (either order)."""
    if n_pixels < 2:
        raise ValueError(f"an image line needs at least 2 pixels, not {n_pixels}")
    if x_stop_m == x_start_m:
        raise ValueError("an image line must cover a non-zero length")
    width = (x_stop_m - x_start_m) / n_pixels
    return x_start_m + width * (np.arange(n_pixels) + 0.5)


def line_to_pixels(
    stage_x_m: np.ndarray, height_m: np.ndarray, x_start_m: float, x_stop_m: float, n_pixels: int
) -> np.ndarray:
    """Mean height of the samples falling in each of `n_pixels` pixels from x_start to x_stop.

    Samples are placed by their recorded stage position, so a scan in either direction (or
    at varying speed) lands on the same grid. Pixels no sample fell into are NaN.
    """
    _, (x, z) = finite_samples(stage_x_m=stage_x_m, height_m=height_m, min_samples=2)
    lo, hi = min(x_start_m, x_stop_m), max(x_start_m, x_stop_m)
    pixel_centres_m(x_start_m, x_stop_m, n_pixels)  # validates the grid
    index = np.floor((x - lo) / (hi - lo) * n_pixels).astype(np.int64)
    inside = (index >= 0) & (index < n_pixels)
    sums = np.bincount(index[inside], weights=z[inside], minlength=n_pixels)
    counts = np.bincount(index[inside], minlength=n_pixels)
    with np.errstate(invalid="ignore", divide="ignore"):
        pixels = sums / counts
    pixels[counts == 0] = np.nan
    return pixels if x_stop_m > x_start_m else pixels[::-1]


@dataclass(frozen=True)
class ImageAnalysis:
    """Step height and pitch of a line-levelled image: means over the lines.

    Uncertainties are the standard error of the per-line values (at least the mean of the
    per-line uncertainties over sqrt(lines), so one line still gets one).
    """

    step_height_m: float
    step_height_uncertainty_m: float
    pitch_m: float
    pitch_uncertainty_m: float
    per_line_step_m: np.ndarray
    per_line_pitch_m: np.ndarray
    levelled_m: np.ndarray

    def as_dict(self) -> dict[str, Any]:
        def num(value: float, scale: float, digits: int) -> float | None:
            return round(value * scale, digits) if math.isfinite(value) else None

        return {
            "lines": int(self.per_line_step_m.size),
            "step_height_nm": num(self.step_height_m, 1e9, 4),
            "step_height_uncertainty_nm": num(self.step_height_uncertainty_m, 1e9, 4),
            "pitch_um": num(self.pitch_m, 1e6, 6),
            "pitch_uncertainty_um": num(self.pitch_uncertainty_m, 1e6, 6),
        }


def _mean_and_error(values: np.ndarray, errors: np.ndarray) -> tuple[float, float]:
    n = values.size
    floor = float(np.nanmean(errors)) / math.sqrt(n) if np.isfinite(errors).any() else 0.0
    spread = float(np.std(values, ddof=1)) / math.sqrt(n) if n >= 2 else float("nan")
    return float(np.mean(values)), float(np.nanmax([spread, floor]))


def analyse_image(pixel_x_m: np.ndarray, image_m: np.ndarray, *, order: int = 1) -> ImageAnalysis:
    """Line-level the image on its lower level, then step height and pitch of every line.

    `pixel_x_m` is the X of each column (1-D, length = columns) or of each pixel (2-D, the
    image's shape). Lines that give no step or pitch are left out; if none does, ValueError.
    """
    image = np.asarray(image_m, dtype=float)
    levelled = level_lines(image, order=order, on="lower")
    x = np.asarray(pixel_x_m, dtype=float)
    if x.ndim == 1:
        if x.size != image.shape[1]:
            raise ValueError(
                f"pixel_x_m has {x.size} positions for an image of {image.shape[1]} columns"
            )
        x = np.broadcast_to(x, image.shape)
    elif x.shape != image.shape:
        raise ValueError(f"pixel_x_m's shape {x.shape} differs from the image's {image.shape}")
    steps, step_errors, pitches, pitch_errors = [], [], [], []
    reasons = []
    for row_x, row in zip(x, levelled, strict=True):
        try:
            step = measure_step_height(row_x, row)
            pitch = measure_pitch(row_x, row)
        except ValueError as error:
            reasons.append(str(error))
            continue
        steps.append(step.height_m)
        step_errors.append(step.uncertainty_m)
        pitches.append(pitch.pitch_m)
        pitch_errors.append(pitch.uncertainty_m)
    if not steps:
        raise ValueError(f"no line of the image gives a step height and pitch: {reasons[0]}")
    step_m, step_err = _mean_and_error(np.array(steps), np.array(step_errors))
    pitch_m, pitch_err = _mean_and_error(np.array(pitches), np.array(pitch_errors))
    return ImageAnalysis(
        step_height_m=step_m,
        step_height_uncertainty_m=step_err,
        pitch_m=pitch_m,
        pitch_uncertainty_m=pitch_err,
        per_line_step_m=np.array(steps),
        per_line_pitch_m=np.array(pitches),
        levelled_m=levelled,
    )
