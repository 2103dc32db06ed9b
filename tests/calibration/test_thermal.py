"""The thermal tune against the simulated world's truth, and its fit on known spectra.

The world's soft lever: first free mode 15 688 Hz (the 4-DOF model, tuned preset), Q =
1/(alpha w1) = 11.3, static stiffness 0.2 N/m (Table 1, the quasi-static lever's). The
procedure's k uses the ideal beam's mode correction 0.971 while the model lever puts
0.901 of its thermal variance in its first mode, so k reads 7.7 % high: inside the 5 %
(standard) the record allows the mode correction, which is what the test checks.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from rig.calibrations import thermal, thermal_fit
from rig.calibrations.lever import lever_constants
from rig.config import load_config
from sim_backends.cantilever.parameters import CantileverParameters
from sim_backends.cantilever.stiffness import eigen_summary
from tests.conftest import copy_of_shipped_records, run_protocol, run_rig

SOFT_F0_HZ = float(
    eigen_summary(CantileverParameters.preset("soft", "tuned")).free_frequencies_hz[0]
)
SOFT_K_N_PER_M = 0.2


@pytest.fixture(scope="module")
def tunes(tmp_path_factory):
    """The thermal tune's measuring run on the soft lever, 2 s each, over 5 seeds."""
    out = tmp_path_factory.mktemp("thermal")
    given = {"cantilever": "soft", "duration": "2s"}
    return [
        run_protocol(thermal.MEASUREMENT, load_config(), out, given, seed=seed) for seed in range(5)
    ]


def test_f0_within_1_percent_and_k_within_its_uncertainty_over_5_seeds(tunes):
    for outcome in tunes:
        assert outcome.status == "complete", outcome.error
        v = outcome.result
        assert v["resonance_hz"] == pytest.approx(SOFT_F0_HZ, rel=0.01)
        # the stated uncertainty of f0 is honest too (expanded, k = 3)
        assert abs(v["resonance_hz"] - SOFT_F0_HZ) <= v["resonance_uncertainty_hz"]
        assert (
            abs(v["spring_constant_n_per_m"] - SOFT_K_N_PER_M)
            <= v["spring_constant_uncertainty_n_per_m"]
        )
        # Q: the model's damping, 1/(alpha w1)
        q_true = 1 / (9e-7 * 2 * np.pi * SOFT_F0_HZ)
        assert abs(v["quality_factor"] - q_true) <= v["quality_factor_uncertainty"]
        assert v["psd_fit_residual"] == pytest.approx(1.0, abs=0.2)  # the noise alone
        checks = {c.name: c for c in thermal.judge(v, "soft", v["sample_rate_hz"])}
        assert all(c.passed for c in checks.values() if not c.advisory), checks


def test_sader_disagrees_on_the_simulated_lever_and_says_so(tunes):
    """The world damps its levers by the model's alpha (Q 11.3), not by the air (Sader's
    hydrodynamic function gives the world's lever Q 48 in air), so Sader's k is about a
    quarter of the truth: flagged (advisory), not refused."""
    v = tunes[0].result
    assert 0.15 < v["sader_to_thermal_ratio"] < 0.3
    sader = {c.name: c for c in thermal.judge(v, "soft", v["sample_rate_hz"])}["sader"]
    assert sader.advisory and not sader.passed and "air alone" in sader.detail


def test_the_stiff_lever_is_refused_before_anything_runs_with_the_alternative(tmp_path):
    done = run_rig("calibrate", "thermal", "--out", str(tmp_path / "runs"))
    assert done.returncode == 2
    assert "320 kHz" in done.stderr and "0.4 x the 200 kS/s" in done.stderr
    assert "reference lever" in done.stderr and "--cantilever soft" in done.stderr
    assert not (tmp_path / "runs").exists()


