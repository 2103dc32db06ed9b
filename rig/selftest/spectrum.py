"""Noise of one analog channel: rms and the mains lines in its amplitude spectrum."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAINS_FREQUENCIES_HZ = (50.0, 60.0)
HARMONICS = (1, 2, 3, 4, 5)
LINE_SEARCH_HALF_WIDTH_HZ = 1.5
"""A mains line is looked for within ±1.5 Hz of its nominal frequency: the grid is held
to ±0.2 Hz (EN 50160: 50 Hz ±1 % covers 99.5 % of a year)."""


@dataclass(frozen=True)
class MainsLine:
    frequency_hz: float
    harmonic: int
    mains_hz: float
    amplitude_v: float
    """Peak amplitude of the sine at that frequency."""


def amplitude_spectrum(
    signal_v: np.ndarray, sample_rate_hz: float
) -> tuple[np.ndarray, np.ndarray]:
    """(frequencies Hz, peak amplitude V) of a record, Hann-windowed.

    Scaled so that a sine of amplitude A whose frequency falls on a bin reads A: the sum
    of the window is the coherent gain. The mean is removed first.
    """
    x = np.asarray(signal_v, dtype=float)
    x = x - x.mean()
    window = np.hanning(x.size)
    spectrum = np.abs(np.fft.rfft(x * window)) * 2.0 / window.sum()
    frequencies = np.fft.rfftfreq(x.size, 1.0 / sample_rate_hz)
    return frequencies, spectrum


def detrended_rms_v(signal_v: np.ndarray) -> float:
    """rms about a straight line: slow drift (a supply warming up) is not noise."""
    x = np.asarray(signal_v, dtype=float)
    t = np.arange(x.size, dtype=float)
    slope, intercept = np.polyfit(t, x, 1)
    return float(np.sqrt(np.mean((x - (slope * t + intercept)) ** 2)))


def mains_lines(frequencies_hz: np.ndarray, amplitude_v: np.ndarray) -> list[MainsLine]:
    """The amplitude at every harmonic of 50 Hz and of 60 Hz the record resolves.

    Each is the largest bin within the search width (a Hann window spreads a line over
    ±2 bins; its peak bin reads within 1.4 dB of the true amplitude at 1 Hz resolution).
    """
    lines = []
    resolution_hz = frequencies_hz[1] - frequencies_hz[0] if frequencies_hz.size > 1 else np.inf
    for mains_hz in MAINS_FREQUENCIES_HZ:
        for harmonic in HARMONICS:
            f = mains_hz * harmonic
            if f > frequencies_hz[-1] or resolution_hz > 2 * LINE_SEARCH_HALF_WIDTH_HZ:
                continue
            near = np.abs(frequencies_hz - f) <= LINE_SEARCH_HALF_WIDTH_HZ
            lines.append(MainsLine(f, harmonic, mains_hz, float(amplitude_v[near].max())))
    return lines
