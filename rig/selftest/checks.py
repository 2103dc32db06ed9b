"""Checks of the sensor wiring, its supply and zero, channel noise and the pickup's rest.

Each is a pure function of recorded signals (numpy arrays in volts, taken with the pump
off and the line vented) that returns a `Verdict`. Bands come from the MPXV5050GP
datasheet (drivers/mpxv5050gp.py, docs/references.md §3) or are stated here with their reason.
"""

from __future__ import annotations

import numpy as np

from drivers.mpxv5050gp import OFFSET_RANGE_V, RATED_SUPPLY_V, SUPPLY_RANGE_V
from rig.selftest.spectrum import amplitude_spectrum, detrended_rms_v, mains_lines
from rig.selftest.verdict import Verdict, advice_for

POWERED_SUPPLY_MIN_V = 1.0
"""Below this the Vs channel carries no supply at all (the datasheet's least is 4.75 V)."""
UNPOWERED_BELOW_V = 0.05
"""Both channels below this: neither carries a sensor signal (the least offset is 0.088 V)."""
SUPPLY_STABILITY_PP_V = 0.025
"""Peak-to-peak of the Vs block means over the rest record: 0.5 % of 5 V. The reading is
ratiometric, so only fast wander (faster than one block) would matter; a supply moving
more than this in a second is failing or overloaded."""
NOISE_RMS_MAX_V = {
    "pressure_sensor_output": 0.005,
    "sensor_supply": 0.005,
    "deflection_signal": 0.010,
}
"""Broadband noise budget per channel. The sensor output: 5 mV rms = 0.056 kPa, under the
0.02 kPa settle band once averaged over a 10 ms block (2000 samples). The pickup: 10 mV
rms ≈ 7 nm at the simulated rig's 667 nm/V. Stage monitors: 5 mV ≈ 25 nm of X."""
STAGE_MONITOR_NOISE_RMS_MAX_V = 0.005
MAINS_WARN_V = 0.0005
MAINS_FAIL_V = 0.002
"""Peak amplitude of any mains line: 2 mV on the sensor output is 0.022 kPa, the settle
band; on the pickup 1.3 nm. Below 0.5 mV (a few ADC codes) it is not worth a cable."""
PICKUP_LINEAR_HALF_RANGE_UM = 6.0
"""The focus-error S-curve's linear zone, ±6 µm (Hwu et al., docs/references.md §7)."""
PICKUP_TRAVEL_NEEDED_UM = 4.0
"""The pressure sweep moves the lever 4 µm towards the sample (Fig. 7): the rest level
must leave that much of the linear zone."""
PICKUP_RAIL_MARGIN_UM = 0.5
"""Within this of the linear zone's end the output is at its rail."""


def _mean(v: np.ndarray) -> float:
    return float(np.mean(v))


def sensor_wiring(output_v: np.ndarray, supply_v: np.ndarray) -> Verdict:
    """The sensor is powered and its output and supply are on their own channels.

    Pump off, line vented: the output channel must read an offset (~0.2 V) well below the
    supply channel's ~5 V. Swapped wires show the reverse: the supply channel reads an
    offset-like level and the output channel a supply-like one.
    """
    out, vs = _mean(output_v), _mean(supply_v)
    figures = {"output_channel_v": out, "supply_channel_v": vs}
    value = f"Vs channel {vs:.3f} V, output channel {out:.3f} V"
    expected = f"Vs channel >= {POWERED_SUPPLY_MIN_V:g} V and above the output channel"
    if vs >= POWERED_SUPPLY_MIN_V and out < vs:
        return Verdict("sensor-wiring", "pass", value, expected, figures=figures)
    low, high = SUPPLY_RANGE_V
    if vs < POWERED_SUPPLY_MIN_V and low * 0.9 <= out <= high * 1.1:
        cause = "sensor-channels-swapped"
    elif vs < UNPOWERED_BELOW_V and out < UNPOWERED_BELOW_V:
        cause = "sensor-unpowered"
    else:
        cause = ""
    advice = advice_for(
        cause,
        "the sensor channels read neither a powered sensor nor a known wiring fault: "
        "measure Vs (pin 2) and Vout (pin 4) at the sensor with a meter",
    )
    return Verdict("sensor-wiring", "fail", value, expected, cause, advice, figures)


def sensor_supply(supply_block_means_v: np.ndarray) -> Verdict:
    """Vs inside the datasheet's 4.75..5.25 V, and steady over the record."""
    means = np.asarray(supply_block_means_v, dtype=float)
    mean, pp = float(means.mean()), float(np.ptp(means))
    low, high = SUPPLY_RANGE_V
    value = f"{mean:.3f} V, {pp * 1e3:.1f} mV peak-to-peak"
    expected = f"{low}..{high} V, <= {SUPPLY_STABILITY_PP_V * 1e3:g} mV peak-to-peak"
    figures = {"supply_v": mean, "supply_pp_v": pp}
    if not low <= mean <= high:
        advice = (
            f"Vs is {'low' if mean < low else 'high'}: the sensor's 5 V regulator or its "
            "wiring; the MPXV5050GP is specified for 4.75..5.25 V only"
        )
        return Verdict("sensor-supply", "fail", value, expected, "", advice, figures)
    if pp > SUPPLY_STABILITY_PP_V:
        advice = "Vs wanders: check the regulator's load and the 1 µF + 10 nF decoupling at pin 2"
        return Verdict("sensor-supply", "fail", value, expected, "", advice, figures)
    return Verdict("sensor-supply", "pass", value, expected, figures=figures)


