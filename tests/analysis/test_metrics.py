"""Per-pass metrics, deflection-to-height, on synthetic passes with known answers."""

import json
import math

import numpy as np
import pytest

from rig.analysis import (
    GratingReference,
    analyse_pass,
    compliance_sensitivity_nm_per_v,
    height_from_deflection_m,
)

RATE_HZ = 200e3
SPEED = 112e-6


def clean_pass(length_m=20e-6, noise_m=0.2e-9, seed=0):
    t = np.arange(0.0, length_m / SPEED, 1.0 / RATE_HZ)
    x = SPEED * t
    z = GratingReference().height_at(x)
    return t, x, z + np.random.default_rng(seed).normal(0.0, noise_m, x.size)


def test_overshoot_after_rises_gives_bounce_and_settling():
    # after every rise the tip overshoots by B e^(-(t - t_end)/tau): bounce = B, and it
    # enters the 5 % band (12 nm) for good at tau * ln(B / 12 nm)
    b, tau = 48e-9, 1e-3
    t, x, z = clean_pass()
    for edge in GratingReference().edges(0.0, 20e-6):
        if edge.kind == "rise":
            after = (x >= edge.x_end_m) & (x < edge.x_end_m + 1000e-9)
            z[after] += b * np.exp(-(x[after] - edge.x_end_m) / SPEED / tau)
    result = analyse_pass(t, x, z)
    # 0.2 nm noise and a phase fitted to < 0.1 nm: bounce within 1 nm of B
    assert result.bounce_m == pytest.approx(b, abs=1e-9)
    assert result.max_deviation_m == pytest.approx(b, abs=1e-9)
    assert result.peak_m == pytest.approx(240e-9 + b, abs=1e-9)
    expected = tau * math.log(b / 12e-9)  # 1.386 ms
    # band edge crossed at 12 nm/ms: 0.2 nm noise moves it by ~20 us; allow 3 % (42 us)
    assert result.settling_after_rise_s == pytest.approx(expected, rel=0.03)
    assert result.settling_after_fall_s == pytest.approx(0.0, abs=1e-5)  # never left the band
    assert result.settle_band_m == pytest.approx(0.05 * result.step_height_m)
    # a tip above the surface is off it: the overshoot is a flight launched by each rise
    assert result.contact_lost
    assert {i.after_edge for i in result.contact.intervals} == {"rise"}
    assert len(result.contact.intervals) == 10


def test_clean_pass_figures_and_json_keys():
    t, x, z = clean_pass(noise_m=1e-9)
    result = analyse_pass(t, x, z)
    # 2 % and 1 % are the bounds; the synthetic line does far better (tests in
    # test_analysis_steps.py bound them at 0.2 % and 0.05 %)
    assert result.step_height_m == pytest.approx(240e-9, rel=0.02)
    assert result.pitch_m == pytest.approx(2e-6, rel=0.01)
    assert result.speed_m_per_s == pytest.approx(SPEED, rel=1e-9)
    assert result.direction == 1
    # bounce and deviation of a perfect tracker are the largest noise samples: about 4 to
    # 5 sigma over 35 715 samples of 1 nm
    assert 3e-9 < result.bounce_m < 6e-9
    figures = result.as_dict()
    json.dumps(figures)  # all JSON types (NaN became None)
    for key in (
        "step_height_nm", "step_height_uncertainty_nm", "pitch_um", "pitch_uncertainty_um",
        "peak_nm", "bounce_nm", "max_deviation_nm", "time_out_of_contact_us",
        "fraction_out_of_contact", "longest_flight_us", "contact_lost",
        "settling_after_rise_us", "settling_after_fall_us", "intervals",
    ):  # fmt: skip
        assert key in figures, key
    assert figures["step_height_nm"] == pytest.approx(240, rel=0.02)
    assert figures["contact_lost"] is False and figures["intervals"] == []


def test_flights_after_falls_are_reported():
    t, x, z = clean_pass(noise_m=1e-9)
    for edge in GratingReference().edges(0.0, 20e-6):
        if edge.kind == "fall":
            s = x - edge.x_end_m
            flight = (s > 0) & (s < 200e-9)
            z[flight] += 40e-9 * (1 - s[flight] / 200e-9) ** 2
    figures = analyse_pass(t, x, z).as_dict()
    assert figures["contact_lost"] is True
    assert figures["contact_loss_after_falls"] == figures["contact_loss_intervals"] == 10
    # each flight lasts 200 nm / 112 um/s = 1.79 ms; the detected part is ~70 % of it
    assert 1000 < figures["longest_flight_us"] < 1790
    assert figures["bounce_nm"] == pytest.approx(40, abs=3)  # the flight's 40 nm, +-3 sigma


def test_pass_refusals():
    t, x, z = clean_pass(length_m=2e-6)
    with pytest.raises(ValueError, match="at least two"):
        analyse_pass(t, x, z)  # one period: no pitch
    with pytest.raises(ValueError, match="no finite samples"):
        analyse_pass(t, x, np.full(t.size, np.nan))


def test_height_from_deflection_sign_and_scale():
    # positive volts = tip towards the sample (drivers/optical_pickup.py), so +0.36 V
    # at 666.67 nm/V is the tip 240 nm lower
    h = height_from_deflection_m(np.array([0.1, 0.46]), 666.67, zero_v=0.1)
    np.testing.assert_allclose(h, [0.0, -240.0012e-9], rtol=1e-9)
    h_up = height_from_deflection_m(np.array([0.36]), 666.67, positive_volts_towards_sample=False)
    assert h_up[0] == pytest.approx(240.0012e-9, rel=1e-9)
    with pytest.raises(ValueError, match="positive number of nm/V"):
        height_from_deflection_m(np.zeros(3), -1.0)


def test_compliance_sensitivity_includes_the_contact_transmission():
    # in contact the tip follows g = 10/11 of the surface (tuned preset); the pickup gives
    # 1.5 V/um of tip motion, volts rising as the tip moves down: the sensitivity that
    # turns volts into surface height is 1/(1.5e6 * g) m/V = 733.33 nm/V
    z = np.linspace(0, 200e-9, 101)
    volts = 0.02 - 1.5e6 * (10 / 11) * z
    fit = compliance_sensitivity_nm_per_v(z, volts)
    assert fit.sensitivity_nm_per_v == pytest.approx(733.333, rel=1e-6)
    assert fit.slope_v_per_m < 0
    step_v = -1.5e6 * (10 / 11) * 240e-9  # a 240 nm step seen through the tip
    height = height_from_deflection_m(np.array([step_v]), fit.sensitivity_nm_per_v)
    assert height[0] == pytest.approx(240e-9, rel=1e-6)
    with pytest.raises(ValueError, match="does not move"):
        compliance_sensitivity_nm_per_v(np.zeros(5), np.arange(5.0))
