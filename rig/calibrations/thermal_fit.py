"""The thermal tune's analysis, on plain arrays: the spectrum, its fit, k by two methods.

* `displacement_psd`: Welch's power spectral density of the free lever's displacement
  (scipy.signal.welch, Hann window, 50 % overlap, one-sided, m²/Hz).
* `fit_thermal_peak`: a simple harmonic oscillator plus white noise fitted to it by
  weighted least squares (scipy.optimize.curve_fit): each bin's scatter is the model's
  own value over the square root of the number of independent averages (a Welch
  estimate is chi-squared with 2K degrees of freedom), so the reduced chi-squared says
  how the residual compares with the noise (1 for a model that describes the data).
* `equipartition_spring_constant`: k = chi kB T / <x1²>, <x1²> the first mode's peak
  area. chi = 0.971 is the mode correction for a displacement sensor at the free end of
  a uniform rectangular beam (Butt & Jaschke 1995): the first mode holds 97.1 % of the
  tip's thermal variance (12 / alpha1^4, alpha1 = 1.8751). An optical lever would need
  0.817 instead (it sees the slope); the rig's pickup reads the tip's displacement.
* `sader_spring_constant`: the Sader, Chon & Mulvaney (1999) method for a rectangular
  lever from its plan size, f0 and Q in air, with the hydrodynamic function of Sader
  (1998); air density (ideal gas) and viscosity (Sutherland) at the lab's temperature.

References: docs/references.md §11.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

BOLTZMANN_J_PER_K = 1.380649e-23
MODE_CORRECTION_DISPLACEMENT = 0.971
"""Butt & Jaschke (1995): first mode's share of the free end's thermal variance, 12/alpha1^4."""
MODE_CORRECTION_RELATIVE_U = 0.05
"""Standard relative uncertainty of that share for a real lever: tip mass, a tip set back
from the free end, the spot's position along the lever and a section that is not a
rectangle each move it by per cents (docs/calibration.md)."""
WELCH_OVERLAP_VARIANCE = 1.056
"""Hann window, 50 % overlap: K overlapping segments average like K / 1.056 independent
ones (Welch 1967; the 0.167 correlation of adjacent Hann segments, 1 + 2 x 0.167²)."""
HANN_BIN_CORRELATION = 2.0
"""Neighbouring bins of a Hann-windowed spectrum are not independent. In one segment's
periodogram their powers correlate by (2/3)² and, two bins apart, by (1/6)²; Welch's 50 %
overlap adds the correlations between overlapping segments (already in `averages` for
each bin's own variance). A least-squares fit that takes the bins as independent then
understates its parameters' variances by 1 + 2 x (the sum of the correlations) = 2.0 for
a peak many bins wide (2.005 measured on white noise through scipy's welch). On one
mode's real thermal noise (tests/calibration/test_thermal.py, 40 records) the errors
over the stated standard uncertainties of f0 and Q scattered by 1.33 and 1.36 without it."""
STANDARD_PRESSURE_PA = 101_325.0
AIR_MOLAR_MASS_KG_PER_MOL = 0.0289647
GAS_CONSTANT_J_PER_MOL_K = 8.314462618
SUTHERLAND_REFERENCE = (1.716e-5, 273.15, 110.4)
"""Air viscosity mu0 (Pa s) at T0 (K), and Sutherland's constant S (K)."""


@dataclass(frozen=True)
class Spectrum:
    frequency_hz: np.ndarray
    psd_m2_per_hz: np.ndarray
    averages: float
    """Independent averages per bin (segments / the overlap's variance factor)."""
    segment_samples: int

    @property
    def resolution_hz(self) -> float:
        return float(self.frequency_hz[1] - self.frequency_hz[0])


def displacement_psd(
    displacement_m: np.ndarray, sample_rate_hz: float, segment_samples: int
) -> Spectrum:
    """Welch's one-sided PSD (m²/Hz) of a displacement record, each segment's mean removed."""
    from scipy.signal import welch

    x = np.asarray(displacement_m, dtype=float)
    if x.size < 2 * segment_samples:
        raise ValueError(
            f"{x.size} samples are too few for segments of {segment_samples}: record longer"
        )
    f, psd = welch(
        x, fs=sample_rate_hz, window="hann", nperseg=segment_samples,
        noverlap=segment_samples // 2, detrend="constant", scaling="density",
    )  # fmt: skip
    segments = (x.size - segment_samples) // (segment_samples // 2) + 1
    return Spectrum(f, psd, segments / WELCH_OVERLAP_VARIANCE, segment_samples)


def sho_psd(f, white, low_frequency, f0, q, sample_rate_hz: float):
    """White noise plus a simple harmonic oscillator's PSD, with the oscillator's image
    folded from above the Nyquist frequency (the DAQ samples without an anti-alias filter):
    low_frequency / ((1 - (f/f0)²)² + (f/(f0 q))²) at f and at fs - f."""

    def oscillator(nu):
        r = nu / f0
        return low_frequency / ((1.0 - r * r) ** 2 + (r / q) ** 2)

    return white + oscillator(f) + oscillator(sample_rate_hz - f)


@dataclass(frozen=True)
class PeakFit:
    resonance_hz: float
    resonance_u_hz: float
    quality_factor: float
    quality_factor_u: float
    mean_square_m2: float
    """The oscillator's variance: pi/2 x low_frequency x f0 x Q (its PSD's area)."""
    mean_square_u_m2: float
    white_m2_per_hz: float
    low_frequency_m2_per_hz: float
    reduced_chi2: float
    """Residual against the noise: 1 when the model describes the spectrum."""
    band_hz: tuple[float, float]
    bins: int
    bins_across_peak: float
    """The peak's full width at half maximum, f0/Q, in frequency bins."""
    peak_over_white: float
    """The oscillator's peak PSD over the white floor."""
    fitted_psd: np.ndarray
    """The model at the fitted band's bins."""
    band_mask: np.ndarray


def _first_guess(spectrum: Spectrum, low_hz: float, high_hz: float):
    f, s = spectrum.frequency_hz, spectrum.psd_m2_per_hz
    inside = (f >= low_hz) & (f <= high_hz)
    if inside.sum() < 10:
        raise ValueError(f"fewer than 10 spectrum bins between {low_hz:g} and {high_hz:g} Hz")
    fi, si = f[inside], s[inside]
    white = float(np.median(si[-max(5, si.size // 5) :]))  # the top fifth: above any peak
    width = max(1, int(round(si.size / 200)))
    smooth = np.convolve(si, np.ones(2 * width + 1) / (2 * width + 1), mode="same")
    peak = int(np.argmax(smooth))
    height = float(smooth[peak]) - white
    if height <= 0:
        raise ValueError("no resonance peak above the white noise floor")
    above = np.flatnonzero(smooth - white >= height / 2)
    fwhm = max(float(fi[above[-1]] - fi[above[0]]), spectrum.resolution_hz)
    f0 = float(fi[peak])
    q = max(f0 / fwhm, 0.6)
    return white, height / q**2, f0, q


def fit_thermal_peak(
    spectrum: Spectrum, sample_rate_hz: float, search_hz: tuple[float, float]
) -> PeakFit:
    """Fit `sho_psd` around the highest peak found within `search_hz`.

    The fit band is f0/3 .. 3 f0 (inside `search_hz` and below 0.48 fs): wide enough to
    fix the white floor on both sides, narrow enough to leave the next flexural mode (6.3
    f0 for a beam) out. Two passes: weights from the data, then from the first fit (the
    data's own scatter would bias the fit low). Raises ValueError without a peak.
    """
    from scipy.optimize import curve_fit

    white, low, f0, q = _first_guess(spectrum, *search_hz)
    f, s = spectrum.frequency_hz, spectrum.psd_m2_per_hz
    lo = max(search_hz[0], f0 / 3.0)
    hi = min(search_hz[1], 3.0 * f0, 0.48 * sample_rate_hz)
    band = (f >= lo) & (f <= hi)
    fb, sb = f[band], s[band]
    if fb.size < 20:
        raise ValueError(f"only {fb.size} bins in the fit band {lo:.0f}..{hi:.0f} Hz")

    def model(nu, w, a, f0_, q_):
        return sho_psd(nu, w, a, f0_, q_, sample_rate_hz)

    scale = float(np.median(sb))  # fit in units of the floor: well-conditioned
    p0 = (white / scale, low / scale, f0, q)
    bounds = ((0.0, 0.0, lo, 0.3), (np.inf, np.inf, hi, 1e5))
    sigma = sb / scale / math.sqrt(spectrum.averages)
    params, _ = curve_fit(model, fb, sb / scale, p0=p0, sigma=sigma, bounds=bounds, maxfev=20_000)
    for _ in range(2):  # reweight with the model's own expected scatter
        sigma = model(fb, *params) / math.sqrt(spectrum.averages)
        params, cov = curve_fit(
            model, fb, sb / scale, p0=params, sigma=sigma, absolute_sigma=True,
            bounds=bounds, maxfev=20_000,
        )  # fmt: skip
    fitted = model(fb, *params)
    chi2 = float(np.sum(((sb / scale - fitted) / sigma) ** 2) / max(fb.size - 4, 1))
    # a worse fit than the noise allows widens the uncertainty; so do the bins' correlations
    cov = cov * max(chi2, 1.0) * HANN_BIN_CORRELATION
    w, a, f0, q = (float(v) for v in params)
    area = math.pi / 2.0 * a * f0 * q
    # d(area)/d(a, f0, q) = area / a, area / f0, area / q
    gradient = np.array([0.0, area / a, area / f0, area / q])
    area_u = float(math.sqrt(gradient @ cov @ gradient))
    return PeakFit(
        resonance_hz=f0,
        resonance_u_hz=float(math.sqrt(cov[2, 2])),
        quality_factor=q,
        quality_factor_u=float(math.sqrt(cov[3, 3])),
        mean_square_m2=area * scale,
        mean_square_u_m2=area_u * scale,
        white_m2_per_hz=w * scale,
        low_frequency_m2_per_hz=a * scale,
        reduced_chi2=chi2,
        band_hz=(float(fb[0]), float(fb[-1])),
        bins=int(fb.size),
        bins_across_peak=f0 / q / spectrum.resolution_hz,
        peak_over_white=a * q * q / w if w > 0 else math.inf,
        fitted_psd=fitted * scale,
        band_mask=band,
    )


def equipartition_spring_constant(mean_square_m2: float, temperature_k: float) -> float:
    """k = chi kB T / <x1²> (chi: the displacement sensor's first-mode correction)."""
    return MODE_CORRECTION_DISPLACEMENT * BOLTZMANN_J_PER_K * temperature_k / mean_square_m2


def air_density_kg_per_m3(temperature_k: float, pressure_pa: float = STANDARD_PRESSURE_PA):
    """Dry air as an ideal gas."""
    return pressure_pa * AIR_MOLAR_MASS_KG_PER_MOL / (GAS_CONSTANT_J_PER_MOL_K * temperature_k)


def air_viscosity_pa_s(temperature_k: float) -> float:
    """Sutherland's law for air."""
    mu0, t0, s = SUTHERLAND_REFERENCE
    return mu0 * (temperature_k / t0) ** 1.5 * (t0 + s) / (temperature_k + s)


def _omega_correction(reynolds: float) -> complex:
    """Sader (1998): the rectangular section's correction to the circular cylinder's
    hydrodynamic function, rational in tau = log10(Re) (valid 1e-6 < Re < 1e4)."""
    t = math.log10(reynolds)
    real = (
        0.91324 - 0.48274 * t + 0.46842 * t**2 - 0.12886 * t**3 + 0.044055 * t**4
        - 0.0035117 * t**5 + 0.00069085 * t**6
    ) / (
        1 - 0.56964 * t + 0.48690 * t**2 - 0.13444 * t**3 + 0.045155 * t**4
        - 0.0035862 * t**5 + 0.00069085 * t**6
    )  # fmt: skip
    imag = (
        -0.024134 - 0.029256 * t + 0.016294 * t**2 - 0.00010961 * t**3
        + 0.000064577 * t**4 - 0.000044510 * t**5
    ) / (
        1 - 0.59702 * t + 0.55182 * t**2 - 0.18357 * t**3 + 0.079156 * t**4
        - 0.014369 * t**5 + 0.0028361 * t**6
    )  # fmt: skip
    return complex(real, imag)


def hydrodynamic_function(reynolds: float) -> complex:
    """Gamma(Re) of a rectangular beam: Omega(Re) x the circular cylinder's
    1 + 4 i K1(-i sqrt(i Re)) / (sqrt(i Re) K0(-i sqrt(i Re)))."""
    from scipy.special import kv

    root = np.sqrt(1j * reynolds)
    circular = 1.0 + 4j * kv(1, -1j * root) / (root * kv(0, -1j * root))
    return _omega_correction(reynolds) * complex(circular)


@dataclass(frozen=True)
class SaderEstimate:
    spring_constant_n_per_m: float
    reynolds_number: float
    hydrodynamic_imag: float
    air_density_kg_per_m3: float
    air_viscosity_pa_s: float


def sader_spring_constant(
    length_m: float, width_m: float, resonance_hz: float, quality_factor: float,
    temperature_k: float, pressure_pa: float = STANDARD_PRESSURE_PA,
) -> SaderEstimate:  # fmt: skip
    """k = 0.1906 rho b² L Q Gamma_i(Re) w0², Re = rho w0 b² / (4 mu) (Sader et al. 1999).

    Valid for a rectangular lever with L/b > 3 in a fluid that alone damps it, Q >> 1."""
    rho = air_density_kg_per_m3(temperature_k, pressure_pa)
    mu = air_viscosity_pa_s(temperature_k)
    w0 = 2.0 * math.pi * resonance_hz
    reynolds = rho * w0 * width_m**2 / (4.0 * mu)
    gamma_i = hydrodynamic_function(reynolds).imag
    k = 0.1906 * rho * width_m**2 * length_m * quality_factor * gamma_i * w0**2
    return SaderEstimate(k, reynolds, gamma_i, rho, mu)