def test_the_thermal_record_is_stored_and_becomes_the_levers_k(tmp_path):
    folder = copy_of_shipped_records(tmp_path / "cal")
    done = run_rig(
        "calibrate", "thermal", "--cantilever", "soft", "--duration", "2s", "--seed", "7",
        "--calibration-dir", str(folder), "--out", str(tmp_path / "runs"), "--json",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    new = json.loads(done.stdout)
    assert new["record"]["components"]["cantilever"] == "sim-CONTR-soft"
    assert "deflection-sim-0001" in new["record"]["built_on"]  # the free-lever gain used
    assert "warning: thermal tune: sader" in done.stderr
    assert new["plot"].endswith(".png") and Path(new["plot"]).is_file()  # the spectrum figure
    config = load_config()
    soft = lever_constants(config, "soft", calibration_dir=folder)
    assert soft.measured and soft.source == new["record"]["id"]
    assert soft.spring_constant_n_per_m == new["values"]["spring_constant_n_per_m"]
    stiff = lever_constants(config, "stiff", calibration_dir=folder)  # not this lever's
    assert not stiff.measured and stiff.source == "Table 1"
    assert stiff.spring_constant_n_per_m == 40.0


def _synthetic_spectrum(seed: int, f0=20_000.0, q=30.0, area=2e-20, white=1e-23, k=800):
    """A Welch-like spectrum: the model times chi-squared(2K)/2K scatter."""
    f = np.arange(0, 100_000, 25.0)
    low = area / (np.pi / 2 * f0 * q)
    model = thermal_fit.sho_psd(f, white, low, f0, q, 200_000.0)
    rng = np.random.default_rng(seed)
    psd = model * rng.chisquare(2 * k, f.size) / (2 * k)
    return thermal_fit.Spectrum(f, psd, float(k), 8000), model


def test_the_fit_recovers_a_known_oscillator_within_its_uncertainty():
    for seed in range(3):
        spectrum, _ = _synthetic_spectrum(seed)
        fit = thermal_fit.fit_thermal_peak(spectrum, 200_000.0, (200.0, 96_000.0))
        assert abs(fit.resonance_hz - 20_000.0) <= 3 * fit.resonance_u_hz
        assert abs(fit.quality_factor - 30.0) <= 3 * fit.quality_factor_u
        assert abs(fit.mean_square_m2 - 2e-20) <= 3 * fit.mean_square_u_m2
        assert fit.reduced_chi2 == pytest.approx(1.0, abs=0.15)


def test_the_stated_uncertainties_of_f0_and_q_match_their_spread_over_40_records():
    """Real thermal noise of one mode (the world's exact sampling, sim_backends/
    lever_thermal.py), 2 s each, through the tune's own Welch spectrum and fit: the
    errors over their stated standard uncertainties scatter with a spread of 1. Without
    the Hann bins' correlation (thermal_fit.HANN_BIN_CORRELATION) it was 1.33 and 1.36."""
    from sim_backends.lever_thermal import LeverThermalNoise, ThermalMode

    f0, q, rate_hz = 15_688.0, 11.27, 200_000.0
    mode = ThermalMode(f0, 1.0 / (2.0 * q), 1.0, 0.2)
    z_f0, z_q = [], []
    for seed in range(40):
        noise = LeverThermalNoise((mode,), 296.15, rate_hz, np.random.default_rng(seed))
        x_m = np.random.default_rng(1000 + seed).normal(0.0, 2e-11, 400_000)  # a pickup floor
        noise.add_to(x_m)
        spectrum = thermal_fit.displacement_psd(x_m, rate_hz, 4096)
        fit = thermal_fit.fit_thermal_peak(spectrum, rate_hz, (1000.0, 80_000.0))
        z_f0.append((fit.resonance_hz - f0) / fit.resonance_u_hz)
        z_q.append((fit.quality_factor - q) / fit.quality_factor_u)
    for z in (np.array(z_f0), np.array(z_q)):
        assert 0.75 <= z.std(ddof=1) <= 1.25, z.std(ddof=1)
        assert abs(z.mean()) <= 0.5  # no bias of the fit itself (2 sigma of the mean: 0.32)


def test_a_line_in_the_band_shows_in_the_residual():
    spectrum, model = _synthetic_spectrum(1)
    psd = spectrum.psd_m2_per_hz.copy()
    psd[np.argmin(np.abs(spectrum.frequency_hz - 35_000.0))] += 50 * model.max()  # a pickup line
    lined = thermal_fit.Spectrum(spectrum.frequency_hz, psd, spectrum.averages, 8000)
    fit = thermal_fit.fit_thermal_peak(lined, 200_000.0, (200.0, 96_000.0))
    assert fit.reduced_chi2 > thermal.MAX_REDUCED_CHI2


def test_air_at_20_c_and_the_hydrodynamic_function_at_high_reynolds_number():
    # dry air at 20 °C, 101.325 kPa: 1.204 kg/m³ and 1.81e-5 Pa s (handbook values)
    assert thermal_fit.air_density_kg_per_m3(293.15) == pytest.approx(1.204, rel=0.002)
    assert thermal_fit.air_viscosity_pa_s(293.15) == pytest.approx(1.81e-5, rel=0.01)
    # the circular cylinder's part: Gamma -> 1 + 2 sqrt(2) (1 + i) / sqrt(Re) as Re grows
    re = 1e4
    cylinder = thermal_fit.hydrodynamic_function(re) / thermal_fit._omega_correction(re)
    assert cylinder.imag == pytest.approx(2 * np.sqrt(2) / 100, rel=0.02)
    assert cylinder.real == pytest.approx(1 + 2 * np.sqrt(2) / 100, rel=0.002)
    # the rectangle's correction at Re = 1 is the rational functions' leading terms
    assert thermal_fit._omega_correction(1.0) == pytest.approx(0.91324 - 0.024134j)


def test_with_a_known_spring_constant_the_tune_measures_the_pickups_gain(tmp_path):
    """The other way round, with no free-lever record in the store at all: k = 0.2 N/m
    given, the gain follows from the peak's area in volts². The world's pickup is
    666.67 nm/V; the ideal beam's mode correction makes the gain read sqrt(0.971/0.901)
    = 3.8 % high, inside the uncertainty (the correction's 5 % counts half in a gain)."""
    from calibration.records import shipped_dir

    store = tmp_path / "cal"
    store.mkdir()
    sensor = shipped_dir() / "pressure-sensor-sim-0001.toml"
    (store / sensor.name).write_text(sensor.read_text())  # no deflection record
    given = {
        "cantilever": "soft", "duration": "2s", "spring_constant": "0.2N/m",
        "spring_constant_uncertainty": "0.01N/m",
    }  # fmt: skip
    outcome = run_protocol(
        thermal.MEASUREMENT, load_config(), tmp_path, given, seed=2, calibration_dir=store
    )
    assert outcome.status == "complete", outcome.error
    v = outcome.result
    truth = 1e9 / 1.5e6
    gain, gain_u = v["free_lever_gain_nm_per_v"], v["free_lever_gain_uncertainty_nm_per_v"]
    assert abs(gain - truth) <= gain_u
    assert gain_u / gain < thermal.MAX_GAIN_RELATIVE_UNCERTAINTY
    assert v["resonance_hz"] == pytest.approx(SOFT_F0_HZ, rel=0.01)
