"""Input checks shared by the analysis functions: one clear ValueError per unusable input."""

from __future__ import annotations

import numpy as np


def as_1d(name: str, values: np.ndarray) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if array.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array, not one of shape {array.shape}")
    return array


def finite_samples(
    *, min_samples: int = 8, **arrays: np.ndarray
) -> tuple[np.ndarray, list[np.ndarray]]:
    """The same-length 1-D arrays with every sample that is non-finite in any of them dropped.

    Returns the kept indices (into the original arrays) and the cleaned arrays, in the order
    given. Refuses mismatched lengths, all-NaN input and too few finite samples.
    """
    names = list(arrays)
    cleaned = [as_1d(name, arrays[name]) for name in names]
    lengths = {a.size for a in cleaned}
    if len(lengths) != 1:
        sizes = ", ".join(f"{n} {a.size}" for n, a in zip(names, cleaned, strict=True))
        raise ValueError(f"the input arrays differ in length ({sizes})")
    ok = np.ones(cleaned[0].size, dtype=bool)
    for array in cleaned:
        ok &= np.isfinite(array)
    kept = np.flatnonzero(ok)
    if kept.size == 0:
        raise ValueError(f"{' / '.join(names)} hold no finite samples (all NaN or inf)")
    if kept.size < min_samples:
        raise ValueError(
            f"only {kept.size} finite samples; this analysis needs at least {min_samples}"
        )
    return kept, [a[kept] for a in cleaned]


def oriented(x_m: np.ndarray) -> int:
    """+1 if the stage moved towards +x over the record, -1 if towards -x."""
    direction = float(np.sign(x_m[-1] - x_m[0]))
    if direction == 0.0:
        raise ValueError("the stage position does not change over the record: no line was scanned")
    return int(direction)


def robust_sigma(values: np.ndarray) -> float:
    """Standard deviation estimated from the median absolute deviation (Gaussian-consistent)."""
    if values.size == 0:
        return float("nan")
    return float(1.4826 * np.median(np.abs(values - np.median(values))))


def runs_of_true(mask: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) of every run of True in a 1-D boolean array."""
    padded = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    change = np.flatnonzero(padded[1:] != padded[:-1])
    return list(zip(change[::2].tolist(), change[1::2].tolist(), strict=True))
