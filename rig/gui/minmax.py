"""Reducing a long signal for display so that spikes stay visible.

Plain decimation keeps every k-th sample and drops a one-sample spike with probability
(k-1)/k; a screen pixel cannot show more than one column anyway. So each pixel column
gets the minimum and the maximum of the samples that fall in it, drawn as a vertical
stroke: the envelope is exact at the pixel scale and no extreme is ever lost.
"""

from __future__ import annotations

import numpy as np


def min_max_per_pixel(
    time_s: np.ndarray, values: np.ndarray, pixels: int
) -> tuple[np.ndarray, np.ndarray]:
    """(time, value) of 2 points per pixel column: its minimum and its maximum.

    Samples are split into `pixels` consecutive groups of (nearly) equal size; a short
    signal (no more than 2 samples per pixel) is returned as it is.
    """
    n = int(values.shape[0])
    pixels = max(1, int(pixels))
    if n <= 2 * pixels:
        return np.asarray(time_s, dtype=float), np.asarray(values, dtype=float)
    edges = np.linspace(0, n, pixels + 1).astype(np.int64)
    starts = edges[:-1]
    lows = np.minimum.reduceat(values, starts)
    highs = np.maximum.reduceat(values, starts)
    centres = time_s[(edges[:-1] + edges[1:]) // 2]
    t = np.repeat(centres, 2)
    v = np.empty(2 * pixels, dtype=float)
    v[0::2] = lows
    v[1::2] = highs
    return t, v