def sensor_zero(output_v: np.ndarray, supply_v: np.ndarray) -> Verdict:
    """The output at 0 kPa (pump off, line vented), scaled to Vs = 5 V, in the datasheet's
    offset band 0.088..0.313 V."""
    out, vs = _mean(output_v), _mean(supply_v)
    at_5v = out / vs * RATED_SUPPLY_V
    low, high = OFFSET_RANGE_V
    value = f"{at_5v:.4f} V at Vs = 5 V ({out:.4f} V at {vs:.3f} V)"
    expected = f"{low}..{high} V at Vs = 5 V (datasheet offset)"
    figures = {"offset_v_at_5v": at_5v, "offset_fraction": out / vs}
    if low <= at_5v <= high:
        return Verdict("sensor-zero", "pass", value, expected, figures=figures)
    advice = (
        "the zero is outside the datasheet band: vent the line (pump off, tube open) and "
        "repeat; if it stays out, the sensor is damaged or its port is blocked"
    )
    return Verdict("sensor-zero", "fail", value, expected, "", advice, figures)


def channel_noise(channel: str, signal_v: np.ndarray, sample_rate_hz: float) -> Verdict:
    """rms about a straight line, and the mains lines (50/60 Hz and harmonics) named with
    their amplitude. Needs a record of >= 1 s for 1 Hz resolution."""
    name = f"noise:{channel}"
    rms = detrended_rms_v(signal_v)
    frequencies, amplitude = amplitude_spectrum(signal_v, sample_rate_hz)
    lines = mains_lines(frequencies, amplitude)
    rms_max = NOISE_RMS_MAX_V.get(channel, STAGE_MONITOR_NOISE_RMS_MAX_V)
    figures = {"rms_v": rms}
    for line in lines:
        figures[f"mains_{line.frequency_hz:g}hz_v"] = line.amplitude_v
    worst = max(lines, key=lambda line: line.amplitude_v) if lines else None
    named = ", ".join(
        f"{line.frequency_hz:g} Hz {line.amplitude_v * 1e3:.2f} mV"
        for line in sorted(lines, key=lambda line: -line.amplitude_v)[:3]
    )
    value = f"rms {rms * 1e3:.2f} mV; largest mains lines: {named or 'none resolved'}"
    expected = (
        f"rms <= {rms_max * 1e3:g} mV; mains lines < {MAINS_WARN_V * 1e3:g} mV "
        f"(fail at {MAINS_FAIL_V * 1e3:g} mV)"
    )
    hum = worst.amplitude_v if worst else 0.0
    if hum >= MAINS_FAIL_V:
        family = f"{worst.mains_hz:g} Hz mains"
        advice = f"{family} on {channel}: " + advice_for("mains-hum")
        return Verdict(name, "fail", value, expected, "mains-hum", advice, figures)
    if rms > rms_max:
        advice = (
            f"broadband noise on {channel} above its budget: check the cable's shield, the "
            "terminal configuration in the config (RSE/DIFF) and the source's own noise"
        )
        return Verdict(name, "fail", value, expected, "", advice, figures)
    if hum >= MAINS_WARN_V:
        advice = f"some mains pickup on {channel}: " + advice_for("mains-hum")
        return Verdict(name, "warn", value, expected, "mains-hum", advice, figures)
    return Verdict(name, "pass", value, expected, figures=figures)


def pickup_rest(deflection_v: np.ndarray, sensitivity_nm_per_v: float) -> Verdict:
    """The pickup's resting level leaves the sweep's travel inside the linear zone and is
    not at a rail. Volts become µm through the deflection record's sensitivity."""
    rest_v = _mean(deflection_v)
    rest_um = rest_v * sensitivity_nm_per_v * 1e-3
    band_um = PICKUP_LINEAR_HALF_RANGE_UM - PICKUP_TRAVEL_NEEDED_UM
    rail_um = PICKUP_LINEAR_HALF_RANGE_UM - PICKUP_RAIL_MARGIN_UM
    value = f"{rest_v:.3f} V = {rest_um:+.2f} µm from focus"
    expected = (
        f"within ±{band_um:g} µm of focus (±{band_um / sensitivity_nm_per_v * 1e3:.2f} V); "
        f"rail beyond ±{rail_um:g} µm"
    )
    figures = {"rest_v": rest_v, "rest_um": rest_um}
    if abs(rest_um) >= rail_um:
        return Verdict(
            "pickup-rest", "fail", value, expected, "pickup-saturated",
            advice_for("pickup-saturated"), figures,
        )  # fmt: skip
    if abs(rest_um) > band_um:
        advice = (
            "the lever rests off focus: the sweep's 4 µm would leave the linear zone; "
            "refocus the pickup towards 0 V, then rig calibrate deflection"
        )
        return Verdict("pickup-rest", "warn", value, expected, "", advice, figures)
    return Verdict("pickup-rest", "pass", value, expected, figures=figures)
